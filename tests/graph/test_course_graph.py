"""A closed-loop manoeuvre through the graph: the driver node steers from the odometry of each
step, and the run's digest equals the in-process one (simulate_cores with the driver)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from acm_vehicle_sim.graph_run import run_graph
from acm_vehicle_sim.inprocess import simulate

from ..helpers import run_options


def test_iso3888_1_through_the_graph_equals_in_process(tmp_path: Path) -> None:
    options = run_options("iso3888_1", "--speed-kmh", "60", "--duration", "3", "--no-bag",
                          out=tmp_path)
    graph = run_graph(options)
    inproc = simulate(options.config)
    assert graph.digest == inproc.digest
    assert np.array_equal(graph.series, inproc.series)
    assert np.max(np.abs(inproc.front)) > 0.005  # the driver did steer
