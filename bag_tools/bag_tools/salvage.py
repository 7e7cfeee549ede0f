"""Repair a bag whose writer died (pure): read what the storage file holds, write a new bag.

- MCAP: the records are read sequentially from the header: chunks (decompressed, CRC checked
  when set), schemas, channels and messages inside or outside chunks, and the metadata records
  (``bag_tools`` custom data, ``rosbag2``). Reading stops at the data end, the footer or the
  first truncated or corrupt record — the chunk being written when the process died.
- sqlite3: the database and its ``-journal`` / ``-wal`` are copied to a temporary directory
  and opened there, so SQLite rolls the hot journal back (or replays the WAL) on the copy and
  the original stays as it was; every committed message is read in insertion order.
- Missing metadata.yaml only: the same path (the storage is read and rewritten).

The output is a complete bag (summary, footer, metadata.yaml) written with the same writer as
the recorder, with each topic's type, RIHS01 hash, offered QoS and the custom data. By default
it goes next to the input, ``BAG.salvaged``; ``in_place`` moves the input to ``BAG.broken``
and puts the repaired bag at ``BAG`` (nothing is ever deleted).
"""

from __future__ import annotations

import shutil
import sqlite3
import struct
import tempfile
from binascii import crc32
from collections.abc import Iterator
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any, BinaryIO

from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import DECOMPRESSORS
from ruamel.yaml import YAML

from .bag_reader import BagError
from .bag_writer import CUSTOM_DATA_RECORD, BagRecorder, typestore

# --- the whole bag --------------------------------------------------------------------------

def storage_file(bag: Path) -> Path:
    if not bag.is_dir():
        raise BagError(f"{bag}: a bag is a directory (with the .mcap or .db3 storage file)")
    files = sorted([*bag.glob("*.mcap"), *bag.glob("*.db3")])
    if not files:
        raise BagError(f"{bag}: no .mcap or .db3 storage file in the bag directory")
    if len(files) > 1:
        raise BagError(f"{bag}: several storage files ({', '.join(f.name for f in files)}); "
                       f"split bags are not supported")
    return files[0]


def scan(bag: Path) -> Recovered:
    path = storage_file(bag)
    return scan_mcap(path) if path.suffix == ".mcap" else scan_sqlite3(path)


@dataclass
class SalvageReport:
    source: str
    output: str
    storage: str
    had_metadata: bool
    storage_complete: bool
    dropped_bytes: int
    note: str
    counts: dict[str, int]
    first_ns: int
    last_ns: int
    custom_data: dict[str, str]

    def as_dict(self) -> dict[str, Any]:
        return {**self.__dict__, "message_count": sum(self.counts.values())}


def write_recovered(rec: Recovered, out: Path) -> None:
    store = typestore()
    bag = BagRecorder(out, rec.storage, rec.custom_data)
    try:
        names: dict[int, str] = {}
        for tid, topic in sorted(rec.topics.items()):
            type_hash = topic.type_hash
            if not type_hash and topic.msgtype in store.fielddefs:
                type_hash = store.hash_rihs01(topic.msgtype)
            bag.add_topic(topic.name, topic.msgtype, topic.offered, type_hash)
            names[tid] = topic.name
        for tid, timestamp, data in rec.messages:
            bag.write(names[tid], timestamp, data)
    finally:
        bag.close()


def salvage(bag: Path, in_place: bool = False) -> SalvageReport:
    """Rewrite what ``bag`` holds as a complete bag (see the module docstring for where)."""
    bag = bag.absolute()
    rec = scan(bag)
    had_metadata = (bag / "metadata.yaml").is_file()
    if in_place:
        broken = bag.with_name(bag.name + ".broken")
        if broken.exists():
            raise BagError(f"{broken} exists already; move it away first")
        tmp = Path(tempfile.mkdtemp(prefix=f".{bag.name}.salvage-", dir=bag.parent))
        try:
            write_recovered(rec, tmp / bag.name)
            bag.rename(broken)
            (tmp / bag.name).rename(bag)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        output = bag
    else:
        output = bag.with_name(bag.name + ".salvaged")
        if output.exists():
            raise BagError(f"{output} exists already (use --in-place, or move it away)")
        write_recovered(rec, output)
    times = [t for _, t, _ in rec.messages]
    return SalvageReport(str(bag), str(output), rec.storage, had_metadata, rec.complete,
                         rec.dropped_bytes, rec.note, rec.counts(), min(times, default=0),
                         max(times, default=0), rec.custom_data)
