"""Crash-safe rosbag2 writing (pure: no rclpy), on top of rosbags' ``Writer``.

rosbags buffers an MCAP chunk until it holds 1 MiB and commits sqlite3 only at close, so a
SIGKILLed writer loses everything since the last chunk / all of it. The two storage writers
below add one explicit ``flush()``:

- MCAP: close the pending chunk (if it holds a message) and flush the file to the OS. The data
  section is then a valid sequence of chunks up to the kill; only the summary, footer and the
  ``rosbag2`` metadata record (written by ``close``) are missing — ``bag-tools salvage`` reads
  the chunks sequentially and rewrites a complete bag.
- sqlite3: commit the open transaction. Whatever was committed survives a kill (sqlite rolls a
  hot journal back on the next open).

The recorder calls ``flush()`` every ``flush_period`` seconds, so a kill loses at most that much.
The custom data (scenario, μ, ...) is also written at open — an MCAP ``bag_tools`` metadata
record, a provisional row of the sqlite3 ``metadata`` table — so a salvaged bag keeps it.
Each channel also carries its RIHS01 type hash (``topic_type_hash`` channel metadata, as
rosbag2's own MCAP plugin does), which rosbags' MCAP writer would otherwise keep only in
metadata.yaml, and each chunk the CRC-32 of its records (rosbags writes 0 = none), so that a
damaged chunk is found and dropped by ``salvage`` instead of yielding garbage.

Storage errors (full disk, quota, file size limit, read-only or failing file system: any
``OSError``, or sqlite3's "database or disk is full") make ``BagRecorder`` abandon the bag —
the file is closed without another write, so it ends at the last flush plus at most a
truncated record, which ``salvage`` handles — and raise ``BagWriteError`` with one line that
names the file.
"""

from __future__ import annotations

import contextlib
import shutil
import sqlite3
import struct
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from io import BytesIO
from itertools import chain
from operator import itemgetter
from pathlib import Path
from typing import Literal, cast
from zlib import crc32

from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.storage_mcap import (
    Channel,
    McapWriter,
    PendingChunk,
    write_channel,
    write_record,
    write_string,
    write_uint16,
    write_uint32,
    write_uint64,
)
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

from . import completeness
from .completeness import Completeness, Expected

STORAGES: dict[str, StoragePlugin] = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
CUSTOM_DATA_RECORD = "bag_tools"  # name of the MCAP metadata record with the custom data
# MCAP Message record: opcode, length, channel id, sequence, log time, publish time.
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_HEAD_SIZE = _MESSAGE_HEAD.size  # 31 bytes before the data
# MCAP Chunk record up to the compression string: opcode, length, message start / end time,
# uncompressed size, uncompressed CRC (0: none), compression string length.
_CHUNK_HEAD = struct.Struct("<BQQQQII")
_CHUNK_LIMIT = 2**20  # rosbags closes a chunk once it holds more than 1 MiB
_SQLITE_INSERT = "INSERT INTO messages (topic_id, timestamp, data) VALUES(?, ?, ?)"
# A received message as the recorder queues it: (topic, receive time ns, raw CDR).
Pending = tuple[str, int, bytes]
BAG_VERSION: Literal[9] = 9
# Topics of every ROS graph that say nothing about the run (recorded only on request).
ROS_INTERNAL_TOPICS = frozenset({"/rosout", "/parameter_events"})
# Refused up front below this much free space: one MCAP chunk (1 MiB) plus the summary.
MIN_FREE_BYTES = 2**20 + 2**16
# A 10-s run of the graph writes ~2.5 kB per exchange step (8 lockstep topics, no controller);
# below this estimate the recorder warns that the disk may fill up mid-run.
BYTES_PER_STEP = 2500
# The failures of a storage write that end the recording (sqlite3 reports a full disk or an
# I/O error as its own exception, not as OSError).
STORAGE_ERRORS: tuple[type[Exception], ...] = (OSError, sqlite3.Error)

_TYPESTORE: Typestore | None = None


