"""The standard-test manoeuvres through the node graph (a diagonal: each manoeuvre, each
controller and each plant at least once): the bag gives the in-process run's digest and the
same figures, float for float."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from acm_vehicle_model.params import load
from acm_vehicle_model.results import RunResult
from acm_vehicle_model.standards import sine_with_dwell as swd
from acm_vehicle_model.standards import steady_state_circular as circular
from acm_vehicle_model.standards import step_response as iso7401
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from acm_vehicle_sim.graph.run import run_graph
from acm_vehicle_sim.studies.standard_tests import hand_wheel_at
from bag_tools.analysis import load_run, run_result
from driver_scenarios.manoeuvres import get
from tests.helpers import acm_sim, run_options

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)


def test_sine_with_dwell_verdict_from_the_bag_equals_in_process(tmp_path: Path) -> None:
    spec = "sine_with_dwell:amplitude=0.1"
    proc = acm_sim("run", spec, "--mu", "0.9", "--speed-kmh", "80", "--json",
                   "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    graph = json.loads(proc.stdout)
    params = load().with_overrides(mu=0.9, speed=80.0 / 3.6)
    manoeuvre = get(spec)
    inproc = simulate(RunConfig(params, manoeuvre, manoeuvre.duration))
    assert graph["digest"] == inproc.digest and graph["scenario"] == spec
    bag = next(tmp_path.glob("runs/*/bag"))
    a_hw = math.radians(19.3)
    from_bag = swd.evaluate_result(run_result(load_run(bag)), a_hw=a_hw).to_dict()
    assert from_bag == swd.evaluate_result(inproc, a_hw=a_hw).to_dict()


def _graph_and_inprocess(tmp_path: Path, spec: str, *argv: str) -> tuple[RunResult, RunResult]:
    """The run through the graph (as its bag reads back) and in-process; one digest."""
    options = run_options(spec, *argv, out=tmp_path)
    graph = run_graph(options)
    inproc = simulate(options.config)
    assert graph.digest == inproc.digest and graph.fallbacks == []
    assert graph.bag is not None
    return run_result(load_run(graph.bag)), inproc


def test_iso4138_ramp_on_multibody_under_lqg_from_the_bag(tmp_path: Path) -> None:
    """The slowly increasing steer (A at 0.3 g; ISO 4138's gradients) on the multibody plant
    under LQG: the bag's figures are the in-process run's."""
    bag, inproc = _graph_and_inprocess(tmp_path, "slowly_increasing_steer:duration=6.0",
                                       "--mu", "0.9", "--speed-kmh", "80", "--plant",
                                       "multibody", "--controller", "lqg")
    assert hand_wheel_at(bag, 0.3 * 9.81) == hand_wheel_at(inproc, 0.3 * 9.81)
    assert math.isfinite(hand_wheel_at(inproc, 0.3 * 9.81))
    assert circular.evaluate_result(bag).to_dict() == circular.evaluate_result(inproc).to_dict()


def test_iso7401_sweep_under_p_from_the_bag(tmp_path: Path) -> None:
    """A shortened chirp (0.1–3 Hz over 10 s) under P: the frequency figures from the bag."""
    bag, inproc = _graph_and_inprocess(tmp_path, "chirp:sweep=10.0,duration=12.0",
                                       "--mu", "0.9", "--speed-kmh", "80", "--controller", "p")
    assert iso7401.frequency_result(bag).to_dict() == iso7401.frequency_result(inproc).to_dict()


def test_driven_side_wind_on_multibody_from_the_bag(tmp_path: Path) -> None:
    """Closed-loop driver, crosswind and the multibody plant at once (no controller)."""
    bag, inproc = _graph_and_inprocess(tmp_path, "side_wind_driven:duration=5.0",
                                       "--plant", "multibody")
    assert np.array_equal(bag.front, inproc.front)
    assert np.max(np.abs(inproc.front)) > 1e-4  # the driver answered the gust
    # a closed-loop bag's δf is the recorded command: its metrics are the run's
    key = "yaw_rate_error_rms_deg_s"
    assert bag.summarize()[key] == inproc.summarize()[key] and math.isfinite(bag.summarize()[key])
