"""Reading rosbag2 storage files record by record (pure), without their index or summary.

Used by ``salvage`` on files whose writer died, and by the analysis as its fast reader of
complete bags (rosbags' reader parses every channel's QoS YAML with ruamel on each open,
which costs more than decoding a whole 10-s run; here QoS parsing is optional).

- MCAP: records from the header on: chunks (decompressed, CRC checked when set), schemas,
  channels and messages inside or outside chunks, and the metadata records (``bag_tools``
  custom data, ``rosbag2``). Reading stops at the data end, the footer or a record truncated
  by the end of the file — the chunk being written when the process died. A damaged record
  in between (it does not parse, or fails its CRC) is skipped: a chunk with a consistent
  header exactly, anything else up to the next chunk whose header is consistent; only the
  damaged chunk(s) are lost (``Recovered.damaged``; a closed file's summary statistics give
  the exact number of lost messages).
- sqlite3: for salvage the database and its ``-journal`` / ``-wal`` are copied to a temporary
  directory and opened there, so SQLite rolls the hot journal back (or replays the WAL) on
  the copy and the original stays as it was; complete bags are opened read-only in place.
  Messages come in insertion order (= receive order).

The MCAP record layouts and their readers: ``mcap_records``; what a scan gives: ``recovered``.
"""

from __future__ import annotations

import contextlib
import shutil
import sqlite3
import struct
import tempfile
from binascii import crc32
from collections import Counter
from collections.abc import Collection
from pathlib import Path
from typing import Any

from rosbags.rosbag2.storage_mcap import DECOMPRESSORS
from ruamel.yaml import YAML

from . import mcap_records as mcap
from .recovered import Damage, Recovered, Topic
from .storage import CUSTOM_DATA_RECORD


class BagError(Exception):
    """A bag that cannot be used as asked; the message is one line for the user."""


# --- MCAP -----------------------------------------------------------------------------------

