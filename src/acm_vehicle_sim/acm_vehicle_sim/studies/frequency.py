"""Frequency domain on the multibody plant (issue 13; docs/frequency.md): what the thesis could
not do with ADAMS (its section 8.2).

- The multibody plant linearised with the tire forces inside the derivative
  (``yaw_controller.linearize.linearize_multibody``), its poles next to the simple model's.
- The frequency response identified from the nonlinear lockstep run (``simulate_cores`` on
  the multibody plant, μ 0.7): a periodic multisine of at most 0.05° road-wheel angle,
  0.1–3 Hz, on the front axle (δf → Ψ̇, δf → β) and on the rear (δr → Ψ̇, open loop). The
  inputs are the road-wheel angles the corners *report* (axle means of the series), so the
  actuator lag and the exchange step between command and wheel are outside the compared
  transfer; they are identified separately (command → reported angle).
- Robustness (thesis eq. 7.5, |T||Δ| < 1): the multiplicative error Δ = (G_mb − G)/G of
  δr → Ψ̇ (= δr → ΔΨ̇) of the multibody plant against the simple design model G, against
  1/|T| of the P and LQG loops designed on the simple model; also with the rear actuator and
  the exchange hold in the plant (what the loop on the multibody plant meets).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.series import COL
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate_cores
from driver_scenarios.manoeuvres import Straight
from yaw_controller.design import error_system, lqg_loop, p_loop
from yaw_controller.gains import Design
from yaw_controller.linearize import LinearModel, linearize, linearize_multibody

Array = npt.NDArray[np.float64]
CArray = npt.NDArray[np.complex128]

IDENTIFICATION_MU = 0.7
PERIOD = 10.0  # [s] of the multisine: lines on a 0.1 Hz grid
SETTLE = 2.0  # [s] before the analysed period (slowest pole ≈ −7/s: e^−14 left)
LINES = (1, 2, 3, 5, 7, 10, 15, 20, 25, 30)  # harmonics of 1/PERIOD: 0.1 … 3 Hz
# A second run pair above the brief's band, around the robustness test's worst frequencies.
HIGH_LINES = (50, 70, 100, 120, 150, 200)  # 5 … 20 Hz
PEAK = math.radians(0.05)  # largest commanded road-wheel angle [rad]
TEST_FREQUENCIES = (0.2, 0.5, 1.0, 2.0)  # [Hz] where identified and linear must agree
AGREEMENT_DB, AGREEMENT_DEG = 1.0, 5.0
OMEGA = np.logspace(-2, 3, 4001)  # [rad/s] of the robustness test and the figures

# (key, label, output row of the linear models, input column, excited axle)
TRANSFERS = (("df_yaw_rate", "δf → Ψ̇", 1, 0, "front"),
             ("df_beta", "δf → β", 0, 0, "front"),
             ("dr_yaw_rate", "δr → Ψ̇", 1, 1, "rear"))
OUTPUT_COLUMNS = ("beta", "r")  # series columns of the outputs β, Ψ̇ (rows of the models)
LOOPS = ("p", "lqg")


class Multisine:
    """A periodic multisine δ(t) = a Σ sin(2π f_k t + φ_k), Schroeder phases, scaled so that
    its largest value over a period is ``peak``; a ``Manoeuvre`` (front steer) and the rear
    open-loop command alike."""

    name = "multisine"

    def __init__(self, *, period: float = PERIOD, lines: tuple[int, ...] = LINES,
                 peak: float = PEAK, duration: float = SETTLE + PERIOD) -> None:
        self.period = period
        self.lines = lines
        self.duration = duration
        n = len(lines)
        self.phases = -math.pi * np.arange(n) * (np.arange(n) + 1) / n
        self.omegas = 2.0 * math.pi * np.array(lines) / period
        grid = np.linspace(0.0, period, 20001)
        self.amplitude = 1.0
        self.amplitude = peak / float(np.max(np.abs(self.values(grid))))

    @property
    def frequencies(self) -> Array:
        return np.array(self.lines, dtype=float) / self.period

    def values(self, t: Array) -> Array:
        phase = np.outer(t, self.omegas) + self.phases
        return np.asarray(self.amplitude * np.sin(phase).sum(axis=1), dtype=float)

    def front_steer(self, t: float) -> float:
        return float(self.values(np.array([t]))[0])


@dataclass(frozen=True)
class Identification:
    """Frequency responses identified from the nonlinear lockstep runs."""

    frequencies: Array  # [Hz], the multisine's lines
    responses: dict[str, control.FrequencyResponseData]  # TRANSFERS keys: reported δ → y
    actuators: dict[str, control.FrequencyResponseData]  # "front"/"rear": command → reported
    peak_angle: float  # largest reported road-wheel angle of both runs [rad]
    amplitude: float  # per line [rad]
    wall_time_s: float
    mu: float
    plant: str

    def complex(self, key: str) -> CArray:
        return np.asarray(self.responses[key].complex, dtype=complex).ravel()


def _lines_dft(x: Array, lines: tuple[int, ...]) -> CArray:
    return np.asarray(np.fft.rfft(x)[list(lines)], dtype=complex)


def identify(params: VehicleParams, *, signal: Multisine | None = None,
             settle: float = SETTLE, plant: str = "multibody") -> Identification:
    """Two open-loop runs of the nodes' cores (``simulate_cores``) on ``plant`` at μ 0.7:
    the multisine on the front command (rear at zero), then on the rear command (front at
    zero). Over one period after ``settle``: Y/U at the lines, U the DFT of the reported
    axle angle; and the reported angle over the command (actuator and exchange)."""
    signal = signal or Multisine()
    params = params.with_overrides(mu=IDENTIFICATION_MU)
    dt = params.simulation.dt
    duration = settle + signal.period
    k0 = round(settle / dt)
    k1 = k0 + round(signal.period / dt)
    if not math.isclose((k1 - k0) * dt, signal.period, rel_tol=1e-9):
        raise ValueError(f"multisine period {signal.period} s is not a whole number of steps")
    start = time.perf_counter()
    responses: dict[str, control.FrequencyResponseData] = {}
    actuators: dict[str, control.FrequencyResponseData] = {}
    peak = 0.0
    omega = 2.0 * math.pi * signal.frequencies
    for axle in ("front", "rear"):
        front = axle == "front"
        config = RunConfig(params, signal if front else Straight(duration=duration), duration,
                           plant=plant)
        steps = config.steps
        times = np.asarray(np.arange(steps + 1) * (params.simulation.dt_ns * 1e-9),
                           dtype=np.float64)  # t_k as the driver evaluates it
        command = signal.values(times)
        result = simulate_cores(config, rear=None if front else command)
        s = result.series[k0:k1]
        left, right = ("fl", "fr") if front else ("rl", "rr")
        reported = 0.5 * (s[:, COL[f"{left}_steer_angle"]] + s[:, COL[f"{right}_steer_angle"]])
        peak = max(peak, float(np.max(np.abs(result.series[:, COL[f"{left}_steer_angle"]]))),
                   float(np.max(np.abs(result.series[:, COL[f"{right}_steer_angle"]]))))
        u = _lines_dft(reported, signal.lines)
        actuators[axle] = control.frd(u / _lines_dft(command[k0:k1], signal.lines), omega)
        for key, _, row, _, excited in TRANSFERS:
            if excited == axle:
                y = _lines_dft(s[:, COL[OUTPUT_COLUMNS[row]]], signal.lines)
                responses[key] = control.frd(y / u, omega)
    return Identification(signal.frequencies, responses, actuators, peak, signal.amplitude,
                          time.perf_counter() - start, IDENTIFICATION_MU, plant)


def response(lin: LinearModel, key: str, omega: Array) -> CArray:
    """The linear model's transfer ``key`` (TRANSFERS) at ``omega`` [rad/s]."""
    _, _, row, col, _ = next(t for t in TRANSFERS if t[0] == key)
    fr = control.frequency_response(lin.minimal[row, col], omega)
    return np.asarray(fr.complex, dtype=complex).ravel()


