"""Magic-Formula lateral tire force (thesis section 5.4, eq. 5.1; no shifts, no camber), and the
camber term the multibody plant adds (``mf_lateral_force_cambered``).

    Fy = D sin(C atan(Bα − E(Bα − atan(Bα))))

Sign convention: the thesis's slip angle α = δ − atan(v_y/v_x), so Fy > 0 (to the left of the
wheel) for α > 0. ISO 8855 defines the slip angle with the opposite sign; we keep the thesis's.

How μ enters: only through the peak D = μ·Fz. The cornering stiffness
K = B·C·D = p_Ky1 · Fz0 · sin(2 atan(Fz / (p_Ky2 · Fz0))) (Pacejka's load-degressive form)
does not depend on μ, so B = K / (C·D) grows as μ falls. Small-slip forces are therefore the
same on dry road and on ice (the thesis's observation, section 7.4.1) while the force saturates
at μ·Fz: at μ = 0.07 the peak is reached at about 0.8° of slip instead of about 8°.
"""

from __future__ import annotations

import math

from .jit import kernel
from .params import Tire

_BA_LIMIT = 1e15


@kernel
def mf_cornering_stiffness(normal_force: float, ky1: float, ky2: float, fz0: float) -> float:
    """K = p_Ky1 · Fz0 · sin(2 atan(Fz / (p_Ky2 · Fz0))) [N/rad]; 0 for a lifted wheel."""
    if normal_force <= 0.0:
        return 0.0
    return ky1 * fz0 * math.sin(2.0 * math.atan(normal_force / (ky2 * fz0)))


@kernel
def mf_lateral_force(slip_angle: float, normal_force: float, mu: float, c: float, e: float,
                     ky1: float, ky2: float, fz0: float) -> float:
    """Fy [N] from the Magic-Formula coefficients (C, E, p_Ky1, p_Ky2, Fz0) as plain floats."""
    peak = mu * normal_force
    if not 0.0 < peak < math.inf:
        return 0.0  # wheel lifted (or a load/μ outside any physical range): no force
    if slip_angle == 0.0:
        return 0.0
    b = mf_cornering_stiffness(normal_force, ky1, ky2, fz0) / (c * peak)
    return mf_curve(peak, b, c, e, slip_angle)


@kernel
def mf_curve(peak: float, b: float, c: float, e: float, x: float) -> float:
    """D sin(C atan(B x − E(B x − atan(B x)))) with D = ``peak``: the curve itself, for a
    caller that keeps B over several slips (the load held)."""
    # Past |Bx| = 1e15 the curve is flat to double precision; the clamp keeps inf out of it
    # (a subnormal μ·Fz makes B infinite, a huge slip overflows Bx).
    bx = max(-_BA_LIMIT, min(_BA_LIMIT, b * x))
    return peak * math.sin(c * math.atan(bx - e * (bx - math.atan(bx))))


@kernel
def mf_lateral_force_cambered(slip_angle: float, inclination: float, normal_force: float,
                              mu: float, c: float, e: float, ky1: float, ky2: float,
                              fz0: float, camber_factor: float) -> float:
    """Fy [N] with camber: the camber thrust K_γ·γ (K_γ = ``camber_factor``·Fz [N/rad]) as a
    horizontal shift of the curve, Fy = MF(α + S_H) with S_H = −K_γ γ / K (Pacejka's
    small-camber form: at α = 0, Fy = −K_γ γ; the peak stays μ·Fz).

    ``inclination`` γ is the wheel's rotation about its x axis (ISO 8855 inclination angle):
    γ > 0 leans the wheel's top to the right and pushes the tire to the right (−y). With
    γ = 0 this is ``mf_lateral_force`` bit for bit."""
    if inclination == 0.0 or camber_factor == 0.0:
        return mf_lateral_force(slip_angle, normal_force, mu, c, e, ky1, ky2, fz0)
    stiffness = mf_cornering_stiffness(normal_force, ky1, ky2, fz0)
    if not stiffness > 0.0:
        return 0.0
    shift = -camber_factor * normal_force * inclination / stiffness
    return mf_lateral_force(slip_angle + shift, normal_force, mu, c, e, ky1, ky2, fz0)


def coefficients(tire: Tire) -> tuple[float, float, float, float, float]:
    """(C, E, p_Ky1, p_Ky2, Fz0): the tire as ``mf_lateral_force`` takes it."""
    return (tire.shape_factor, tire.curvature_factor, tire.cornering_stiffness_factor,
            tire.cornering_stiffness_load_factor, tire.nominal_load)


def cornering_stiffness(tire: Tire, normal_force: float) -> float:
    """Cornering stiffness K = dFy/dα at α = 0 [N/rad]; degressive in load (understeer source)."""
    return float(mf_cornering_stiffness(float(normal_force), tire.cornering_stiffness_factor,
                                        tire.cornering_stiffness_load_factor, tire.nominal_load))


def lateral_force(tire: Tire, slip_angle: float, normal_force: float, mu: float) -> float:
    """Lateral force [N] for slip angle [rad], normal force [N] and friction coefficient [-]."""
    return float(mf_lateral_force(float(slip_angle), float(normal_force), float(mu),
                                  *coefficients(tire)))


def peak_slip_angle(tire: Tire, normal_force: float, mu: float) -> float:
    """Slip angle [rad] at which |Fy| reaches μ·Fz (for E = 0 exactly; close otherwise)."""
    c = tire.shape_factor
    b = cornering_stiffness(tire, normal_force) / (c * mu * normal_force)
    return peak_argument(c, tire.curvature_factor) / b


def peak_argument(c: float, e: float) -> float:
    """The argument u = B·x at which a Magic-Formula curve of shape C and curvature E peaks:
    u − E(u − atan u) = tan(π/(2C)) (Newton; monotone for E ≤ 1)."""
    target = math.tan(math.pi / (2.0 * c))
    u = target
    for _ in range(50):
        f = u - e * (u - math.atan(u)) - target
        u -= f / (1.0 - e * (1.0 - 1.0 / (1.0 + u * u)))
    return u
