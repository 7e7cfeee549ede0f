"""`acm-sim report-card`: the verdict table, its values (the runs' own metrics), bad input."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from acm_vehicle_model.params import load
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios import manoeuvres

ROOT = Path(__file__).resolve().parents[3]
PI = "examples.pi_yaw:PiYawRate"


def test_report_card_values_are_the_runs_metrics(tmp_path: Path) -> None:
    proc = subprocess.run(["acm-sim", "report-card", "--test", "side_wind,lane_change",
                           "--controller", "none,p", "--mu", "0.07", "--quick", "--json",
                           "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300, check=True)
    report = json.loads(proc.stdout)
    cases = [(v["test"], v["controller"]) for v in report["verdicts"]]
    assert cases == [("side_wind", "none"), ("lane_change", "none"), ("side_wind", "p"),
                     ("lane_change", "p")]
    lc = manoeuvres.get("lane_change")
    ice = load().with_overrides(mu=0.07)
    summary = simulate(RunConfig(ice, lc, lc.duration, controller="p")).summarize()
    row = report["verdicts"][3]["values"]
    assert row["yaw_rate_error_rms_deg_s"] == summary["yaw_rate_error_rms_deg_s"]
    text = (tmp_path / "report.md").read_text()
    assert "## side-wind gust" in text and "| simple | 0.07 | p |" in text
    assert (tmp_path / "side_wind_simple_mu0.07_p.png").exists()
    assert "4/4 runs" in proc.stderr  # the progress line's last state


@pytest.mark.slow
def test_a_user_controller_gets_a_report_card(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """`--controller MODULE:CLASS` (looked up from the current directory, as for `simulate`):
    its verdict's values are its own in-process run's metrics."""
    monkeypatch.chdir(ROOT)
    proc = subprocess.run(["acm-sim", "report-card", "--test", "lane_change", "--controller",
                           f"none,{PI}", "--mu", "0.07", "--quick", "--json", "--out",
                           str(tmp_path)], capture_output=True, text=True, timeout=300,
                          check=True)
    verdicts = json.loads(proc.stdout)["verdicts"]
    assert [v["controller"] for v in verdicts] == ["none", PI]
    lc = manoeuvres.get("lane_change")
    ice = load().with_overrides(mu=0.07)
    own = simulate(RunConfig(ice, lc, lc.duration, controller=PI,
                             controller_path=(str(ROOT),))).summarize()
    assert verdicts[1]["values"]["yaw_rate_error_rms_deg_s"] == own["yaw_rate_error_rms_deg_s"]
    assert verdicts[1]["values"]["yaw_rate_error_rms_deg_s"] \
        < verdicts[0]["values"]["yaw_rate_error_rms_deg_s"]
    assert f"| simple | 0.07 | {PI} |" in (tmp_path / "report.md").read_text()


@pytest.mark.slow
def test_report_card_refuses_bad_input_in_one_line(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    for argv in (["--test", "slalom"], ["--mu", "0"], ["--controller", "pid"],
                 ["--plant", "rocket"], ["--controller", "p,examples.pi_yaw:Nope"],
                 ["--controller", ","]):
        proc = subprocess.run(["acm-sim", "report-card", *argv, "--out", str(tmp_path)],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2, (argv, proc.stderr)
        assert len(proc.stderr.splitlines()) == 1 and "Traceback" not in proc.stderr


@pytest.mark.slow
def test_every_standard_test_gives_a_verdict_or_its_values(tmp_path: Path) -> None:
    proc = subprocess.run(["acm-sim", "report-card", "--controller", "p", "--mu", "0.9",
                           "--quick", "--json", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300, check=True)
    verdicts = {v["test"]: v for v in json.loads(proc.stdout)["verdicts"]}
    assert set(verdicts) == {"lane_change", "side_wind", "side_wind_driven", "sine_with_dwell",
                             "sine_with_dwell_coasting", "iso7401_step", "iso7401_frequency",
                             "iso4138", "iso3888_1", "iso3888_2", "iso3888_2_coasting"}
    swd = verdicts["sine_with_dwell"]
    assert isinstance(swd["passed"], bool) and swd["values"]["amplitudes"] == 3.0
    coasting = verdicts["sine_with_dwell_coasting"]
    assert isinstance(coasting["passed"], bool) and coasting["values"]["amplitudes"] == 3.0
    assert coasting["values"]["a_hw_deg"] == swd["values"]["a_hw_deg"]  # S7.6 at held speed
    assert coasting["values"]["ratio_1s_max"] != swd["values"]["ratio_1s_max"]
    assert 15.0 < swd["values"]["a_hw_deg"] < 25.0
    assert 0.1 < verdicts["iso7401_step"]["values"]["response_time_s"] < 0.5
    assert 0.0 < verdicts["iso4138"]["values"]["understeer_gradient_deg_g"] < 2.0
    for course in ("iso3888_1", "iso3888_2", "iso3888_2_coasting"):
        assert 30.0 < verdicts[course]["values"]["max_speed_kmh"] < 100.0
    # the driver holds the lane the fixed steering leaves: less drift, the same gust
    driven, fixed = verdicts["side_wind_driven"]["values"], verdicts["side_wind"]["values"]
    assert abs(driven["lateral_drift_m"]) < 0.5 * abs(fixed["lateral_drift_m"])
    assert driven["front_steer_peak_deg"] > 0.01 and fixed["front_steer_peak_deg"] == 0.0
    text = (tmp_path / "report.md").read_text()
    assert "FMVSS 126" in text
    # the figures: sine-with-dwell ratios, step response, each course with its paths, gusts
    for test in ("sine_with_dwell", "iso7401_step", "iso3888_1", "iso3888_2", "side_wind",
                 "side_wind_driven"):
        figure = tmp_path / f"{test}_simple_mu0.9_p.png"
        assert figure.stat().st_size > 10_000 and f"]({figure.name})" in text, test