@dataclass(frozen=True)
class Agreement:
    """Identified against linearised, per transfer, at the lines: 20 log10 |G_id/G_lin| [dB]
    and ∠(G_id/G_lin) [deg]."""

    frequencies: Array
    db: dict[str, Array]
    deg: dict[str, Array]

    def worst(self, up_to: float = TEST_FREQUENCIES[-1]) -> tuple[float, float]:
        """(max |dB|, max |deg|) over the transfers at the lines up to ``up_to`` Hz."""
        sel = self.frequencies <= up_to + 1e-9
        return (max(float(np.max(np.abs(v[sel]))) for v in self.db.values()),
                max(float(np.max(np.abs(v[sel]))) for v in self.deg.values()))

    def at(self, key: str, hz: float) -> tuple[float, float]:
        i = int(np.argmin(np.abs(self.frequencies - hz)))
        return float(self.db[key][i]), float(self.deg[key][i])

    def table(self) -> dict[str, list[dict[str, float]]]:
        return {key: [{"hz": float(f), "db": float(d), "deg": float(a)}
                      for f, d, a in zip(self.frequencies, self.db[key], self.deg[key],
                                         strict=True)]
                for key in self.db}


def agreement(ident: Identification, lin: LinearModel) -> Agreement:
    omega = 2.0 * math.pi * ident.frequencies
    db, deg = {}, {}
    for key, *_ in TRANSFERS:
        ratio = ident.complex(key) / response(lin, key, omega)
        db[key] = 20.0 * np.log10(np.abs(ratio))
        deg[key] = np.degrees(np.angle(ratio))
    return Agreement(ident.frequencies, db, deg)


