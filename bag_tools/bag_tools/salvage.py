"""Repair a bag whose writer died (pure): read what the storage file holds (``scan``: MCAP
records up to the truncation, or the committed sqlite3 rows after SQLite's journal recovery
on a copy), write a new bag. A bag that only lacks metadata.yaml takes the same path.

The output is a complete bag (summary, footer, metadata.yaml) written with the same writer as
the recorder, with each topic's type, RIHS01 hash, offered QoS and the custom data. By default
it goes next to the input, ``BAG.salvaged``; ``in_place`` moves the input to ``BAG.broken``
and puts the repaired bag at ``BAG`` (nothing is ever deleted).
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .bag_writer import BagRecorder, typestore
from .scan import BagError, Recovered, scan_mcap, scan_sqlite3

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
            bag.add_topic(topic.name, topic.msgtype, topic.offered(), type_hash)
            names[tid] = topic.name
        bag.write_batch([(names[tid], timestamp, data) for tid, timestamp, data in rec.messages])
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