def typestore() -> Typestore:
    """The ROS 2 Jazzy type store (message definitions, RIHS01 hashes, CDR codecs)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def canonical_cdr(msgtype: str, data: bytes, *, rewrite: bool = False) -> bytes:
    """``data`` without the transport's padding: Fast DDS pads a delivered message with up to
    3 zero bytes to a multiple of 4, which change no value but make the bytes differ from the
    message's CDR (rosbags' ``serialize_cdr`` of it). ``rewrite``: the whole message as rosbags
    serialises it — for messages rcl serialises itself (lifecycle ``transition_event``), which
    carry stale bytes in their alignment padding. Anything else is kept as received, so a
    publisher that sends non-canonical bytes shows in the bag."""
    store = typestore()
    if msgtype not in store.fielddefs:
        return data
    try:
        canonical = bytes(store.serialize_cdr(store.deserialize_cdr(data, msgtype), msgtype))
    except Exception:  # rosbags raises several kinds on a malformed message: keep it as is
        return data
    if rewrite:
        return canonical
    tail = data[len(canonical):]
    if data[:len(canonical)] == canonical and len(tail) <= 3 and not any(tail):
        return canonical
    return data


def _metadata_map(pairs: Mapping[str, str]) -> bytes:
    """MCAP ``Map<string, string>``: uint32 byte length, then key/value strings."""
    body = BytesIO()
    for key, value in pairs.items():
        write_string(body, key)
        write_string(body, value)
    out = BytesIO()
    write_uint32(out, body.tell())
    out.write(body.getbuffer())
    return out.getvalue()


class FlushingMcapWriter(McapWriter):
    """rosbags' MCAP storage plus ``flush()``, the type hash per channel and early custom data."""

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        """As rosbags does, with ``topic_type_hash`` next to ``offered_qos_profiles``."""
        meta = BytesIO()
        for key, value in (("offered_qos_profiles", offered_qos_profiles),
                           ("topic_type_hash", connection.digest)):
            write_string(meta, key)
            write_string(meta, value)
        ext = cast("ConnectionExtRosbag2", connection.ext)
        self.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                     ext.serialization_format, meta.getvalue()))
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def write_custom_data(self, custom_data: Mapping[str, str]) -> None:
        """An MCAP Metadata record (outside any chunk) with the custom data, flushed now."""
        rec = BytesIO()
        write_string(rec, CUSTOM_DATA_RECORD)
        rec.write(_metadata_map(custom_data))
        write_record(self.bio, 0x0C, rec)
        self.bio.flush()

    def write_batch(self, pending: Sequence[Pending], ids: Mapping[str, int]) -> None:
        """rosbags' ``write`` for each message of ``pending`` (topic -> channel id by ``ids``),
        in order: the same bytes and chunks, without a call, a BytesIO write and several
        attribute updates per message. ``channel_stats`` is left to the caller."""
        chunk = self.chunk
        msgs = chunk.msgs
        lo, hi = chunk.message_start_time, chunk.message_end_time
        pos = chunk.bio.tell()
        parts: list[bytes] = []
        append = parts.append
        pack = _MESSAGE_HEAD.pack
        for topic, timestamp, data in pending:
            cid = ids[topic]
            size = len(data)
            msgs[cid].append((timestamp, pos))
            append(pack(0x05, 22 + size, cid, 0, timestamp, timestamp))
            append(data)
            pos += _MESSAGE_HEAD_SIZE + size
            if timestamp < lo:
                lo = timestamp
            if timestamp > hi:
                hi = timestamp
            if pos > _CHUNK_LIMIT:
                self._end_batch(chunk, parts, lo, hi)
                chunk = self.chunk
                msgs = chunk.msgs
                lo, hi = chunk.message_start_time, chunk.message_end_time
                pos = chunk.bio.tell()
                parts.clear()
        if parts:
            chunk.bio.write(b"".join(parts))
            self._set_times(chunk, lo, hi)

    def _end_batch(self, chunk: PendingChunk, parts: list[bytes], lo: int, hi: int) -> None:
        chunk.bio.write(b"".join(parts))
        self._set_times(chunk, lo, hi)
        self.close_chunk()

    def _set_times(self, chunk: PendingChunk, lo: int, hi: int) -> None:
        chunk.message_start_time, chunk.message_end_time = lo, hi
        if lo < self.message_start_time:
            self.message_start_time = lo
        if hi > self.message_end_time:
            self.message_end_time = hi

    def close_chunk(self) -> None:
        """As rosbags' ``close_chunk`` (the same bytes but the CRC), but each channel's Message
        Index record is packed in one call instead of two writes per message, and the chunk's
        records go to the file without another copy."""
        chunk = self.chunk
        bio = self.bio
        records = chunk.bio.getvalue()
        compressed = self.compressor(records)
        compression = self.compression.encode()
        chunk_start = bio.tell()
        bio.write(_CHUNK_HEAD.pack(
            0x06, 8 + 8 + 8 + 4 + 4 + len(compression) + 8 + len(compressed),
            chunk.message_start_time, chunk.message_end_time, len(records), crc32(records),
            len(compression)))
        bio.write(compression)
        bio.write(struct.pack("<Q", len(compressed)))
        bio.write(compressed)
        chunk_end = bio.tell()

        offsets: list[tuple[int, int]] = []
        for cid, msgs in chunk.msgs.items():
            offsets.append((cid, bio.tell()))
            n = len(msgs)
            bio.write(struct.pack(f"<BQHI{2 * n}Q", 0x07, 6 + 16 * n, cid, 16 * n,
                                  *chain.from_iterable(msgs)))

        rec = BytesIO()  # the Chunk Index record, written by ``close``
        write_uint64(rec, chunk.message_start_time)
        write_uint64(rec, chunk.message_end_time)
        write_uint64(rec, chunk_start)
        write_uint64(rec, chunk_end - chunk_start)
        write_uint32(rec, len(offsets) * 10)
        for cid, offset in offsets:
            write_uint16(rec, cid)
            write_uint64(rec, offset)
        write_uint64(rec, bio.tell() - chunk_end)
        write_string(rec, self.compression)
        write_uint64(rec, len(compressed))
        write_uint64(rec, len(records))
        self.chunks.append(rec)
        self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))

    def flush(self) -> None:
        """Close the pending chunk if it holds a message, then hand the file to the OS."""
        if self.chunk.msgs:
            self.close_chunk()
        self.bio.flush()


