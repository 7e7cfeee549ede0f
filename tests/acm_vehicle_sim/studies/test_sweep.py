"""`acm-sim sweep` embedded: grid expansion, the seeded sample, bad input in one line, resume
after Ctrl-C equal to an uninterrupted run, every row replayable (digest and figures of
`acm-sim simulate --json`), the standard tests' rows, the --set override."""

from __future__ import annotations

import csv
import json
import os
import shlex
from pathlib import Path
from typing import Any

import pytest

from acm_vehicle_model.params import ParameterError, load
from acm_vehicle_sim.cli.main import main
from acm_vehicle_sim.studies.sweep import execute, tasks
from acm_vehicle_sim.studies.sweep import rows as sweep_rows
from acm_vehicle_sim.studies.sweep import scenarios as sweep_scenarios
from acm_vehicle_sim.studies.sweep.scenarios import Axes, Scenario

GRID = ["--mu", "0.07,0.7", "--speed-kmh", "60,90", "--controller", "none,lqg",
        "--vary", "body.mass=1350,1600"]


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's refusals
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_grid_expands_every_combination_in_order() -> None:
    axes = Axes(mu=(0.07, 0.7), speed_kmh=(60.0, 90.0), controller=(None, "lqg"),
                manoeuvre=("lane_change", "step_steer:amplitude=0.01"),
                perturbations={"body.mass": (1350.0, 1600.0), "cg_shift": (0.1,)})
    scenarios = sweep_scenarios.expand(axes)
    assert len(scenarios) == axes.size() == 32
    assert scenarios[0] == Scenario(0.07, 60.0 / 3.6, None, "lane_change", "simple",
                                    (("body.mass", 1350.0), ("cg_shift", 0.1)))
    assert scenarios[1].overrides[0] == ("body.mass", 1600.0)
    assert {s.manoeuvre for s in scenarios} == {"lane_change", "step_steer:amplitude=0.01"}
    assert len(set(scenarios)) == 32
    # the CG shift is the two axle distances, the wheelbase kept
    sets = dict(sweep_scenarios.perturbed(load(), scenarios[0].overrides))
    b = load().body
    assert sets["body.cg_to_front_axle"] == b.cg_to_front_axle - 0.1
    assert sets["body.cg_to_front_axle"] + sets["body.cg_to_rear_axle"] == pytest.approx(
        b.wheelbase, abs=1e-12)
    with_amp = sweep_scenarios.expand(Axes(manoeuvre=("step_steer",), amplitude=(0.01, 0.02)))
    assert [s.manoeuvre for s in with_amp] == ["step_steer:amplitude=0.01",
                                               "step_steer:amplitude=0.02"]


SPEC = {"n": 6, "seed": 11, "mu": {"uniform": [0.07, 1.0]}, "speed_kmh": [60, 90, 120],
        "controller": ["none", "p", "lqg"], "manoeuvre": "lane_change",
        "set": {"body.mass": {"normal": [1450, 40]}, "cg_shift": {"uniform": [-0.05, 0.05]},
                "actuator_rear.time_constant": {"loguniform": [0.01, 0.05]}}}


def test_spec_sample_is_reproducible_by_seed_and_per_index() -> None:
    a, b = sweep_scenarios.sample(SPEC), sweep_scenarios.sample(SPEC)
    assert a == b and len(a) == 6
    assert sweep_scenarios.sample({**SPEC, "n": 3}) == a[:3]  # row i does not depend on N
    other = sweep_scenarios.sample({**SPEC, "seed": 12})
    assert [s.mu for s in other] != [s.mu for s in a]
    assert all(0.07 <= s.mu <= 1.0 and s.controller in (None, "p", "lqg") for s in a)
    assert [k for k, _ in a[0].overrides] == ["body.mass", "cg_shift",
                                               "actuator_rear.time_constant"]
    assert len({s.overrides for s in a}) == 6
    reordered = {**dict(reversed(list(SPEC.items()))),
                 "set": dict(reversed(list(SPEC["set"].items())))}
    assert [(s.mu, dict(s.overrides)) for s in sweep_scenarios.sample(reordered)] == [
        (s.mu, dict(s.overrides)) for s in a]  # the keys' order does not matter


