"""`acm-sim bench --smoke`: every part of the benchmark runs and reports finite figures (the
figures themselves are measured by `acm-sim bench`, never asserted in a test)."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)


def test_bench_smoke_reports_every_figure(tmp_path: Path) -> None:
    out = subprocess.run(["acm-sim", "bench", "--smoke", "--json", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=420, check=True).stdout
    report = json.loads(out)
    assert report["smoke"] is True
    assert set(report["controller_step"]) == {"p", "lqg", "ff", "4ws", "hinf", "esc", "tv",
                                              "icc", "allocation_icc"}
    assert report["controller_step"]["allocation_icc"]["iterations_max"] >= 1
    for figure in (report["inprocess"]["real_time_factor"],
                   report["inprocess_full_corner"]["real_time_factor"],
                   report["inprocess"]["speedup_vs_commonroad_mb"],
                   report["commonroad_mb"]["real_time_factor"],
                   report["controller_step"]["lqg"]["p99_us"],
                   report["ceiling"]["steps_per_s"], report["ceiling"]["full_over_ceiling"],
                   report["graph_full_corner"]["full_over_held_median"],
                   report["untuned"]["steps_per_s"], report["untuned"]["full_over_untuned"],
                   report["execd"]["steps_per_s"], report["execd"]["forked_over_execd"],
                   *(b["aggregate_real_time_factor"] for b in report["batch"]),
                   *(g["steps_per_s"] for g in report["graph"])):
        assert math.isfinite(figure) and figure > 0.0
    assert [b["scenarios"] for b in report["batch"]] == [1, 10]
    assert report["graph_full_corner"]["bit_identical_to_inprocess"] is True
    sweeps = report["sweeps"]
    assert [r["scenarios"] for r in sweeps["embedded"]] == [10, 40]
    assert sweeps["dask"] is None  # the cluster's sweep: test_sweep_dask.py
    for figure in (*(r["aggregate_real_time_factor"] for r in sweeps["embedded"]),
                   sweeps["embedded_one_process"]["aggregate_real_time_factor"],
                   sweeps["cost_per_scenario_ratio"]):
        assert math.isfinite(figure) and figure > 0.0
    # the tuning (scheduler, Fast DDS timing) changes no number
    assert all(g["bit_identical_to_inprocess"]
               for g in [*report["graph"], report["untuned"], report["execd"]])
    assert math.isfinite(sweeps["linear_fit"]["ms_per_scenario"])  # (its sign: not at N=40)
    load = report["under_load"]
    assert load["runs"] == 1
    for label in ("tuned", "untuned"):
        # the in-process bits, or a wall-clock fallback that says why not (four busy loops
        # on two cores can starve a node past its 1 s wall timeout: seen once, untuned)
        assert load[label]["silently_different"] == 0, load[label]
    assert load["tuned"]["bit_identical"] == 1, load["tuned"]
    first = report["time_to_first_step"]
    for name in ("simulate", "graph", "graph_recorded", "graph_execd"):
        assert 0.0 < first[name]["cold_s"] < 60.0 and first[name]["warm_s"] == []
