"""A closed-loop manoeuvre through the graph: the driver node steers from the odometry of each
step, and the run's digest and δf per step equal the in-process ones (simulate_cores with the
driver)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from acm_vehicle_sim.engine.inprocess import simulate
from acm_vehicle_sim.graph.run import run_graph
from tests.helpers import run_options

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)


def test_iso3888_1_through_the_graph_equals_in_process(tmp_path: Path) -> None:
    options = run_options("iso3888_1", "--speed-kmh", "60", "--duration", "3", out=tmp_path)
    graph = run_graph(options)
    inproc = simulate(options.config)
    assert graph.digest == inproc.digest
    assert np.array_equal(graph.series, inproc.series)
    assert np.max(np.abs(inproc.front)) > 0.005  # the driver did steer
    # the driver node's commands, as recorded, are the in-process driver's
    assert np.array_equal(graph.front, inproc.front)


def test_closed_loop_on_multibody_with_lqg_and_without_a_bag(tmp_path: Path) -> None:
    """ISO 3888-2 on the multibody plant under LQG, through the graph without a bag: the
    in-process digest, and δf recovered from the recorded states is the driver's (so the
    run's metrics are finite: Ψ̇des needs δf)."""
    options = run_options("iso3888_2", "--speed-kmh", "60", "--duration", "2.5",
                          "--plant", "multibody", "--controller", "lqg", "--no-bag",
                          out=tmp_path)
    assert not options.record
    graph = run_graph(options)
    inproc = simulate(options.config)
    assert graph.plant == "multibody" and graph.bag is None
    assert graph.digest == inproc.digest
    assert np.array_equal(graph.front, inproc.front)
    assert np.max(np.abs(graph.front)) > 0.005
    assert np.isfinite(graph.summarize()["yaw_rate_error_rms_deg_s"])
