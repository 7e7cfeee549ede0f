"""Graph runs that several test modules read (each graph run costs seconds of start-up)."""

from __future__ import annotations

import pytest

from acm_vehicle_model.results import RunResult
from acm_vehicle_sim.graph.run import run_graph

from ..helpers import run_options


@pytest.fixture(scope="session")
def ice(tmp_path_factory: pytest.TempPathFactory) -> dict[str, RunResult]:
    """The 10 s ice lane change (μ 0.07) through the graph, uncontrolled, under P and LQG."""
    out = tmp_path_factory.mktemp("ice")
    return {name: run_graph(run_options("lane_change", "--mu", "0.07", "--controller", name,
                                        out=out))
            for name in ("none", "p", "lqg")}
