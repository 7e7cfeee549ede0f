"""Control design on the linearised model (thesis sections 7.1–7.3).

Signs. ΔΨ̇ = Ψ̇ − Ψ̇des and Δβ = β − 0 (actual minus desired, as in the thesis's extended
error system). Every controller is written as δr = −F(s)·ΔΨ̇, so that with G_r(s) the
transfer from δr to ΔΨ̇ the loop gives S = 1 / (1 + G_r·F) and T = 1 − S (eq. 7.4, 7.12).
Our δr > 0 points the rear wheels left (same as the front); the thesis's rear angle has the
opposite sign, so its G_sys = −G_r has a positive DC gain (≈ 8, Fig. 7.3) and its P law
δr = P·ΔΨ̇ (P > 0) is F = −P here: δr = P·(Ψ̇ − Ψ̇des) in our signs.

LQG (7.3): the extended error system z = (x_vehicle, Ψ̇des) with input δr and outputs
(Δβ, ΔΨ̇); Kalman gain K = lqe(A, N, C_ΔΨ̇, R1, R2) with N a column of ones (δf's effect is
modelled as process noise, eq. 7.7), LQ gain L = lqry(sys, Q1, Q2); controller
dẑ/dt = (A − K C) ẑ + B δr + K ΔΨ̇, δr = −L ẑ (eq. 7.8).

Discretisation: the estimator is discretised by zero-order hold at the controller period with
inputs (δr, ΔΨ̇) — δr being the rear-wheel angle actually applied (measured by the rear corner
modules), so an inactive controller keeps tracking and a handover is bumpless.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.reference_model import (
    ReferenceParams,
    axle_cornering_stiffnesses,
    reference_for,
)

from .gains import Design, Feedforward, HinfGains, HinfWeights, LqgWeights
from .linearize import LinearModel, linearize

Array = NDArray[np.float64]
__all__ = ["Design", "LqgWeights", "design", "error_system", "feedforward", "hinf", "lqg_gains",
           "lqry", "zoh"]

# The 4WS law's design values (docs/control.md#four-wheel-steering-4ws): the yaw-rate feedback to
# the front [s]; the cornering stiffnesses its inverse uses, × the nominal (static-load)
# ones — the tires' secant stiffness over the lane change is lower (load transfer on the
# degressive tire, saturation on ice), tuned on the in-process lane change, dry and ice;
# the correction's bound, the 0.5°.
FRONT_FEEDBACK = 1.0
STIFFNESS_FACTOR = 0.9
MAX_CORRECTION = math.radians(0.5)


@dataclass(frozen=True)
class ErrorSystem:
    """Extended error system; state z = (x_min, Ψ̇des)."""

    a: Array
    b_r: Array  # δr column
    b_f: Array  # δf column
    c: Array  # rows: Δβ, ΔΨ̇

    def tf(self, output: int, inp: str) -> control.TransferFunction:
        b = self.b_r if inp == "r" else self.b_f
        return control.ss2tf(control.ss(self.a, b, self.c[output:output + 1], 0.0))


def error_system(lin: LinearModel, ref: ReferenceParams) -> ErrorSystem:
    m = lin.minimal
    n = m.nstates
    a = np.zeros((n + 1, n + 1))
    a[:n, :n] = m.A
    a[n, n] = -1.0 / ref.tau_r
    b_f = np.concatenate([np.asarray(m.B)[:, 0], [ref.kr / ref.tau_r]]).reshape(-1, 1)
    b_r = np.concatenate([np.asarray(m.B)[:, 1], [0.0]]).reshape(-1, 1)
    c = np.zeros((2, n + 1))
    c[0, :n] = np.asarray(m.C)[0]
    c[1, :n] = np.asarray(m.C)[1]
    c[1, n] = -1.0
    return ErrorSystem(a, b_r, b_f, c)


def lqry(sys: control.StateSpace, q: Array, r: Array) -> Array:
    """MATLAB's lqry (output weighting), which python-control lacks: minimise ∫ yᵀQy + uᵀRu.

    With y = Cx + Du it is lqr with Q_x = CᵀQC, R_u = R + DᵀQD and cross term N = CᵀQD.
    """
    c, d = np.asarray(sys.C), np.asarray(sys.D)
    gain, _, _ = control.lqr(sys.A, sys.B, c.T @ q @ c, r + d.T @ q @ d, c.T @ q @ d)
    return np.asarray(gain, dtype=float)


def lqg_gains(es: ErrorSystem, w: LqgWeights) -> tuple[Array, Array]:
    """(K, L): Kalman gain measuring ΔΨ̇ only, and the LQ output-weighting gain."""
    n = es.a.shape[0]
    c_meas = es.c[1:2]
    kal, _, _ = control.lqe(es.a, np.ones((n, 1)), c_meas, w.r1 * np.eye(1), w.r2 * np.eye(1))
    sys = control.ss(es.a, es.b_r, es.c, np.zeros((2, 1)))
    lq = lqry(sys, np.diag([w.q_beta, w.q_yaw]), w.r_input * np.eye(1))
    return np.asarray(kal, dtype=float), lq


def zoh(a: Array, b: Array, dt: float) -> tuple[Array, Array]:
    """Exact zero-order-hold discretisation via the augmented matrix exponential."""
    n, m = a.shape[0], b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a
    aug[:n, n:] = b
    e = expm(aug * dt)
    return e[:n, :n], e[:n, n:]


def feedforward(params: VehicleParams, ref: ReferenceParams, *,
                front_feedback: float = FRONT_FEEDBACK,
                stiffness_factor: float = STIFFNESS_FACTOR,
                max_correction: float = MAX_CORRECTION) -> Feedforward:
    """The single-track model's inverse for β ≡ 0, Ψ̇ = r (Ackermann's decoupling target).

    With vy ≡ 0 the model m(v̇y + v·r) = F_f + F_r, I_z·ṙ = a·F_f − b·F_r gives the axle forces
    F_f = (b·m·v·r + I_z·ṙ)/L, F_r = (a·m·v·r − I_z·ṙ)/L, and with F = C·α, α_f = δf − a·r/v,
    α_r = δr + b·r/v the road-wheel angles δf = F_f/C_f + a·r/v, δr = F_r/C_r − b·r/v.
    The ``ff`` ratio is their steady state (ṙ = 0) at the nominal stiffnesses.
    """
    for name, value in (("front_feedback", front_feedback),
                        ("stiffness_factor", stiffness_factor),
                        ("max_correction", max_correction)):
        if not (math.isfinite(value) and value >= 0.0) or (name != "front_feedback"
                                                           and value == 0.0):
            raise ValueError(f"{name}: must be {'>= 0' if name == 'front_feedback' else '> 0'},"
                             f" got {value!r}")
    body, v = params.body, params.simulation.speed
    m, iz, a, b, length = (body.mass, body.inertia_zz, body.cg_to_front_axle,
                           body.cg_to_rear_axle, body.wheelbase)
    c_f, c_r = axle_cornering_stiffnesses(params)

    def axles(k: float) -> tuple[float, float, float, float]:
        return (a * m * v / (length * k * c_r) - b / v, -iz / (length * k * c_r),
                b * m * v / (length * k * c_f) + a / v, iz / (length * k * c_f))

    rear_r, rear_rdot, front_r, front_rdot = axles(stiffness_factor)
    nominal = axles(1.0)
    return Feedforward(rear_r=rear_r, rear_rdot=rear_rdot, front_r=front_r,
                       front_rdot=front_rdot, front_feedback=front_feedback,
                       ratio=nominal[0] / nominal[2], tau_r=ref.tau_r,
                       max_correction=max_correction, stiffness_factor=stiffness_factor)


def hinf(es: ErrorSystem, dt: float, weights: HinfWeights | None = None) -> HinfGains:
    """Mixed-sensitivity H∞ synthesis (python-control ``mixsyn``, slycot) on G_r: δr → ΔΨ̇
    of the error system, weights ``HinfWeights``; the controller K (δr = −K·ΔΨ̇: augw's
    measurement is −ΔΨ̇) discretised by Tustin at ``dt``."""
    w = weights or HinfWeights()
    g = control.ss(control.minreal(es.tf(1, "r"), verbose=False))
    w1 = control.tf([1.0 / w.peak, w.bandwidth], [1.0, w.bandwidth * w.low_frequency_error])
    w2 = control.ss([], [], [], [[w.effort]])
    with warnings.catch_warnings():  # python-control's own augw still calls connect()
        warnings.filterwarnings("ignore", message="connect", category=FutureWarning)
        k, _, info = control.mixsyn(g, w1, w2, None)
    kd = control.sample_system(k, dt, "tustin")
    return HinfGains(a=np.asarray(kd.A).tolist(), b=np.asarray(kd.B)[:, 0].tolist(),
                     c=np.asarray(kd.C)[0].tolist(), d=float(np.asarray(kd.D)[0, 0]),
                     gamma=float(info[0]), weights=w)


def needs_hinf(controllers: Iterable[str]) -> bool:
    return "hinf" in controllers


def design(params: VehicleParams, *, ref: ReferenceParams | None = None, p_gain: float = 1.3,
           weights: LqgWeights | None = None, lin: LinearModel | None = None,
           with_hinf: bool = False) -> Design:
    """Every controller's gains at the speed of ``params``; the H∞ synthesis (≈ 0.5 s, 30× the
    rest) only ``with_hinf`` (``needs_hinf``: a run with the hinf controller)."""
    ref = ref or reference_for(params)
    weights = weights or LqgWeights()
    if not (math.isfinite(p_gain) and p_gain >= 0.0):
        raise ValueError(f"p_gain: must be >= 0 s, got {p_gain!r}")
    lin = lin or linearize(params)
    es = error_system(lin, ref)
    kal, lq = lqg_gains(es, weights)
    c_meas = es.c[1:2]
    est_a = es.a - kal @ c_meas
    est_b = np.hstack([es.b_r, kal])
    ad, bd = zoh(est_a, est_b, params.simulation.dt)
    beta_row = es.c[0]
    return Design(
        dt=params.simulation.dt,
        reference=ref,
        p_gain=p_gain,
        weights=weights,
        kalman_gain=kal.ravel().tolist(),
        lq_gain=lq.ravel().tolist(),
        estimator_a=ad.tolist(),
        estimator_b=bd.tolist(),
        beta_row=beta_row.tolist(),
        poles=[[float(p.real), float(p.imag)] for p in lin.minimal.poles()],
        dc_gain_yaw=lin.dc_gain_yaw,
        feedforward=feedforward(params, ref),
        hinf=hinf(es, params.simulation.dt) if with_hinf else None,
    )


# --- frequency-domain characteristics (Figs. 7.3, 7.4, 7.8–7.10) -----------------------------

@dataclass(frozen=True)
class Loop:
    s: control.TransferFunction  # δf-disturbance w -> ΔΨ̇ sensitivity
    t: control.TransferFunction


def p_loop(es: ErrorSystem, p_gain: float) -> Loop:
    g_r = es.tf(1, "r")
    f = control.tf([-p_gain], [1.0])
    s = control.feedback(1, g_r * f)
    return Loop(s, 1 - s)


def lqg_controller_tf(es: ErrorSystem, kal: Array, lq: Array) -> control.TransferFunction:
    """F(s) from ΔΨ̇ to −δr of the continuous LQG controller (δr = −F ΔΨ̇)."""
    c_meas = es.c[1:2]
    a = es.a - kal @ c_meas - es.b_r @ lq
    return control.ss2tf(control.ss(a, kal, lq, 0.0))


def lqg_loop(es: ErrorSystem, kal: Array, lq: Array) -> tuple[Loop, control.TransferFunction,
                                                                control.TransferFunction]:
    """(S, T) of the LQG loop and the improvement ratios S1/Gw1 (Δβ), S2/Gw2 (ΔΨ̇)."""
    f = lqg_controller_tf(es, kal, lq)
    g_r1, g_r2 = es.tf(0, "r"), es.tf(1, "r")
    g_w1, g_w2 = es.tf(0, "f"), es.tf(1, "f")
    s = control.feedback(1, g_r2 * f)
    s1 = g_w1 - g_r1 * f * g_w2 * s  # eq. 7.11
    ratio_beta = control.minreal(s1 / g_w1, verbose=False)
    return Loop(s, 1 - s), ratio_beta, control.minreal(s, verbose=False)  # S2/Gw2 = S (7.12)


def model_error_margin(loop: Loop, omega: Array) -> float:
    """min over ω of 1/|T(iω)| (eq. 7.5): the relative model error the loop tolerates."""
    mag = np.abs(control.frequency_response(loop.t, omega).complex).ravel()
    return float(1.0 / np.max(mag))
