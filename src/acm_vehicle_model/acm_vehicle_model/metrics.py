"""Every run metric, defined once: ``acm-sim run --json``, bags, sweeps, bench and
``evaluate`` all call these functions on the recorded series (``series.COLUMNS``).

Angles in the results are degrees, rates °/s, lengths m. "Over the run" means every exchange
step recorded, step 0 included.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from .corners import CORNERS, Corner, axle_angle, corner_forces, corner_params
from .exchange import ChassisState
from .params import VehicleParams
from .rigid_body import to_wire
from .series import COL
from .tire import cornering_stiffness
from .vehicle import constants

Array = npt.NDArray[np.float64]

AXLES = (("front", ("fl", "fr")), ("rear", ("rl", "rr")))


def yaw_rate_peak_deg_s(r: Array) -> float:
    """Peak |Ψ̇| over the run [°/s] (true body yaw rate, not the gyro)."""
    return math.degrees(float(np.max(np.abs(r))))


def yaw_rate_error_rms_deg_s(r: Array, r_des: Array) -> float:
    """RMS over every exchange step of the true Ψ̇ minus Ψ̇des [°/s] (thesis eq. 7.2's
    reference; defined without a controller too)."""
    return math.degrees(float(np.sqrt(np.mean((r - r_des) ** 2))))


def rear_steer_peak_deg(rl: Array, rr: Array) -> float:
    """Peak over the run of max(|δ_rl|, |δ_rr|) [°]."""
    return math.degrees(float(max(np.max(np.abs(rl)), np.max(np.abs(rr)))))


def front_steer_peak_deg(fl: Array, fr: Array) -> float:
    """Peak |δf| over the run, δf the front axle's mean angle [°]."""
    return math.degrees(float(np.max(np.abs(axle_angle(fl, fr)))))


BETA_MIN_SPEED = 1.0  # [m/s]: below it the direction of motion, and β, is not defined


def beta_peak_deg(beta: Array, speed: Array | None = None) -> float:
    """Peak |β| over the run [°]; given the ``speed`` per row, over the rows moving at
    BETA_MIN_SPEED or more (a run that stops: 0 if it never moves)."""
    if speed is not None:
        beta = beta[speed >= BETA_MIN_SPEED]
        if beta.size == 0:
            return 0.0
    return math.degrees(float(np.max(np.abs(beta))))


def final_lateral_offset_m(y: Array) -> float:
    """Y of the last step [m]."""
    return float(y[-1])


def path_deviation_max_m(x: Array, y: Array, x_ref: Array, y_ref: Array) -> float:
    """Largest lateral distance [m] between a path and a reference path, at the same X."""
    inside = (x >= x_ref[0]) & (x <= x_ref[-1])
    return float(np.max(np.abs(y[inside] - np.interp(x[inside], x_ref, y_ref))))


def steady_state_yaw_gain(t: Array, r: Array, delta_f: Array) -> float | None:
    """Mean Ψ̇ over mean δf in the last second (the steady state of a step steer) [1/s];
    None without front steer."""
    final = t >= t[-1] - 1.0
    mean_df = float(np.mean(delta_f[final]))
    gain = float(np.mean(r[final]) / mean_df) if abs(mean_df) > 1e-9 else math.nan
    return gain if math.isfinite(gain) else None


def run_metrics(series: Array, r_des: Array) -> dict[str, float]:
    """The per-run figures of ``acm-sim run --json`` (and of every sweep row) from the
    recorded series and Ψ̇des per step."""
    col = series.T
    return {
        "yaw_rate_peak_deg_s": yaw_rate_peak_deg_s(col[COL["r"]]),
        "yaw_rate_error_rms_deg_s": yaw_rate_error_rms_deg_s(col[COL["r"]], r_des),
        "rear_steer_peak_deg": rear_steer_peak_deg(col[COL["rl_steer_angle"]],
                                                   col[COL["rr_steer_angle"]]),
        "beta_peak_deg": beta_peak_deg(col[COL["beta"]], np.hypot(col[COL["vx"]],
                                                                  col[COL["vy"]])),
        "front_steer_peak_deg": front_steer_peak_deg(col[COL["fl_steer_angle"]],
                                                     col[COL["fr_steer_angle"]]),
        "lateral_offset_m": final_lateral_offset_m(col[COL["Y"]]),
    }


