"""The figures and the report of `acm-sim design --plant multibody` (docs/frequency.md): the
Bode plots of the linearised and identified transfers, the robustness figure, and
``multibody_report``, which runs the whole study (``frequency``: linearisation,
identification, agreement; ``robustness``: the loops' verdicts) into ``out``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from acm_vehicle_model.params import VehicleParams
from yaw_controller.gains import Design
from yaw_controller.linearize import LinearModel, linearize, linearize_multibody

from .frequency import (
    AGREEMENT_DB,
    AGREEMENT_DEG,
    HIGH_LINES,
    TEST_FREQUENCIES,
    TRANSFERS,
    Array,
    CArray,
    Identification,
    Multisine,
    agreement,
    identify,
    response,
)
from .robustness import Robustness, rear_actuator, robustness_data, robustness_lines

# --- figures -----------------------------------------------------------------------------------

def _phase(values: CArray) -> Array:
    """Unwrapped phase [deg], the branch with the first value in (−270°, 90°]."""
    ph = np.degrees(np.unwrap(np.angle(values)))
    return np.asarray(ph - 360.0 * np.ceil((ph[0] - 90.0) / 360.0), dtype=float)


def bode_figure(simple: LinearModel, multibody: LinearModel, idents: list[Identification],
                path: Path) -> Path:
    omega = np.logspace(-1, np.log10(200.0), 600)
    fig, axes = plt.subplots(2, 3, figsize=(14, 7), sharex=True)
    for col, (key, label, *_) in enumerate(TRANSFERS):
        g_s, g_mb = response(simple, key, omega), response(multibody, key, omega)
        ph_mb = _phase(g_mb)
        mag, ph = axes[0, col], axes[1, col]
        mag.semilogx(omega, 20 * np.log10(np.abs(g_s)), label="simple plant, linear")
        mag.semilogx(omega, 20 * np.log10(np.abs(g_mb)), "--", label="multibody, linear")
        ph.semilogx(omega, _phase(g_s))
        ph.semilogx(omega, ph_mb, "--")
        for i, ident in enumerate(idents):
            om_id = 2.0 * math.pi * ident.frequencies
            g_id = ident.complex(key)
            # The identified phase on the multibody curve's branch.
            ph_id = (np.interp(np.log(om_id), np.log(omega), ph_mb)
                     + np.degrees(np.angle(g_id / response(multibody, key, om_id))))
            mag.semilogx(om_id, 20 * np.log10(np.abs(g_id)), "o", mfc="none", color="C2",
                         label=f"multibody, identified (lockstep, μ {ident.mu:g})"
                         if i == 0 else None)
            ph.semilogx(om_id, ph_id, "o", mfc="none", color="C2")
        unit = "rad/rad" if key == "df_beta" else "1/s"
        # Matplotlib's fonts drop the combining dot of Ψ̇: the figures say r.
        mag.set(title=label.replace("Ψ̇", "r (yaw rate)"), ylabel=f"|G| (dB re 1 {unit})")
        ph.set(xlabel="Frequency (rad/s)", ylabel="phase (deg)")
        for a in (mag, ph):
            a.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Road-wheel angle (as the corners report it) to β and yaw rate r, 90 km/h")
    return _save(fig, path)


def robustness_figure(rob: Robustness, idents: list[Identification], simple: LinearModel,
                      path: Path) -> Path:
    """|Δ| against 1/|T| (the thesis's form of eq. 7.5), and the products |T||Δ| against 1,
    for the continuous design loops and for the loops as the lockstep closes them."""
    om, om_s = rob.omega, rob.omega_lockstep
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 5))
    colors = {"p": "C0", "lqg": "C1"}
    for name, color in colors.items():
        a1.loglog(om, 1.0 / rob.t[name], "-", color=color,
                  label=f"1/|T|, {name.upper()}, design loop")
        a1.loglog(om_s, 1.0 / rob.t_lockstep[name], "-.", color=color,
                  label=f"1/|T|, {name.upper()}, as the lockstep closes it")
    a1.loglog(om, np.abs(rob.delta), "k--", label="|Δ| multibody vs simple (linear)")
    a1.loglog(om_s, np.abs(rob.delta_lockstep), ":", color="0.4",
              label="|Δ| as the lockstep samples the plants")
    for i, ident in enumerate(idents):
        om_id = 2.0 * math.pi * ident.frequencies
        g = response(simple, "dr_yaw_rate", om_id)
        delta_id = (ident.complex("dr_yaw_rate") - g) / g
        a1.loglog(om_id, np.abs(delta_id), "ko", mfc="none",
                  label="|Δ| identified (lockstep, reported δr)" if i == 0 else None)
    a1.set(xlabel="Frequency (rad/s)", ylabel="magnitude (-)", ylim=(1e-3, 1e2),
           title="Model error and the loops' tolerance (thesis eq. 7.5)")
    for name, color in colors.items():
        loop, lock = rob.summary["loops"][name], rob.summary["lockstep"][name]
        a2.loglog(om, rob.t[name] * np.abs(rob.delta), "-", color=color,
                  label=f"{name.upper()}, design loop: margin {loop['margin']:.2f}")
        a2.loglog(om_s, rob.t_lockstep[name] * np.abs(rob.delta_lockstep), "-.", color=color,
                  label=f"{name.upper()}, lockstep: margin {lock['margin']:.2f}")
        for m in (loop, lock):
            a2.plot(m["worst_rad_s"], 1.0 / m["margin"], "o", color=color)
    a2.axhline(1.0, color="k", lw=0.8)
    a2.set(xlabel="Frequency (rad/s)", ylabel="|T||Δ| (-)", ylim=(1e-3, 5.0),
           title="|T(jω)||Δ(jω)| < 1 for all ω: margin = 1/max")
    for a in (a1, a2):
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    return _save(fig, path)


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# --- the report of `acm-sim design --plant multibody` ------------------------------------------

def _poles(lin: LinearModel) -> list[complex]:
    poles = np.asarray(lin.minimal.poles(), dtype=complex)
    keep = poles[poles.imag >= -1e-12]
    return sorted((complex(p) for p in keep), key=lambda p: (-p.real, abs(p.imag)))


def _pole_text(poles: list[complex]) -> str:
    return ", ".join(f"{p.real:.2f}" + (f" ± {abs(p.imag):.2f}j" if abs(p.imag) > 1e-9 else "")
                     for p in poles)


def multibody_report(params: VehicleParams, gains: Design, out: Path) -> list[str]:
    """Linearise the multibody plant, identify it from the lockstep, compare, test the
    loops' robustness; figures and ``multibody_summary.json`` into ``out``; the lines to
    print."""
    out.mkdir(parents=True, exist_ok=True)
    simple = linearize(params)
    multibody = linearize_multibody(params)
    ident = identify(params)
    agree = agreement(ident, multibody)
    high = identify(params, signal=Multisine(lines=HIGH_LINES))
    agree_high = agreement(high, multibody)
    rob = robustness_data(params, gains, simple=simple, multibody=multibody)
    bode = bode_figure(simple, multibody, [ident, high], out / "multibody_bode.png")
    robust = robustness_figure(rob, [ident, high], simple, out / "multibody_robustness.png")
    p_simple, p_mb = _poles(simple), _poles(multibody)
    worst_db, worst_deg = agree.worst()
    om_id = 2.0 * math.pi * ident.frequencies
    rear_model = rear_actuator(params, om_id)
    rear_id = np.asarray(ident.actuators["rear"].complex, dtype=complex).ravel()
    summary = {
        "simple_poles": [[p.real, p.imag] for p in p_simple],
        "multibody_poles": [[p.real, p.imag] for p in p_mb],
        "simple_states": simple.minimal.nstates,
        "multibody_states": {"full": multibody.full.nstates,
                             "minimal": multibody.minimal.nstates},
        "dc_gain_yaw": {"simple": simple.dc_gain_yaw, "multibody": multibody.dc_gain_yaw},
        "identification": {
            "mu": ident.mu, "lines_hz": ident.frequencies.tolist(),
            "amplitude_per_line_deg": math.degrees(ident.amplitude),
            "peak_reported_deg": math.degrees(ident.peak_angle),
            "wall_time_s": ident.wall_time_s,
            "rear_actuator_vs_model_max_db": float(np.max(np.abs(
                20 * np.log10(np.abs(rear_id / rear_model))))),
            "rear_actuator_vs_model_max_deg": float(np.max(np.abs(
                np.degrees(np.angle(rear_id / rear_model))))),
        },
        "agreement": agree.table(),
        "agreement_worst_to_2hz": {"db": worst_db, "deg": worst_deg},
        "agreement_high_band": agree_high.table(),
        "agreement_worst_high_band": dict(zip(("db", "deg"), agree_high.worst(math.inf),
                                              strict=True)),
        "agreement_limit": {"db": AGREEMENT_DB, "deg": AGREEMENT_DEG},
        "robustness": rob.summary,
        "figures": [str(bode), str(robust)],
    }
    path = out / "multibody_summary.json"
    path.write_text(json.dumps(summary, indent=1))
    lines = [f"wrote {p}" for p in (bode, robust, path)]
    lines.append(f"simple plant, linear: {simple.minimal.nstates} states, poles "
                 f"{_pole_text(p_simple)}; DC δf → Ψ̇ {simple.dc_gain_yaw:.4f} 1/s")
    lines.append(f"multibody plant, linear: {multibody.full.nstates} → "
                 f"{multibody.minimal.nstates} states (minreal), poles {_pole_text(p_mb)}; "
                 f"DC δf → Ψ̇ {multibody.dc_gain_yaw:.4f} 1/s")
    for key, label, *_ in TRANSFERS:
        cells = ", ".join(f"{hz:g} Hz {d:+.3f} dB {a:+.2f}°"
                          for hz in TEST_FREQUENCIES for d, a in [agree.at(key, hz)])
        lines.append(f"identified vs linear multibody, {label}: {cells}")
    lines.append(f"identified vs linear multibody up to 2 Hz: worst {worst_db:.3f} dB, "
                 f"{worst_deg:.2f}° (limit {AGREEMENT_DB:g} dB, {AGREEMENT_DEG:g}°; μ "
                 f"{ident.mu:g}, peak road-wheel angle {math.degrees(ident.peak_angle):.4f}°)")
    high_db, high_deg = agree_high.worst(math.inf)
    lines.append(f"identified vs linear multibody {high.frequencies[0]:g}–"
                 f"{high.frequencies[-1]:g} Hz (around the robustness test's worst "
                 f"frequencies): worst {high_db:.3f} dB, {high_deg:.2f}°")
    lines += robustness_lines(rob.summary)
    return lines
