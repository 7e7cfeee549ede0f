"""Fixtures shared by the test folders (helpers are in helpers.py), and the ``graph`` marker:
a test module that starts a node or a DDS participant declares ``pytestmark =
pytest.mark.graph``, and one that does so without it fails (see tests/README.md)."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Generator, Iterator
from pathlib import Path
from typing import Any

import pytest
import rclpy

from acm_vehicle_model.results import RunResult
from acm_vehicle_sim.graph.dds import domain_id, ros_environment, shm_cleaned
from acm_vehicle_sim.graph.launcher import Graph
from acm_vehicle_sim.graph.run import run_graph
from tests.helpers import run_options

COMMANDS = {p.name for p in (Path(__file__).parents[1] / "bin").iterdir()}  # acm-sim, bag-tools


_CACHE: list[str] = []


def pytest_configure(config: pytest.Config) -> None:
    """One design cache for the whole suite, in its own directory (never the user's): the
    tests that design the same share one design, and nothing outlives the session."""
    if "ACM_SIM_CACHE" not in os.environ:
        _CACHE.append(tempfile.mkdtemp(prefix="acm-design-cache-"))
        os.environ["ACM_SIM_CACHE"] = _CACHE[0]


def pytest_unconfigure(config: pytest.Config) -> None:
    if _CACHE:
        shutil.rmtree(_CACHE.pop(), ignore_errors=True)


def _node_executable(argv: Any) -> bool:
    """Whether ``argv`` starts a ROS node: an executable in <prefix>/lib/<package>/ of an
    AMENT_PREFIX_PATH prefix (what `ros2 run` and the launcher start) other than the
    commands, which colcon installs there too."""
    first = argv if isinstance(argv, str | os.PathLike) else argv[0]
    found = shutil.which(os.fspath(first))
    if found is None:
        return False
    exe = Path(found).resolve()
    prefixes = [Path(p).resolve() for p in os.environ.get("AMENT_PREFIX_PATH", "").split(":") if p]
    return (exe.parent.parent.name == "lib" and exe.name not in COMMANDS
            and any(p in exe.parents for p in prefixes))


@contextlib.contextmanager
def _graph_refused(item: pytest.Item) -> Iterator[None]:
    """Without the graph marker: rclpy.init and a node executable raise instead of starting."""
    if item.get_closest_marker("graph"):
        yield
        return

    def refuse(what: str) -> AssertionError:
        return AssertionError(f"{item.nodeid} {what}; a test that starts ROS nodes or DDS "
                              "participants declares pytestmark = pytest.mark.graph "
                              "(tests/README.md)")

    def init(*_args: Any, **_kwargs: Any) -> None:
        raise refuse("calls rclpy.init")

    class Popen(subprocess.Popen):  # type: ignore[type-arg]
        def __init__(self, args: Any, *rest: Any, **kwargs: Any) -> None:
            if _node_executable(args):
                raise refuse(f"starts the node {args[0] if isinstance(args, list) else args}")
            super().__init__(args, *rest, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(rclpy, "init", init)
        patch.setattr(subprocess, "Popen", Popen)
        yield


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """With xdist (``make test``: ``-n 2 --dist loadgroup``) the graph tests run one after
    another on one worker, as without it (a graph run's processes want both cores), and the
    other tests on the second worker, at a lower priority (docs/testing.md)."""
    if config.pluginmanager.hasplugin("xdist"):
        for item in items:
            group = "graph" if item.get_closest_marker("graph") else "in-process"
            item.add_marker(pytest.mark.xdist_group(group))


_RAN_GRAPH: list[bool] = []  # this process ran a graph test (it may have left DDS files)
# Under xdist the worker of the in-process tests yields the CPU to the graph's nodes: their
# wall-clock bounds are what a loaded machine breaks.
IN_PROCESS_NICENESS = 10


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item: pytest.Item) -> Generator[None, None, None]:
    if item.get_closest_marker("graph"):
        if not _RAN_GRAPH:
            _RAN_GRAPH.append(True)
    elif not _RAN_GRAPH and "PYTEST_XDIST_WORKER" in os.environ and os.nice(0) == 0:
        os.nice(IN_PROCESS_NICENESS)
    with _graph_refused(item):  # fixtures too, a module's included
        return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item) -> Generator[None, None, None]:
    with _graph_refused(item):
        return (yield)


@pytest.fixture(scope="session", autouse=True)
def no_fast_dds_files_left() -> Iterator[None]:
    """The suite leaves no Fast DDS shared-memory file behind: at the end it removes, as the
    launcher does after a run, what it created that no process uses any more, and names it
    (a run's own clean-up is checked by
    acm_vehicle_sim/graph/test_graph.py::test_scripted_runs_leave_no_fast_dds_files_in_dev_shm)."""
    from acm_vehicle_sim.graph.dds import remove_orphan_shm

    start = time.time()
    yield
    if not _RAN_GRAPH:  # no DDS participant here; another worker's may still be running
        return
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


@pytest.fixture(scope="session")
def ice(tmp_path_factory: pytest.TempPathFactory) -> dict[str, RunResult]:
    """The 10 s ice lane change (μ 0.07) through the graph, uncontrolled, under P and LQG (one
    session's runs for the graph tests that read them: a graph run costs seconds)."""
    out = tmp_path_factory.mktemp("ice")
    return {name: run_graph(run_options("lane_change", "--mu", "0.07", "--controller", name,
                                        out=out))
            for name in ("none", "p", "lqg")}
