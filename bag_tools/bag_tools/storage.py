"""Crash-safe rosbag2 storage (pure: no rclpy): rosbags' ``Writer`` with its two storage
writers subclassed.

rosbags buffers an MCAP chunk until it holds 1 MiB and commits sqlite3 only at close, so a
SIGKILLed writer loses everything since the last chunk / all of it. The two storage writers
below add one explicit ``flush()``:

- MCAP: close the pending chunk (if it holds a message) and flush the file to the OS. The data
  section is then a valid sequence of chunks up to the kill; only the summary, footer and the
  ``rosbag2`` metadata record (written by ``close``) are missing — ``bag-tools salvage`` reads
  the chunks sequentially and rewrites a complete bag.
- sqlite3: commit the open transaction. Whatever was committed survives a kill (sqlite rolls a
  hot journal back on the next open).

The recorder (``recorder.BagRecorder``) calls ``flush()`` every ``flush_period`` seconds, so a
kill loses at most that much. The custom data (scenario, μ, ...) is also written at open — an
MCAP ``bag_tools`` metadata record, a provisional row of the sqlite3 ``metadata`` table — so a
salvaged bag keeps it. Each channel also carries its RIHS01 type hash (``topic_type_hash``
channel metadata, as rosbag2's own MCAP plugin does), which rosbags' MCAP writer would
otherwise keep only in metadata.yaml, and each chunk the CRC-32 of its records (rosbags writes
0 = none), so that a damaged chunk is found and dropped by ``salvage`` instead of yielding
garbage. Messages go in as batches (``write_batch``): the same bytes as rosbags' per-message
``write``.
"""

from __future__ import annotations

import struct
from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence
from io import BytesIO
from itertools import chain
from operator import itemgetter
from typing import Literal, cast
from zlib import crc32

from rosbags.interfaces import Connection, ConnectionExtRosbag2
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
from ruamel.yaml import YAML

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