# --- robustness (thesis eq. 7.5) --------------------------------------------------------------

def rear_actuator(params: VehicleParams, omega: Array) -> CArray:
    """Rear command → reported rear angle of the lockstep: the first-order lag discretised
    exactly for the command held over the step, A(z) = (1 − p)/(z − p), p = e^(−dt/τ) (the
    command of step k is the corners' target over [t_k, t_k+1], reported at step k+1)."""
    dt = params.simulation.dt
    p = math.exp(-dt / params.actuator_rear.time_constant)
    z = np.exp(1j * omega * dt)
    return np.asarray((1.0 - p) / (z - p), dtype=complex)


def _frequency_response(sys: control.LTI, omega: Array) -> CArray:
    return np.asarray(control.frequency_response(sys, omega).complex, dtype=complex).ravel()


def _design_loops(gains: Design, simple: LinearModel) -> dict[str, control.TransferFunction]:
    """T of the P and LQG loops of ``gains`` on the simple model's error system, continuous
    (``design.p_loop``, ``design.lqg_loop``: δr = −F·ΔΨ̇, T = G_r F/(1 + G_r F))."""
    es = error_system(simple, gains.reference)
    n = es.a.shape[0]
    kal = np.asarray(gains.kalman_gain, dtype=float).reshape(-1, 1)
    lq = np.asarray(gains.lq_gain, dtype=float).reshape(1, -1)
    if kal.shape[0] != n or lq.shape[1] != n:
        raise ValueError(f"gains: LQG gains of {kal.shape[0]} states, the error system of "
                         f"this vehicle has {n} (design them from the same vehicle file)")
    return {"p": p_loop(es, gains.p_gain).t, "lqg": lqg_loop(es, kal, lq)[0].t}


