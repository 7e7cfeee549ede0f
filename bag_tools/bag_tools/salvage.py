"""Repair a bag whose writer died or whose storage file is damaged (pure): read what the
storage file holds (``scan``: MCAP records up to the truncation and around damaged chunks, or
the committed sqlite3 rows after SQLite's journal recovery on a copy), write a new bag. A bag
that only lacks metadata.yaml takes the same path.

The output is a closed bag (summary, footer, metadata.yaml) written with the same writer as
the recorder, with each topic's type, RIHS01 hash, offered QoS and the custom data; the run's
completeness is recomputed from the recovered counts and ``acm.expected_steps`` (if the bag
records it) into ``acm.complete`` / ``acm.missing``. By default it goes next to the input,
``BAG.salvaged`` (or to ``out``: a full disk has no room next to the input);
``in_place`` moves the input to ``BAG.broken`` and puts the repaired bag at ``BAG`` (nothing
is ever deleted).
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import completeness
from .completeness import Completeness
from .recorder import BagRecorder, BagWriteError
from .recovered import Recovered
from .scan import BagError, scan_mcap, scan_sqlite3
from .typestore import typestore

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
    damaged: list[dict[str, int | None]]  # MCAP regions skipped: start, end, chunks, messages
    lost_chunks: int | None
    lost_messages: int | None
    run: Completeness  # of the salvaged bag (complete None: no expectation recorded)

    def as_dict(self) -> dict[str, Any]:
        out = {k: v for k, v in self.__dict__.items() if k != "run"}
        return {**out, "message_count": sum(self.counts.values()), **self.run.as_dict()}


def write_recovered(rec: Recovered, out: Path) -> Completeness:
    """``rec`` as a closed bag at ``out``; the run's completeness written into it."""
    store = typestore()
    try:
        bag = BagRecorder(out, rec.storage, rec.custom_data,
                          expected=completeness.expected_from_custom_data(rec.custom_data))
    except ValueError as exc:
        raise BagError(str(exc)) from None
    try:
        names: dict[int, str] = {}
        for tid, topic in sorted(rec.topics.items()):
            type_hash = topic.type_hash
            if not type_hash and topic.msgtype in store.fielddefs:
                type_hash = store.hash_rihs01(topic.msgtype)
            bag.add_topic(topic.name, topic.msgtype, topic.offered(), type_hash)
            names[tid] = topic.name
        bag.write_batch([(names[tid], timestamp, data) for tid, timestamp, data in rec.messages])
        verdict = bag.completeness()
        bag.close()
    except BagWriteError as exc:
        raise BagError(f"{exc} (the salvaged bag {out} is incomplete)") from None
    finally:
        bag.abort()  # after close: nothing; after an error: the file is let go
    return verdict


def _custom_data(custom: dict[str, str], verdict: Completeness) -> dict[str, str]:
    """The custom data as written: the input's verdict replaced by the recomputed one."""
    kept = {k: v for k, v in custom.items() if k not in completeness.VERDICT_KEYS}
    return {**kept, **verdict.custom_data()}


def salvage(bag: Path, in_place: bool = False, out: Path | None = None) -> SalvageReport:
    """Rewrite what ``bag`` holds as a closed bag (see the module docstring for where)."""
    bag = bag.absolute()
    if in_place and out is not None:
        raise BagError("--in-place and --out exclude each other")
    rec = scan(bag)
    had_metadata = (bag / "metadata.yaml").is_file()
    if in_place:
        broken = bag.with_name(bag.name + ".broken")
        if broken.exists():
            raise BagError(f"{broken} exists already; move it away first")
        tmp = Path(tempfile.mkdtemp(prefix=f".{bag.name}.salvage-", dir=bag.parent))
        try:
            verdict = write_recovered(rec, tmp / bag.name)
            bag.rename(broken)
            (tmp / bag.name).rename(bag)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        output = bag
    else:
        output = (out or bag.with_name(bag.name + ".salvaged")).absolute()
        if output.exists():
            raise BagError(f"{output} exists already (use --in-place, or move it away)")
        verdict = write_recovered(rec, output)
    times = [t for _, t, _ in rec.messages]
    return SalvageReport(str(bag), str(output), rec.storage, had_metadata, rec.complete,
                         rec.dropped_bytes, rec.note, rec.counts(), min(times, default=0),
                         max(times, default=0), _custom_data(rec.custom_data, verdict),
                         [d.as_dict() for d in rec.damaged], rec.lost_chunks,
                         rec.lost_messages, verdict)
