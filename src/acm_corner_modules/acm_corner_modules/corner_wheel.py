"""The full corner's wheel phase: one exchange step of a corner that drives and brakes
(docs/corner.md), the same compiled code in the corner node and in the in-process engine.

At exchange step k the corner has the contact point's velocity (V_x, V_y) in the wheel's
frame and the tire's load F_z for the state of step k; it integrates its wheel over
[t_k, t_{k+1}] with them held — the chassis holds the corner's forces over the same interval —
in ``wheel.substeps`` sub-steps, each:

  1. the tread deflections (``wheel.tread_update``), then the tire's forces for them
     (``tire_combined.mf_combined_at``, its load's factors once per step) plus the
     low-speed damping on their rates;
  2. the signed torque request is blended into motor and brake demands (``blend``), and
     ABS and traction control cap them (``slip_control``);
  3. the motor and the brake move towards their commands (``drive``), or as a fault of
     theirs makes them (``faults``);
  4. the spin (``wheel.spin_update``), and the energy each torque and force did.

It hands the chassis the mean forces of the sub-steps (what the chassis then holds), and
updates the friction estimate μ̂ once per step. All per-corner state is one float64 vector
(W_* indices), all constants another (K_*), so that the node and the engine share the bits.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from acm_vehicle_model.corners import P_MU, P_TIRE, Corner
from acm_vehicle_model.drive import TorqueStep, brake_torque, motor_limit, motor_torque
from acm_vehicle_model.jit import kernel
from acm_vehicle_model.params import VehicleParams, check_full_corner
from acm_vehicle_model.tire import mf_cornering_stiffness, peak_argument
from acm_vehicle_model.tire_combined import (
    L_C,
    L_E,
    L_KX1,
    L_RBX1,
    L_RBX2,
    L_RBY1,
    L_RBY2,
    L_RCX1,
    L_RCY1,
    L_REX1,
    L_REY1,
    N_LONGITUDINAL,
    combined_weight,
    longitudinal_coefficients,
    mf_combined_at,
    mf_load_factors,
)
from acm_vehicle_model.wheel import low_speed_weight, spin_update, tread_update

from .faults import F_BRAKE_FAILED, F_BRAKE_STUCK, F_DEAD, F_MOTOR_FAILED
from .slip_control import TCS_ENGAGE, brake_cap, drive_cap, friction_estimate, slip_gain

Array = npt.NDArray[np.float64]

# The wheel's state (one float64 vector per corner).
(W_OMEGA, W_ANGLE, W_U, W_V, W_MOTOR, W_BRAKE, W_MU, W_ABS, W_TCS, W_FX, W_FY, W_KAPPA,
 W_ALPHA, W_VX, W_E_DRIVE, W_E_REGEN, W_E_BRAKE, W_E_ROLL, W_E_SLIP, W_MU_Y) = range(20)
N_WHEEL_STATE = 20
ENERGIES = {"drive": W_E_DRIVE, "regenerated": W_E_REGEN, "brake": W_E_BRAKE,
            "rolling": W_E_ROLL, "tire_slip": W_E_SLIP}

# The wheel's constants (one float64 vector per corner), built for one exchange step.
(K_INERTIA, K_RE, K_RL, K_ROLL, K_SUBSTEPS, K_SIGMA_X, K_SIGMA_Y, K_VLOW, K_DAMPING,
 K_M_GAIN, K_M_STEP, K_M_MAX, K_M_POWER, K_M_LAG, K_B_GAIN, K_B_STEP, K_B_MAX, K_B_LAG,
 K_MARGIN, K_ZETA, K_RELEASE, K_MU_CEIL, K_MU_RISE, K_PEAK_X, K_PEAK_Y, K_ABS,
 K_TCS) = range(27)
K_LON = 27  # the longitudinal tire coefficients (tire_combined L_* indices) from here
N_WHEEL_PARAMS = K_LON + N_LONGITUDINAL


def wheel_params(params: VehicleParams, corner: Corner, *, abs_on: bool = True,
                 tcs_on: bool = True) -> Array:
    """The corner's wheel constants for the exchange step of ``params`` (ParameterError if
    a section the full corner needs is missing)."""
    check_full_corner(params)
    wheel, transient, lon = params.wheel, params.tire_transient, params.tire_longitudinal
    motor, brake, slip = params.motor, params.brake, params.slip_control
    assert wheel is not None and transient is not None and lon is not None
    assert motor is not None and brake is not None and slip is not None
    h = params.simulation.dt / wheel.substeps
    m_step, b_step = TorqueStep.motor(motor, h), TorqueStep.brake(brake, h)
    front = corner.is_front
    tire = params.tire
    peak_x = peak_argument(lon.shape_factor, lon.curvature_factor) * lon.shape_factor \
        / lon.slip_stiffness_factor  # κ_peak per unit μ
    peak_y = peak_argument(tire.shape_factor, tire.curvature_factor) * tire.shape_factor
    return np.array([
        wheel.inertia_front if front else wheel.inertia_rear, wheel.rolling_radius,
        wheel.loaded_radius, wheel.rolling_resistance * wheel.loaded_radius,
        float(wheel.substeps), transient.longitudinal_relaxation_length,
        transient.lateral_relaxation_length, transient.low_speed_limit,
        transient.low_speed_damping,
        m_step.gain, m_step.max_step, motor.max_torque, motor.max_power,
        max(motor.time_constant, h),
        b_step.gain, b_step.max_step,
        brake.max_torque_front if front else brake.max_torque_rear,
        max(brake.time_constant, h),
        slip.slip_margin, slip.damping_ratio, slip.release_speed, slip.friction_ceiling,
        params.simulation.dt / slip.friction_recovery_time, peak_x, peak_y,
        1.0 if abs_on else 0.0, 1.0 if tcs_on else 0.0,
        *longitudinal_coefficients(lon),
    ])


def initial_wheel(wp: Array, speed: float) -> Array:
    """A wheel rolling freely at ``speed`` [m/s], its friction estimate at the ceiling."""
    w = np.zeros(N_WHEEL_STATE)
    w[W_MU] = w[W_MU_Y] = wp[K_MU_CEIL]
    start_rolling(w, wp, speed)
    return w


@kernel
def start_rolling(w: Array, wp: Array, speed: float) -> None:
    """The wheel rolls freely with its contact point's ``speed`` [m/s] (the corner calls it
    at step 0, so a run that starts at another speed than the vehicle's, or from rest,
    starts with its wheels rolling with it)."""
    w[W_OMEGA] = speed / wp[K_RE]
    w[W_VX] = speed


@kernel
def _caps(fz: float, mu: float, cp: Array, wp: Array, weight: float) -> tuple[float, float]:
    """The deflection caps at low speed (σ_κ κ_peak, σ_α tan α_peak; inf above it)."""
    if weight <= 0.0:
        return math.inf, math.inf
    if not fz > 0.0:
        return 0.0, 0.0
    stiffness = mf_cornering_stiffness(fz, cp[P_TIRE + 2], cp[P_TIRE + 3], cp[P_TIRE + 4])
    alpha_peak = wp[K_PEAK_Y] * mu * fz / stiffness if stiffness > 0.0 else 0.0
    return (wp[K_SIGMA_X] * wp[K_PEAK_X] * mu,
            wp[K_SIGMA_Y] * math.tan(min(alpha_peak, 1.5)))


@kernel
def blend(request: float, omega: float, wp: Array, motor_ok: bool = True
          ) -> tuple[float, float]:
    """(motor, brake) demands [N*m] for a signed wheel-torque request: a drive request goes
    to the motor; a braking one is regenerated as far as the motor can at this spin (fading
    out below the release speed, none rolling backwards; none by a failed motor), the
    friction brake gives the rest."""
    if request >= 0.0:
        return (request if motor_ok else 0.0), 0.0
    regen = 0.0
    if omega > 0.0 and motor_ok:
        fade = min(1.0, omega * wp[K_RE] / max(wp[K_RELEASE], 1e-9))
        regen = fade * motor_limit(omega, wp[K_M_MAX], wp[K_M_POWER])
    motor = max(request, -regen)
    return motor, motor - request


@kernel
def wheel_phase(w: Array, wp: Array, cp: Array, vx: float, vy: float, fz: float,
                request: float, dt: float, fault: int = 0, shift: float = 0.0
                ) -> tuple[float, float]:
    """Advance the wheel ``w`` over one exchange step ``dt`` with the contact velocity
    (``vx``, ``vy``) [m/s] in the wheel's frame and the load ``fz`` [N] held, for the signed
    wheel-torque ``request`` [N*m] (> 0 drives, < 0 brakes: ``blend``) and the ``fault``
    acting (``faults`` F_*, 0 if none); ``shift`` [rad] moves the tire's slip angle (the
    camber thrust, ``corners.camber_shift``). Returns the mean (F_x, F_y) [N] the chassis
    holds."""
    n = int(wp[K_SUBSTEPS])
    h = dt / n
    mu = cp[P_MU]
    lateral = cp[P_TIRE:P_TIRE + 5]
    lon = wp[K_LON:K_LON + N_LONGITUDINAL]
    inertia, r_e, r_l = wp[K_INERTIA], wp[K_RE], wp[K_RL]
    sigma_x, sigma_y = wp[K_SIGMA_X], wp[K_SIGMA_Y]
    load = max(fz, 0.0)
    weight = low_speed_weight(vx, wp[K_VLOW])
    damping = weight * wp[K_DAMPING]
    cap_x, cap_y = _caps(load, mu, cp, wp, weight)
    peak, b_y, b_x = mf_load_factors(load, mu, lateral, lon)  # the load is held
    t_roll = wp[K_ROLL] * load
    # Slip control: its set-point and its gains at this speed (the speed floored where the
    # slip's denominator would vanish).
    target = (1.0 - wp[K_MARGIN]) * wp[K_PEAK_X] * w[W_MU]
    speed = max(abs(vx), wp[K_VLOW])
    abs_on = wp[K_ABS] != 0.0 and request < 0.0 and vx > wp[K_RELEASE]
    tcs_on = wp[K_TCS] != 0.0 and request > 0.0 and vx >= 0.0
    k_brake = slip_gain(inertia, speed, r_e, wp[K_B_LAG], wp[K_ZETA])
    k_motor = slip_gain(inertia, speed, r_e, wp[K_M_LAG], wp[K_ZETA])
    # The spin-down (or up) that holds the slip while the car decelerates (accelerates):
    # I Ω̇ at the set-point, from the contact speed's change over the last step.
    accel = (vx - w[W_VX]) / dt
    w[W_VX] = vx
    hold_brake = -inertia * accel * (1.0 - target) / r_e
    hold_drive = inertia * accel * (1.0 + target) / r_e
    motor_ok = fault != F_MOTOR_FAILED and fault != F_DEAD
    brake_ok = fault != F_BRAKE_FAILED and fault != F_DEAD
    brake_stuck = fault == F_BRAKE_STUCK
    tcs_engaged = w[W_TCS] > 0.0  # it capped the motor in the last step: it still acts
    omega, u, v = w[W_OMEGA], w[W_U], w[W_V]
    t_motor, t_brake = w[W_MOTOR], w[W_BRAKE]
    fx_sum = fy_sum = 0.0
    capped_abs = capped_tcs = 0
    kappa = alpha = fx_tire = fy_tire = 0.0
    for _ in range(n):
        u1, v1 = tread_update(u, v, omega, vx, vy, h, r_e, sigma_x, sigma_y, cap_x, cap_y)
        kappa, alpha = u1 / sigma_x, math.atan(v1 / sigma_y)
        if shift != 0.0:
            alpha += shift
        fx_tire, fy_tire = mf_combined_at(kappa, alpha, peak, b_y, b_x, lateral, lon)
        fx, fy = fx_tire, fy_tire
        if damping > 0.0:  # the damping too is friction: the sum stays within μ F_z
            fx = min(max(fx + damping * (u1 - u) / h, -mu * load), mu * load)
            fy = min(max(fy + damping * (v1 - v) / h, -mu * load), mu * load)
        slip = (omega * r_e - vx) / speed
        motor_cmd, brake_cmd = blend(request, omega, wp, motor_ok)
        if abs_on:
            cap = brake_cap(-r_l * fx + hold_brake, t_roll, k_brake, target, -slip)
            if cap < -request:
                if brake_ok:  # the brake alone then: no regeneration while ABS acts
                    motor_cmd, brake_cmd = 0.0, cap
                else:  # the motor's regeneration is all there is
                    motor_cmd = max(motor_cmd, -cap)
                capped_abs += 1
        if tcs_on and motor_ok and (tcs_engaged or kappa >= TCS_ENGAGE * target):
            cap = drive_cap(r_l * fx + hold_drive, t_roll, k_motor, target, slip)
            tcs_engaged = cap < request
            if tcs_engaged:
                motor_cmd = cap
                capped_tcs += 1
        if brake_stuck:
            brake_cmd = wp[K_B_MAX]
        # A failed motor or brake gives no torque at once (its power or pressure is gone).
        t_motor = motor_torque(t_motor, motor_cmd, omega, wp[K_M_GAIN], wp[K_M_STEP],
                               wp[K_M_MAX], wp[K_M_POWER]) if motor_ok else 0.0
        t_brake = brake_torque(t_brake, brake_cmd, wp[K_B_GAIN], wp[K_B_STEP],
                               wp[K_B_MAX]) if brake_ok else 0.0
        drive = t_motor - r_l * fx
        resist = t_brake + t_roll
        omega1 = spin_update(omega, drive, resist, h, inertia)
        # Work over the sub-step at the mean spin: the wheel's kinetic energy balances it
        # exactly (½ I (Ω₁² − Ω²) = I (Ω₁ − Ω) Ω̄).
        mean = 0.5 * (omega + omega1)
        resisted = inertia * (omega + h * drive / inertia - omega1) * mean
        share = t_brake / resist if resist > 0.0 else 0.0
        w[W_E_BRAKE] += share * resisted
        w[W_E_ROLL] += (1.0 - share) * resisted
        motor_work = t_motor * mean * h
        if motor_work >= 0.0:
            w[W_E_DRIVE] += motor_work
        else:
            w[W_E_REGEN] -= motor_work
        w[W_E_SLIP] -= (fx * vx + fy * vy - r_l * fx * mean) * h
        w[W_ANGLE] += mean * h
        omega, u, v = omega1, u1, v1
        fx_sum += fx
        fy_sum += fy
    w[W_OMEGA], w[W_U], w[W_V], w[W_MOTOR], w[W_BRAKE] = omega, u, v, t_motor, t_brake
    w[W_FX], w[W_FY] = fx_sum / n, fy_sum / n
    w[W_KAPPA], w[W_ALPHA] = kappa, alpha
    w[W_ABS], w[W_TCS] = capped_abs / n, capped_tcs / n
    w[W_MU] = _friction(w[W_MU], kappa, alpha, fx_tire, load, lon, wp)
    w[W_MU_Y] = _friction_lateral(w[W_MU_Y], kappa, alpha, fy_tire, load, lateral, lon, wp)
    return w[W_FX], w[W_FY]


@kernel
def friction_of(w: Array) -> float:
    """The corner's friction estimate as it reports it: the lower of the longitudinal and
    the lateral one (each is the ceiling where its slip leaves μ unobservable)."""
    return float(min(w[W_MU], w[W_MU_Y]))


@kernel
def _friction(mu_hat: float, kappa: float, alpha: float, fx_tire: float, load: float,
              lon: Array, wp: Array) -> float:
    """μ̂ after a step: inferred from the tread's slip and force, else rising to the ceiling."""
    ceiling = float(wp[K_MU_CEIL])
    g = combined_weight(alpha, kappa, lon[L_RBX1], lon[L_RBX2], lon[L_RCX1], lon[L_REX1])
    if load > 0.0 and g > 0.05:
        estimate = friction_estimate(abs(kappa), abs(fx_tire) / (g * load), lon[L_C],
                                     lon[L_E], lon[L_KX1], mu_hat)
        if not math.isnan(estimate):
            return min(estimate, ceiling)
    return min(ceiling, mu_hat + (ceiling - mu_hat) * float(wp[K_MU_RISE]))


@kernel
def _friction_lateral(mu_hat: float, kappa: float, alpha: float, fy_tire: float,
                      load: float, lateral: Array, lon: Array, wp: Array) -> float:
    """The lateral μ̂ after a step: the μ for which the pure-slip lateral curve
    Fy0 = μ Fz S(K_y α/(C μ Fz)) (``tire.mf_lateral_force``) passes through the tread's slip
    angle and its force |F_y|/G_yκ, else rising to the ceiling. The same inversion as the
    longitudinal one, K_y(F_z)/F_z taking p_Kx1's place."""
    ceiling = float(wp[K_MU_CEIL])
    g = combined_weight(kappa, alpha, lon[L_RBY1], lon[L_RBY2], lon[L_RCY1], lon[L_REY1])
    if load > 0.0 and g > 0.05:
        stiffness = mf_cornering_stiffness(load, lateral[2], lateral[3], lateral[4])
        estimate = friction_estimate(abs(alpha), abs(fy_tire) / (g * load), lateral[0],
                                     lateral[1], stiffness / load, mu_hat)
        if not math.isnan(estimate):
            return min(estimate, ceiling)
    return min(ceiling, mu_hat + (ceiling - mu_hat) * float(wp[K_MU_RISE]))