def controller_branches(gains: Design, name: str, omega: Array) -> tuple[CArray, CArray]:
    """(M_a, M_e): the rear command as the lockstep's controller computes it,
    c = −(M_a·a + M_e·ΔΨ̇) in z = e^(jωdt), a the rear angle the corners report. P: c = P·ΔΨ̇
    (M_a = 0, M_e = −P). LQG (``controllers.control_step``): c_k = −L ẑ_k,
    ẑ_k+1 = Ad ẑ_k + Bd (a_k, ΔΨ̇_k), so M = L (zI − Ad)⁻¹ Bd column by column."""
    if name == "p":
        return np.zeros(len(omega), dtype=complex), np.full(len(omega), -gains.p_gain,
                                                            dtype=complex)
    ad = np.asarray(gains.estimator_a, dtype=float)
    bd = np.asarray(gains.estimator_b, dtype=float)
    lq = np.asarray(gains.lq_gain, dtype=float)
    eye = np.eye(ad.shape[0])
    z = np.exp(1j * omega * gains.dt)
    resolvent = np.array([np.linalg.solve(zi * eye - ad, bd) for zi in z])  # (n_ω, n, 2)
    m = np.einsum("j,wjk->wk", lq, resolvent)
    return np.asarray(m[:, 0], dtype=complex), np.asarray(m[:, 1], dtype=complex)


def gain_margin(loop_gain: CArray, omega: Array) -> tuple[float, float]:
    """(factor, ω [rad/s]) by which the loop gain L(jω) can grow before the loop 1/(1 + L)
    goes unstable: 1/|L| where L crosses the negative real axis (smallest such); (inf, nan)
    if it never does on ``omega``."""
    im = loop_gain.imag
    best, where = math.inf, math.nan
    for i in np.flatnonzero(np.sign(im[:-1]) != np.sign(im[1:])):
        w = im[i] / (im[i] - im[i + 1])  # linear in log ω between the grid points
        value = loop_gain[i] + w * (loop_gain[i + 1] - loop_gain[i])
        if value.real < 0.0 and 1.0 / abs(value) < best:
            best = 1.0 / abs(value)
            where = float(np.exp(np.log(omega[i]) + w * (np.log(omega[i + 1])
                                                          - np.log(omega[i]))))
    return best, where


def unstable_poles(loop_gain: CArray) -> int:
    """Closed-loop poles of 1/(1 + L) outside the unit circle, by the Nyquist criterion for a
    stable open loop: minus the winding number of 1 + L(e^(jωdt)) about 0, ``loop_gain`` on
    a grid from near 0 to near the Nyquist frequency (the other half is its mirror)."""
    angle = np.unwrap(np.angle(1.0 + loop_gain))
    return -round(float(angle[-1] - angle[0]) / math.pi)


def lockstep_plant(params: VehicleParams, lin: LinearModel, omega: Array, *,
                   relaxed: bool) -> CArray:
    """δr → Ψ̇ as the lockstep samples it (reported rear angle of step k to Ψ̇ of the steps):
    the linear model, times a half step e^(−jω dt/2) where the corners compute F_y from the
    kinematic slip of step k and the chassis holds it over the step (no relaxation: the
    simple plant). With relaxation (σ > 0, the multibody plant) the corners' update of α,
    exact for α_kin of step k held over the step *before*, leads by that half step and
    cancels it (measured: docs/frequency.md)."""
    g = response(lin, "dr_yaw_rate", omega)
    if relaxed:
        return g
    return np.asarray(g * np.exp(-0.5j * omega * params.simulation.dt), dtype=complex)


def _margin(t_mag: Array, delta: CArray, omega: Array) -> dict[str, Any]:
    product = t_mag * np.abs(delta)
    i = int(np.argmax(product))
    margin = 1.0 / float(product[i])
    return {"margin": margin, "worst_rad_s": float(omega[i]),
            "worst_hz": float(omega[i] / (2.0 * math.pi)), "t_at_worst": float(t_mag[i]),
            "delta_at_worst": float(abs(delta[i])), "max_t": float(np.max(t_mag)),
            "stable": bool(margin > 1.0)}


