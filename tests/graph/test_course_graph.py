"""A closed-loop manoeuvre through the graph: the driver node steers from the odometry of each
step, and the run's digest and δf per step equal the in-process ones (simulate_cores with the
driver)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from acm_vehicle_sim.graph_run import run_graph
from acm_vehicle_sim.inprocess import simulate

from ..helpers import run_options


def test_iso3888_1_through_the_graph_equals_in_process(tmp_path: Path) -> None:
    options = run_options("iso3888_1", "--speed-kmh", "60", "--duration", "3", out=tmp_path)
    graph = run_graph(options)
    inproc = simulate(options.config)
    assert graph.digest == inproc.digest
    assert np.array_equal(graph.series, inproc.series)
    assert np.max(np.abs(inproc.front)) > 0.005  # the driver did steer
    # the driver node's commands, as recorded, are the in-process driver's
    assert np.array_equal(graph.front, inproc.front)
