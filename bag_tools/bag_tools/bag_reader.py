"""Reading complete bags (pure): summary info, custom data and decoded messages.

A bag is closed when its metadata.yaml is there (the writer closed it). For a bag whose
writer died, or whose storage file is damaged (a chunk that does not parse or fails its CRC,
a truncated file), every function here refuses with one line pointing to
``bag-tools salvage``: nothing is computed from part of a bag without saying so. Whether the
run's bag holds every step (``completeness``) is a separate verdict (``bag_completeness``).
Messages are decoded with rosbags' Jazzy type store; analysis uses their header stamps.
"""

from __future__ import annotations

import contextlib
import struct
from collections.abc import Collection, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from rosbags.interfaces import ConnectionExtRosbag2
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.metadata import dump_qos_v9

from . import completeness
from .completeness import Completeness
from .recovered import Recovered
from .scan import BagError, scan_mcap, scan_sqlite3
from .typestore import typestore

__all__ = ["BagError", "bag_completeness", "custom_data", "metadata", "open_reader",
           "read_messages", "storage", "summarize_bag", "topic_names"]


def _check_bag(path: Path) -> None:
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    if not path.is_dir():
        raise BagError(f"{path}: a bag is a directory (with metadata.yaml and the storage file)")
    if not (path / "metadata.yaml").is_file():
        raise BagError(f"{path}: no metadata.yaml (the writer did not close the bag); "
                       f"run `bag-tools salvage {path}`")


@contextlib.contextmanager
def open_reader(path: Path) -> Iterator[Reader]:
    """An opened rosbags Reader of a complete bag, closed on exit."""
    _check_bag(path)
    reader = Reader(path)
    try:
        reader.open()
    except Exception as exc:  # rosbags on a damaged summary: OverflowError, struct.error, ...
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BagError(f"{path}: cannot read the bag ({reason}); if its storage file is "
                       f"damaged, `bag-tools salvage {path}` recovers what is intact") from None
    try:
        yield reader
    finally:
        reader.close()


def metadata(path: Path) -> dict[str, Any]:
    _check_bag(path)
    try:
        text = (path / "metadata.yaml").read_text()
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # ruamel: ~50x slower
        info = yaml.load(text, Loader=loader)["rosbag2_bagfile_information"]
    except Exception as exc:
        raise BagError(f"{path}/metadata.yaml: not rosbag2 metadata: {exc}") from None
    if not isinstance(info, dict):
        raise BagError(f"{path}/metadata.yaml: not rosbag2 metadata")
    return info


def custom_data(path: Path) -> dict[str, str]:
    return {str(k): str(v) for k, v in (metadata(path).get("custom_data") or {}).items()}


def _counts(meta: dict[str, Any]) -> dict[str, int]:
    """Messages per topic as metadata.yaml lists them."""
    out: dict[str, int] = {}
    for entry in meta.get("topics_with_message_count") or []:
        out[str(entry["topic_metadata"]["name"])] = int(entry.get("message_count", 0))
    return out


def bag_completeness(path: Path) -> Completeness:
    """Does the run's bag hold every step? (``completeness.from_bag`` on metadata.yaml)."""
    meta = metadata(path)
    custom = {str(k): str(v) for k, v in (meta.get("custom_data") or {}).items()}
    try:
        counts = _counts(meta)
    except (KeyError, TypeError, ValueError):
        raise BagError(f"{path}/metadata.yaml: topics_with_message_count unreadable") from None
    return completeness.from_bag(custom, counts)


# Every message the graph publishes is canonical CDR (codecs.canonical_bytes; checked by
# tests/acm_ros/test_canonical_cdr.py), so decode() allows after a message only what rosbags
# allows.


def decode(raw: bytes | memoryview, msgtype: str) -> Any:
    """A CDR message decoded with the Jazzy type store, as strictly as rosbags decodes it."""
    store = typestore()
    if len(raw) < 4 or bytes(raw[:2]) not in (b"\x00\x00", b"\x00\x01"):
        raise BagError(f"{msgtype}: invalid or unsupported CDR encapsulation")
    msgdef = store.get_msgdef(msgtype)
    func = msgdef.deserialize_cdr_le if raw[1] else msgdef.deserialize_cdr_be
    try:
        message, pos = func(raw[4:], 0, msgdef.cls, store)
    except (struct.error, UnicodeDecodeError, ValueError, IndexError) as exc:
        raise BagError(f"{msgtype}: cannot decode a message: {exc}") from None
    # As rosbags' deserialize_cdr: at most 3 bytes, the zeros with which Fast DDS pads a
    # message delivered to another process to a multiple of 4 (its options field stays 0);
    # more is not this message.
    if len(raw) - 4 - pos > 3:
        raise BagError(f"{msgtype}: {len(raw) - 4 - pos} bytes after the end of a message")
    return message


