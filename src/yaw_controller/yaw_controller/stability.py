"""Stability control with every actuator of the corner (docs/control.md#stability-control):
the friction-bounded reference, the vehicle's friction and body-slip estimates, the
corrective yaw moment, and its allocation over the four wheel torques for ESC (braking),
torque vectoring (the motors) and integrated chassis control (both, with four-wheel steering).

Pure kernels on float64 vectors, called by ``controllers.controller_step`` in the node, the
compiled engine and the cores alike. Layouts: the constants ``stability_vector`` (V_*), one
row per corner of inputs (C_*), the controller memory's S_* of ``controllers``.

Sources: the bounds |Ψ̇des| ≤ 0.85·μ̂·g/vx and |β| ≤ atan(0.02·μ̂·g) are Rajamani, *Vehicle
Dynamics and Control* (2nd ed., 2012), sec. 8.5 (eqs. 8.13 and 8.16, after van Zanten's Bosch
VDC); the moment law and the activation thresholds follow TUMFTM's tam-stability-control
(Apache-2.0, esc.cpp: M = I_z·(k_r·e_r + k_β·e_β), on/off thresholds on the yaw-rate error);
the allocation is the constrained least squares of Jonasson, Andreasson and Jacobson's corner
allocation for the ACM (KTH, 2006–2010), here over the wheel torques with each corner's
friction (μ̂·F_N on its longitudinal force; the steering's stiffness falls with the friction
used), its actuators' limits and rates as bounds.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from acm_vehicle_model.corners import CORNERS, corner_geometry
from acm_vehicle_model.drive import motor_limit
from acm_vehicle_model.jit import kernel
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.tire import mf_cornering_stiffness

from .allocation import box_qp

Array = npt.NDArray[np.float64]

# The laws of this module (``controllers`` numbers the thesis's 0–4).
ESC_LAW, TV_LAW, ICC_LAW = 5, 6, 7
STABILITY_LAWS = (ESC_LAW, TV_LAW, ICC_LAW)

# Per corner and step, what the corner state reports and the driver asks (C_* columns).
C_STEER, C_FX, C_FY, C_FN, C_MU, C_HEALTH, C_OMEGA, C_REQUEST = range(8)
N_CORNER_IN = 8
# health bits (acm_corner_modules.faults: the corner's own; this package does not import it)
H_DRIVE_LOST, H_BRAKE_LOST = 4, 8

# Constants (``stability_vector``): the vehicle, then the tuning.
(V_MASS, V_IZ, V_G, V_RL, V_MOTOR, V_POWER, V_TORQUE_STEP, V_SPEED, V_MU_GIVEN, V_BOUNDED,
 V_RATE_FACTOR, V_BETA_FACTOR, V_K_R, V_K_BETA, V_R_ON, V_R_OFF, V_BETA_TAU, V_V_MIN,
 V_W_MOMENT, V_EPSILON) = range(20)
V_X, V_Y, V_BRAKE = 20, 24, 28  # four each: corner positions from the CG, brake limits
# ICC's steering: the tire's cornering stiffness (p_Ky1, p_Ky2, Fz0), the front's authority
# beyond the 4WS command and both axles' steps per exchange step, the rear's range.
V_KY1, V_KY2, V_FZ0, V_FRONT_MAX, V_FRONT_STEP, V_REAR_MAX, V_REAR_STEP = range(32, 39)
V_K_HEADING, V_HEADING_MAX = 39, 40  # ICC's gain on the heading error and its bound
V_K_D, V_D_TAU = 41, 42  # the yaw-rate error's derivative gain and its filter
N_STABILITY = 43

# Tuning (docs/control.md#stability-control has each one's reason).
RATE_FACTOR = 0.85  # Rajamani eq. 8.13
BETA_FACTOR = 0.02  # [s²/m] Rajamani eq. 8.16: β_max = atan(0.02·μ·g)
K_YAW = 8.0  # [1/s] the yaw-rate error's gain (TUMFTM's kp)
K_BETA = 25.0  # [1/s²] the body slip's excess (TUMFTM's)
K_D = 0.6  # [-] the yaw-rate error's rate (TUMFTM's kd)
DERIVATIVE_TAU = 0.02  # [s] its filter
YAW_ON, YAW_OFF = 0.04, 0.026  # [rad/s] ESC's activation hysteresis (TUMFTM at 25 m/s)
BETA_LEAK = 2.0  # [s] the kinematic β estimate's washout
MIN_SPEED = 5.0  # [m/s] below it ESC does not act (the fade takes the rest away)
W_MOMENT = 1.0  # [1/m²] weight of the yaw moment in the allocation (forces scaled by m·g/4)
EPSILON = 1e-3  # the torques' own weight: the least change that gives the moment
# The total longitudinal force's weight, per law: ESC trades deceleration for yaw moment
# (a brake makes the moment), torque vectoring keeps it (its definition), ICC keeps the
# driver's.
W_FORCE_ESC, W_FORCE_TV, W_FORCE_ICC = 1e-2, 1e2, 1.0
MAX_ITERATIONS = 16
# ICC (``allocate_icc``): the front's steering authority beyond the driver's δf and the 4WS
# law's Δδf, the steering's share of each actuator's rate, the weights of the lateral force
# kept and of the steering offsets (scaled: the forces by m·g/4, the angles by STEER_SCALE).
ICC_FRONT_MAX = math.radians(3.0)
ICC_RATE_SHARE = 0.5
W_LATERAL = 1.0
W_STEER = 1e-2
STEER_SCALE = math.radians(1.0)
# ICC's heading error (∫ΔΨ̇): with K_YAW a critically damped error, s² + k_r s + k_ψ; its
# integral held within ±HEADING_MAX (anti-windup)
K_HEADING = K_YAW * K_YAW / 4.0  # [1/s²]
HEADING_MAX = math.radians(10.0)


def stability_vector(params: VehicleParams, *, bounded: bool = False,
                     friction: float = math.nan) -> Array:
    """The constants of the stability laws for ``params`` (and the bounded reference of any
    law: ``bounded``; ``friction`` a given μ̂ instead of the corners' estimate)."""
    body, env = params.body, params.environment
    v = np.zeros(N_STABILITY)
    v[V_MASS], v[V_IZ], v[V_G] = body.mass, body.inertia_zz, env.gravity
    v[V_SPEED] = params.simulation.speed
    v[V_MU_GIVEN] = friction
    v[V_BOUNDED] = 1.0 if bounded else 0.0
    v[V_RATE_FACTOR], v[V_BETA_FACTOR] = RATE_FACTOR, BETA_FACTOR
    v[V_K_R], v[V_K_BETA], v[V_R_ON], v[V_R_OFF] = K_YAW, K_BETA, YAW_ON, YAW_OFF
    v[V_BETA_TAU], v[V_V_MIN], v[V_W_MOMENT], v[V_EPSILON] = (BETA_LEAK, MIN_SPEED, W_MOMENT,
                                                              EPSILON)
    for i, corner in enumerate(CORNERS):
        g = corner_geometry(params, corner)
        v[V_X + i], v[V_Y + i] = g.position[0], g.position[1]
    if params.wheel is not None and params.motor is not None and params.brake is not None:
        brake, motor = params.brake, params.motor
        v[V_RL] = params.wheel.loaded_radius
        v[V_MOTOR], v[V_POWER] = motor.max_torque, motor.max_power
        v[V_BRAKE:V_BRAKE + 4] = (brake.max_torque_front, brake.max_torque_front,
                                  brake.max_torque_rear, brake.max_torque_rear)
        # a torque moves no faster than its slower actuator (the brake's rate)
        v[V_TORQUE_STEP] = min(brake.max_rate, motor.max_rate) * params.simulation.dt
    tire, dt = params.tire, params.simulation.dt
    v[V_KY1], v[V_KY2], v[V_FZ0] = (tire.cornering_stiffness_factor,
                                    tire.cornering_stiffness_load_factor, tire.nominal_load)
    v[V_FRONT_MAX] = ICC_FRONT_MAX
    v[V_FRONT_STEP] = ICC_RATE_SHARE * params.actuator_front.max_rate * dt
    v[V_REAR_MAX] = params.actuator_rear.max_angle
    v[V_REAR_STEP] = ICC_RATE_SHARE * params.actuator_rear.max_rate * dt
    v[V_K_HEADING], v[V_HEADING_MAX] = K_HEADING, HEADING_MAX
    v[V_K_D], v[V_D_TAU] = K_D, DERIVATIVE_TAU
    return v


@kernel
def vehicle_friction(v: Array, ci: Array) -> float:
    """μ̂ of the car: the given one, else the corners' estimates weighted by their loads
    (the friction that carries the car's forces; a μ-split gives its mean), corners that
    report a lost drive and brake or no estimate (held speed) left out; NaN if none."""
    if not math.isnan(v[V_MU_GIVEN]):
        return float(v[V_MU_GIVEN])
    num = den = 0.0
    for i in range(4):
        if gone(ci[i, C_HEALTH]):
            continue
        mu, fn = ci[i, C_MU], ci[i, C_FN]
        if math.isfinite(mu) and fn > 0.0:
            num += mu * fn
            den += fn
    return num / den if den > 0.0 else math.nan


@kernel
def gone(health: float) -> bool:
    """Whether a corner's health bits say it lost both its drive and its brake."""
    h = int(health)
    return (h & H_DRIVE_LOST) != 0 and (h & H_BRAKE_LOST) != 0


@kernel
def corner_limits(v: Array, ci: Array, i: int, mu_car: float
                  ) -> tuple[float, float, float]:
    """(the friction μ̂·F_N [N], the motor's torque at the wheel's spin, the brake's
    [N·m]) of corner ``i``: a lost drive or brake gives 0, a corner without its own μ̂
    the car's (inf if neither)."""
    h = int(ci[i, C_HEALTH])
    motor = motor_limit(ci[i, C_OMEGA], v[V_MOTOR], v[V_POWER]) if (
        h & H_DRIVE_LOST) == 0 else 0.0
    brake = v[V_BRAKE + i] if (h & H_BRAKE_LOST) == 0 else 0.0
    mu = ci[i, C_MU] if math.isfinite(ci[i, C_MU]) else mu_car
    room = mu * max(ci[i, C_FN], 0.0) if math.isfinite(mu) else math.inf
    return room, motor, brake


@kernel
def lateral_force(ci: Array) -> float:
    """The corners' forces in the body's y [N] (each along and across its wheel)."""
    total = 0.0
    for i in range(4):
        d = ci[i, C_STEER]
        total += ci[i, C_FX] * math.sin(d) + ci[i, C_FY] * math.cos(d)
    return total


@kernel
def rate_bound(v: Array, mu: float, speed: float) -> float:
    """Rajamani's bound on the reference yaw rate, 0.85·μ̂·g/vx [rad/s] (inf without μ̂)."""
    if math.isnan(mu):
        return math.inf
    return float(v[V_RATE_FACTOR] * mu * v[V_G] / max(speed, v[V_V_MIN]))


@kernel
def beta_bound(v: Array, mu: float) -> float:
    """Rajamani's body-slip bound atan(0.02·μ̂·g) [rad] (inf without μ̂)."""
    if math.isnan(mu):
        return math.inf
    return math.atan(v[V_BETA_FACTOR] * mu * v[V_G])


@kernel
def beta_update(v: Array, ci: Array, beta: float, yaw_rate: float, speed: float,
                dt: float) -> float:
    """The kinematic body-slip estimate one step on: β̇ = a_y/v − Ψ̇ − β/τ, a_y the corners'
    forces in the body's y over the mass (what an accelerometer reads on a level road),
    washed out over τ (``BETA_LEAK``) against the integration's drift."""
    ay = lateral_force(ci) / v[V_MASS]
    speed = max(speed, v[V_V_MIN])
    return float(beta + dt * (ay / speed - yaw_rate - beta / v[V_BETA_TAU]))


@kernel
def yaw_moment(v: Array, error: float, error_rate: float, beta: float,
               beta_max: float) -> tuple[float, float]:
    """(M_z [N·m], the body slip's excess over its bound [rad]): M_z = I_z·(−k_r·ΔΨ̇ −
    k_d·dΔΨ̇/dt + k_β·(β̂ − clamp(β̂, ±β_max))) — a yaw rate above the reference, one
    running away from it and a slip beyond the bound all turn the car back (ISO 8855:
    M_z > 0 turns left)."""
    excess = beta - max(-beta_max, min(beta_max, beta))
    return v[V_IZ] * (-v[V_K_R] * error - v[V_K_D] * error_rate
                      + v[V_K_BETA] * excess), excess


@kernel
def error_rate(v: Array, rate: float, error: float, last: float, dt: float) -> float:
    """dΔΨ̇/dt through a first-order filter of time constant ``DERIVATIVE_TAU`` (``rate``
    the last value, ``last`` the last error; NaN: none yet)."""
    if math.isnan(last):
        return 0.0
    a = math.exp(-dt / v[V_D_TAU])
    return float(a * rate + (1.0 - a) * (error - last) / dt)


@kernel
def esc_engaged(v: Array, active: bool, error: float, excess: float, speed: float) -> bool:
    """ESC's activation with hysteresis: on when |ΔΨ̇| passes YAW_ON or the slip its bound,
    off once |ΔΨ̇| is below YAW_OFF with the slip inside it; never below MIN_SPEED."""
    if speed < v[V_V_MIN]:
        return False
    if active:
        return not (abs(error) < v[V_R_OFF] and excess == 0.0)
    return abs(error) > v[V_R_ON] or excess != 0.0


@kernel
def allocate(law: int, v: Array, ci: Array, moment: float, last: Array, out: Array,
             oversteer: bool = True) -> int:
    """The wheel-torque changes ``out`` [N·m] (added to the driver's requests) that make the
    yaw moment ``moment`` [N·m], by constrained least squares over the four longitudinal
    tire forces d_i (``box_qp``; ``last``, the torques in force, is its warm start):

        min  w_m (Σ a_i d_i − ΔM*)² + w_x (Σ cos δ_i d_i − ΔF_x*)² + ε Σ d_i²

    a_i = x_i sin δ_i − y_i cos δ_i the arm of a force along wheel i. Bounds per corner: the
    tire's friction |F_x| ≤ μ̂ F_N (a laterally loaded tire gives way sideways as it brakes),
    the actuators (ESC: brakes, drive cut at most to zero; torque vectoring: the motors'
    spare torque), the torque's rate per step; a corner without drive and brake stays at 0.
    In understeer (not ``oversteer``) ESC brakes the rear only — braking the front would take
    lateral force from the axle that already has too little (van Zanten's ESP logic,
    Rajamani sec. 8.4); in oversteer any wheel. Returns the solver's iterations."""
    rl = v[V_RL]
    f_ref = v[V_MASS] * v[V_G] / 4.0
    mu_car = vehicle_friction(v, ci)
    a = np.empty(4)
    c = np.empty(4)
    lo = np.empty(4)
    hi = np.empty(4)
    for i in range(4):
        d = ci[i, C_STEER]
        a[i] = v[V_X + i] * math.sin(d) - v[V_Y + i] * math.cos(d)
        c[i] = math.cos(d)
        request = ci[i, C_REQUEST] / rl  # the driver's force at this corner [N]
        room, motor, brake = corner_limits(v, ci, i, mu_car)
        if law == ESC_LAW:
            upper, lower = max(request, 0.0), -brake / rl
        else:  # torque vectoring: the motor's spare torque (none if it is lost)
            spare = max(motor - abs(request) * rl, 0.0) / rl
            upper, lower = request + spare, request - spare
        upper = min(upper, room)
        lower = max(lower, -room)
        if law == ESC_LAW and not oversteer and i < 2:
            upper = lower = request  # ESC brakes the front in oversteer, the rear else
        step = v[V_TORQUE_STEP]
        lo[i] = max(lower - request, (last[i] - step) / rl) / f_ref
        hi[i] = min(upper - request, (last[i] + step) / rl) / f_ref
        if gone(ci[i, C_HEALTH]):
            lo[i] = hi[i] = 0.0
    w_m, eps = v[V_W_MOMENT], v[V_EPSILON]
    w_x = W_FORCE_ESC if law == ESC_LAW else W_FORCE_TV
    h_mat = np.empty((4, 4))
    f = np.empty(4)
    tm = moment / f_ref  # (the total force's target: no change)
    for i in range(4):
        for j in range(4):
            h_mat[i, j] = w_m * a[i] * a[j] + w_x * c[i] * c[j]
        h_mat[i, i] += eps
        f[i] = -(w_m * tm * a[i])
    u = np.empty(4)
    for i in range(4):
        u[i] = last[i] / (rl * f_ref)
    iterations = box_qp(h_mat, f, lo, hi, u, MAX_ITERATIONS)
    for i in range(4):
        out[i] = u[i] * f_ref * rl
    return iterations


@kernel
def release(v: Array, last: Array, out: Array) -> None:
    """Torque changes returning to zero at the actuators' rate (an inactive ESC, a law
    without torques after a handover from one with them)."""
    step = v[V_TORQUE_STEP]
    for i in range(4):
        out[i] = max(-step, min(step, 0.0 - last[i])) + last[i]


@kernel
def allocate_icc(v: Array, ci: Array, moment: float, lateral: float, last: Array,
                 steer: Array, rear_base: float, out: Array) -> int:
    """ICC's allocation: the four longitudinal tire forces F_i and a steering offset per
    axle (s_f on the front's Δδf, s_r on the rear's δr, beyond the 4WS law's) that give the
    car the total yaw moment ``moment`` and lateral force ``lateral`` [N] and the driver's
    longitudinal force, by constrained least squares (``box_qp``, warm-started from the
    torques in force ``last`` and the offsets ``steer``, which it updates):

        min  w_m (M(u) − M*)² + w_y (F_y(u) − F_y*)² + w_x (F_x(u) − F_x*)²
             + ε Σ (F_i − F_i*)² + w_s (s_f² + s_r²)

    with the forces as measured and linear in u: M(u) = Σ a_i F_i + Σ b_i (F_y,i + C_i Δs_i),
    a_i = x_i sin δ_i − y_i cos δ_i, b_i = x_i cos δ_i + y_i sin δ_i, C_i the tire's
    cornering stiffness at its load, reduced by its friction used (1 − |F|/μ̂F_N), Δs_i the
    offset's change on its axle; F_i* the driver's request held to the tire's friction,
    F_x* their sum. Bounds: each corner's friction μ̂ F_N and actuators, the torque's and
    the steering's rates per step, the front's authority, the rear's range around
    ``rear_base`` (the 4WS command); a corner without drive and brake is held at 0 and out
    of the steering (its lateral force is what its tire gives). Returns the iterations."""
    rl = v[V_RL]
    f_ref = v[V_MASS] * v[V_G] / 4.0
    mu_car = vehicle_friction(v, ci)
    n = 6
    a_m = np.zeros(n)  # rows of M(u), F_y(u), F_x(u) in the scaled u
    a_y = np.zeros(n)
    a_x = np.zeros(n)
    lo = np.empty(n)
    hi = np.empty(n)
    pref = np.zeros(n)
    m0 = y0 = x0 = 0.0  # the parts that do not move with u
    target_x = 0.0  # the driver's force along the wheels, plus the lateral forces' drag
    driving = ci[0, C_REQUEST] + ci[1, C_REQUEST] + ci[2, C_REQUEST] + ci[3, C_REQUEST] > 0.0
    for i in range(4):
        d = ci[i, C_STEER]
        sd, cd = math.sin(d), math.cos(d)
        fy, fn = ci[i, C_FY], max(ci[i, C_FN], 0.0)
        dead = gone(ci[i, C_HEALTH])
        room, motor, brake = corner_limits(v, ci, i, mu_car)
        request = ci[i, C_REQUEST] / rl
        wanted = max(-room, min(room, request))  # what the tire can give of the request
        target_x += cd * wanted
        a_arm = v[V_X + i] * sd - v[V_Y + i] * cd
        b_arm = v[V_X + i] * cd + v[V_Y + i] * sd
        # the longitudinal force (u_i = F_i / f_ref)
        a_m[i], a_y[i], a_x[i] = a_arm * f_ref, sd * f_ref, cd * f_ref
        pref[i] = wanted / f_ref
        step = v[V_TORQUE_STEP]
        # no drive the driver did not ask for: while it drives, the motors' torque moves
        # between the wheels (torque vectoring); while it brakes or coasts, ICC brakes
        drive = motor / rl if driving else max(request, 0.0)
        lower = max(-room, -(brake + motor) / rl, (last[i] + ci[i, C_REQUEST] - step) / rl)
        upper = min(room, drive, (last[i] + ci[i, C_REQUEST] + step) / rl)
        if dead:
            lower = upper = 0.0
        lo[i], hi[i] = lower / f_ref, upper / f_ref
        # the lateral force as measured, and its change with the axle's offset
        m0 += b_arm * fy
        y0 += cd * fy
        x0 -= sd * fy
        target_x -= sd * fy  # the drag of the lateral forces is not ICC's to make up
        if dead or not fn > 0.0:
            continue
        used = math.hypot(ci[i, C_FX], fy) / room if math.isfinite(room) and room > 0.0 \
            else 0.0
        stiffness = mf_cornering_stiffness(fn, v[V_KY1], v[V_KY2], v[V_FZ0]) * max(
            0.0, 1.0 - used) * STEER_SCALE
        j = 4 if i < 2 else 5
        a_m[j] += b_arm * stiffness
        a_y[j] += cd * stiffness
        a_x[j] -= sd * stiffness
    # u_4, u_5: the offsets in STEER_SCALE; the measured forces hold the last ones
    for j in range(2):
        m0 -= a_m[4 + j] * steer[j] / STEER_SCALE
        y0 -= a_y[4 + j] * steer[j] / STEER_SCALE
        x0 -= a_x[4 + j] * steer[j] / STEER_SCALE
    span, rate = v[V_FRONT_MAX], v[V_FRONT_STEP]
    lo[4] = max(-span, steer[0] - rate) / STEER_SCALE
    hi[4] = min(span, steer[0] + rate) / STEER_SCALE
    span, rate = v[V_REAR_MAX], v[V_REAR_STEP]
    lo[5] = max(-span - rear_base, steer[1] - rate) / STEER_SCALE
    hi[5] = min(span - rear_base, steer[1] + rate) / STEER_SCALE
    # ½uᵀHu + fᵀu of the weighted sum (the scale f_ref² out of every term)
    w_m, w_y, w_x, eps = v[V_W_MOMENT], W_LATERAL, W_FORCE_ICC, v[V_EPSILON]
    tm = (moment - m0) / f_ref
    ty = (lateral - y0) / f_ref
    tx = (target_x - x0) / f_ref
    h_mat = np.empty((n, n))
    f = np.empty(n)
    for p in range(n):
        for q in range(n):
            h_mat[p, q] = (w_m * a_m[p] * a_m[q] + w_y * a_y[p] * a_y[q]
                           + w_x * a_x[p] * a_x[q]) / (f_ref * f_ref)
        f[p] = -(w_m * tm * a_m[p] + w_y * ty * a_y[p] + w_x * tx * a_x[p]) / f_ref
    for i in range(4):
        h_mat[i, i] += eps
        f[i] -= eps * pref[i]
    for j in range(4, 6):
        h_mat[j, j] += W_STEER
    u = np.empty(n)
    for i in range(4):
        u[i] = (last[i] + ci[i, C_REQUEST]) / (rl * f_ref)
    u[4], u[5] = steer[0] / STEER_SCALE, steer[1] / STEER_SCALE
    iterations = box_qp(h_mat, f, lo, hi, u, MAX_ITERATIONS)
    for i in range(4):
        out[i] = 0.0 if gone(ci[i, C_HEALTH]) else u[i] * f_ref * rl - ci[i, C_REQUEST]
    steer[0], steer[1] = u[4] * STEER_SCALE, u[5] * STEER_SCALE
    return iterations