class _McapScan:
    """One pass over an MCAP file held in memory. The data section is read record by record;
    a record that does not parse is skipped — a chunk with a consistent header exactly, else
    up to the next chunk whose header is consistent (``_next_chunk``) — so only the damaged
    chunk(s) are lost. A closed file's summary (found through the footer) supplies the
    channels, the statistics (message counts: what was lost) and the chunk offsets."""

    def __init__(self, out: Recovered, topics: Collection[str] | None, data: bytes) -> None:
        self.out = out
        self.topics = topics
        self.data = data
        self.schemas: dict[int, tuple[str, str]] = {}  # id -> (name, data)
        self.channels: dict[int, tuple[str, int, dict[str, str]]] = {}  # id -> topic, schema
        self.summary_channels: dict[int, tuple[str, int, dict[str, str]]] = {}
        self.summary_schemas: dict[int, tuple[str, str]] = {}
        self.skip: set[int] = set()  # channels known and not wanted
        self.messages: list[tuple[int, int, bytes]] = []
        self.metadata_yaml: dict[str, Any] | None = None
        self.statistics: dict[int, int] | None = None  # channel -> messages
        self.chunk_starts: list[int] = []  # from the summary's chunk indexes
        self.bad_chunk: Damage | None = None  # the last damaged chunk, for its indexes

    # --- the file ------------------------------------------------------------------------
    def run(self) -> None:
        data = self.data
        size = len(data)
        end = self.summary(size)
        self.out.complete = end is not None
        self.section(8, size if end is None else end)
        self.resolve()

    def summary(self, size: int) -> int | None:
        """The footer's summary start (= end of the data section) of a closed file, None if
        it has no valid footer; reads the summary's records (best effort: a damaged summary
        only costs the loss figures)."""
        foot = size - 8 - mcap.FOOTER.size
        if foot < 8 or self.data[size - 8:] != mcap.MCAP_MAGIC:
            return None
        op, length, start, _offsets, _crc = mcap.FOOTER.unpack_from(self.data, foot)
        if op != mcap.OP_FOOTER or length != mcap.FOOTER.size - 9:
            return None
        if not 8 < start <= foot:
            return foot  # no summary (0) or a damaged offset: the data run to the footer
        pos = start
        with contextlib.suppress(mcap.CorruptError, struct.error, UnicodeDecodeError):
            while pos < foot:
                op, a, b = mcap.head(self.data, pos, foot)
                self.summary_record(op, a, b)
                pos = b
        return int(start)

    def summary_record(self, op: int, a: int, b: int) -> None:
        data = self.data
        if op == mcap.OP_SCHEMA:
            sid, name, _enc, text = self.schema(a, b)
            self.summary_schemas[sid] = (name, text)
        elif op == mcap.OP_CHANNEL:
            cid, channel = self.channel(a, b)
            self.summary_channels[cid] = channel
        elif op == mcap.OP_STATISTICS:
            p = a + 8 + 2 + 4 * 4 + 8 + 8  # message/schema/channel/attachment/... counts, times
            n = mcap.u32(data, p)
            if p + 4 + n > b or n % 10:
                raise mcap.CorruptError("statistics")
            self.statistics = {int(mcap.U16.unpack_from(data, q)[0]):
                               int(mcap.U64.unpack_from(data, q + 2)[0])
                               for q in range(p + 4, p + 4 + n, 10)}
        elif op == mcap.OP_CHUNK_INDEX:
            self.chunk_starts.append(int(mcap.U64.unpack_from(data, a + 16)[0]))

    def section(self, pos: int, end: int) -> None:
        """The data section [pos, end): records until Data End, skipping damage."""
        data = self.data
        while pos < end:
            try:
                try:
                    op, a, b = mcap.head(data, pos, end)
                    if op not in mcap.DATA_OPS or (op == mcap.OP_HEADER and pos != 8):
                        raise mcap.CorruptError(f"opcode {op:#x} in the data section")
                    if not self.record(op, a, b):
                        self.out.complete = True  # Data End / Footer
                        return
                except (struct.error, UnicodeDecodeError, ValueError) as exc:
                    raise mcap.CorruptError(str(exc)) from None
            except mcap.BadChunkError:
                self.bad_chunk = self.damage(pos, b, 1, 0)
                pos = b
                continue
            except mcap.CorruptError as exc:
                self.bad_chunk = None
                nxt = self.next_chunk(pos + 1, end)
                if nxt is None:
                    if isinstance(exc, mcap.TruncatedError) and not self.out.complete:
                        self.out.note = "file ends inside a record (writer killed)"
                        self.out.dropped_bytes = len(data) - pos
                    else:
                        self.damage(pos, end, None, None)
                    return
                self.damage(pos, nxt, None, None)
                pos = nxt
                continue
            pos = b

    def damage(self, start: int, end: int, chunks: int | None,
               messages: int | None) -> Damage:
        """Record a skipped region (merged with one it continues)."""
        regions = self.out.damaged
        if regions and regions[-1].end == start:
            last = regions[-1]
            last.end = end
            last.chunks = None if last.chunks is None or chunks is None else last.chunks + chunks
            last.messages = (None if last.messages is None or messages is None
                             else last.messages + messages)
            return last
        regions.append(Damage(start, end, chunks, messages))
        return regions[-1]

    def next_chunk(self, pos: int, end: int) -> int | None:
        """The next offset >= ``pos`` where a chunk record with a consistent header starts."""
        data = self.data
        while True:
            pos = data.find(b"\x06", pos, end - 9)
            if pos < 0:
                return None
            try:
                _op, a, b = mcap.head(data, pos, end)
                mcap.chunk_header(data, a, b)
                return pos
            except (mcap.CorruptError, struct.error):
                pos += 1

    # --- records -------------------------------------------------------------------------
    def record(self, op: int, a: int, b: int) -> bool:
        """Handle one record of the data section; False at its end."""
        data = self.data
        if op == mcap.OP_CHUNK:
            self.chunk(a, b)
            self.bad_chunk = None
        elif op == mcap.OP_MESSAGE_INDEX:
            _cid, n = struct.unpack_from("<HI", data, a)
            if a + 6 + n != b or n % 16:
                raise mcap.CorruptError("message index")
            if self.bad_chunk is not None and self.bad_chunk.messages is not None:
                self.bad_chunk.messages += n // 16  # the damaged chunk's messages
        elif op in (mcap.OP_SCHEMA, mcap.OP_CHANNEL, mcap.OP_MESSAGE):
            self.commit([(op, a, b)], data)
        elif op == mcap.OP_METADATA:
            name, p = mcap.str_at(data, a, b)
            meta, _ = mcap.map_at(data, p, b)
            if name == CUSTOM_DATA_RECORD:
                self.out.custom_data.update(meta)
            elif name == "rosbag2" and "serialized_metadata" in meta:
                self.metadata_yaml = YAML(typ="safe").load(meta["serialized_metadata"])
        elif op in (mcap.OP_DATA_END, mcap.OP_FOOTER):
            return False
        return True

    def chunk(self, a: int, b: int) -> None:
        """A chunk's records, all or none (``mcap.BadChunkError`` if any is damaged)."""
        size, crc, compression, p = mcap.chunk_header(self.data, a, b)
        try:
            raw = DECOMPRESSORS[compression](self.data[p:b], size)
        except Exception:  # any decompressor's error: the compressed bytes are damaged
            raise mcap.BadChunkError("chunk does not decompress") from None
        if len(raw) != size or (crc and crc32(raw) != crc):
            raise mcap.BadChunkError("chunk size or CRC mismatch")
        records = []
        pos = 0
        try:
            while pos < size:
                op, ra, rb = mcap.head(raw, pos, size)
                if op not in mcap.CHUNK_OPS:
                    raise mcap.CorruptError(f"opcode {op:#x} in a chunk")
                records.append((op, ra, rb))
                pos = rb
            self.commit(records, raw)
        except (mcap.CorruptError, struct.error, UnicodeDecodeError, ValueError):
            raise mcap.BadChunkError("chunk records do not parse") from None

    def commit(self, records: list[tuple[int, int, int]], data: bytes) -> None:
        """Schemas, channels and messages of one chunk (parsed first, kept if all parse)."""
        schemas: list[tuple[int, str, str]] = []
        channels: list[tuple[int, tuple[str, int, dict[str, str]]]] = []
        messages: list[tuple[int, int, bytes]] = []
        skip = self.skip
        unpack = mcap.MSG_HEAD.unpack_from
        for op, a, b in records:
            if op == mcap.OP_MESSAGE:
                if b - a < mcap.MSG_HEAD.size:
                    raise mcap.CorruptError("message too short")
                cid, _seq, log_time, _pub = unpack(data, a)
                if cid not in skip:
                    messages.append((cid, log_time, data[a + mcap.MSG_HEAD.size:b]))
            elif op == mcap.OP_SCHEMA:
                sid, name, _enc, text = self.schema(a, b, data)
                schemas.append((sid, name, text))
            else:
                channels.append(self.channel(a, b, data))
        for sid, name, text in schemas:
            self.schemas[sid] = (name, text)
        for cid, channel in channels:
            self.channels.setdefault(cid, channel)
            if self.topics is not None and channel[0] not in self.topics:
                skip.add(cid)
        if skip and messages:
            messages = [m for m in messages if m[0] not in skip]
        self.messages += messages

    def schema(self, a: int, b: int, data: bytes | None = None) -> tuple[int, str, str, str]:
        data = self.data if data is None else data
        (sid,) = mcap.U16.unpack_from(data, a)
        name, p = mcap.str_at(data, a + 2, b)
        encoding, p = mcap.str_at(data, p, b)
        text, _ = mcap.str_at(data, p, b)
        return int(sid), name, encoding, text

    def channel(self, a: int, b: int, data: bytes | None = None
                ) -> tuple[int, tuple[str, int, dict[str, str]]]:
        data = self.data if data is None else data
        cid, sid = struct.unpack_from("<HH", data, a)
        topic, p = mcap.str_at(data, a + 4, b)
        _encoding, p = mcap.str_at(data, p, b)
        meta, _ = mcap.map_at(data, p, b)
        return int(cid), (topic, int(sid), meta)

    # --- the result ------------------------------------------------------------------------
    def resolve(self) -> None:
        """Topics from the channels (the summary's fill in those a damaged chunk defined),
        the messages of known, wanted channels, and what was lost."""
        out = self.out
        schemas = {**self.summary_schemas, **self.schemas}
        for cid, (topic, sid, meta) in {**self.summary_channels, **self.channels}.items():
            if self.topics is None or topic in self.topics:
                name, text = schemas.get(sid, ("", ""))
                out.topics[cid] = Topic(topic, name, text, meta.get("topic_type_hash", ""),
                                        meta.get("offered_qos_profiles", ""))
        known = out.topics
        out.messages = [m for m in self.messages if m[0] in known]
        self.losses()
        if self.metadata_yaml:  # a closed bag: its own custom data wins
            out.custom_data.update({str(k): str(v) for k, v in
                                    (self.metadata_yaml.get("custom_data") or {}).items()})

    def losses(self) -> None:
        """Chunks lost per region (the summary's chunk offsets count them where a region's
        content is unknown) and messages lost (statistics minus what was recovered, exact)."""
        out = self.out
        if not out.damaged:
            return
        for region in out.damaged:
            if region.chunks is None and self.chunk_starts:
                region.chunks = sum(region.start <= s < region.end for s in self.chunk_starts)
        if self.statistics is not None:
            held = Counter(cid for cid, _, _ in out.messages)
            out.lost_messages = sum(max(0, n - held[cid]) for cid, n in self.statistics.items()
                                    if cid in out.topics)
        elif all(r.messages is not None for r in out.damaged):
            out.lost_messages = sum(r.messages or 0 for r in out.damaged)
        if all(r.chunks is not None for r in out.damaged):
            out.lost_chunks = sum(r.chunks or 0 for r in out.damaged)
        skipped = (f"{len(out.damaged)} damaged region(s) skipped: "
                   + ", ".join(f"bytes {r.start}..{r.end}" for r in out.damaged))
        out.note = f"{skipped}; {out.note}" if out.note else skipped