def topic_names(path: Path) -> list[str]:
    """The bag's topics, from metadata.yaml."""
    return [str(t["topic_metadata"]["name"])
            for t in metadata(path).get("topics_with_message_count") or []]


def stamp_ns(msg: Any) -> int | None:
    """The header stamp [ns] of a decoded message (``clock`` for rosgraph_msgs/Clock)."""
    header = getattr(msg, "header", None)
    if header is not None:
        return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
    clock = getattr(msg, "clock", None)
    if clock is not None and hasattr(clock, "nanosec"):
        return int(clock.sec) * 1_000_000_000 + int(clock.nanosec)
    return None


@dataclass
class TopicSummary:
    name: str
    msgtype: str
    count: int
    type_hash: str
    offered_qos: list[dict[str, Any]]
    first_ns: int = 0  # receive time (bag timestamp)
    last_ns: int = 0
    first_stamp_ns: int | None = None  # header stamp (sim time)
    last_stamp_ns: int | None = None

    @property
    def rate_hz(self) -> float:
        """Messages per second of receive (wall) time."""
        span = (self.last_ns - self.first_ns) * 1e-9
        return (self.count - 1) / span if self.count > 1 and span > 0 else 0.0

    @property
    def sim_rate_hz(self) -> float | None:
        """Messages per second of header-stamp (sim) time."""
        if self.first_stamp_ns is None or self.last_stamp_ns is None or self.count < 2:
            return None
        span = (self.last_stamp_ns - self.first_stamp_ns) * 1e-9
        return (self.count - 1) / span if span > 0 else None


@dataclass
class BagSummary:
    path: str
    storage: str
    version: int
    message_count: int
    start_ns: int
    end_ns: int
    topics: list[TopicSummary] = field(default_factory=list)
    custom_data: dict[str, str] = field(default_factory=dict)
    completeness: Completeness = field(default_factory=lambda: Completeness(None))

    @property
    def duration_s(self) -> float:
        return max(0, self.end_ns - self.start_ns) * 1e-9

    def as_dict(self) -> dict[str, Any]:
        return {
            "path": self.path, "storage": self.storage, "version": self.version,
            "message_count": self.message_count, "start_ns": self.start_ns,
            "end_ns": self.end_ns, "duration_s": self.duration_s,
            "custom_data": self.custom_data,
            **self.completeness.as_dict(),
            "topics": [{
                "name": t.name, "type": t.msgtype, "count": t.count, "rate_hz": t.rate_hz,
                "sim_rate_hz": t.sim_rate_hz, "type_hash": t.type_hash,
                "first_stamp_s": None if t.first_stamp_ns is None else t.first_stamp_ns * 1e-9,
                "last_stamp_s": None if t.last_stamp_ns is None else t.last_stamp_ns * 1e-9,
                "offered_qos": t.offered_qos,
            } for t in self.topics],
        }


def _summary_messages(path: Path, meta: dict[str, Any], reader: Reader
                      ) -> Iterator[tuple[str, int, bytes]]:
    """(topic, receive ns, raw) of every message. Through the record-by-record reader, which
    checks every chunk (rosbags' reader follows the index and returns whatever bytes a damaged
    chunk holds); rosbags' only for compressed bags, which that reader does not read."""
    if not meta.get("compression_mode"):
        rec = storage(path)
        names = {tid: t.name for tid, t in rec.topics.items()}
        for tid, timestamp, raw in rec.messages:
            yield names[tid], timestamp, raw
        return
    try:
        for conn, timestamp, raw in reader.messages():
            yield conn.topic, timestamp, raw
    except Exception as exc:  # a damaged chunk: OverflowError, struct.error, zstd errors ...
        raise BagError(f"{path}: cannot read the bag ({type(exc).__name__}: {exc}); "
                       f"`bag-tools salvage {path}` recovers what is intact") from None


