"""Fixtures shared by the test folders (helpers are in helpers.py)."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from acm_vehicle_sim.launcher import Graph, domain_id, ros_environment, shm_cleaned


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


@pytest.fixture
def graph(tmp_path: Path) -> Iterator[Graph]:
    """An empty graph on a domain id of its own; every process is stopped afterwards."""
    with domain_id() as domain:
        g = Graph(tmp_path, ros_environment(domain))
        try:
            yield g
        finally:
            g.stop()


@pytest.fixture
def ros_context(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """This process's ROS environment on a domain id of its own, for nodes made in-process
    (the shared memory they leave is removed afterwards)."""
    with domain_id() as domain, shm_cleaned():
        for key, value in ros_environment(domain).items():
            if key.startswith(("FASTDDS_", "ROS_")):
                monkeypatch.setenv(key, value)
        yield
