"""Reading rosbag2 storage files record by record (pure), without their index or summary.

Used by ``salvage`` on files whose writer died, and by the analysis as its fast reader of
complete bags (rosbags' reader parses every channel's QoS YAML with ruamel on each open,
which costs more than decoding a whole 10-s run; here QoS parsing is optional).

- MCAP: records from the header on: chunks (decompressed, CRC checked when set), schemas,
  channels and messages inside or outside chunks, and the metadata records (``bag_tools``
  custom data, ``rosbag2``). Reading stops at the data end, the footer or the first truncated
  or corrupt record — the chunk being written when the process died.
- sqlite3: for salvage the database and its ``-journal`` / ``-wal`` are copied to a temporary
  directory and opened there, so SQLite rolls the hot journal back (or replays the WAL) on
  the copy and the original stays as it was; complete bags are opened read-only in place.
  Messages come in insertion order (= receive order).
"""

from __future__ import annotations

import shutil
import sqlite3
import struct
import tempfile
from binascii import crc32
from collections.abc import Collection, Iterator
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any, BinaryIO

from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import DECOMPRESSORS
from ruamel.yaml import YAML

from .bag_writer import CUSTOM_DATA_RECORD


class BagError(Exception):
    """A bag that cannot be used as asked; the message is one line for the user."""


MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_METADATA, _OP_DATA_END = 0x0C, 0x0F


@dataclass
class Topic:
    name: str
    msgtype: str
    msgdef: str = ""
    type_hash: str = ""
    qos_yaml: str = ""  # offered QoS profiles as stored (rosbag2 YAML)

    def offered(self) -> list[Qos]:
        return parse_qos(self.qos_yaml) if self.qos_yaml else []


@dataclass
class Recovered:
    """What a storage file still holds."""

    storage: str
    topics: dict[int, Topic] = field(default_factory=dict)  # by channel / topic id
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)  # id, time, data
    custom_data: dict[str, str] = field(default_factory=dict)
    complete: bool = False  # the storage was closed properly (footer / final metadata)
    dropped_bytes: int = 0  # MCAP: bytes after the last readable record
    note: str = ""

    def counts(self) -> dict[str, int]:
        out = {t.name: 0 for t in self.topics.values()}
        for topic_id, _, _ in self.messages:
            out[self.topics[topic_id].name] += 1
        return dict(sorted(out.items()))


# --- MCAP -----------------------------------------------------------------------------------

def _string(bio: BinaryIO) -> str:
    (n,) = struct.unpack("<I", _exact(bio, 4))
    return _exact(bio, n).decode()


def _exact(bio: BinaryIO, n: int) -> bytes:
    data = bio.read(n)
    if len(data) != n:
        raise EOFError
    return data


def _string_map(bio: BinaryIO) -> dict[str, str]:
    (n,) = struct.unpack("<I", _exact(bio, 4))
    sub = BytesIO(_exact(bio, n))
    out: dict[str, str] = {}
    while sub.tell() < n:
        key = _string(sub)
        out[key] = _string(sub)
    return out


def _records(bio: BinaryIO, end: int) -> Iterator[tuple[int, bytes]]:
    """(opcode, body) until ``end`` or the first truncated record (EOFError)."""
    while bio.tell() < end:
        head = bio.read(9)
        if len(head) < 9:
            raise EOFError
        op, size = head[0], struct.unpack("<Q", head[1:])[0]
        if bio.tell() + size > end:
            raise EOFError
        yield op, _exact(bio, size)


class _McapScan:
    def __init__(self, out: Recovered, topics: Collection[str] | None) -> None:
        self.out = out
        self.topics = topics
        self.schemas: dict[int, tuple[str, str]] = {}  # id -> (name, data)
        self.metadata_yaml: dict[str, Any] | None = None

    def record(self, op: int, body: bytes, nested: bool) -> bool:
        """Handle one record; False at the end of the data section."""
        bio = BytesIO(body)
        if op == _OP_SCHEMA:
            (sid,) = struct.unpack("<H", bio.read(2))
            name, _encoding, data = _string(bio), _string(bio), _string(bio)
            self.schemas[sid] = (name, data)
        elif op == _OP_CHANNEL:
            cid, sid = struct.unpack("<HH", bio.read(4))
            topic, _encoding = _string(bio), _string(bio)
            meta = _string_map(bio)
            name, data = self.schemas.get(sid, ("", ""))
            if self.topics is None or topic in self.topics:
                self.out.topics.setdefault(cid, Topic(topic, name, data,
                                                      meta.get("topic_type_hash", ""),
                                                      meta.get("offered_qos_profiles", "")))
        elif op == _OP_MESSAGE:
            cid, _seq, log_time, _pub = struct.unpack("<HIQQ", bio.read(22))
            if cid in self.out.topics:
                self.out.messages.append((cid, log_time, body[22:]))
        elif op == _OP_CHUNK and not nested:
            _start, _end, size, crc = struct.unpack("<QQQI", bio.read(28))
            compression = _string(bio)
            (csize,) = struct.unpack("<Q", bio.read(8))
            raw = DECOMPRESSORS[compression](_exact(bio, csize), size)
            if len(raw) != size or (crc and crc32(raw) != crc):
                raise ValueError("chunk size or CRC mismatch")
            for sub_op, sub_body in _records(BytesIO(raw), size):
                self.record(sub_op, sub_body, nested=True)
        elif op == _OP_METADATA:
            name = _string(bio)
            meta = _string_map(bio)
            if name == CUSTOM_DATA_RECORD:
                self.out.custom_data.update(meta)
            elif name == "rosbag2" and "serialized_metadata" in meta:
                self.metadata_yaml = YAML(typ="safe").load(meta["serialized_metadata"])
        elif op in (_OP_DATA_END, _OP_FOOTER):
            return False
        return True


def scan_mcap(path: Path, topics: Collection[str] | None = None) -> Recovered:
    """Everything readable in an MCAP file (only the ``topics`` given, if any)."""
    out = Recovered("mcap")
    scan = _McapScan(out, topics)
    size = path.stat().st_size
    with path.open("rb") as bio:
        if bio.read(8) != MCAP_MAGIC:
            raise BagError(f"{path}: not an MCAP file (bad magic)")
        good = bio.tell()
        try:
            for op, body in _records(bio, size):
                if op == _OP_HEADER:
                    good = bio.tell()
                    continue
                messages_before = len(out.messages)
                try:
                    more = scan.record(op, body, nested=False)
                except (EOFError, ValueError, KeyError, struct.error, UnicodeDecodeError):
                    del out.messages[messages_before:]  # a corrupt chunk: drop it whole
                    out.note = "stopped at a corrupt record"
                    break
                good = bio.tell()
                if not more:
                    out.complete = True
                    break
        except EOFError:
            out.note = "file ends inside a record (writer killed)"
    out.dropped_bytes = 0 if out.complete else size - good
    if scan.metadata_yaml:  # a closed bag: its own custom data wins
        out.custom_data.update({str(k): str(v) for k, v in
                                (scan.metadata_yaml.get("custom_data") or {}).items()})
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
