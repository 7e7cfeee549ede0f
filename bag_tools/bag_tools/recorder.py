"""A bag being recorded (pure: no rclpy): ``BagRecorder`` on the crash-safe storage.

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
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import cast

from rosbags.interfaces import Connection, ConnectionExtRosbag2, Qos

from . import completeness
from .completeness import Completeness, Expected
from .storage import BAG_VERSION, STORAGES, CrashSafeWriter, Pending
from .typestore import typestore

# Refused up front below this much free space: one MCAP chunk (1 MiB) plus the summary.
MIN_FREE_BYTES = 2**20 + 2**16
# A 10-s run of the graph writes ~2.5 kB per exchange step (8 lockstep topics, no controller);
# below this estimate the recorder warns that the disk may fill up mid-run.
BYTES_PER_STEP = 2500
# The failures of a storage write that end the recording (sqlite3 reports a full disk or an
# I/O error as its own exception, not as OSError).
STORAGE_ERRORS: tuple[type[Exception], ...] = (OSError, sqlite3.Error)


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
