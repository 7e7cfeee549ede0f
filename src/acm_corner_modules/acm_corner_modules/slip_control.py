"""The corner's wheel-slip control: ABS on the friction brake, traction control on the motor.

Structure of Johansen et al., "Gain-scheduled wheel slip control in automotive brake
systems" (IEEE TCST 11(6), 2003): a set-point from a friction estimate and a feedback on the
wheel slip, scheduled with the speed. Both limit the driver's (or a controller's) torque
demand, never raise it; each runs at every wheel sub-step inside the corner's step.

Set-point: κ* = (1 − margin)·κ_peak(μ̂), the slip just below the peak of the tire's
longitudinal curve for the friction μ̂ the corner infers (``friction_estimate``). The
corner knows its own tire (the vehicle file's coefficients), never the road's μ.

Torque cap (braking; driving mirrors it): T_cap = R_l |F_x| − T_roll + I |V̇| (1 − κ*)/R_e
+ K (κ* − |κ|). The first three terms are the torque that holds the slip where it is while
the car decelerates (the wheel spins down with it), the last pulls |κ| to κ*. With the
wheel's slip dynamics κ̇ ≈ R_e/(I V) · (torque imbalance) and the actuator's first-order lag
τ, the loop is ẍ τ + ẋ + (R_e K/(I V)) x = 0 on the slip error x, where the tire's curve is
flat (at its peak); K = I V / (4 ζ² R_e τ) gives it the damping ratio ζ at every speed.

Friction estimate: the μ for which the pure-slip curve Fx0 = μ Fz S(p_Kx1 κ/(C μ)) passes
through the tread's slip κ' and force |F_x|/G_xα (``tire_combined``). With t = p_Kx1 κ/(C μ)
the ratio S(t)/t falls monotonically from C (the linear range) to 0, so t — and μ — is found
by Newton's method from the last estimate (bisection where it does not settle). Where the
force is within ``LINEAR_FRACTION`` of linear, μ is not observable (any μ large enough
gives the same force): the estimate then returns NaN and the corner lets μ̂ rise towards
its ceiling, so that a road that turns grippier is found again.
"""

from __future__ import annotations

import math

from acm_vehicle_model.jit import kernel

LINEAR_FRACTION = 0.98  # |F| above this share of the linear force: μ is not observable
# Traction control engages once the slip reaches this share of its set-point, and acts
# until the demand no longer exceeds its cap: in the tire's linear range the cap would
# otherwise hold the motor just above the transmitted torque (its proportional term is
# small at low speed) and slow every start, on dry road too.
TCS_ENGAGE = 0.5
NEWTON_STEPS = 8
_T_LO, _T_HI, _BISECTIONS = math.log(1e-3), math.log(1e4), 36


@kernel
def _ratio(t: float, c: float, e: float) -> tuple[float, float]:
    """(S(t)/t, its derivative in t) of the normalised curve S(t) = sin(C atan(ξ(t)))."""
    xi = t - e * (t - math.atan(t))
    angle = c * math.atan(xi)
    s = math.sin(angle)
    ds = math.cos(angle) * c * (1.0 - e * (1.0 - 1.0 / (1.0 + t * t))) / (1.0 + xi * xi)
    return s / t, (ds * t - s) / (t * t)


@kernel
def friction_estimate(slip: float, force_ratio: float, c: float, e: float, kx1: float,
                      guess: float) -> float:
    """μ with μ·S(kx1·slip/(C μ)) = ``force_ratio`` (|Fx0|/Fz at |κ| = ``slip``); NaN where
    the tire is in its linear range (μ not observable). Newton from ``guess`` (the last
    estimate: one or two steps), bisection where Newton does not settle in NEWTON_STEPS."""
    if not (slip > 1e-6 and force_ratio > 0.0):
        return math.nan
    x = kx1 * slip / c
    q = force_ratio / x
    if q >= LINEAR_FRACTION * c:
        return math.nan
    t = x / guess if guess > 0.0 else 1.0
    for _ in range(NEWTON_STEPS):
        value, slope = _ratio(t, c, e)
        if not slope < 0.0:
            break
        step = (value - q) / slope
        t -= step
        if not t > 0.0:
            break
        if abs(step) <= 1e-12 * t:
            return x / t
    lo, hi = _T_LO, _T_HI
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if _ratio(math.exp(mid), c, e)[0] > q:
            lo = mid
        else:
            hi = mid
    return x / math.exp(0.5 * (lo + hi))


@kernel
def slip_gain(inertia: float, speed: float, rolling_radius: float, lag: float,
              damping_ratio: float) -> float:
    """K [N*m per unit slip] that gives the slip loop the damping ratio ζ at ``speed``."""
    return inertia * speed / (4.0 * damping_ratio * damping_ratio * rolling_radius * lag)


@kernel
def brake_cap(tire_torque: float, rolling_torque: float, gain: float, target: float,
              slip: float) -> float:
    """ABS's ceiling on the brake torque [N*m, ≥ 0]: ``tire_torque`` = R_l·(−F_x) plus the
    spin-down that holds the slip, ``slip`` = −κ (> 0 braking)."""
    return max(0.0, tire_torque - rolling_torque + gain * (target - slip))


@kernel
def drive_cap(tire_torque: float, rolling_torque: float, gain: float, target: float,
              slip: float) -> float:
    """Traction control's ceiling on the motor torque [N*m, ≥ 0]: ``tire_torque`` = R_l·F_x
    plus the spin-up that holds the slip, ``slip`` = κ (> 0 driving)."""
    return max(0.0, tire_torque + rolling_torque + gain * (target - slip))
