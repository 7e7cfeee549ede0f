"""The side-wind gust through the node graph: the chassis drives its plant through the
scenario's wind (from its ``scenario`` parameter, the manoeuvre's spec), and the graph gives
the in-process digest; the bag's metrics are the run's."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from acm_vehicle_sim.engine.inprocess import simulate
from acm_vehicle_sim.graph.run import run_graph
from tests.helpers import bag_tools, run_options

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)


def test_a_gust_through_the_graph_equals_in_process_and_its_bag(tmp_path: Path) -> None:
    options = run_options("side_wind:wind_speed=12", "--controller", "p", "--duration", "5",
                          out=tmp_path)
    graph = run_graph(options)
    inproc = simulate(options.config)
    assert graph.digest == inproc.digest and graph.fallbacks == []
    assert graph.scenario == "side_wind:wind_speed=12.0"
    assert graph.bag is not None
    bag = json.loads(bag_tools("metrics", str(graph.bag), "--json").stdout)
    summary = inproc.summarize()
    for key in ("yaw_rate_peak_deg_s", "yaw_rate_error_rms_deg_s", "rear_steer_peak_deg",
                "lateral_offset_m"):
        assert bag[key] == summary[key], key
