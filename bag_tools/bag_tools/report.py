"""The thesis's figure set from bags, runs overlaid and labelled, plus ``report.md``.

Figures (thesis numbering): front steer δf (6.1), XY path (6.4 / 7.15), Ψ̇ with Ψ̇des (7.12),
ΔΨ̇ = Ψ̇ − Ψ̇des (7.13), rear steer δr = mean of the rear corners' angles (7.14), body slip β
(7.20, with the LQG's estimate β̂ dashed when recorded), lateral and normal force per wheel
(6.6), slip angle per wheel (6.7, recomputed with the corner modules' ``corner_forces``).
Ψ̇des comes from the controller's signals topic when the bag has it, else from the
driver's /driver/front_steer_cmd through the reference model (eq. 7.2).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from acm_vehicle_model.corners import CORNERS, axle_angle
from acm_vehicle_model.results import RunResult
from acm_vehicle_model.series import N_FULL_COLUMNS

from .analysis import (
    BagRun,
    load_run,
    run_result,
    signals_topic,
    slip_angles,
    yaw_rate_desired,
)

WHEELS = {"fl": "front left (1)", "fr": "front right (2)", "rl": "rear left (3)",
          "rr": "rear right (4)"}


@dataclass
class Loaded:
    run: BagRun
    result: RunResult
    label: str
    r_des: np.ndarray
    r_des_source: str
    alpha: np.ndarray

    def t(self) -> np.ndarray:
        return self.result.column("t")



def _style(i: int) -> Any:
    """Nearly equal runs (P and LQG) overlap: later runs dashed and thinner, so all show."""
    return ("-", "--", (0, (4, 2, 1, 2)), ":")[i % 4]


def _width(i: int) -> float:
    return 2.2 - 0.4 * (i % 4)

def _labels(runs: Sequence[BagRun]) -> list[str]:
    labels = [r.label for r in runs]
    return [f"{lab} ({r.path.name})" if labels.count(lab) > 1 else lab
            for lab, r in zip(labels, runs, strict=True)]


def _plot(runs: Sequence[Loaded], ylabel: str, title: str, series: Any, path: Path,
          xlabel: str = "Time (s)", x: Any = None, extra: Any = None) -> Path:
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for i, lr in enumerate(runs):
        color = f"C{i}"
        xs = lr.t() if x is None else x(lr)
        ax.plot(xs, series(lr), color=color, label=lr.label, linestyle=_style(i),
                linewidth=_width(i))
        if extra is not None:
            extra(ax, lr, color)
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.12, top=0.92)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _per_wheel(runs: Sequence[Loaded], rows: Sequence[tuple[str, str, Any]], title: str,
               path: Path) -> Path:
    height = 3.0 * len(rows) + 0.8
    fig, axes = plt.subplots(len(rows), 4, figsize=(14, height), sharex=True, squeeze=False)
    for r, (ylabel, name, fn) in enumerate(rows):
        for c, corner in enumerate(CORNERS):
            ax = axes[r][c]
            for i, lr in enumerate(runs):
                ax.plot(lr.t(), fn(lr, corner), color=f"C{i}", label=lr.label,
                        linestyle=_style(i), linewidth=_width(i))
            ax.set_title(f"{name}, {WHEELS[corner.label]}", fontsize=9)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
            if r == len(rows) - 1:
                ax.set_xlabel("Time (s)")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.5 / height, top=1.0 - 0.75 / height,
                        wspace=0.3, hspace=0.3)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def figures(runs: Sequence[Loaded], out: Path) -> list[tuple[str, Path]]:
    def col(name: str) -> Any:
        return lambda lr: np.degrees(lr.result.column(name))

    def front_cmd(ax: Any, lr: Loaded, color: str) -> None:
        sig = lr.run.signals.get("/driver/front_steer_cmd")
        if sig is not None and lr is runs[0]:  # the same manoeuvre in every run
            ax.plot(sig.stamps_ns * 1e-9, np.degrees(sig.values[:, 0]), ":", color="k",
                    linewidth=1, label=f"driver command ({lr.label})")

    def r_des(ax: Any, lr: Loaded, color: str) -> None:
        ax.plot(lr.t(), np.degrees(lr.r_des), "--", color=color, linewidth=1,
                label=f"{lr.label}: " + r"$\dot\Psi_{des}$")

    def beta_hat(ax: Any, lr: Loaded, color: str) -> None:
        sig = lr.run.signals.get(signals_topic(f"yaw_{lr.run.controller}"))
        if sig is not None and lr.run.controller == "lqg":
            ax.plot(sig.stamps_ns * 1e-9, np.degrees(sig.values[:, 2]), "--",
                    color=color, linewidth=1, label=f"{lr.label}: LQG estimate " + r"$\hat\beta$")

    def front(lr: Loaded) -> Any:
        r = lr.result
        return np.degrees(axle_angle(r.column("fl_steer_angle"), r.column("fr_steer_angle")))

    def rear(lr: Loaded) -> Any:
        r = lr.result
        return np.degrees(axle_angle(r.column("rl_steer_angle"), r.column("rr_steer_angle")))

    out.mkdir(parents=True, exist_ok=True)
    figs = [
        ("Front steer angle δf (Fig. 6.1)", _plot(
            runs, "Angle (deg)", r"Front wheel steer angle $\delta_f$ (mean of FL, FR)", front,
            out / "fig6_1_front_steer.png", extra=front_cmd)),
        ("Path X–Y (Figs. 6.4, 7.15)", _plot(
            runs, "Y (m)", "Path of the centre of gravity", lambda lr: lr.result.column("Y"),
            out / "fig6_4_xy_path.png", xlabel="X (m)", x=lambda lr: lr.result.column("X"))),
        ("Yaw rate Ψ̇ and Ψ̇des (Fig. 7.12)", _plot(
            runs, "Angular velocity (deg/s)",
            r"Yaw rate $\dot\Psi$ (solid) and $\dot\Psi_{des}$ (dashed)",
            col("r"), out / "fig7_12_yaw_rate.png", extra=r_des)),
        ("Yaw-rate error ΔΨ̇ (Fig. 7.13)", _plot(
            runs, "Angular velocity (deg/s)",
            r"Yaw-rate error $\Delta\dot\Psi = \dot\Psi - \dot\Psi_{des}$",
            lambda lr: np.degrees(lr.result.column("r") - lr.r_des),
            out / "fig7_13_yaw_rate_error.png")),
        ("Rear steer angle δr (Fig. 7.14)", _plot(
            runs, "Angle (deg)", r"Rear wheel steer angle $\delta_r$ (mean of RL, RR)", rear,
            out / "fig7_14_rear_steer.png")),
        ("Body slip β (Fig. 7.20)", _plot(
            runs, "Angle (deg)", r"Body slip angle $\beta$", col("beta"),
            out / "fig7_20_body_slip.png", extra=beta_hat)),
        ("Tire forces per wheel (Fig. 6.6)", _per_wheel(runs, [
            ("Force (N)", r"Lateral force $F_y$",
             lambda lr, c: lr.result.column(f"{c.label}_lateral_force")),
            ("Force (N)", r"Normal force $F_N$",
             lambda lr, c: lr.result.column(f"{c.label}_normal_force")),
        ], "Lateral and normal tire force per wheel", out / "fig6_6_tire_forces.png")),
        ("Slip angle per wheel (Fig. 6.7)", _per_wheel(runs, [
            ("Angle (deg)", r"Slip angle $\alpha$", lambda lr, c: np.degrees(lr.alpha[:, int(c)])),
        ], "Tire slip angle per wheel (recomputed with corner_forces)",
            out / "fig6_7_slip_angles.png")),
    ]
    full = [lr for lr in runs if lr.result.series.shape[1] == N_FULL_COLUMNS]
    if full:  # the full corner's: the free speed, each wheel's speed and force
        figs += [
            ("Speed vx", _plot(full, "Speed (km/h)", "Forward speed $v_x$ (full corner)",
                               lambda lr: 3.6 * lr.result.column("vx"), out / "speed.png")),
            ("Wheel spin and longitudinal force per wheel", _per_wheel(full, [
                ("Speed (km/h)", r"Wheel speed $\Omega R_e$",
                 lambda lr, c: 3.6 * lr.result.column(f"{c.label}_wheel_speed")
                 * _rolling_radius(lr)),
                ("Force (N)", r"Longitudinal force $F_x$",
                 lambda lr, c: lr.result.column(f"{c.label}_longitudinal_force")),
            ], "Wheel speed and longitudinal tire force per wheel (full corner)",
                out / "wheels.png")),
        ]
    return figs


def _rolling_radius(lr: Loaded) -> float:
    wheel = lr.run.params.wheel
    return wheel.rolling_radius if wheel is not None else float("nan")


def load(paths: Sequence[Path]) -> list[Loaded]:
    runs = [load_run(p) for p in paths]
    out = []
    for run, label in zip(runs, _labels(runs), strict=True):
        result = run_result(run)
        r_des, source = yaw_rate_desired(run, result)
        out.append(Loaded(run, result, label, r_des, source, slip_angles(run)))
    return out


METRIC_COLUMNS = (("yaw_rate_peak_deg_s", "peak Ψ̇ (°/s)"),
                  ("yaw_rate_error_rms_deg_s", "RMS ΔΨ̇ (°/s)"),
                  ("beta_peak_deg", "peak abs β (°)"), ("rear_steer_peak_deg", "peak abs δr (°)"),
                  ("path_deviation_max_m", "path deviation (m)"), ("final_y_m", "final Y (m)"))


def write_report(paths: Sequence[Path], out: Path, reference: Path | None = None
                 ) -> tuple[Path, list[Path]]:
    """Every figure and ``report.md`` into ``out``; path deviation against ``reference``
    (default: the first bag)."""
    loaded = load(paths)
    if reference is not None and reference not in paths:
        ref = run_result(load_run(reference))
    else:
        ref = loaded[paths.index(reference) if reference is not None else 0].result
    figs = figures(loaded, out)
    lines = ["# Bag report", "",
             f"{len(loaded)} run(s); path deviation against "
             f"`{reference if reference is not None else paths[0]}`.", "",
             "| run | bag | scenario | steps | " + " | ".join(h for _, h in METRIC_COLUMNS)
             + " | Ψ̇des from |",
             "|---|---|---|---|" + "---|" * len(METRIC_COLUMNS) + "---|"]
    for lr in loaded:
        m = lr.result.evaluation(ref)
        steps = len(lr.result.series) - 1
        lines.append(f"| {lr.label} | `{lr.run.path.name}` | {lr.run.scenario} | {steps} | "
                     + " | ".join(f"{m[k]:.4f}" for k, _ in METRIC_COLUMNS)
                     + f" | `{lr.r_des_source}` |")
    full = [lr for lr in loaded if lr.result.series.shape[1] == N_FULL_COLUMNS]
    if full:  # the free speed's figures (metrics.longitudinal_metrics)
        lines += ["", "| run | speed at start / end (km/h) | distance (m) | standstill at (s) "
                      "| MFDD (m/s²) |", "|---|---|---|---|---|"]
        for lr in full:
            g = lr.result.summarize()["longitudinal"]
            lines.append(f"| {lr.label} | {g['speed_start_kmh']:.1f} / "
                         f"{g['speed_final_kmh']:.1f} | {g['distance_m']:.2f} | "
                         f"{g['standstill_s']:.3f} | {g['mfdd_m_s2']:.2f} |")
    lines += ["", "Custom data of each bag:", ""]
    for lr in loaded:
        items = ", ".join(f"{k} = {v}" for k, v in sorted(lr.run.custom.items()))
        lines.append(f"- `{lr.run.path}`: {items or '(none)'}")
    lines.append("")
    for title, path in figs:
        lines += [f"## {title}", "", f"![{title}]({path.name})", ""]
    md = out / "report.md"
    md.write_text("\n".join(lines), encoding="utf-8")
    return md, [p for _, p in figs]
