"""The thesis's four-run evaluation (section 7.4) and the design report (`acm-sim design`).

Runs: μ 0.7 without controller (the reference path), μ 0.07 without controller, μ 0.07 with
P, LQG (the thesis's four), the zero-sideslip feedforward, four-wheel steering and H∞ — on the
nonlinear model (through the graph, or in-process) and on the
linear model in-process; and the same with the full corner (the driver holding the speed)
for the laws that act on the wheel torques, ESC, TV and ICC. Metrics per run: peak Ψ̇, RMS
ΔΨ̇, peak |β|, peak |δr|, maximum path deviation from the μ 0.7 reference path, final Y.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from acm_vehicle_model import metrics
from acm_vehicle_model.metrics import EVALUATION_COLUMNS, evaluation_metrics
from acm_vehicle_model.params import VehicleParams, load
from acm_vehicle_model.reference_model import ReferenceParams
from acm_vehicle_model.results import yaw_rate_desired
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from acm_vehicle_sim.engine.linear import LinearRun, simulate_linear
from acm_vehicle_sim.graph.options import RunOptions
from acm_vehicle_sim.graph.run import run_graph
from driver_scenarios.manoeuvres import LaneChange
from yaw_controller.design import design
from yaw_controller.figures import design_figures, design_summary
from yaw_controller.gains import RETUNED_LQG_WEIGHTS
from yaw_controller.linearize import linearize

from .output import write_bag_report

RUNS: tuple[tuple[float, str | None], ...] = ((0.7, None), (0.07, None), (0.07, "p"),
                                              (0.07, "lqg"), (0.07, "ff"), (0.07, "4ws"),
                                              (0.07, "hinf"))
# The laws that act on the wheel torques, on the same lane change with the full corner (the
# driver holding the speed), against the same car without a controller.
WHEEL_RUNS: tuple[tuple[float, str | None], ...] = ((0.7, None), (0.07, None), (0.07, "esc"),
                                                    (0.07, "tv"), (0.07, "icc"))


def _linear_row(run: LinearRun, reference: LinearRun | None, ref: ReferenceParams,
                front_cmd: np.ndarray) -> dict[str, float]:
    r_des = yaw_rate_desired(run.t, front_cmd, ref)
    return evaluation_metrics(run.yaw_rate, r_des, run.beta, run.rear, run.rear, run.x, run.y,
                              None if reference is None else (reference.x, reference.y))


def evaluate(out: Path, *, as_json: bool, inprocess: bool, plant: str = "simple") -> int:
    """The four runs on the simple plant, and with ``plant`` multibody the same four on the
    multibody plant side by side (controllers designed on the simple model's linearisation,
    the thesis's design model, whatever the plant), the LQG re-tuned for it on ice on both
    plants, the plants' comparison table and the robustness verdict."""
    params = load()
    gains = design(params, with_hinf=True)
    plants = ["simple"] if plant == "simple" else ["simple", "multibody"]
    nonlinear: list[dict[str, Any]] = []
    linear: list[dict[str, Any]] = []
    results: dict[str, list[Any]] = {}
    lc = LaneChange()
    for name in plants:
        runs = results.setdefault(name, [])
        for mu, controller in RUNS:
            config = RunConfig(params.with_overrides(mu=mu), lc, lc.duration,
                               controller=controller, design=gains, plant=name)
            runs.append(_nonlinear_run(config, out, inprocess))
            nonlinear.append(_row(runs[-1], runs[0] if runs[:-1] else None))
    wheels: list[dict[str, Any]] = []
    for name in plants:
        runs = []
        for mu, controller in WHEEL_RUNS:
            config = RunConfig(params.with_overrides(mu=mu), lc, lc.duration,
                               controller=controller, plant=name, longitudinal=True)
            runs.append(_nonlinear_run(config, out, inprocess))
            wheels.append({**_row(runs[-1], runs[0] if runs[:-1] else None),
                           "mode": f"{runs[-1].mode}, full corner"})
    lin_results: list[LinearRun] = []
    for mu, controller in RUNS:
        config = RunConfig(params.with_overrides(mu=mu), lc, lc.duration,
                           controller=controller, design=gains)
        lin_run = simulate_linear(config, linearize(config.params))  # at this run's μ
        lin_results.append(lin_run)
        front_cmd = np.array([lc.front_steer(t) for t in lin_run.t])
        linear.append({"mu": mu, "controller": controller or "none", "mode": "linear",
                       "plant": "linear",
                       **_linear_row(lin_run, lin_results[0] if lin_results[:-1] else None,
                                     gains.reference, front_cmd)})
    report: dict[str, Any] = {"nonlinear": nonlinear, "linear": linear, "wheel_torques": wheels}
    cuts = {name: _cuts(rows) for name, rows in _by_plant(nonlinear).items()}
    report["rms_cut_p"] = cuts[plant]["p"]
    report["rms_cut_lqg"] = cuts[plant]["lqg"]
    if plant != "simple":
        retuned = design(params, weights=RETUNED_LQG_WEIGHTS)
        report["retuned_lqg"] = {"weights": asdict(RETUNED_LQG_WEIGHTS), "runs": []}
        for name in plants:
            config = RunConfig(params.with_overrides(mu=0.07), lc, lc.duration,
                               controller="lqg", design=retuned, plant=name)
            result = _nonlinear_run(config, out, inprocess)
            results[name].append(result)
            row = _row(result, results[name][0])
            row["controller"] = "lqg-rt"
            report["retuned_lqg"]["runs"].append(row)
            cuts[name]["lqg-rt"] = 1.0 - (row["yaw_rate_error_rms_deg_s"]
                                          / _by_plant(nonlinear)[name][1][
                                              "yaw_rate_error_rms_deg_s"])
        report["plants"] = plant_comparison(results)
        from .robustness import robustness

        report["robustness"] = {"thesis": robustness(params, gains),
                                "retuned": robustness(params, retuned)}
    report["rms_cut"] = cuts
    bags = [r.bag for runs in results.values() for r in runs if r.bag is not None]
    report["report"] = str(write_bag_report(bags, out / "evaluation_report")) if bags else None
    if as_json:
        print(json.dumps(report))
    else:
        print_table(report)
    return 0


def _nonlinear_run(config: RunConfig, out: Path, inprocess: bool) -> Any:
    return simulate(config) if inprocess else run_graph(RunOptions(config, out=out))


def _row(result: Any, reference: Any) -> dict[str, Any]:
    return {"mu": result.mu, "controller": result.controller or "none", "mode": result.mode,
            "plant": result.plant, **result.evaluation(reference), "digest": result.digest}


def _by_plant(rows: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        out.setdefault(row["plant"], []).append(row)
    return out


def _cuts(rows: list[dict[str, Any]]) -> dict[str, float]:
    """RMS ΔΨ̇ cut on ice of each controller against no control (rows in ``RUNS`` order)."""
    ice = rows[1]["yaw_rate_error_rms_deg_s"]
    return {controller: 1.0 - row["yaw_rate_error_rms_deg_s"] / ice
            for (_, controller), row in zip(RUNS, rows, strict=False) if controller is not None}


COMPARISON_COLUMNS = (("yaw_rate_peak_deg_s", "peak Ψ̇ °/s"), ("beta_peak_deg", "peak |β| °"),
                      ("roll_peak_deg", "peak |Φ| °"), ("final_y_m", "final Y m"),
                      ("load_transfer_front", "ΔF_N front"), ("load_transfer_rear", "ΔF_N rear"),
                      ("friction_use_front", "μ-use front"), ("friction_use_rear", "μ-use rear"))


def plant_comparison(results: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """The uncontrolled dry and ice lane changes of each plant (the plants table of
    docs/results.md#the-multibody-plant)."""
    rows = []
    for plant, runs in results.items():
        for result in runs[:2]:  # μ 0.7 and μ 0.07, no controller
            series = result.series
            transfer = metrics.load_transfer_peak(series)
            use = metrics.friction_use_peak(series, result.mu)
            rows.append({
                "plant": plant, "mu": result.mu,
                "yaw_rate_peak_deg_s": metrics.yaw_rate_peak_deg_s(result.column("r")),
                "beta_peak_deg": metrics.beta_peak_deg(result.column("beta")),
                "roll_peak_deg": metrics.roll_peak_deg(series),
                "final_y_m": metrics.final_lateral_offset_m(result.column("Y")),
                "load_transfer_front": transfer["front"], "load_transfer_rear": transfer["rear"],
                "friction_use_front": use["front"], "friction_use_rear": use["rear"]})
    return rows


def print_table(report: dict[str, Any]) -> None:
    header = (f"{'plant':<10} {'model':<22} {'mu':>5} {'ctrl':>6} "
              + " ".join(f"{h:>12}" for _, h in EVALUATION_COLUMNS))
    print(header)
    rows = [*report["nonlinear"], *report.get("retuned_lqg", {}).get("runs", []),
            *report["linear"], *report["wheel_torques"]]
    for row in rows:
        print(f"{row['plant']:<10} {row['mode']:<22} {row['mu']:>5g} {row['controller']:>6} "
              + " ".join(f"{row[k]:>12.4f}" for k, _ in EVALUATION_COLUMNS))
    for plant, cut in report["rms_cut"].items():
        print(f"RMS ΔΨ̇ cut on ice, {plant} plant: "
              + ", ".join(f"{name.upper()} {100 * value:.1f} %" for name, value in cut.items()))
    if "plants" in report:
        print()
        print(f"{'plant':<10} {'mu':>5} " + " ".join(f"{h:>12}" for _, h in COMPARISON_COLUMNS))
        for row in report["plants"]:
            print(f"{row['plant']:<10} {row['mu']:>5g} "
                  + " ".join(f"{row[k]:>12.4f}" for k, _ in COMPARISON_COLUMNS))
    for design_name, verdicts in report.get("robustness", {}).items():
        print(f"robustness, {design_name} design: {verdicts['summary']}")
    if report["report"]:
        print(f"report: {report['report']}")


def write_design(params: VehicleParams, out: Path, *, plant: str = "simple") -> list[str]:
    """Design figures, the linear-vs-nonlinear check (Fig. 6.7) and the design file; with
    ``plant`` multibody also the multibody linearisation, the Bode overlay and the robustness
    check (``frequency``)."""
    out.mkdir(parents=True, exist_ok=True)
    lin = linearize(params)
    gains = design(params, lin=lin, with_hinf=True)
    gains.save(out / "design.json")
    paths = design_figures(lin, out)
    comparison = linear_vs_nonlinear(params, lin, out)
    paths.append(comparison.pop("figure"))
    summary = {**design_summary(lin), **comparison}
    (out / "design_summary.json").write_text(json.dumps(summary, indent=1))
    lines = [f"wrote {p}" for p in (*paths, out / "design.json", out / "design_summary.json")]
    lines.append(json.dumps({k: v for k, v in summary.items()
                             if k not in ("kalman_gain", "lq_gain", "minimal_poles")}))
    if plant == "multibody":
        from .frequency_report import multibody_report

        lines += multibody_report(params, gains, out)
        # The LQG re-tuned for the multibody plant (RETUNED_LQG_WEIGHTS): `--design` file.
        retuned = out / "design_lqg_retuned.json"
        design(params, lin=lin, weights=RETUNED_LQG_WEIGHTS).save(retuned)
        lines.append(f"wrote {retuned}")
    return lines


def linear_vs_nonlinear(params: VehicleParams, lin: Any, out: Path) -> dict[str, Any]:
    """Dry lane change, no control: Ψ̇ and β of the nonlinear and the linear model."""
    lc = LaneChange()
    config = RunConfig(params, lc, lc.duration)
    nl = simulate(config)
    li = simulate_linear(config, lin)
    r_nl, r_li = nl.column("r"), li.yaw_rate
    t = nl.column("t")
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    a1.plot(t, np.degrees(r_nl), label="nonlinear model")
    a1.plot(t, np.degrees(r_li), "--", label="linear model")
    a1.set(xlabel="Time (s)", ylabel="Angular velocity (deg/s)", title="Yaw rate Ψ̇")
    a2.plot(t, np.degrees(nl.column("beta")), label="nonlinear model")
    a2.plot(t, np.degrees(li.beta), "--", label="linear model")
    a2.set(xlabel="Time (s)", ylabel="Angle (deg)", title="Body slip β")
    for a in (a1, a2):
        a.legend()
        a.grid(True, alpha=0.3)
    fig.suptitle("Linear vs nonlinear model, dry lane change (cf. thesis Fig. 6.7, lower)")
    fig.tight_layout()
    path = out / "fig6_7_linear_vs_nonlinear.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    peak = float(np.max(np.abs(r_nl)))
    return {"figure": path,
            "linear_vs_nonlinear_yaw_diff_rel": float(np.max(np.abs(r_nl - r_li))) / peak}
