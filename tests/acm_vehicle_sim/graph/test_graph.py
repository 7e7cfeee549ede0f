"""The node graph: real processes over DDS (shared memory only), one per node."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from acm_vehicle_model.reference import simulate_reference
from acm_vehicle_model.results import RunResult
from acm_vehicle_sim.engine.inprocess import simulate
from acm_vehicle_sim.graph.dds import SHM_DIR, _shm_in_use, port_locks
from acm_vehicle_sim.graph.errors import LaunchError
from acm_vehicle_sim.graph.launcher import Graph, descendants, wait_for
from acm_vehicle_sim.graph.node_specs import node_specs, recorder_spec
from acm_vehicle_sim.graph.run import run_graph
from tests.helpers import assert_bag_sane, run_options

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)


@pytest.fixture(scope="module")
def dry_graph_runs(tmp_path_factory: pytest.TempPathFactory) -> list[RunResult]:
    out = tmp_path_factory.mktemp("runs")
    options = run_options("lane_change", out=out)
    return [run_graph(options) for _ in range(2)]


def test_dry_lane_change_through_the_graph(dry_graph_runs: list[RunResult]) -> None:
    s = dry_graph_runs[0].summarize()
    assert s["mode"] == "graph" and s["steps"] == 2000 and s["sim_time_s"] == 10.0
    assert s["front_steer_peak_deg"] == pytest.approx(0.2, abs=0.025)
    assert 1.4 <= s["yaw_rate_peak_deg_s"] <= 2.0
    assert 3.0 <= s["lateral_offset_m"] <= 4.0


def test_graph_is_deterministic_and_identical_to_in_process(
    dry_graph_runs: list[RunResult], tmp_path: Path
) -> None:
    first, second = dry_graph_runs
    assert first.digest == second.digest
    config = run_options("lane_change", out=tmp_path).config
    inproc = simulate(config)
    assert inproc.digest == first.digest
    assert np.array_equal(inproc.series, first.series)


def test_graph_matches_fully_coupled_reference(dry_graph_runs: list[RunResult],
                                               tmp_path: Path) -> None:
    config = run_options("lane_change", out=tmp_path).config
    _, x = simulate_reference(config.params, config.manoeuvre.front_steer, config.duration,
                              rtol=1e-9)
    run = dry_graph_runs[0]
    ref_peak = float(np.max(np.abs(x[:, 11])))
    assert abs(float(np.max(np.abs(run.column("r")))) - ref_peak) < 0.01 * ref_peak
    assert abs(run.column("Y")[-1] - x[-1, 1]) < 0.02


def test_ice_lane_change_through_the_graph(dry_graph_runs: list[RunResult],
                                           ice: dict[str, RunResult], tmp_path: Path) -> None:
    options = run_options("lane_change", "--mu", "0.07", out=tmp_path)
    s, dry = ice["none"].summarize(), dry_graph_runs[0].summarize()
    assert s["axles_at_friction_limit"], s["friction_use_peak"]
    assert s["yaw_rate_peak_deg_s"] < dry["yaw_rate_peak_deg_s"]
    assert ice["none"].digest == simulate(options.config).digest


def udp_inodes() -> set[str]:
    inodes = set()
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        with open(table) as f:
            next(f)
            inodes |= {line.split()[9] for line in f if line.strip()}
    return inodes


def socket_inodes(pid: int) -> set[str]:
    out = set()
    try:
        for fd in os.listdir(f"/proc/{pid}/fd"):
            try:
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if target.startswith("socket:["):
                out.add(target[8:-1])
    except OSError:
        pass
    return out


def thread_policies(pid: int) -> set[int]:
    policies = set()
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            policies.add(os.sched_getscheduler(int(tid)))
        except OSError:
            pass  # the thread has just ended
    return policies


def test_a_default_run_opens_no_udp_socket_and_runs_as_batch_tasks(graph: Graph,
                                                                    tmp_path: Path) -> None:
    options = run_options("lane_change", "--duration", "4", out=tmp_path)
    procs = [graph.start(s) for s in node_specs(options, tmp_path / "r.npz")]
    seen_running = seen_stepping = 0
    deadline = time.monotonic() + 60
    while procs[-1].popen.poll() is None and time.monotonic() < deadline:
        pids = [d for p in procs if p.popen.poll() is None for d in descendants(p.popen.pid)]
        sockets = set().union(*(socket_inodes(pid) for pid in pids))
        assert not sockets & udp_inodes(), "a node opened a UDP socket"
        if "progress" in procs[-1].log_path.read_text():  # stepping: every node is up
            with contextlib.suppress(FileNotFoundError):  # (a process that has just ended)
                assert set().union(*map(thread_policies, pids)) == {os.SCHED_BATCH}
                seen_stepping += 1
        seen_running += 1
        time.sleep(0.2)
    assert procs[-1].popen.returncode == 0, procs[-1].tail()
    assert seen_running >= 3 and seen_stepping >= 1  # the checks ran while the graph was up


def test_a_silent_corner_stops_the_run_with_an_error_naming_it(graph: Graph,
                                                              tmp_path: Path) -> None:
    options = run_options("lane_change", out=tmp_path)
    specs = node_specs(options, tmp_path / "r.npz")
    specs[-1].parameters["step_timeout"] = 2.0
    specs.insert(0, recorder_spec(options, tmp_path / "bag"))
    specs[-1].parameters["expected_nodes"].append("recorder_ready")  # type: ignore[union-attr]
    procs = [graph.start(s) for s in specs]
    chassis, victim = procs[-1], graph.find("corner_rl")
    deadline = time.monotonic() + 60
    while "progress" not in chassis.tail() and time.monotonic() < deadline:
        time.sleep(0.1)
    os.kill(victim.popen.pid, signal.SIGKILL)
    t_kill = time.monotonic()
    with pytest.raises(LaunchError) as info:
        wait_for(graph, chassis, [p for p in procs[:-1] if p is not victim], timeout=30)
    assert time.monotonic() - t_kill < 10
    assert "corner module(s) corner_rl did not answer step" in str(info.value)
    graph.stop()
    assert (tmp_path / "bag" / "metadata.yaml").exists()  # the recorder closed its bag
    assert_bag_sane(tmp_path / "bag")
    leftovers = [p.name for p in Path("/dev/shm").glob("*fastrtps_*")
                 if p.stat().st_mtime >= graph.started_at - 1.0]
    in_use = _shm_in_use(Path("/dev/shm"))
    assert all(f"/dev/shm/{name}" in in_use for name in leftovers), (
        "orphaned shm segments", sorted(n for n in leftovers if f"/dev/shm/{n}" not in in_use))


def test_killing_the_chassis_ends_every_other_node(graph: Graph, tmp_path: Path) -> None:
    options = run_options("lane_change", "--duration", "60", "--rtf", "1", out=tmp_path)
    specs = node_specs(options, tmp_path / "r.npz")
    specs.insert(0, recorder_spec(options, tmp_path / "bag"))
    specs[-1].parameters["expected_nodes"].append("recorder_ready")  # type: ignore[union-attr]
    for spec in specs[:-1]:
        spec.parameters["idle_timeout"] = 4.0
    procs = [graph.start(s) for s in specs]
    chassis = procs[-1]
    deadline = time.monotonic() + 60
    while "progress" not in chassis.tail() and time.monotonic() < deadline:
        time.sleep(0.1)
    os.killpg(chassis.popen.pid, signal.SIGKILL)
    t_kill = time.monotonic()
    for p in procs[:-1]:
        p.popen.wait(timeout=20)
    assert time.monotonic() - t_kill < 12  # idle timeout 4 s + shutdown
    assert all(p.popen.returncode == 4 for p in procs[:-1]), [p.popen.returncode for p in procs]
    assert "the chassis is gone" in graph.find("corner_fl").tail()
    assert "the graph is gone" in graph.find("recorder").tail()
    assert_bag_sane(tmp_path / "bag")  # closed by the recorder itself


def test_a_node_that_never_starts_is_named_after_a_bounded_wait(graph: Graph,
                                                               tmp_path: Path) -> None:
    options = run_options("lane_change", out=tmp_path)
    specs = node_specs(options, tmp_path / "r.npz")
    specs[-1].parameters["startup_timeout"] = 3.0
    procs = [graph.start(s) for s in specs if s.name != "corner_rr"]
    with pytest.raises(LaunchError) as info:
        wait_for(graph, procs[-1], procs[:-1], timeout=30)
    message = str(info.value)
    assert "graph not ready after 3 s" in message and "corner_rr" in message


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_stopping_acm_sim_stops_every_node(sig: signal.Signals, tmp_path: Path) -> None:
    """Also when started with the signal ignored, as a script's background job is (the
    suite run in one once kept a run going to its end)."""
    proc = subprocess.Popen(["acm-sim", "run", "lane_change", "--duration", "60", "--rtf", "1",
                             "--out", str(tmp_path)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(sig, signal.SIG_IGN))
    deadline = time.monotonic() + 60
    nodes: list[int] = []
    while time.monotonic() < deadline and not list(tmp_path.glob("runs/*/bag")):
        time.sleep(0.2)
    while time.monotonic() < deadline and not any(
            "progress" in p.read_text() for p in tmp_path.glob("runs/*/chassis.log")):
        time.sleep(0.2)  # the graph is driving
    nodes = [p for p in descendants(proc.pid) if p != proc.pid]
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "all nodes stopped" in err
    alive = [p for p in nodes if Path(f"/proc/{p}").exists()
             and "zombie" not in Path(f"/proc/{p}/status").read_text().lower()]
    assert not alive, f"processes left: {alive}"
    (bag,) = (tmp_path / "runs").glob("*/bag")
    assert_bag_sane(bag)  # closed completely although the run was interrupted


def test_scripted_runs_leave_no_fast_dds_files_in_dev_shm(tmp_path: Path) -> None:
    """... and a controller started after two kills listens on ports of its own, not on a
    dead one's (dds.RetiredPorts)."""
    before = {p.name for p in SHM_DIR.iterdir()}
    options = run_options("lane_change", "--mu", "0.07", "--duration", "6", "--controller",
                          "p", "--swap-at", "1:lqg", "--kill-at", "2", "--kill-at", "2.5:p",
                          "--start-at", "3:lqg", "--rtf", "2", "--no-bag", out=tmp_path)
    ports: dict[int, set[str]] = {}
    domains: set[int] = set()

    def monitor(graph: Graph) -> None:
        domains.add(int(graph.env["ROS_DOMAIN_ID"]))
        for p in graph.processes:
            if p.spec.name.startswith("yaw_") and p.popen.poll() is None:
                ports.setdefault(p.popen.pid, set()).update(port_locks(p.popen.pid))

    run_graph(options, monitor=monitor)
    *killed, joiner = ports.values()
    assert len(killed) == 2 and joiner and all(k for k in killed), ports
    assert not joiner & set().union(*killed), ports
    in_use = _shm_in_use(SHM_DIR)
    left = sorted(p.name for p in SHM_DIR.iterdir()
                  if p.name not in before and str(p) not in in_use and "fastrtps" in p.name
                  and port_domain(p.name) in (None, *domains))
    assert not left, left


def port_domain(name: str) -> int | None:
    """The DDS domain of a Fast DDS port file (``fastrtps_port<N>``, ``sem.fastrtps_port<N>
    _mutex``: N = 7400 + 250·domain + offset, RTPS's port mapping), None for another file: a
    run at once on another domain (a test of the other pytest worker that calls `acm-sim`)
    leaves files that are not this run's."""
    digits = name.split("port", 1)[1].split("_")[0] if "fastrtps_port" in name else ""
    return (int(digits) - 7400) // 250 if digits.isdigit() else None