@dataclass
class Robustness:
    """Everything of the robustness checks (also what the figure draws)."""

    omega: Array
    t: dict[str, Array]  # |T(jω)| per loop, continuous design loops
    delta: CArray  # Δ of δr → Ψ̇, multibody linear vs simple linear
    omega_lockstep: Array  # up to just below the exchange's Nyquist frequency
    t_lockstep: dict[str, Array]  # |T| of the loops as the lockstep closes them (simple)
    delta_lockstep: CArray  # Δ of the two plants as the lockstep samples them
    summary: dict[str, Any] = field(default_factory=dict)


def robustness_data(params: VehicleParams, gains: Design, *, simple: LinearModel | None = None,
                    multibody: LinearModel | None = None, omega: Array = OMEGA) -> Robustness:
    """The robustness checks of the P and LQG loops of ``gains`` (docs/frequency.md):

    - ``loops``: the thesis's test, eq. 7.5: T of the continuous design loops
      (``design.p_loop``, ``design.lqg_loop``) against Δ = (G_mb − G)/G of δr → Ψ̇.
    - ``lockstep``: the loops as the lockstep closes them: the rear actuator and exchange
      A(z) in the loop, the controllers discrete as ``controllers.control_step`` (the LQG
      estimator fed with the rear angle the corners report), each plant as the lockstep
      samples it (``lockstep_plant``). T of that loop on the simple plant against Δ of the
      multibody plant, and per plant the Nyquist count (poles outside the unit circle: exact
      for the linear loop) and the gain margin.
    """
    simple = simple or linearize(params)
    multibody = multibody or linearize_multibody(params)
    g = response(simple, "dr_yaw_rate", omega)
    g_mb = response(multibody, "dr_yaw_rate", omega)
    delta = (g_mb - g) / g
    t_mag = {name: np.abs(_frequency_response(t, omega))
             for name, t in _design_loops(gains, simple).items()}
    loops = {name: _margin(t_mag[name], delta, omega) for name in LOOPS}
    nyquist = math.pi / params.simulation.dt
    om_s = np.append(omega[omega < 0.999 * nyquist], 0.999 * nyquist)
    mb = params.multibody
    plants = {"simple": lockstep_plant(params, simple, om_s, relaxed=False),
              "multibody": lockstep_plant(params, multibody, om_s, relaxed=mb is not None
                                          and mb.relaxation_length > 0.0)}
    actuator = rear_actuator(params, om_s)
    d_s = (plants["multibody"] - plants["simple"]) / plants["simple"]
    lockstep: dict[str, dict[str, Any]] = {}
    t_lock: dict[str, Array] = {}
    for name in LOOPS:
        m_a, m_e = controller_branches(gains, name, om_s)
        nominal = (m_a + m_e * plants["simple"]) * actuator  # broken at the rear command
        t_lock[name] = np.abs(plants["simple"] * actuator * m_e / (1.0 + nominal))
        entry = _margin(t_lock[name], d_s, om_s)
        for plant, g_plant in plants.items():
            loop = (m_a + m_e * g_plant) * actuator
            factor, where = gain_margin(loop, om_s)
            poles = unstable_poles(loop)
            entry[plant] = {"gain_margin": factor, "gain_margin_hz": where / (2.0 * math.pi),
                            "unstable_poles": poles, "stable": poles == 0}
        lockstep[name] = entry
    summary: dict[str, Any] = {
        "transfer": "δr → Ψ̇ (= δr → ΔΨ̇), multiplicative Δ = (G_mb − G_simple)/G_simple",
        "test": "thesis eq. 7.5: |T(jω)|·|Δ(jω)| < 1 for all ω (margin = min 1/(|T||Δ|))",
        "omega_rad_s": [float(omega[0]), float(omega[-1])],
        "max_delta": float(np.max(np.abs(delta))),
        "loops": loops,
        "verdict": {name: _verdict(name, loops[name]) for name in LOOPS},
        "lockstep": lockstep,
        "verdict_lockstep": {name: _lockstep_verdict(name, lockstep[name]) for name in LOOPS},
        "p_gain_limit": {plant: gains.p_gain * lockstep["p"][plant]["gain_margin"]
                         for plant in plants},
    }
    summary["summary"] = "; ".join(_short_verdict(name, loops[name], lockstep[name])
                                   for name in LOOPS)
    return Robustness(omega, t_mag, delta, om_s, t_lock, d_s, summary)