def summarize_bag(path: Path) -> BagSummary:
    """Topics, types, counts, receive-time span and rate, header-stamp span per topic."""
    meta = metadata(path)
    store = typestore()
    with open_reader(path) as reader:
        topics: dict[str, TopicSummary] = {}
        ends: dict[str, tuple[bytes, bytes]] = {}
        for conn in reader.connections:
            ext = conn.ext
            qos = dump_qos_v9(ext.offered_qos_profiles) if isinstance(
                ext, ConnectionExtRosbag2) else []
            topics[conn.topic] = TopicSummary(conn.topic, conn.msgtype, 0, conn.digest,
                                              [dict(q) for q in qos])
        for name, timestamp, raw in _summary_messages(path, meta, reader):
            t = topics.get(name)
            if t is None:
                continue  # in the storage file but not in metadata.yaml: not the bag's
            if t.count == 0:
                t.first_ns = timestamp
                ends[name] = (raw, raw)
            t.count += 1
            t.last_ns = timestamp
            ends[name] = (ends[name][0], raw)
        for name, (first, last) in ends.items():
            t = topics[name]
            if t.msgtype in store.fielddefs:
                try:
                    t.first_stamp_ns = stamp_ns(decode(first, t.msgtype))
                    t.last_stamp_ns = stamp_ns(decode(last, t.msgtype))
                except Exception:  # undecodable: no sim-time span
                    t.first_stamp_ns = t.last_stamp_ns = None
        counted = [t for t in topics.values() if t.count]
        start = min((t.first_ns for t in counted), default=0)
        end = max((t.last_ns for t in counted), default=0)
        return BagSummary(
            path=str(path), storage=str(meta.get("storage_identifier", "")),
            version=int(meta.get("version", 0)),
            message_count=sum(t.count for t in topics.values()), start_ns=start, end_ns=end,
            topics=sorted(topics.values(), key=lambda t: t.name),
            custom_data={str(k): str(v) for k, v in (meta.get("custom_data") or {}).items()},
            completeness=bag_completeness(path))


def storage(path: Path, topics: Collection[str] | None = None) -> Recovered:
    """The messages of a complete bag (only ``topics``, if given), read record by record."""
    meta = metadata(path)
    files = [path / Path(str(f)).name for f in meta.get("relative_file_paths", [])]
    if len(files) != 1 or not files[0].is_file():
        raise BagError(f"{path}: expected one storage file, metadata.yaml lists "
                       f"{[f.name for f in files]}")
    if meta.get("compression_mode"):
        raise BagError(f"{path}: compressed bags are not supported")
    kind = str(meta.get("storage_identifier", ""))
    if kind == "mcap":
        rec = scan_mcap(files[0], topics)
    elif kind == "sqlite3":
        rec = scan_sqlite3(files[0], topics, recover=False)
    else:
        raise BagError(f"{path}: storage {kind!r} is not supported (mcap, sqlite3)")
    if not rec.intact:
        raise BagError(f"{path}: {damage_summary(rec)}; run `bag-tools salvage {path}` to "
                       f"keep what is intact")
    return rec


def damage_summary(rec: Recovered) -> str:
    """One phrase: what is wrong with a storage file that is not intact."""
    if not rec.damaged:
        return f"storage file incomplete ({rec.note or 'not closed by its writer'})"
    lost = ("an unknown number of" if rec.lost_messages is None
            else str(rec.lost_messages))
    return (f"storage file damaged: {len(rec.damaged)} damaged region(s) "
            f"(bytes {', '.join(f'{d.start}..{d.end}' for d in rec.damaged)}), "
            f"{lost} messages unreadable")


def read_messages(path: Path, topics: Collection[str] | None = None
                  ) -> Iterator[tuple[str, int, Any]]:
    """(topic, receive time [ns], decoded message) in bag (receive) order; ``topics``
    filters, and each must be in the bag."""
    store = typestore()
    rec = storage(path, topics)
    names = {t.name for t in rec.topics.values()}
    if topics is not None and set(topics) - names:
        raise BagError(f"{path}: no topic(s) {', '.join(sorted(set(topics) - names))} "
                       f"in the bag (see `bag-tools info {path}`)")
    for topic in rec.topics.values():
        if topic.msgtype not in store.fielddefs:
            raise BagError(f"{path}: {topic.name}: type {topic.msgtype} unknown to the "
                           f"ROS 2 Jazzy type store")
    by_id = {tid: (t.name, t.msgtype) for tid, t in rec.topics.items()}
    for tid, timestamp, raw in rec.messages:
        name, msgtype = by_id[tid]
        yield name, timestamp, decode(raw, msgtype)
