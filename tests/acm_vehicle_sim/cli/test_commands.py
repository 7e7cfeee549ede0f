"""`acm-sim evaluate --inprocess` and `acm-sim design`: the commands that start no graph."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

RUNS = ((0.7, "none"), (0.07, "none"), (0.07, "p"), (0.07, "lqg"), (0.07, "ff"), (0.07, "4ws"),
        (0.07, "hinf"))


@pytest.mark.slow
def test_evaluate_prints_the_thesis_runs_and_the_new_controllers(tmp_path: Path) -> None:
    proc = subprocess.run(["acm-sim", "evaluate", "--inprocess", "--json", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300, check=True)
    report = json.loads(proc.stdout)
    assert [(r["mu"], r["controller"]) for r in report["nonlinear"]] == list(RUNS)
    assert report["rms_cut_p"] >= 0.5 and report["rms_cut_lqg"] >= 0.5
    assert report["rms_cut"]["simple"]["4ws"] >= 0.8
    rows = {r["controller"]: r for r in report["nonlinear"][1:]}
    assert rows["4ws"]["beta_peak_deg"] < 0.5 * rows["none"]["beta_peak_deg"]
    # the linear model steered by the same cores, the correction included
    linear = {r["controller"]: r for r in report["linear"]}
    assert len(report["linear"]) == len(RUNS)
    assert linear["4ws"]["beta_peak_deg"] < 0.25 * linear["none"]["beta_peak_deg"]


@pytest.mark.slow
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


@pytest.mark.slow
def test_evaluate_on_the_multibody_plant_shows_both_plants_and_the_retuned_lqg(
        tmp_path: Path) -> None:
    proc = subprocess.run(["acm-sim", "evaluate", "--inprocess", "--plant", "multibody",
                           "--json", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300, check=True)
    report = json.loads(proc.stdout)
    assert [(r["plant"], r["mu"], r["controller"]) for r in report["nonlinear"]] == [
        (plant, mu, ctrl) for plant in ("simple", "multibody")
        for mu, ctrl in RUNS]
    cut = report["rms_cut"]["multibody"]
    # P keeps its cut; the thesis-tuned LQG does not (its loop is unstable there, the
    # robustness verdict says so), the re-tuned one does, on both plants.
    assert cut["p"] >= 0.5 and cut["lqg-rt"] >= 0.5 and report["rms_cut"]["simple"]["lqg-rt"] >= 0.5
    assert cut["lqg"] < 0.5
    assert "UNSTABLE" in report["robustness"]["thesis"]["summary"]
    assert "UNSTABLE" not in report["robustness"]["retuned"]["summary"]
    for row in report["retuned_lqg"]["runs"]:
        assert row["rear_steer_peak_deg"] <= 0.5
    assert {row["plant"] for row in report["plants"]} == {"simple", "multibody"}


@pytest.mark.slow
def test_design_on_the_multibody_plant_writes_bode_robustness_and_the_retuned_gains(
        tmp_path: Path) -> None:
    proc = subprocess.run(["acm-sim", "design", "--plant", "multibody", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300, check=True)
    names = {p.name for p in tmp_path.iterdir()}
    assert {"multibody_bode.png", "multibody_robustness.png", "multibody_summary.json",
            "design_lqg_retuned.json", "design.json"} <= names
    assert "simple plant, linear: 4 states, poles" in proc.stdout
    assert "multibody plant, linear: 24 → 10 states" in proc.stdout
    summary = json.loads((tmp_path / "multibody_summary.json").read_text())
    worst = summary["agreement_worst_to_2hz"]
    assert worst["db"] <= 1.0 and worst["deg"] <= 5.0