@pytest.mark.parametrize("spec, field", [
    ({"n": 2, "mu": {"uniform": [0.9, 0.1]}}, "mu"),
    ({"n": 2, "mu": {"uniform": [0.5, 3.0]}}, "mu"),
    ({"n": 2, "speed_kmh": [90, 500]}, "speed_kmh"),
    ({"n": 2, "controller": ["pid"]}, "controller"),
    ({"n": 2, "set": {"body.mass": {"uniform": [10, 2000]}}}, "body.mass"),
    ({"n": 2, "set": {"body.wings": 2}}, "body.wings"),
    ({"n": 0}, "n"),
    ({"n": 2, "velocity": 3}, "velocity"),
])
def test_spec_refuses_bad_ranges_naming_the_field(spec: dict[str, Any], field: str) -> None:
    with pytest.raises(ParameterError, match=field):
        sweep_scenarios.sample(spec)


@pytest.mark.parametrize("argv", [
    ["--mu", "0"], ["--mu", "0.7,2.5"], ["--speed-kmh", "fast"], ["--controller", "pid"],
    ["--manoeuvre", "slalom"], ["--manoeuvre", "step_steer:height=2"], ["--plant", "rocket"],
    ["--vary", "body.mass="], ["--vary", "body.wings=1,2"], ["--vary", "body.mass=-5"],
    ["--vary", "simulation.speed=20"], ["--test", "slalom"], ["--mu", ","],
    ["--scheduler", "localhost"],
])
def test_bad_input_is_one_line_exit_2(argv: list[str], tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(["sweep", *argv, "--out", str(tmp_path / "o")], capsys)
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "o").exists()  # refused before anything is written


