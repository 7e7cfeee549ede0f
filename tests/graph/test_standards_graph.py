"""A standard-test manoeuvre through the node graph: the bag gives the in-process run's
digest and the same sine-with-dwell verdict, float for float."""

from __future__ import annotations

import json
import math
from pathlib import Path

from acm_vehicle_model.params import load
from acm_vehicle_model.standards import sine_with_dwell as swd
from acm_vehicle_sim.inprocess import RunConfig, simulate
from bag_tools.analysis import load_run, run_result
from driver_scenarios.manoeuvres import get

from ..helpers import acm_sim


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
