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
metadata.yaml.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Literal, cast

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
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import (
    Channel,
    McapWriter,
    write_channel,
    write_record,
    write_string,
    write_uint32,
)
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

STORAGES: dict[str, StoragePlugin] = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
CUSTOM_DATA_RECORD = "bag_tools"
# MCAP Message record: opcode, length, channel id, sequence, log time, publish time.
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # name of the MCAP metadata record with the custom data
BAG_VERSION: Literal[9] = 9
# Topics of every ROS graph that say nothing about the run (recorded only on request).
ROS_INTERNAL_TOPICS = frozenset({"/rosout", "/parameter_events"})

_TYPESTORE: Typestore | None = None


def typestore() -> Typestore:
    """The ROS 2 Jazzy type store (message definitions, RIHS01 hashes, CDR codecs)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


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

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """As rosbags' ``write`` (same bytes), packing the record header in one call: the
        recorder writes ~4000 messages/s next to the graph on two cores."""
        cid = connection.id
        chunk = self.chunk
        if timestamp < self.message_start_time:
            self.message_start_time = timestamp
        if timestamp > self.message_end_time:
            self.message_end_time = timestamp
        if timestamp < chunk.message_start_time:
            chunk.message_start_time = timestamp
        if timestamp > chunk.message_end_time:
            chunk.message_end_time = timestamp
        self.channel_stats[cid] += 1
        bio = chunk.bio
        chunk.msgs[cid].append((timestamp, bio.tell()))
        bio.write(_MESSAGE_HEAD.pack(0x05, 22 + len(data), cid, 0, timestamp, timestamp))
        bio.write(data)
        if bio.tell() > 2**20:
            self.close_chunk()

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


@dataclass
class TopicStats:
    msgtype: str
    count: int = 0
    first_ns: int = 0
    last_ns: int = 0


class BagRecorder:
    """Everything the recorder node does with a bag, without ROS: add topics, write raw CDR
    with a receive timestamp, flush when ``flush_period`` has passed, close with counts.

    ``flush_if_due`` is called after every write and from a timer: with the EventsExecutor a
    timer event waits in the same queue as the messages, so a timer alone would flush late
    exactly when the recorder is busy; checking in the write path keeps the period."""

    def __init__(self, path: Path, storage: str = "mcap",
                 custom_data: Mapping[str, str] | None = None,
                 flush_period: float = 0.5) -> None:
        if storage not in STORAGES:
            raise ValueError(f"storage: {storage!r} is not one of {', '.join(STORAGES)}")
        if path.exists():
            raise ValueError(f"bag_path: {path} exists already (a bag is never overwritten)")
        self.path = path
        self.storage = storage
        self.flush_period_ns = int(flush_period * 1e9)
        self.next_flush_ns = time.monotonic_ns() + self.flush_period_ns
        self.flushes = 0
        self.writer = CrashSafeWriter(path, version=BAG_VERSION, storage_plugin=STORAGES[storage])
        for key, value in (custom_data or {}).items():
            self.writer.set_custom_data(key, value)
        self.writer.open()
        self.writer.write_custom_data()
        self.connections: dict[str, Connection] = {}
        self.stats: dict[str, TopicStats] = {}
        self.hash_mismatches: dict[str, tuple[str, str]] = {}
        self.closed = False

    def add_topic(self, topic: str, msgtype: str, offered: Sequence[Qos],
                  type_hash: str = "") -> None:
        """Register a topic; the type hash from the publisher wins over the type store's (a
        mismatch is kept in ``hash_mismatches``: the definition may then not decode it)."""
        store = typestore()
        if msgtype in store.fielddefs:
            msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
            store_hash = store.hash_rihs01(msgtype)
        else:
            msgdef, store_hash = "", ""
        if type_hash and store_hash and type_hash != store_hash:
            self.hash_mismatches[topic] = (type_hash, store_hash)
        self.connections[topic] = self.writer.add_connection(
            topic, msgtype, msgdef=msgdef, rihs01=type_hash or store_hash or "RIHS01_unknown",
            offered_qos_profiles=list(offered))
        self.stats[topic] = TopicStats(msgtype)

    def add_offered_qos(self, topic: str, offered: Sequence[Qos]) -> None:
        """More publishers on a known topic: their QoS go into metadata.yaml at close."""
        ext = cast("ConnectionExtRosbag2", self.connections[topic].ext)
        for q in offered:
            if q not in ext.offered_qos_profiles:
                ext.offered_qos_profiles.append(q)

    def write(self, topic: str, receive_ns: int, data: bytes | memoryview) -> None:
        self.writer.write(self.connections[topic], receive_ns, data)
        s = self.stats[topic]
        if s.count == 0:
            s.first_ns = receive_ns
        s.count += 1
        s.last_ns = receive_ns

    def flush(self) -> None:
        if not self.closed:
            self.writer.flush()
            self.flushes += 1
        self.next_flush_ns = time.monotonic_ns() + self.flush_period_ns

    def flush_if_due(self) -> None:
        if time.monotonic_ns() >= self.next_flush_ns:
            self.flush()

    def close(self) -> dict[str, int]:
        """Write the summary / commit and metadata.yaml; the per-topic message counts."""
        if not self.closed:
            self.closed = True
            self.writer.close()
        return {topic: s.count for topic, s in sorted(self.stats.items())}

