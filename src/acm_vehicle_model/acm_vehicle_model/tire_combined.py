"""Magic-Formula longitudinal force and combined slip (Pacejka, *Tire and Vehicle Dynamics*,
3rd ed. 2012, sec. 4.3.2, eqs. 4.E9–4.E18 and 4.E50–4.E67, without shifts, camber, turn slip
or load terms beyond those below): what a corner that drives and brakes adds to ``tire.py``.

    Fx0 = D_x sin(C_x atan(B_x κ − E_x(B_x κ − atan(B_x κ)))),  D_x = μ·Fz, K_x = p_Kx1·Fz
    Fx  = G_xα(κ, α) · Fx0,   G_xα = cos(C_xα atan(B_xα α − E_xα(B_xα α − atan(B_xα α))))
    Fy  = G_yκ(κ, α) · Fy0,   G_yκ = cos(C_yκ atan(B_yκ κ − E_yκ(B_yκ κ − atan(B_yκ κ))))
    B_xα = r_Bx1 cos(atan(r_Bx2 κ)),   B_yκ = r_By1 cos(atan(r_By2 α))   (cos atan q = 1/√(1+q²))

Fy0 is the pure-slip lateral force of ``tire.mf_lateral_force``; at κ = 0, G_yκ = 1 and Fy is
Fy0 bit for bit. As for Fy0, μ enters only through the peak D_x = μ·Fz: the slip stiffness
K_x does not depend on μ, so the peak slip shrinks with μ and ice still saturates at μ·Fz
on both axes. The weights are clamped at 0 where C·atan(·) passes π/2 (|α| ≳ 50° with
the packaged values, beyond any fit): a slip never reverses the other force.

Signs: κ = (Ω R_e − V_x)/|V_x| > 0 drives (Fx > 0 forward), κ = −1 is a locked wheel; α is
the thesis's (``tire.py``). The weights are even in κ and α.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from .jit import kernel
from .params import Tire, TireLongitudinal
from .tire import coefficients, mf_cornering_stiffness, mf_curve, peak_argument

Array = npt.NDArray[np.float64]

# The longitudinal and combined-slip coefficients as the kernels take them (these indices).
L_C, L_E, L_KX1, L_RBX1, L_RBX2, L_RCX1, L_REX1, L_RBY1, L_RBY2, L_RCY1, L_REY1 = range(11)
N_LONGITUDINAL = 11

_BK_LIMIT = 1e15  # as tire._BA_LIMIT: past it the curve is flat to double precision


@kernel
def mf_longitudinal_force(slip: float, normal_force: float, mu: float, c: float, e: float,
                          kx1: float) -> float:
    """Fx0 [N] for the longitudinal slip κ [-] (pure slip); 0 for a lifted wheel."""
    peak = mu * normal_force
    if not 0.0 < peak < math.inf or slip == 0.0:
        return 0.0
    b = kx1 * normal_force / (c * peak)
    return mf_curve(peak, b, c, e, slip)


@kernel
def combined_weight(slip: float, other: float, b1: float, b2: float, c: float,
                    e: float) -> float:
    """G = cos(C atan(B x − E(B x − atan(B x)))) with B = b1·cos(atan(b2·y)): the weight of a
    force by the other direction's slip ``slip`` (x), ``other`` its own slip (y); in [0, 1]."""
    if slip == 0.0:
        return 1.0
    q = b2 * other
    b = b1 / math.sqrt(1.0 + q * q)  # cos(atan(q)), without its two transcendentals
    bx = max(-_BK_LIMIT, min(_BK_LIMIT, b * slip))
    return max(0.0, math.cos(c * math.atan(bx - e * (bx - math.atan(bx)))))


@kernel
def mf_combined_forces(kappa: float, alpha: float, normal_force: float, mu: float,
                       lateral: Array, lon: Array) -> tuple[float, float]:
    """(Fx, Fy) [N] for the slips (κ, α), the lateral coefficients ``lateral`` (C, E, p_Ky1,
    p_Ky2, Fz0: ``tire.coefficients``) and the longitudinal ones ``lon`` (L_* indices)."""
    peak, b_y, b_x = mf_load_factors(normal_force, mu, lateral, lon)
    return mf_combined_at(kappa, alpha, peak, b_y, b_x, lateral, lon)


@kernel
def mf_load_factors(normal_force: float, mu: float, lateral: Array, lon: Array
                    ) -> tuple[float, float, float]:
    """(D = μ·Fz, B_y, B_x) of the load ``normal_force``, as ``mf_lateral_force`` and
    ``mf_longitudinal_force`` compute them; D = 0 where the tire gives no force. A wheel
    integrating several sub-steps at one load computes them once."""
    peak = mu * normal_force
    if not 0.0 < peak < math.inf:
        return 0.0, 0.0, 0.0
    b_y = mf_cornering_stiffness(normal_force, lateral[2], lateral[3], lateral[4]) / (
        lateral[0] * peak)
    return peak, b_y, lon[L_KX1] * normal_force / (lon[L_C] * peak)


@kernel
def mf_combined_at(kappa: float, alpha: float, peak: float, b_y: float, b_x: float,
                   lateral: Array, lon: Array) -> tuple[float, float]:
    """``mf_combined_forces`` from its load's ``mf_load_factors`` (the same bits)."""
    if peak == 0.0:
        return 0.0, 0.0
    fy = 0.0 if alpha == 0.0 else mf_curve(peak, b_y, lateral[0], lateral[1], alpha)
    if kappa == 0.0:
        return 0.0, fy
    fx = mf_curve(peak, b_x, lon[L_C], lon[L_E], kappa)
    fx *= combined_weight(alpha, kappa, lon[L_RBX1], lon[L_RBX2], lon[L_RCX1], lon[L_REX1])
    fy *= combined_weight(kappa, alpha, lon[L_RBY1], lon[L_RBY2], lon[L_RCY1], lon[L_REY1])
    return fx, fy


def longitudinal_coefficients(tire: TireLongitudinal) -> Array:
    """The longitudinal section as ``mf_combined_forces`` takes it (L_* indices)."""
    return np.array([tire.shape_factor, tire.curvature_factor, tire.slip_stiffness_factor,
                     tire.combined_x_slope, tire.combined_x_slope_slip,
                     tire.combined_x_shape, tire.combined_x_curvature,
                     tire.combined_y_slope, tire.combined_y_slope_angle,
                     tire.combined_y_shape, tire.combined_y_curvature])


def longitudinal_force(tire: TireLongitudinal, slip: float, normal_force: float,
                       mu: float) -> float:
    """Pure-slip longitudinal force Fx0 [N]."""
    return float(mf_longitudinal_force(float(slip), float(normal_force), float(mu),
                                       tire.shape_factor, tire.curvature_factor,
                                       tire.slip_stiffness_factor))


def combined_forces(tire: Tire, lon: TireLongitudinal, kappa: float, alpha: float,
                    normal_force: float, mu: float) -> tuple[float, float]:
    """(Fx, Fy) [N] under combined slip."""
    fx, fy = mf_combined_forces(float(kappa), float(alpha), float(normal_force), float(mu),
                                np.array(coefficients(tire)), longitudinal_coefficients(lon))
    return float(fx), float(fy)


def peak_slip(tire: TireLongitudinal, mu: float) -> float:
    """Longitudinal slip κ > 0 at which Fx0 peaks at μ·Fz; independent of the load (K_x ∝
    Fz), proportional to μ (B_x = p_Kx1/(C μ))."""
    c = tire.shape_factor
    return peak_argument(c, tire.curvature_factor) * c * mu / tire.slip_stiffness_factor
