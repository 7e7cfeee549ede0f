"""Shared helpers for the graph tests: they start the real node processes over DDS."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from acm_vehicle_sim import cli
from acm_vehicle_sim.launcher import Graph, domain_id, ros_environment
from acm_vehicle_sim.run_options import RunOptions


@pytest.fixture(scope="session", autouse=True)
def no_fast_dds_files_left() -> Iterator[None]:
    """The suite leaves no Fast DDS shared-memory file behind: at the end it removes, as the
    launcher does after a run, what it created that no process uses any more, and names it
    (a run's own clean-up is checked by
    test_bounded_input.py::test_scripted_runs_leave_no_fast_dds_files_in_dev_shm)."""
    from acm_vehicle_sim.launcher import remove_orphan_shm

    start = time.time()
    yield
    removed = remove_orphan_shm(start)
    if removed:
        print(f"\nconftest: removed {len(removed)} Fast DDS files the suite left: "
              f"{sorted(removed)}", file=sys.stderr)


def run_options(*argv: str, out: Path) -> RunOptions:
    """The options of `acm-sim run ARGV --out OUT`."""
    return cli.run_options(cli.build_parser().parse_args(["run", *argv, "--out", str(out)]))


@pytest.fixture
def graph(tmp_path: Path) -> Iterator[Graph]:
    """An empty graph on a domain id of its own; every process is stopped afterwards."""
    with domain_id() as domain:
        g = Graph(tmp_path, ros_environment(domain))
        try:
            yield g
        finally:
            g.stop()


def _floats(value: object) -> Iterator[float]:
    if isinstance(value, float):
        yield value
    elif isinstance(value, list | tuple):
        for v in value:
            yield from _floats(v)
    elif hasattr(value, "__dataclass_fields__"):
        for name in value.__dataclass_fields__:
            yield from _floats(getattr(value, name))
    elif hasattr(value, "dtype") and value.dtype.kind == "f":
        yield from (float(v) for v in value.ravel())  # type: ignore[attr-defined]


def assert_bag_sane(bag: Path) -> int:
    """The run's bag opens, every message decodes and no published number is non-finite."""
    from bag_tools.bag_reader import read_messages

    count = 0
    for topic, _, msg in read_messages(bag):
        bad = [v for v in _floats(msg) if not math.isfinite(v)]
        # Imu.orientation_covariance[0] = -1 is finite; only NaN/inf are faults.
        assert not bad, f"{topic}: non-finite value in {msg}"
        count += 1
    assert count > 0
    return count
