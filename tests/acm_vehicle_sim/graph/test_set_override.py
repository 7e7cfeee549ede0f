"""`acm-sim run --set`: every node applies the perturbation (the ``overrides`` node
parameter), so the graph gives the digest of `acm-sim simulate` with the same --set, the
controller designed on the unperturbed vehicle in both."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.helpers import acm_sim

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)

SETS = ["--set", "body.mass=1600", "--set", "tire.cornering_stiffness_factor=15"]
RUN = ["lane_change", "--mu", "0.07", "--controller", "lqg", "--duration", "3", *SETS]


def test_run_with_set_gives_the_simulate_digest(tmp_path: Path) -> None:
    graph = acm_sim("run", *RUN, "--no-bag", "--json", "--out", str(tmp_path), timeout=200)
    assert graph.returncode == 0, graph.stderr
    inproc = acm_sim("simulate", *RUN, "--json")
    nominal = acm_sim("simulate", *RUN[:-len(SETS)], "--json")
    digest = json.loads(graph.stdout)["digest"]
    assert digest == json.loads(inproc.stdout)["digest"]
    assert digest != json.loads(nominal.stdout)["digest"]  # the perturbation acts
