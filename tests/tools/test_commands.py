"""`acm-sim evaluate --inprocess` and `acm-sim design`: the commands that start no graph."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path


def test_evaluate_prints_the_four_runs(tmp_path: Path) -> None:
    proc = subprocess.run(["acm-sim", "evaluate", "--inprocess", "--json", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300, check=True)
    report = json.loads(proc.stdout)
    assert [(r["mu"], r["controller"]) for r in report["nonlinear"]] == [
        (0.7, "none"), (0.07, "none"), (0.07, "p"), (0.07, "lqg")]
    assert report["rms_cut_p"] >= 0.5 and report["rms_cut_lqg"] >= 0.5
    assert len(report["linear"]) == 4


def test_design_writes_the_figures_and_the_gains(tmp_path: Path) -> None:
    proc = subprocess.run(["acm-sim", "design", "--out", str(tmp_path)], capture_output=True,
                          text=True, timeout=300, check=True)
    names = {p.name for p in tmp_path.iterdir()}
    for fig in ("fig5_7_poles", "fig5_8_bode_front_steer", "fig6_7_linear_vs_nonlinear",
                "fig7_3_gsys", "fig7_4_p_sensitivity", "fig7_8_lqg_improvement",
                "fig7_9_sensitivity_p_vs_lqg", "fig7_10_complementary_p_vs_lqg"):
        assert f"{fig}.png" in names
    assert "design.json" in names
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["minimal_states"] == 4 and summary["all_poles_stable"]