def _verdict(name: str, m: dict[str, Any]) -> str:
    what = ("stable by |T||Δ| < 1" if m["stable"]
            else "not shown stable by |T||Δ| < 1 (a sufficient test only)")
    return (f"{name.upper()}: margin {m['margin']:.3f} (worst at {m['worst_rad_s']:.1f} rad/s "
            f"= {m['worst_hz']:.2f} Hz, |T| {m['t_at_worst']:.3f}, |Δ| "
            f"{m['delta_at_worst']:.3f}): {what}")


def _short_verdict(name: str, loop: dict[str, Any], lock: dict[str, Any]) -> str:
    """One loop in one clause: the thesis's test, then the lockstep loop on the multibody
    plant by the Nyquist count."""
    mb = lock["multibody"]
    state = "stable" if mb["stable"] else "UNSTABLE"
    gm = (f", gain margin {mb['gain_margin']:.2f} at {mb['gain_margin_hz']:.1f} Hz"
          if math.isfinite(mb["gain_margin"]) else "")
    test = "stable" if loop["stable"] else "not shown stable"
    return (f"{name.upper()} eq. 7.5 margin {loop['margin']:.2f} at {loop['worst_hz']:.1f} Hz "
            f"({test}), lockstep loop on the multibody plant {state}{gm}")


def _lockstep_verdict(name: str, m: dict[str, Any]) -> str:
    cells = []
    for plant in ("simple", "multibody"):
        e = m[plant]
        gm = (f"gain margin {e['gain_margin']:.3f} at {e['gain_margin_hz']:.2f} Hz"
              if math.isfinite(e["gain_margin"]) else "no phase crossover")
        state = "stable" if e["stable"] else f"UNSTABLE ({e['unstable_poles']} poles outside)"
        cells.append(f"{plant} plant {state}, {gm}")
    return f"{_verdict(name, m)}; Nyquist: " + "; ".join(cells)


def robustness(params: VehicleParams, gains: Design) -> dict[str, Any]:
    """The robustness verdicts of the P and LQG loops of ``gains`` (designed on the simple
    model) against the multibody plant (``robustness_data``): per loop the margin
    min 1/(|T||Δ|), the worst frequency and stable or not by that test — the thesis's test
    on the continuous loops (``loops``, ``verdict``) and the loops as the lockstep closes
    them, with the Nyquist verdict per plant (``lockstep``, ``verdict_lockstep``)."""
    return robustness_data(params, gains).summary


def robustness_lines(summary: dict[str, Any]) -> list[str]:
    """The verdicts as printed by ``acm-sim design --plant multibody`` (and ``evaluate``)."""
    lines = [f"robustness, thesis eq. 7.5 (continuous design loops; Δ of δr → Ψ̇, multibody "
             f"vs simple): {v}" for v in summary["verdict"].values()]
    lines += [f"robustness, loops as the lockstep closes them (actuator, exchange, discrete "
              f"controller): {v}" for v in summary["verdict_lockstep"].values()]
    limits = summary["p_gain_limit"]
    lines.append("P gain at the lockstep loop's stability limit: " + ", ".join(
        f"{plant} plant {value:.3f} s" for plant, value in limits.items()))
    return lines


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
