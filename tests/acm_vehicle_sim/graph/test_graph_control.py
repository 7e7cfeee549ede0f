"""Yaw controllers in the node graph: real processes, lifecycle swaps, a killed controller."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from acm_vehicle_model.results import RunResult
from acm_vehicle_model.series import COL
from acm_vehicle_sim.engine.inprocess import simulate
from acm_vehicle_sim.graph.node_specs import node_specs, recorder_spec
from acm_vehicle_sim.graph.run import run_graph
from bag_tools.analysis import bag_metrics
from tests.helpers import assert_bag_sane, run_options

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)


def test_p_and_lqg_through_the_graph_on_ice(ice: dict[str, RunResult],
                                            tmp_path: Path) -> None:
    none = ice["none"].summarize()["yaw_rate_error_rms_deg_s"]
    for name in ("p", "lqg"):
        s = ice[name].summarize()
        assert s["yaw_rate_error_rms_deg_s"] <= 0.5 * none, (name, s)
        assert s["rear_steer_peak_deg"] <= 0.5
        options = run_options("lane_change", "--mu", "0.07", "--controller", name, out=tmp_path)
        assert ice[name].digest == simulate(options.config).digest  # graph == in-process


def test_hot_swap_p_to_lqg_at_4_s(tmp_path: Path) -> None:
    options = run_options("lane_change", "--mu", "0.07", "--controller", "p", "--swap-at",
                          "4:lqg", out=tmp_path)
    result = run_graph(options)
    s = result.summarize()
    assert s["sim_time_s"] == 10.0 and s["steps"] == 2000
    (event,) = s["events"]
    assert event["action"] == "swap" and 4.0 <= event["sim_time_s"] < 4.1
    assert s["swap_jumps_deg"][0] <= 0.05
    run_dir = next((tmp_path / "runs").iterdir())
    assert "inactive from step" in (run_dir / "yaw_p.log").read_text()
    assert "active from step" in (run_dir / "yaw_lqg.log").read_text()
    # every step got exactly one command stream, with no gap
    steps = result.command_series()[:, 0]
    assert np.array_equal(steps, np.arange(steps[0], steps[-1] + 1))
    assert result.bag is not None and assert_bag_sane(result.bag) > 20_000


def test_actuator_fault_injected_at_runtime_and_reported(tmp_path: Path) -> None:
    """A fault set through the parameter service of a running corner, seen in /diagnostics;
    the run is recorded and its bag is sane."""
    import os

    from acm_vehicle_sim.graph.dds import (
        SAFE_DDS_ENV,
        domain_id,
        remove_orphan_shm,
        ros_environment,
    )
    from acm_vehicle_sim.graph.launcher import Graph, wait_for
    from acm_vehicle_sim.graph.supervisor import Supervisor

    options = run_options("lane_change", "--mu", "0.07", "--controller", "lqg", "--rtf", "2",
                          out=tmp_path)
    config = options.config
    saved = dict(os.environ)
    with domain_id() as domain:
        env = ros_environment(domain)
        graph = Graph(tmp_path, env)
        os.environ.update({k: env[k] for k in (*SAFE_DDS_ENV, "ROS_DOMAIN_ID")})
        supervisor = Supervisor(config.params.simulation.dt_ns)
        try:
            design_file = tmp_path / "design.json"
            from yaw_controller.design import design
            design(config.params).save(design_file)
            options = dataclasses.replace(options, design_file=design_file)
            specs = node_specs(options, tmp_path / "r.npz")
            specs.insert(0, recorder_spec(options, tmp_path / "bag"))
            specs[-1].parameters["expected_nodes"].append("recorder_ready")  # type: ignore[union-attr]
            procs = [graph.start(s) for s in specs]
            fault_set = []

            def tick() -> None:
                if not fault_set and supervisor.sim_time >= 3.0:
                    supervisor.set_parameter("corner_rl", "fault", "stuck")
                    fault_set.append(supervisor.sim_time)

            wait_for(graph, procs[-1], timeout=120, tick=tick)
            with pytest.raises(Exception, match="refused fault='melted'"):
                supervisor.set_parameter("corner_rr", "fault", "melted")
        finally:
            graph.stop()
            supervisor.close()
            remove_orphan_shm(graph.started_at)  # the supervisor's, now it is closed
            os.environ.clear()
            os.environ.update(saved)
    data = np.load(tmp_path / "r.npz")
    t, rl = data["series"][:, 0], data["series"][:, COL["rl_steer_angle"]]
    frozen = t > fault_set[0] + 0.05
    assert np.ptp(rl[frozen]) == 0.0  # stuck from shortly after the request
    errors = [d for d in supervisor.diagnostics if d[1] == "acm/corner_rl" and d[2] == 2]
    assert any("actuator fault: stuck" in d[3] for d in errors)
    assert "fault injected: stuck" in (tmp_path / "corner_rl.log").read_text()
    assert assert_bag_sane(tmp_path / "bag") > 20_000  # the recorder closed a readable bag


def test_swaps_p_4ws_lqg_through_the_graph(tmp_path: Path) -> None:
    """Issue 16's swap: P → 4WS at 3 s → LQG at 5 s on ice. The front corners add the active
    controller's correction (recorded, one message per step); the graph gives the in-process
    bits, the commands stay bumpless on every wheel, and the bag's metrics are the run's."""
    from acm_vehicle_model.protocol import contract
    from bag_tools.bag_reader import read_messages

    options = run_options("lane_change", "--mu", "0.07", "--controller", "p", "--swap-at",
                          "3:4ws", "--swap-at", "5:lqg", out=tmp_path)
    graph = run_graph(options)
    inproc = simulate(options.config)
    assert graph.digest == inproc.digest and graph.fallbacks == []
    assert [round(j, 6) <= 0.05 for j in graph.summarize()["swap_jumps_deg"]] == [True, True]
    corrections = {}
    assert graph.bag is not None
    for _, _, msg in read_messages(graph.bag, [contract.FRONT_CORRECTION.name]):
        corrections[round((msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec) / 5e6)] = \
            msg.position[0]
    assert sorted(corrections) == list(range(2001))  # every step, whoever is active
    assert np.array_equal([corrections[k] for k in range(2001)], inproc.control[:, 6])
    front = inproc.front + inproc.control[:, 6]
    for k in (600, 1000):
        assert np.degrees(np.max(np.abs(np.diff(front[k - 10:k + 11])))) <= 0.05
    bag = bag_metrics(graph.bag)
    for key in ("yaw_rate_error_rms_deg_s", "beta_peak_deg", "rear_steer_peak_deg"):
        assert bag[key] == inproc.summarize()[key], key


def test_4ws_on_the_multibody_plant_through_the_graph(tmp_path: Path) -> None:
    options = run_options("lane_change", "--mu", "0.07", "--controller", "4ws", "--plant",
                          "multibody", "--duration", "5", "--no-bag", out=tmp_path)
    graph = run_graph(options)
    assert graph.digest == simulate(options.config).digest and graph.fallbacks == []


def test_killed_4ws_controller_leaves_the_driver_steering(tmp_path: Path) -> None:
    """The 4WS process killed at 2 s: the front corners stop waiting for its correction after
    one command timeout and steer the driver's δf alone (recorded), the run goes on."""
    # paced, as every kill test: flat out the 6 s ran in 0.5 s of wall time and ended before
    # the launcher's kill at sim time 2 s could land (a clean-clone suite once)
    options = run_options("lane_change", "--mu", "0.7", "--controller", "4ws", "--kill-at",
                          "2", "--duration", "6", "--rtf", "2", "--no-bag", out=tmp_path)
    result = run_graph(options)
    assert result.summarize()["steps"] == 1200
    kinds = {(e["node"], e["kind"]) for e in result.fallbacks}
    assert ("corner_fl", "correction_timeout") in kinds and ("corner_fr", "correction_timeout") \
        in kinds
    log = (next((tmp_path / "runs").iterdir()) / "corner_fl.log").read_text()
    assert "steering the driver's command alone" in log
    t, front = result.column("t"), result.column("fl_steer_angle")
    # from the step the corner stopped waiting (the kill lands in wall time, late on a loaded
    # machine), plus the actuator's settling: the driver's own command
    lost = next(int(e["step"]) for e in result.fallbacks
                if (e["node"], e["kind"]) == ("corner_fl", "correction_timeout"))
    late = t > lost * options.config.params.simulation.dt + 0.5
    assert late.sum() > 100, (result.events, result.fallbacks)
    error = np.max(np.abs(front[late] - result.front[late]))
    assert error < 2e-3, (error, result.events, result.fallbacks)


