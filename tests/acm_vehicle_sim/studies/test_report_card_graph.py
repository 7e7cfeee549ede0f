"""`acm-sim report-card --graph`: the same verdicts through the node graph, recorded."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)


def test_report_card_through_the_graph_equals_in_process(tmp_path: Path) -> None:
    argv = ["acm-sim", "report-card", "--test", "side_wind", "--controller", "p", "--mu", "0.7",
            "--json"]
    graph = subprocess.run([*argv, "--graph", "--out", str(tmp_path / "g")],
                           capture_output=True, text=True, timeout=300, check=True)
    inproc = subprocess.run([*argv, "--out", str(tmp_path / "i")], capture_output=True,
                            text=True, timeout=300, check=True)
    assert json.loads(graph.stdout)["verdicts"][0]["values"] == \
        json.loads(inproc.stdout)["verdicts"][0]["values"]
    assert list((tmp_path / "g" / "runs").glob("*/bag"))
