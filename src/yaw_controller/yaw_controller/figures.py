"""The design figures of the thesis (Figs. 5.7, 5.8, 7.3, 7.4, 7.8–7.10) from a linear model."""

from __future__ import annotations

from pathlib import Path

import control
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from acm_vehicle_model.reference_model import ReferenceParams

from .design import (
    LqgWeights,
    error_system,
    lqg_gains,
    lqg_loop,
    model_error_margin,
    p_loop,
)
from .linearize import LinearModel

OMEGA = np.logspace(-1, 4, 600)
P_GAINS = (0.7, 0.9, 1.1, 1.3)


def _mag(sys: control.LTI, omega: np.ndarray = OMEGA) -> np.ndarray:
    mag: np.ndarray = np.abs(control.frequency_response(sys, omega).complex).ravel()
    return mag


def _phase(sys: control.LTI, omega: np.ndarray = OMEGA) -> np.ndarray:
    response = control.frequency_response(sys, omega).complex
    phase: np.ndarray = np.degrees(np.unwrap(np.angle(response).ravel()))
    return phase


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def design_figures(lin: LinearModel, out: Path, *, ref: ReferenceParams | None = None,
                   p_gain: float = 1.3, weights: LqgWeights | None = None) -> list[Path]:
    ref = ref or ReferenceParams()
    weights = weights or LqgWeights()
    out.mkdir(parents=True, exist_ok=True)
    es = error_system(lin, ref)
    kal, lq = lqg_gains(es, weights)
    lqg, ratio_beta, ratio_yaw = lqg_loop(es, kal, lq)
    paths = []

    fig, ax = plt.subplots(figsize=(6, 4.5))
    full = lin.full.poles()
    minimal = lin.minimal.poles()
    ax.plot(full.real, full.imag, "o", mfc="none", color="0.6", label="full order (12)")
    ax.plot(minimal.real, minimal.imag, "x", ms=9, color="C0",
            label=f"minimal realisation ({lin.minimal.nstates})")
    ax.axvline(0.0, color="k", lw=0.5)
    ax.set(xlabel="Real axis (1/s)", ylabel="Imaginary axis (rad/s)",
           title="Poles of the linear model (cf. thesis Fig. 5.7)")
    ax.legend()
    ax.grid(True, alpha=0.3)
    paths.append(_save(fig, out / "fig5_7_poles.png"))

    fig, axes = plt.subplots(4, 1, figsize=(6.5, 8), sharex=True)
    for row, (idx, name, unit) in enumerate(((0, "Body slip β", "rad/rad"),
                                             (1, "Yaw rate Ψ̇", "1/s"))):
        sys = lin.minimal[idx, 0]
        axes[2 * row].semilogx(OMEGA, _mag(sys))
        axes[2 * row].set_ylabel(f"|{name}/δf| ({unit})")
        axes[2 * row + 1].semilogx(OMEGA, _phase(sys))
        axes[2 * row + 1].set_ylabel("phase (deg)")
    axes[0].set_title("Bode diagram from δf to β and Ψ̇ (cf. thesis Fig. 5.8)")
    axes[-1].set_xlabel("Frequency (rad/s)")
    for a in axes:
        a.grid(True, which="both", alpha=0.3)
    paths.append(_save(fig, out / "fig5_8_bode_front_steer.png"))

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(OMEGA, _mag(es.tf(1, "r")))
    ax.set(xlabel="Frequency (rad/s)", ylabel="|G_sys| (1/s)",
           title="Rear steer δr to yaw-rate error ΔΨ̇ (cf. thesis Fig. 7.3)")
    ax.grid(True, which="both", alpha=0.3)
    paths.append(_save(fig, out / "fig7_3_gsys.png"))

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for gain in P_GAINS:
        loop = p_loop(es, gain)
        a1.semilogx(OMEGA, _mag(loop.s), label=f"P = {gain:g} s")
        a2.semilogx(OMEGA, 20 * np.log10(_mag(loop.t)), label=f"P = {gain:g} s")
    a1.set(xlabel="Frequency (rad/s)", ylabel="|S| (-)", title="Sensitivity function")
    a2.set(xlabel="Frequency (rad/s)", ylabel="|T| (dB)",
           title="Complementary sensitivity function")
    for a in (a1, a2):
        a.legend()
        a.grid(True, which="both", alpha=0.3)
    fig.suptitle("P controller (cf. thesis Fig. 7.4)")
    paths.append(_save(fig, out / "fig7_4_p_sensitivity.png"))

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.5, 6))
    a1.semilogx(OMEGA, _mag(ratio_yaw))
    a1.set(ylabel="|S2 / Gw2| (-)", title="ΔΨ̇ improvement")
    a2.semilogx(OMEGA, _mag(ratio_beta))
    a2.set(xlabel="Frequency (rad/s)", ylabel="|S1 / Gw1| (-)", title="Δβ improvement")
    for a in (a1, a2):
        a.axhline(1.0, color="k", lw=0.5)
        a.grid(True, which="both", alpha=0.3)
    fig.suptitle("LQG against no control (cf. thesis Fig. 7.8)")
    paths.append(_save(fig, out / "fig7_8_lqg_improvement.png"))

    p = p_loop(es, p_gain)
    for name, fig_no, pick in (("sensitivity", "7_9", "s"), ("complementary", "7_10", "t")):
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.semilogx(OMEGA, _mag(getattr(p, pick)), label=f"P controller (P = {p_gain:g} s)")
        ax.semilogx(OMEGA, _mag(getattr(lqg, pick)), label="LQG controller")
        label = "S" if pick == "s" else "T"
        thesis_fig = fig_no.replace("_", ".")
        ax.set(xlabel="Frequency (rad/s)", ylabel=f"|{label}| (-)",
               title=f"{name.capitalize()} function, δf to ΔΨ̇ (cf. thesis Fig. {thesis_fig})")
        ax.legend()
        ax.grid(True, which="both", alpha=0.3)
        paths.append(_save(fig, out / f"fig{fig_no}_{name}_p_vs_lqg.png"))
    return paths


def design_summary(lin: LinearModel, *, ref: ReferenceParams | None = None,
                   p_gain: float = 1.3, weights: LqgWeights | None = None) -> dict[str, object]:
    ref = ref or ReferenceParams()
    es = error_system(lin, ref)
    kal, lq = lqg_gains(es, weights or LqgWeights())
    lqg, _, _ = lqg_loop(es, kal, lq)
    p = p_loop(es, p_gain)
    return {
        "full_states": lin.full.nstates,
        "minimal_states": lin.minimal.nstates,
        "minimal_poles": [[float(z.real), float(z.imag)] for z in lin.minimal.poles()],
        "all_poles_stable": bool(np.all(lin.minimal.poles().real < 0.0)),
        "dc_gain_yaw_per_front_steer": lin.dc_gain_yaw,
        "kr": ref.kr,
        "p_sensitivity_dc": float(_mag(p.s, np.array([1e-3]))[0]),
        "lqg_sensitivity_dc": float(_mag(lqg.s, np.array([1e-3]))[0]),
        "p_model_error_margin": model_error_margin(p, OMEGA),
        "lqg_model_error_margin": model_error_margin(lqg, OMEGA),
        "kalman_gain": kal.ravel().tolist(),
        "lq_gain": lq.ravel().tolist(),
    }
