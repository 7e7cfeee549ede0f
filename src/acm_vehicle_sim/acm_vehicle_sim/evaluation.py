"""The thesis's four-run evaluation (section 7.4) and the design report (`acm-sim design`).

Runs: μ 0.7 without controller (the reference path), μ 0.07 without controller, μ 0.07 with
P, μ 0.07 with LQG — on the nonlinear model (through the graph, or in-process) and on the
linear model in-process. Metrics per run: peak Ψ̇, RMS ΔΨ̇, peak |β|, peak |δr|, maximum
path deviation from the μ 0.7 reference path, final Y.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from acm_vehicle_model.metrics import EVALUATION_COLUMNS, evaluation_metrics
from acm_vehicle_model.params import VehicleParams, load
from acm_vehicle_model.reference_model import ReferenceParams
from acm_vehicle_model.results import yaw_rate_desired
from driver_scenarios.manoeuvres import LaneChange
from yaw_controller.design import design
from yaw_controller.figures import design_figures, design_summary
from yaw_controller.linearize import linearize

from .graph_run import run_graph
from .inprocess import RunConfig, simulate
from .linear_sim import LinearRun, simulate_linear
from .output import write_bag_report
from .run_options import RunOptions

RUNS: tuple[tuple[float, str | None], ...] = ((0.7, None), (0.07, None), (0.07, "p"),
                                              (0.07, "lqg"))


def _linear_row(run: LinearRun, reference: LinearRun | None, ref: ReferenceParams,
                front_cmd: np.ndarray) -> dict[str, float]:
    r_des = yaw_rate_desired(run.t, front_cmd, ref)
    return evaluation_metrics(run.yaw_rate, r_des, run.beta, run.rear, run.rear, run.x, run.y,
                              None if reference is None else (reference.x, reference.y))


def evaluate(out: Path, *, as_json: bool, inprocess: bool, plant: str = "simple") -> int:
    """The four runs on ``plant``, controllers designed on the simple model's linearisation
    (the thesis's design model) whatever the plant."""
    params = load()
    gains = design(params)
    nonlinear, linear = [], []
    nl_results: list[Any] = []
    lin_results: list[LinearRun] = []
    lc = LaneChange()
    for mu, controller in RUNS:
        config = RunConfig(params.with_overrides(mu=mu), lc, lc.duration, controller=controller,
                           design=gains, plant=plant)
        result = simulate(config) if inprocess else run_graph(RunOptions(config, out=out))
        nl_results.append(result)
        row = {"mu": mu, "controller": controller or "none", "mode": result.mode,
               "plant": plant,
               **result.evaluation(nl_results[0] if nl_results[:-1] else None),
               "digest": result.digest}
        nonlinear.append(row)
        lin_run = simulate_linear(config, linearize(config.params))  # at this run's μ
        lin_results.append(lin_run)
        front_cmd = np.array([lc.front_steer(t) for t in lin_run.t])
        linear.append({"mu": mu, "controller": controller or "none", "mode": "linear",
                       **_linear_row(lin_run, lin_results[0] if lin_results[:-1] else None,
                                     gains.reference, front_cmd)})
    bags = [r.bag for r in nl_results if r.bag is not None]
    report_path = None
    if bags:
        report_path = str(write_bag_report(bags, out / "evaluation_report"))
    report = {"nonlinear": nonlinear, "linear": linear, "report": report_path,
              "rms_cut_p": 1.0 - nonlinear[2]["yaw_rate_error_rms_deg_s"]
              / nonlinear[1]["yaw_rate_error_rms_deg_s"],
              "rms_cut_lqg": 1.0 - nonlinear[3]["yaw_rate_error_rms_deg_s"]
              / nonlinear[1]["yaw_rate_error_rms_deg_s"]}
    if as_json:
        print(json.dumps(report))
    else:
        print_table(report)
    return 0


def print_table(report: dict[str, Any]) -> None:
    header = (f"{'model':<10} {'mu':>5} {'ctrl':>5} "
              + " ".join(f"{h:>12}" for _, h in EVALUATION_COLUMNS))
    print(header)
    for kind in ("nonlinear", "linear"):
        for row in report[kind]:
            label = row["mode"] if kind == "nonlinear" else "linear"
            print(f"{label:<10} {row['mu']:>5g} {row['controller']:>5} "
                  + " ".join(f"{row[k]:>12.4f}" for k, _ in EVALUATION_COLUMNS))
    print(f"RMS ΔΨ̇ cut on ice: P {100 * report['rms_cut_p']:.1f} %, "
          f"LQG {100 * report['rms_cut_lqg']:.1f} %")
    if report["report"]:
        print(f"report: {report['report']}")


def write_design(params: VehicleParams, out: Path, *, plant: str = "simple") -> list[str]:
    """Design figures, the linear-vs-nonlinear check (Fig. 6.7) and the design file; with
    ``plant`` multibody also the multibody linearisation, the Bode overlay and the robustness
    check (``frequency``)."""
    out.mkdir(parents=True, exist_ok=True)
    lin = linearize(params)
    gains = design(params, lin=lin)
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
        from .frequency import multibody_report

        lines += multibody_report(params, gains, out)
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