def summary_metrics(series: Array, r_des: Array, mu: float) -> dict[str, object]:
    """``run_metrics`` and the steady-state gain and friction use: the figures of
    ``acm-sim run --json`` that every sweep row carries too (``linear_demand_peak``, which
    recomputes every step's slip in Python, only ``run`` and ``simulate`` give)."""
    col = series.T
    return {
        **run_metrics(series, r_des),
        "steady_state_yaw_gain": steady_state_yaw_gain(
            col[COL["t"]], col[COL["r"]],
            axle_angle(col[COL["fl_steer_angle"]], col[COL["fr_steer_angle"]])),
        "friction_use_peak": friction_use_peak(series, mu),
    }


STANDSTILL = 0.01  # [m/s]: a car this slow has stopped
MOVING = 1.0  # [m/s]: and one this fast was moving


def longitudinal_metrics(series: Array) -> dict[str, float]:
    """The free speed's figures of a run with the full corner (its series has the wheel
    columns): speeds at the start and end [km/h], the distance driven [m], the time it
    comes to a standstill after moving (NaN if it does not) and the braking's mean fully
    developed deceleration MFDD = (v_b² − v_e²)/(2 (s_e − s_b)) [m/s²] between 0.8 and 0.1
    of the top speed after which it falls there (UN R13-H, annex 4, with the top speed as the
    speed at the brake's onset; NaN if it never does)."""
    col = series.T
    t, vx = col[COL["t"]], col[COL["vx"]]
    if len(vx) == 0:
        return dict.fromkeys(("speed_start_kmh", "speed_final_kmh", "distance_m",
                              "standstill_s", "mfdd_m_s2"), math.nan)
    travelled = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(col[COL["X"]]),
                                                           np.diff(col[COL["Y"]])))])
    moved = np.flatnonzero(vx > MOVING)
    stopped = np.flatnonzero((vx <= STANDSTILL) & (np.arange(len(vx)) > moved[0])) \
        if len(moved) else np.zeros(0, dtype=np.int64)
    mfdd = math.nan
    top = int(np.argmax(vx))
    b = top + np.flatnonzero(vx[top:] <= 0.8 * vx[top])
    e = top + np.flatnonzero(vx[top:] <= 0.1 * vx[top])
    if vx[top] > MOVING and len(b) and len(e) and travelled[e[0]] > travelled[b[0]]:
        vb, ve = vx[b[0]], vx[e[0]]
        mfdd = float((vb * vb - ve * ve) / (2.0 * (travelled[e[0]] - travelled[b[0]])))
    return {"speed_start_kmh": float(vx[0] * 3.6), "speed_final_kmh": float(vx[-1] * 3.6),
            "distance_m": float(travelled[-1]),
            "standstill_s": float(t[stopped[0]]) if len(stopped) else math.nan,
            "mfdd_m_s2": mfdd}


def friction_use_peak(series: Array, mu: float) -> dict[str, float]:
    """Peak Σ|F_y| / (μ ΣF_N) per axle: the share of the available friction in use."""
    out: dict[str, float] = {}
    for axle, pair in AXLES:
        fy = sum(np.abs(series[:, COL[f"{c}_lateral_force"]]) for c in pair)
        fn = sum(series[:, COL[f"{c}_normal_force"]] for c in pair)
        out[axle] = float(np.max(fy / (mu * fn)))
    return out


def lateral_drift_m(x: Array, y: Array, x_from: float, x_to: float) -> float:
    """Y where the CG first reaches X = ``x_to`` minus Y where it first reaches ``x_from``
    [m] (the last step if the run ends first): the sideways drift over a stretch of road."""
    def y_at(x_mark: float) -> float:
        past = np.nonzero(x >= x_mark)[0]
        return float(y[past[0]] if len(past) else y[-1])
    return y_at(x_to) - y_at(x_from)


