"""A user's own controller in the node graph (yaw_controller/user.py hosted by the controller
node): hot-swapped in and out while the graph runs, bumpless and with the in-process bits;
a step that raises, returns NaN or garbage or never returns makes the run degraded (exit 5),
recorded, and the run completes; a class that cannot be built stops the node's configure."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.lifecycle import TransitionCallbackReturn

from acm_vehicle_model.params import load
from acm_vehicle_sim.engine.inprocess import simulate
from acm_vehicle_sim.graph.run import run_graph
from tests import user_toys
from tests.helpers import assert_bag_sane, run_options
from yaw_controller.controller_node import YawControllerNode
from yaw_controller.design import design
from yaw_controller.user import node_name

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)

ROOT = Path(__file__).resolve().parents[2]
PI = "examples.pi_yaw:PiYawRate"
TOY = "tests.user_toys:Misbehaving"


def command_change_after(commands: np.ndarray, step: int, steps: int = 10) -> float:
    """Largest step-to-step rear-command change [deg] from the step before ``step`` to
    ``steps`` steps after it."""
    window = commands[(commands[:, 0] >= step - 1) & (commands[:, 0] <= step + steps)]
    assert len(window) == steps + 2, window[:, 0]
    return math.degrees(float(np.max(np.abs(np.diff(window[:, 1])))))


def test_hot_swap_p_to_a_user_controller_and_back(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # examples/ is found from the working directory, as documented
    options = run_options("lane_change", "--mu", "0.07", "--controller", "p", "--swap-at",
                          f"3:{PI}", "--swap-at", "6:p", out=tmp_path)
    result = run_graph(options)
    s = result.summarize()
    assert s["steps"] == 2000
    # None from the controllers or the corners (a loaded machine may make the recorder lose
    # messages: that is the bag's, not the swaps').
    assert [e for e in result.fallbacks if e["node"] != "recorder"] == []
    assert [(e["controller"], e["step"]) for e in s["events"]] == [(PI, 600), ("p", 1200)]
    commands = result.command_series()
    assert np.array_equal(commands[:, 0], np.arange(2001))  # one command every step, no gap
    changes = [command_change_after(commands, k) for k in (600, 1200)]
    print(f"largest command change within 10 steps of the swaps: {changes} deg")
    assert max(changes) <= 0.05
    assert result.digest == simulate(options.config).digest  # graph == in-process
    run_dir = next((tmp_path / "runs").iterdir())
    log = (run_dir / f"{node_name(PI)}.log").read_text()
    assert "active from step 600" in log and "inactive from step 1200" in log
    assert result.bag is not None and assert_bag_sane(result.bag) > 20_000


def test_a_misbehaving_user_controller_degrades_the_run_and_nothing_hangs(
        tmp_path: Path) -> None:
    proc = subprocess.run(["acm-sim", "run", "lane_change", "--mu", "0.07", "--controller", TOY,
                           "--no-bag", "--json", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 5, proc.stderr
    s = json.loads(proc.stdout)
    assert s["steps"] == 2000
    fallbacks = s["wall_clock_fallbacks"]
    assert [(e["step"], e["kind"]) for e in fallbacks["first"]] == [
        (user_toys.RAISE_AT, "raised"), (user_toys.NAN_AT, "non_finite"),
        (user_toys.HANG_AT, "overrun"), (user_toys.GARBAGE_AT, "bad_output")]
    assert {e["node"] for e in fallbacks["first"]} == {node_name(TOY)}
    assert "degraded: 4 wall-clock fallback(s)" in proc.stderr
    # The cut-off of a step that never returns does not depend on timing: in-process bits.
    sim = subprocess.run(["acm-sim", "simulate", "lane_change", "--mu", "0.07", "--controller",
                          TOY, "--json"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert sim.returncode == 5 and json.loads(sim.stdout)["digest"] == s["digest"]
    log = (next((tmp_path / "runs").iterdir()) / f"{node_name(TOY)}.log").read_text()
    for kind in ("raised", "non_finite", "overrun", "bad_output"):
        assert log.count(f": {kind}: ") == 1, kind  # one line per kind ...
    assert ("failed steps: raised 1 (first at step 400), non_finite 1 (first at step 500), "
            "bad_output 1 (first at step 700), overrun 1 (first at step 600)") in log  # + counts


def test_a_class_that_cannot_be_built_fails_the_node_configure(
        tmp_path: Path, ros_context: None) -> None:
    design_file = tmp_path / "design.json"
    design(load(None)).save(design_file)
    rclpy.init(args=["--ros-args", "-p", f"design_file:={design_file}",
                     "-p", "controller:=tests.user_toys:BrokenInit",
                     "-p", f"controller_path:={ROOT}"])
    node = YawControllerNode()
    try:
        assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
        assert node.core is None
    finally:
        node.destroy_node()
        rclpy.shutdown()


def test_a_controller_process_that_follows_the_topic_contract(tmp_path: Path) -> None:
    """examples/external_p.py — rclpy and the standard messages only, as a process in another
    language would be — joins a run started with --external-controller by the domain and
    enclave `acm-sim run` prints, and gives the bits of the built-in P: the contract of
    docs/user_controllers.md is what the graph does."""
    run = subprocess.Popen(["acm-sim", "run", "lane_change", "--mu", "0.07",
                            "--external-controller", "ext_p", "--no-bag", "--json",
                            "--out", str(tmp_path)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    external = None
    try:
        assert run.stderr is not None
        found = None
        while found is None:
            line = run.stderr.readline()
            assert line, "acm-sim ended before it printed the run's domain"
            found = re.search(r"ROS_DOMAIN_ID=(\d+) \(enclave (\S+)\)", line)
        domain, enclave = found.groups()
        env = {**os.environ, "ROS_DOMAIN_ID": domain, "FASTDDS_BUILTIN_TRANSPORTS": "SHM",
               "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
        external = subprocess.Popen([sys.executable, str(ROOT / "examples/external_p.py"),
                                     "--ros-args", "--enclave", enclave, "-r", "__node:=ext_p"],
                                    env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                    text=True)
        out, err = run.communicate(timeout=300)
    finally:
        run.kill()
        if external is not None:
            external.send_signal(signal.SIGINT)  # it leaves cleanly
            external.wait(timeout=30)
    assert run.returncode == 0, err
    s = json.loads(out)
    assert s["steps"] == 2000 and s["wall_clock_fallbacks"]["count"] == 0
    p = run_options("lane_change", "--mu", "0.07", "--controller", "p", out=tmp_path)
    assert s["digest"] == simulate(p.config).digest


def test_a_requested_swap_to_a_user_standby_and_back(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """`acm-sim swap-controller MODULE:CLASS` activates a user standby; swapping back to P
    finds the user controller as the active one (its node is looked up by its name)."""
    from tests.acm_vehicle_sim.graph.test_trust import start_acm_sim, stop_run, wait_until_stepping

    monkeypatch.chdir(ROOT)
    # 14 s at real time: two swap-controller processes (≈ 1.5 s each, ≈ 4 s on a loaded
    # machine) both find the run still going.
    run = start_acm_sim("run", "lane_change", "--mu", "0.07", "--duration", "14", "--rtf", "1",
                        "--no-bag", "--controller", "p", "--standby", PI, "--json",
                        "--out", str(tmp_path))
    try:
        domain = str(wait_until_stepping(run))
        to_user = subprocess.run(["acm-sim", "swap-controller", PI, "--domain-id", domain],
                                 capture_output=True, text=True, timeout=60)
        assert to_user.returncode == 0, to_user.stderr
        assert f"swapped yaw_p -> {node_name(PI)}" in to_user.stdout
        back = subprocess.run(["acm-sim", "swap-controller", "p", "--domain-id", domain],
                              capture_output=True, text=True, timeout=60)
        assert back.returncode == 0, back.stderr
        assert f"swapped {node_name(PI)} -> yaw_p" in back.stdout
        out, err = run.communicate(timeout=120)
    finally:
        stop_run(run)
    assert run.returncode == 0, err
    s = json.loads(out)
    assert s["wall_clock_fallbacks"]["count"] == 0 and s["rear_steer_peak_deg"] <= 0.5


def test_a_user_front_correction_through_the_graph(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """A class with ``steers_front = True``: the graph carries its correction to the front
    corners and gives the in-process bits (the front steered δf + 0.5°)."""
    monkeypatch.chdir(ROOT)
    options = run_options("lane_change", "--mu", "0.7", "--controller",
                          "tests.user_toys:FrontSteering", "--duration", "3", "--no-bag",
                          out=tmp_path)
    result = run_graph(options)
    inproc = simulate(options.config)
    assert result.digest == inproc.digest
    assert [e for e in result.fallbacks if e["node"] != "recorder"] == []
    front = 0.5 * (result.column("fl_steer_angle") + result.column("fr_steer_angle"))
    assert front[-1] == pytest.approx(result.front[-1] + math.radians(0.5), abs=1e-4)