def scan_mcap(path: Path, topics: Collection[str] | None = None) -> Recovered:
    """Everything readable in an MCAP file (only the ``topics`` given, if any): up to a
    truncation at the end (a killed writer), and around damaged chunks (``damaged``)."""
    out = Recovered("mcap")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BagError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if data[:8] != mcap.MCAP_MAGIC:
        raise BagError(f"{path}: not an MCAP file (bad magic)")
    _McapScan(out, topics, data).run()
    return out


# --- sqlite3 --------------------------------------------------------------------------------

def scan_sqlite3(path: Path, topics: Collection[str] | None = None,
                 recover: bool = True) -> Recovered:
    """Every committed message of a sqlite3 bag (only the ``topics`` given, if any);
    ``recover``: work on a copy with the journal / WAL, else open the file read-only."""
    out = Recovered("sqlite3")
    with tempfile.TemporaryDirectory(prefix="bag-tools-salvage-") as tmp:
        copy = Path(tmp) / path.name
        for suffix in ("", "-journal", "-wal", "-shm") if recover else ():
            src = path.with_name(path.name + suffix)
            if src.exists():
                shutil.copy2(src, copy.with_name(copy.name + suffix))
                if suffix:
                    out.note = f"{suffix[1:]} file found (the writer did not close the database)"
        try:
            conn = (sqlite3.connect(str(copy)) if recover
                    else sqlite3.connect(f"file:{path}?mode=ro", uri=True))
            try:
                rows = conn.execute("SELECT id, name, type, offered_qos_profiles, "
                                    "type_description_hash FROM topics").fetchall()
                defs = {t: d for t, d in conn.execute(
                    "SELECT topic_type, encoded_message_definition FROM message_definitions")}
                for tid, name, msgtype, qos, type_hash in rows:
                    if topics is None or name in topics:
                        out.topics[int(tid)] = Topic(name, msgtype, defs.get(msgtype, ""),
                                                     type_hash or "", qos or "")
                wanted = out.topics
                out.messages = [(int(t), int(ts), bytes(d)) for t, ts, d in conn.execute(
                    "SELECT topic_id, timestamp, data FROM messages ORDER BY id") if t in wanted]
                for (text,) in conn.execute("SELECT metadata FROM metadata ORDER BY id"):
                    info = YAML(typ="safe").load(text) or {}
                    out.custom_data.update({str(k): str(v) for k, v in
                                            (info.get("custom_data") or {}).items()})
                    out.complete = out.complete or not info.get("provisional", False)
            finally:
                conn.close()
        except sqlite3.DatabaseError as exc:
            raise BagError(f"{path}: cannot read the sqlite3 database: {exc}") from None
    return out
