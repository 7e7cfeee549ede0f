"""What a storage file still holds, as the scanners (``scan``) give it to salvage and the
reader (pure): its topics, its messages, its custom data, and the damaged regions skipped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import parse_qos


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
    damaged: list[Damage] = field(default_factory=list)  # MCAP: regions skipped
    lost_chunks: int | None = None  # in the damaged regions (None: unknown or none)
    lost_messages: int | None = None

    @property
    def intact(self) -> bool:
        """Everything the storage file should hold is here (closed, nothing damaged)."""
        return self.complete and not self.damaged

    def counts(self) -> dict[str, int]:
        out = {t.name: 0 for t in self.topics.values()}
        for topic_id, _, _ in self.messages:
            out[self.topics[topic_id].name] += 1
        return dict(sorted(out.items()))


@dataclass
class Damage:
    """A damaged region of an MCAP file that was skipped: [start, end) bytes; ``chunks`` /
    ``messages`` lost in it (None: not known)."""

    start: int
    end: int
    chunks: int | None
    messages: int | None

    def as_dict(self) -> dict[str, int | None]:
        return {"start": self.start, "end": self.end, "chunks": self.chunks,
                "messages": self.messages}