class CommittingSqlite3Writer(Sqlite3Writer):
    """rosbags' sqlite3 storage plus ``flush()`` (commit) and early custom data."""

    def write_custom_data(self, custom_data: Mapping[str, str]) -> None:
        """A provisional row of the ``metadata`` table (``close`` appends the final one)."""
        info = {"version": BAG_VERSION, "storage_identifier": "sqlite3",
                "custom_data": dict(custom_data), "provisional": True}
        stream = BytesIO()
        yaml = YAML(typ="safe")
        yaml.default_flow_style = False
        yaml.dump(info, stream)
        self.cursor.execute("INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)",
                            (BAG_VERSION, stream.getvalue().decode()))
        self.conn.commit()

    def write_batch(self, pending: Sequence[Pending], ids: Mapping[str, int]) -> None:
        """``write`` for each message of ``pending``, in order: the same rows."""
        self.cursor.executemany(_SQLITE_INSERT, [(ids[topic], timestamp, data)
                                                 for topic, timestamp, data in pending])

    def flush(self) -> None:
        self.conn.commit()


class CrashSafeWriter(Writer):
    """rosbags ``Writer`` with the two storage writers above."""

    STORAGE_PLUGINS = {
        StoragePlugin.SQLITE3: CommittingSqlite3Writer,
        StoragePlugin.MCAP: FlushingMcapWriter,
    }

    def flush(self) -> None:
        storage = self.storage
        if isinstance(storage, FlushingMcapWriter | CommittingSqlite3Writer):
            storage.flush()

    def write_custom_data(self) -> None:
        storage = self.storage
        if isinstance(storage, FlushingMcapWriter | CommittingSqlite3Writer):
            storage.write_custom_data(self.custom_data)

    def write_batch(self, pending: Sequence[Pending], ids: Mapping[str, int]) -> None:
        """``write`` for each message of ``pending`` (every topic registered, ``ids``: topic
        -> connection id): the storage writes them in one go, the counts and the time span
        are updated per topic / per batch instead of per message."""
        storage = self.storage
        if not pending:
            return
        if not isinstance(storage, FlushingMcapWriter | CommittingSqlite3Writer):
            raise WriterError("Bag was not opened.")
        if self.compression_mode != CompressionMode.NONE:
            raise WriterError("write_batch: compressed bags are not supported")
        storage.write_batch(pending, ids)
        per_topic = Counter(map(itemgetter(0), pending))
        stats = storage.channel_stats if isinstance(storage, FlushingMcapWriter) else None
        for topic, count in per_topic.items():
            cid = ids[topic]
            self.counts[cid] += count
            if stats is not None:
                stats[cid] += count
        times = list(map(itemgetter(1), pending))
        self.min_timestamp = min(self.min_timestamp, min(times))
        self.max_timestamp = max(self.max_timestamp, max(times))