def test_hinf_through_the_graph(tmp_path: Path) -> None:
    options = run_options("lane_change", "--mu", "0.07", "--controller", "hinf", "--duration",
                          "4", "--no-bag", out=tmp_path)
    graph = run_graph(options)
    assert graph.digest == simulate(options.config).digest and graph.fallbacks == []


def test_a_4ws_controller_started_into_the_run_steers_the_front(tmp_path: Path) -> None:
    """--start-at 2:4ws into a run without a controller: the front corners wait for its
    corrections from the first one on (front_correction_from_step -1) and steer δf + Δδf."""
    options = run_options("lane_change", "--mu", "0.7", "--start-at", "2:4ws", "--rtf", "1",
                          "--duration", "7", "--no-bag", out=tmp_path)
    result = run_graph(options)
    assert result.summarize()["steps"] == 1400
    assert not [e for e in result.fallbacks if e["kind"] == "correction_timeout"]
    log = (next((tmp_path / "runs").iterdir()) / "yaw_4ws.log").read_text()
    joined = re.search(r"joined the lockstep at step (\d+)", log)
    assert joined is not None, log  # a cold start (≈ 1-3 s wall) within the 5 s left
    front = 0.5 * (result.column("fl_steer_angle") + result.column("fr_steer_angle"))
    t = result.column("t")
    alone = simulate(options.config)  # (--start-at is the graph's: no controller here)
    alone_front = 0.5 * (alone.column("fl_steer_angle") + alone.column("fr_steer_angle"))
    # from its first correction on, the front is not the driver's δf alone (the front
    # actuator follows δf + Δδf; the uncontrolled car's front follows δf)
    late = t > int(joined.group(1)) * options.config.params.simulation.dt + 0.1
    assert late.sum() > 50, log
    assert np.max(np.abs(front[late] - alone_front[late])) > 1e-6
    early = t < 1.9  # before the start: the uncontrolled car's bits
    assert np.array_equal(result.series[early], alone.series[early])