def roll_peak_deg(series: Array) -> float:
    """Peak |Φ| over the run [°]."""
    return math.degrees(float(np.max(np.abs(series[:, COL["roll"]]))))


def load_transfer_peak(series: Array) -> dict[str, float]:
    """Peak lateral load transfer per axle, |F_N,left − F_N,right| / (F_N,left + F_N,right)
    [-]: 0 level, 1 the inner wheel unloaded."""
    out: dict[str, float] = {}
    for axle, (left, right) in AXLES:
        fl, fr = series[:, COL[f"{left}_normal_force"]], series[:, COL[f"{right}_normal_force"]]
        out[axle] = float(np.max(np.abs(fl - fr) / (fl + fr)))
    return out


def corner_slip_angles(params: VehicleParams, states: Sequence[ChassisState],
                       angles: Array) -> Array:
    """α per state and corner (FL..RR) [rad] with the corner modules' own ``corner_forces``:
    ``states`` as the corners received them, ``angles`` (len(states), 4) their steer angles."""
    geoms = constants(params).corners
    packs = [corner_params(params, g) for g in geoms]
    out = np.empty((len(states), len(CORNERS)))
    for row, state in enumerate(states):
        for i, g in enumerate(geoms):
            out[row, i] = corner_forces(params, g, state, float(angles[row, i]),
                                        packs[i]).slip_angle
    return out


def slip_angles(series: Array, params: VehicleParams) -> Array:
    """α per step and corner (FL..RR) [rad] of a recorded series."""
    x = series[:, COL["X"]:COL["r"] + 1]
    states = [to_wire(k, tuple(row.tolist())) for k, row in enumerate(x)]
    angles = series[:, [COL[f"{c.label}_steer_angle"] for c in CORNERS]]
    return corner_slip_angles(params, states, angles)


def linear_demand_peak(series: Array, params: VehicleParams, mu: float) -> dict[str, float]:
    """Peak Σ K|α| / (μ ΣF_N) per axle: the force a linear tire would need for the slip it
    runs at, over what friction allows. Above 1 the slip asks for more than μ·F_N: the axle
    is at its friction limit (its force saturates on the Magic-Formula curve)."""
    alpha = slip_angles(series, params)
    out: dict[str, float] = {}
    for axle, pair in AXLES:
        need = np.zeros(len(alpha))
        fn_sum = np.zeros(len(alpha))
        for c in pair:
            i = Corner.parse(c)
            fn = series[:, COL[f"{c}_normal_force"]]
            stiffness = np.array([cornering_stiffness(params.tire, f) for f in fn])
            need += stiffness * np.abs(alpha[:, i])
            fn_sum += fn
        out[axle] = float(np.max(need / (mu * fn_sum)))
    return out


# The thesis's evaluation (section 7.4): key, table header.
EVALUATION_COLUMNS = (
    ("yaw_rate_peak_deg_s", "peak Ψ̇ °/s"), ("yaw_rate_error_rms_deg_s", "RMS ΔΨ̇ °/s"),
    ("beta_peak_deg", "peak |β| °"), ("rear_steer_peak_deg", "peak |δr| °"),
    ("path_deviation_max_m", "path dev m"), ("final_y_m", "final Y m"))


def evaluation_metrics(r: Array, r_des: Array, beta: Array, rl: Array, rr: Array, x: Array,
                       y: Array, reference: tuple[Array, Array] | None) -> dict[str, float]:
    """The evaluation row of one run; ``reference``: the (X, Y) path deviations are
    measured against (none for the reference run itself)."""
    return {
        "yaw_rate_peak_deg_s": yaw_rate_peak_deg_s(r),
        "yaw_rate_error_rms_deg_s": yaw_rate_error_rms_deg_s(r, r_des),
        "beta_peak_deg": beta_peak_deg(beta),
        "rear_steer_peak_deg": rear_steer_peak_deg(rl, rr),
        "path_deviation_max_m": 0.0 if reference is None else path_deviation_max_m(
            x, y, *reference),
        "final_y_m": final_lateral_offset_m(y),
    }