def test_bad_spec_file_and_set_are_one_line(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text("n: 4\nmu: {uniform: [0.8, 0.2]}\n")
    code, _, err = run_cli(["sweep", "--spec", str(spec), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "mu" in err and "empty" in err and len(err.splitlines()) == 1
    code, _, err = run_cli(["sweep", "--spec", str(spec), "--mu", "0.5"], capsys)
    assert code == 2 and "--mu" in err
    for value in ("body.mass=5", "body.wings=3", "tire.shape_factor=x", "body.mass",
                  "simulation.speed=20"):
        code, _, err = run_cli(["simulate", "lane_change", "--set", value], capsys)
        assert code == 2 and len(err.splitlines()) == 1, (value, err)
        assert value.split("=")[0] in err


def test_resume_after_ctrl_c_equals_an_uninterrupted_sweep(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    whole, broken = tmp_path / "whole", tmp_path / "broken"
    code, out, _ = run_cli(["sweep", *GRID, "--chunk", "5", "--out", str(whole), "--json"],
                           capsys)
    assert code == 0 and json.loads(out)["rows"] == 16
    real, calls = execute.run_task, []

    def interrupted(*args: Any) -> tasks.Done:
        calls.append(args[0])
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(execute, "run_task", interrupted)
    code, _, err = run_cli(["sweep", *GRID, "--chunk", "5", "--out", str(broken)], capsys)
    assert code == 130
    assert f"acm-sim sweep --resume {broken}" in err and "10 of 16 rows" in err
    assert sorted(p.name for p in (broken / "chunks").iterdir()) == ["rows-000000",
                                                                     "rows-000001"]
    monkeypatch.setattr(execute, "run_task", real)
    code, _, err = run_cli(["sweep", *GRID, "--out", str(broken)], capsys)
    assert code == 2 and "--resume" in err  # a second sweep into the same directory
    code, _, err = run_cli(["sweep", "--resume", str(broken), "--mu", "0.3"], capsys)
    assert code == 2 and "--mu" in err
    code, _, err = run_cli(["sweep", "--resume", str(broken)], capsys)
    assert code == 0, err
    assert "16/16 runs" in err
    # the same rows, bit for bit (the replays name each sweep's own design files)
    text = (broken / "sweep.csv").read_text().replace(str(broken.resolve()), "DIR")
    assert text == (whole / "sweep.csv").read_text().replace(str(whole.resolve()), "DIR")
    assert len(rows(whole / "sweep.csv")) == 16
    for name in ("summary.md", "heatmap_yaw_rate_error_rms_deg_s_lane_change.png"):
        assert (broken / name).exists()


def test_every_figure_and_digest_is_the_replay_commands(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(["sweep", *GRID, "--vary", "cg_shift=0.1", "--out",
                            str(tmp_path)], capsys)
    assert code == 0, err
    table = rows(tmp_path / "sweep.csv")
    row = next(r for r in table if r["controller"] == "lqg" and r["mu"] == "0.07"
               and r["body.mass"] == "1600.0")
    argv = shlex.split(row["replay"])
    assert argv[:2] == ["acm-sim", "simulate"] and "--set" in argv and "--design" in argv
    code, out, err = run_cli([*argv[1:], "--json"], capsys)
    assert code == 0, err
    summary = sweep_rows.flat(json.loads(out))
    assert summary["digest"] == row["digest"]
    for key in sweep_rows.METRIC_COLUMNS:  # the same floats (repr in the CSV)
        value = summary[key]
        assert (repr(float(value)) if value == value else "nan") == row[key], key
    assert len({r["digest"] for r in table}) == len(table)  # every input matters


def test_standard_tests_give_one_row_per_case_and_a_table_of_runs(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(["sweep", "--mu", "0.9", "--controller", "lqg", "--vary",
                            "body.mass=1450,1650", "--test", "sine_with_dwell", "--quick",
                            "--out", str(tmp_path)], capsys)
    assert code == 0, err
    cases = rows(tmp_path / "standard_tests.csv")
    assert [(c["test"], c["body.mass"]) for c in cases] == [("sine_with_dwell", "1450.0"),
                                                            ("sine_with_dwell", "1650.0")]
    assert all(c["verdict"] in ("pass", "fail") for c in cases)
    runs = [r for r in rows(tmp_path / "standard_test_runs.csv") if r["case"] == "0"]
    amplitudes = [r for r in runs if r["scenario"].startswith("sine_with_dwell")]
    assert len(runs) == 5 and len(amplitudes) == 3  # 2 slowly increasing steer + 3 SWD
    # the case's worst ratio is the max over its runs
    assert float(cases[0]["ratio_1s_max"]) == max(float(r["ratio_1s"]) for r in amplitudes
                                                  if r["ratio_1s"])  # (empty: undefined)
    assert (tmp_path / "heatmap_pass_sine_with_dwell.png").exists()
    argv = shlex.split(amplitudes[-1]["replay"])
    code, out, _ = run_cli([*argv[1:], "--json"], capsys)
    assert code == 0 and json.loads(out)["digest"] == amplitudes[-1]["digest"]


def test_chunks_bound_the_batch_and_keep_the_rows(tmp_path: Path) -> None:
    scenarios = sweep_scenarios.expand(Axes(mu=(0.07, 0.3, 0.7), controller=(None, "p")))
    plan = tasks.Plan(scenarios, [], None, chunk=4)
    assert [len(p[1]) for n, p in plan.tasks()] == [4, 2]
    execute.start(tmp_path, plan)
    outcome = execute.execute(tmp_path, plan, quiet=True)
    assert outcome.rows == 6
    assert [int(r["index"]) for r in rows(tmp_path / "sweep.csv")] == list(range(6))


@pytest.mark.slow
def test_local_worker_processes_give_the_same_rows(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    one, two = tmp_path / "one", tmp_path / "two"
    for out, workers in ((one, "0"), (two, "2")):
        code, _, err = run_cli(["sweep", *GRID, "--chunk", "3", "--workers", workers,
                                "--out", str(out)], capsys)
        assert code == 0, err
    assert execute.local_workers(1, None) == 0  # a short sweep: not worth the start
    assert execute.local_workers(1000, None) == ((os.cpu_count() or 1) if
                                                   (os.cpu_count() or 1) > 1 else 0)
    assert ((one / "sweep.csv").read_text().replace(str(one.resolve()), "DIR")
            == (two / "sweep.csv").read_text().replace(str(two.resolve()), "DIR"))


@pytest.mark.slow
def test_the_documented_spec_file_runs(tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    import yaml

    text = (Path(__file__).parents[3] / "docs" / "sweeps.md").read_text()
    block = text.split("## The spec file")[1].split("```yaml\n")[1].split("```")[0]
    spec = yaml.safe_load(block)
    assert spec["n"] == 10000 and set(spec["set"]) >= {"body.mass", "cg_shift"}
    spec["n"] = 6
    (tmp_path / "spec.yaml").write_text(yaml.safe_dump(spec))
    code, out, err = run_cli(["sweep", "--spec", str(tmp_path / "spec.yaml"), "--json",
                              "--out", str(tmp_path / "o")], capsys)
    assert code == 0, err
    table = rows(tmp_path / "o" / "sweep.csv")
    assert len(table) == 6 == json.loads(out)["rows"]
    assert all(r["manoeuvre"].startswith("lane_change:amplitude=") for r in table)
    assert [float(r["body.mass"]) for r in table] == [
        dict(s.overrides)["body.mass"] for s in sweep_scenarios.sample(spec)]