def make_qos(history: int, depth: int, reliability: int, durability: int, deadline_ns: int,
             lifespan_ns: int, liveliness: int, lease_ns: int, avoid_ros_namespace: bool) -> Qos:
    """A rosbags ``Qos`` from rmw enum values (rclpy's policies have the same numbers)."""
    def enum_or_unknown(cls: type[QosHistory] | type[QosReliability] | type[QosDurability]
                        | type[QosLiveliness], value: int) -> object:
        try:
            return cls(value)
        except ValueError:
            return cls.UNKNOWN
    return Qos(
        history=cast("QosHistory", enum_or_unknown(QosHistory, history)),
        depth=depth,
        reliability=cast("QosReliability", enum_or_unknown(QosReliability, reliability)),
        durability=cast("QosDurability", enum_or_unknown(QosDurability, durability)),
        deadline=_qos_time(deadline_ns),
        lifespan=_qos_time(lifespan_ns),
        liveliness=cast("QosLiveliness", enum_or_unknown(QosLiveliness, liveliness)),
        liveliness_lease_duration=_qos_time(lease_ns),
        avoid_ros_namespace_conventions=avoid_ros_namespace,
    )


def _qos_time(ns: int) -> QosTime:
    return QosTime(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


@dataclass(frozen=True)
class SubscriptionQos:
    reliable: bool
    transient_local: bool
    depth: int


def subscription_qos(offered: Sequence[Qos], min_depth: int = 1000) -> SubscriptionQos:
    """The QoS that matches every offering publisher and loses as little as possible.

    Reliable only if every publisher is reliable (a reliable reader does not match a
    best-effort writer); transient-local only if every publisher is (same rule), so that the
    history a transient-local publisher sent before the recorder matched is still received.
    The reader's keep-last depth is generous: it only buffers while the recorder catches up.
    """
    reliable = bool(offered) and all(q.reliability == QosReliability.RELIABLE for q in offered)
    latched = bool(offered) and all(q.durability == QosDurability.TRANSIENT_LOCAL
                                    for q in offered)
    depth = max([min_depth, *(q.depth for q in offered)])
    return SubscriptionQos(reliable, latched, depth)


class ReceiveQueue:
    """The recorder's per-message hot path, kept to one clock read, one append and one
    comparison: each subscription's callback (``callback(topic)``) queues ``(topic, receive
    time, raw CDR)`` — the receive time is the wall clock (ns) in the callback, as before —
    and calls ``on_due`` once that time reaches ``due[0]`` (the next flush, wall clock ns),
    which writes the queue to the bag (``take``) and flushes it. The flush check in the
    message path keeps the flush period when the recorder is busy (a timer event waits in
    the executor's queue behind the messages); a timer covers the idle case."""

    def __init__(self, on_due: Callable[[], None]) -> None:
        self.pending: list[Pending] = []
        self.due = [0]  # wall clock ns; a list so that the callbacks see updates
        self.on_due = on_due
        self.taken = 0

    def callback(self, topic: str) -> Callable[[bytes], None]:
        # Closure variables, not default arguments: rclpy reads a callback that binds two
        # positional arguments as one that wants the message info.
        append = self.pending.append
        due = self.due
        on_due = self.on_due
        now = time.time_ns

        def on_message(data: bytes) -> None:
            t = now()
            append((topic, t, data))
            if t >= due[0]:
                on_due()
        return on_message

    def take(self) -> list[Pending]:
        """Everything queued, oldest first; the queue is then empty."""
        pending = self.pending
        batch = pending[:]
        pending.clear()  # the same list: the callbacks hold its ``append``
        self.taken += len(batch)
        return batch

    def received(self) -> int:
        """Messages received so far (queued or taken)."""
        return self.taken + len(self.pending)


class BagWriteError(Exception):
    """The storage failed (disk full, ...): the bag was abandoned; one line for the user."""


def _reason(exc: Exception) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        return f"[Errno {exc.errno}] {exc.strerror}"
    return str(exc) or type(exc).__name__


def check_free_space(path: Path, need: int) -> int:
    """Free bytes on the file system ``path`` would go to (its first existing ancestor);
    ``ValueError`` (one line) below ``need``."""
    probe = path
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        free = shutil.disk_usage(probe).free
    except OSError:
        return -1  # unknown: the writer's own errors will say more
    if free < need:
        raise ValueError(f"bag_path: {free / 1e6:.2f} MB free on the file system of {probe}, "
                         f"the bag needs at least {need / 1e6:.2f} MB")
    return free


class BagRecorder:
    """Everything the recorder node does with a bag, without ROS: add topics, write raw CDR
    with a receive timestamp (``write``, or ``write_batch`` for a queue of them), flush,
    close with counts.

    ``flush_due`` says when ``flush_period`` has passed since the last ``flush`` (steady
    clock; the recorder's flush timer asks it); ``flush`` resets it. ``expected``: the
    messages each per-step topic must hold (``completeness``); recorded at open, the verdict
    (``acm.complete`` / ``acm.missing``) at close. Opening fails with ``ValueError`` (one
    line), a storage error later with ``BagWriteError``; ``flushed`` then says how many
    messages the file held at the last successful flush."""

    def __init__(self, path: Path, storage: str = "mcap",
                 custom_data: Mapping[str, str] | None = None,
                 flush_period: float = 0.5, expected: Expected | None = None,
                 min_free_bytes: int = 0) -> None:
        if storage not in STORAGES:
            raise ValueError(f"storage: {storage!r} is not one of {', '.join(STORAGES)}")
        if path.exists():
            raise ValueError(f"bag_path: {path} exists already (a bag is never overwritten)")
        self.free_bytes = check_free_space(path, min_free_bytes) if min_free_bytes else -1
        self.path = path
        self.storage = storage
        self.file = path / f"{path.name}.{'mcap' if storage == 'mcap' else 'db3'}"
        self.expected = expected or Expected()
        self.flush_period_ns = int(flush_period * 1e9)
        self.next_flush_ns = time.monotonic_ns() + self.flush_period_ns
        self.flushes = 0
        self.flushed = 0  # messages written as of the last successful flush
        self.error: str | None = None
        self.connections: dict[str, Connection] = {}
        self.ids: dict[str, int] = {}  # topic -> connection id
        self.hash_mismatches: dict[str, tuple[str, str]] = {}
        self.closed = False
        self.writer = CrashSafeWriter(path, version=BAG_VERSION, storage_plugin=STORAGES[storage])
        custom = {k: v for k, v in (custom_data or {}).items()
                  if k not in completeness.VERDICT_KEYS}  # a rewritten bag's are stale
        custom.update(self.expected.custom_data())
        for key, value in custom.items():
            self.writer.set_custom_data(key, value)
        try:
            self.writer.open()
            self.writer.write_custom_data()
        except STORAGE_ERRORS as exc:
            with contextlib.suppress(*STORAGE_ERRORS):
                self.writer.abort()
            raise ValueError(f"bag_path: cannot create the bag {self.file_of(exc)}: "
                             f"{_reason(exc)}") from None

    def file_of(self, exc: Exception) -> Path:
        """The file an error is about: the one it names, else the storage file."""
        name = getattr(exc, "filename", None)
        return Path(name) if isinstance(name, str) and name else self.file

    @contextlib.contextmanager
    def _storage_errors(self, doing: str) -> Iterator[None]:
        """A storage error: abandon the bag (closed without another write) and raise
        ``BagWriteError`` naming the file."""
        try:
            yield
        except STORAGE_ERRORS as exc:
            self.closed = True
            with contextlib.suppress(*STORAGE_ERRORS):
                self.writer.abort()  # MCAP: closes the file even if its buffer cannot go out
            self.error = f"{doing} {self.file_of(exc)}: {_reason(exc)}"
            raise BagWriteError(self.error) from None

    def _check_open(self) -> None:
        if self.closed:
            raise BagWriteError(self.error or f"{self.path}: the bag is closed")

    def add_topic(self, topic: str, msgtype: str, offered: Sequence[Qos],
                  type_hash: str = "") -> None:
        """Register a topic; the type hash from the publisher wins over the type store's (a
        mismatch is kept in ``hash_mismatches``: the definition may then not decode it)."""
        self._check_open()
        store = typestore()
        if msgtype in store.fielddefs:
            msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
            store_hash = store.hash_rihs01(msgtype)
        else:
            msgdef, store_hash = "", ""
        if type_hash and store_hash and type_hash != store_hash:
            self.hash_mismatches[topic] = (type_hash, store_hash)
        with self._storage_errors("cannot write"):  # sqlite3 inserts a row
            connection = self.writer.add_connection(
                topic, msgtype, msgdef=msgdef,
                rihs01=type_hash or store_hash or "RIHS01_unknown",
                offered_qos_profiles=list(offered))
        self.connections[topic] = connection
        self.ids[topic] = connection.id

    def add_offered_qos(self, topic: str, offered: Sequence[Qos]) -> None:
        """More publishers on a known topic: their QoS go into metadata.yaml at close."""
        ext = cast("ConnectionExtRosbag2", self.connections[topic].ext)
        for q in offered:
            if q not in ext.offered_qos_profiles:
                ext.offered_qos_profiles.append(q)

    def write_batch(self, pending: Sequence[Pending]) -> None:
        """Write each ``(topic, receive ns, data)`` in order (every topic added)."""
        self._check_open()
        with self._storage_errors("cannot write"):
            self.writer.write_batch(pending, self.ids)

    def flush(self) -> None:
        if not self.closed:
            with self._storage_errors("cannot write"):
                self.writer.flush()
            self.flushes += 1
            self.flushed = sum(self.writer.counts.values())
        self.next_flush_ns = time.monotonic_ns() + self.flush_period_ns

    def flush_due(self) -> bool:
        return time.monotonic_ns() >= self.next_flush_ns

    def counts(self) -> dict[str, int]:
        """Messages written per topic, by topic name."""
        counts = self.writer.counts
        return {topic: counts[cid] for topic, cid in sorted(self.ids.items())}

    def completeness(self) -> Completeness:
        """The verdict on what has been written so far."""
        return completeness.check(self.expected, self.counts())

    def close(self) -> dict[str, int]:
        """Write the summary / commit and metadata.yaml (with the verdict of ``expected``);
        the per-topic message counts."""
        if not self.closed:
            for key, value in self.completeness().custom_data().items():
                self.writer.set_custom_data(key, value)
            with self._storage_errors("cannot close"):
                self.writer.close()
            self.closed = True
        return self.counts()

    def abort(self) -> None:
        """Close the storage without writing anything more (no summary, no metadata.yaml)."""
        if not self.closed:
            self.closed = True
            with contextlib.suppress(*STORAGE_ERRORS):
                self.writer.abort()
