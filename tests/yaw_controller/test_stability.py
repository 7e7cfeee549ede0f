"""The stability laws' pure cores: the allocation's QP against an independent solver, the
friction bounds' closed forms, the friction estimate of a corner, the allocations' bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from acm_corner_modules.corner_wheel import W_MU_Y, friction_of
from acm_vehicle_model import tire
from acm_vehicle_model.corners import CORNERS, Corner
from acm_vehicle_model.params import load
from yaw_controller.allocation import box_qp
from yaw_controller.controllers import NO_CORNERS
from yaw_controller.stability import (
    C_FN,
    C_FX,
    C_FY,
    C_HEALTH,
    C_MU,
    C_OMEGA,
    C_REQUEST,
    C_STEER,
    ESC_LAW,
    H_BRAKE_LOST,
    H_DRIVE_LOST,
    N_CORNER_IN,
    TV_LAW,
    V_BRAKE,
    V_RL,
    V_TORQUE_STEP,
    V_X,
    V_Y,
    allocate,
    allocate_icc,
    beta_bound,
    rate_bound,
    stability_vector,
    vehicle_friction,
)

PARAMS = load()


def _problem(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    a = rng.normal(size=(n + 2, n))
    h = a.T @ a + 1e-3 * np.eye(n)
    f = rng.normal(size=n) * 3.0
    lo = -rng.uniform(0.0, 1.0, n)
    hi = rng.uniform(0.0, 1.0, n)
    return h, f, lo, hi


def _objective(u: np.ndarray, h: np.ndarray, f: np.ndarray) -> float:
    return float(0.5 * u @ h @ u + f @ u)


def _gradient(u: np.ndarray, h: np.ndarray, f: np.ndarray) -> np.ndarray:
    return np.asarray(h @ u + f)


def test_the_qp_finds_the_optimum_an_independent_solver_finds() -> None:
    """200 random box QPs of 2..8 variables: the active-set solution's objective equals
    L-BFGS-B's to 1e-9 (relative), it is feasible and meets the optimality conditions."""
    rng = np.random.default_rng(3)
    for trial in range(200):
        n = 2 + trial % 7
        h, f, lo, hi = _problem(rng, n)
        u = np.zeros(n)
        iterations = box_qp(h, f, lo, hi, u, 64)
        assert iterations < 64
        assert np.all(u >= lo) and np.all(u <= hi)
        ref = minimize(_objective, np.zeros(n), args=(h, f), jac=_gradient,
                       bounds=list(zip(lo, hi, strict=True)), method="L-BFGS-B",
                       options={"ftol": 1e-15, "gtol": 1e-12})
        assert _objective(u, h, f) <= ref.fun + 1e-9 * (1.0 + abs(ref.fun))
        g = h @ u + f  # KKT: free variables stationary, bound ones pushed outwards
        free = (u > lo) & (u < hi)
        assert np.all(np.abs(g[free]) < 1e-9)
        assert np.all(g[u == lo] >= -1e-9) and np.all(g[u == hi] <= 1e-9)


def test_the_qp_is_deterministic_and_its_warm_start_changes_only_the_path() -> None:
    rng = np.random.default_rng(5)
    h, f, lo, hi = _problem(rng, 6)
    first, again, warm = np.zeros(6), np.zeros(6), np.zeros(6)
    box_qp(h, f, lo, hi, first, 64)
    box_qp(h, f, lo, hi, again, 64)
    assert first.tobytes() == again.tobytes()  # the same inputs, the same bits
    warm[:] = first
    assert box_qp(h, f, lo, hi, warm, 64) == 1  # started at the solution: one solve
    np.testing.assert_allclose(warm, first, atol=1e-12)


def test_contradicting_bounds_pin_the_variable() -> None:
    h, f = np.eye(2), np.array([-5.0, -5.0])
    u = np.zeros(2)
    box_qp(h, f, np.array([1.0, -1.0]), np.array([0.5, 1.0]), u, 16)
    assert u.tolist() == [0.5, 1.0]


@pytest.mark.parametrize("mu", [0.9, 0.3, 0.07])
def test_the_bounds_are_rajamanis_closed_forms(mu: float) -> None:
    """|Ψ̇des| ≤ 0.85·μ·g/vx and |β| ≤ atan(0.02·μ·g) (Rajamani, sec. 8.5)."""
    v = stability_vector(PARAMS)
    g = PARAMS.environment.gravity
    for speed in (10.0, 22.2, 36.1):
        assert rate_bound(v, mu, speed) == pytest.approx(0.85 * mu * g / speed, rel=1e-15)
    assert beta_bound(v, mu) == pytest.approx(math.atan(0.02 * mu * g), rel=1e-15)
    assert math.isinf(rate_bound(v, math.nan, 20.0))  # no estimate: the linear reference


def _corners(columns: dict[int, list[float]] | None = None) -> np.ndarray:
    """Four corners' inputs (C_* columns): 3.5 kN each, μ̂ 0.9, rolling at 70 rad/s, then
    ``columns``."""
    ci = np.zeros((4, N_CORNER_IN))
    ci[:, C_FN] = 3500.0
    ci[:, C_MU] = 0.9
    ci[:, C_OMEGA] = 70.0
    for column, values in (columns or {}).items():
        ci[:, column] = values
    return ci


def test_the_cars_friction_is_the_load_weighted_estimate_of_its_healthy_corners() -> None:
    v = stability_vector(PARAMS)
    ci = _corners({C_MU: [0.9, 0.2, 0.9, 0.2], C_FN: [4000.0, 3000.0, 3500.0, 2500.0]})
    assert vehicle_friction(v, ci) == pytest.approx((0.9 * 7500 + 0.2 * 5500) / 13000)
    ci[1, C_HEALTH] = H_DRIVE_LOST | H_BRAKE_LOST  # gone: left out
    assert vehicle_friction(v, ci) == pytest.approx((0.9 * 7500 + 0.2 * 2500) / 10000)
    assert math.isnan(vehicle_friction(v, NO_CORNERS))  # held speed: none
    given = stability_vector(PARAMS, friction=0.5)
    assert vehicle_friction(given, ci) == 0.5


def _moment(v: np.ndarray, ci: np.ndarray, torques: np.ndarray) -> float:
    """The yaw moment of the torque changes' forces, each along its wheel."""
    m = 0.0
    for i in range(4):
        d = ci[i, C_STEER]
        f = torques[i] / v[V_RL]
        m += f * (v[V_X + i] * math.sin(d) - v[V_Y + i] * math.cos(d))
    return m


def test_esc_makes_the_moment_asked_by_braking_within_every_bound() -> None:
    """Oversteer in a left turn (a moment to the right asked): the right wheels brake, the
    outer front most (its arm is the longest: the least deceleration for the moment), no
    torque exceeds its brake, its friction or its step; understeer brakes the rear only."""
    v = stability_vector(PARAMS)
    ci = _corners({C_STEER: [0.05, 0.05, 0.0, 0.0], C_FY: [2000.0, 3000.0, 1500.0, 2200.0]})
    out = np.zeros(4)
    last = np.zeros(4)
    for _ in range(40):  # the torques rise at their rate to the moment
        allocate(ESC_LAW, v, ci, -2000.0, last, out, True)
        assert np.all(np.abs(out - last) <= v[V_TORQUE_STEP] + 1e-9)
        last[:] = out
    # (the least squares gives up 1.5 % of the moment for the deceleration it costs)
    assert _moment(v, ci, out) == pytest.approx(-2000.0, rel=0.03)
    assert np.all(out <= 1e-9)  # ESC brakes, never drives
    assert out[0] == 0.0 and out[2] == 0.0  # not the left side
    assert out[1] < out[3] < 0.0  # the right side, the outer front most
    for i in range(4):
        assert -out[i] <= v[V_BRAKE + i] + 1e-9
        assert -out[i] / v[V_RL] <= ci[i, C_MU] * ci[i, C_FN] + 1e-6
    allocate(ESC_LAW, v, ci, 2000.0, np.zeros(4), out, False)
    assert out[0] == 0.0 and out[1] == 0.0 and out[2] < 0.0  # understeer: the inner rear


def test_torque_vectoring_moves_drive_between_the_sides_at_a_constant_total() -> None:
    v = stability_vector(PARAMS)
    ci = _corners({C_REQUEST: [100.0] * 4})
    out, last = np.zeros(4), np.zeros(4)
    for _ in range(20):
        allocate(TV_LAW, v, ci, 1500.0, last, out)
        last[:] = out
    assert _moment(v, ci, out) == pytest.approx(1500.0, rel=1e-2)
    assert abs(out.sum()) < 1e-2 * np.abs(out).sum()  # the total kept
    assert out[1] > 0.0 > out[0]  # more drive on the right turns the car left


def test_icc_makes_up_for_a_dead_corner_and_leaves_it_alone() -> None:
    """Braking with the rear left dead, the tires' lateral forces following the steering
    offsets (linear, the allocation's own stiffness): its torque change stays 0, and the
    other three give nearly the driver's force, the moment its missing force would make
    (2 kN at 0.775 m) cut to a tenth (the least squares leaves the rest to the heading
    loop, which the closed-loop test has)."""
    v = stability_vector(PARAMS)
    ci = _corners({C_REQUEST: [-600.0] * 4, C_FX: [-2000.0] * 4})
    ci[Corner.RL, C_HEALTH] = H_DRIVE_LOST | H_BRAKE_LOST
    used = np.hypot(ci[:, C_FX], ci[:, C_FY]) / (ci[:, C_MU] * ci[:, C_FN])
    stiffness = [tire.cornering_stiffness(PARAMS.tire, ci[i, C_FN]) * (1.0 - used[i])
                 for i in range(4)]
    out, last, steer = np.zeros(4), np.zeros(4), np.zeros(2)
    for _ in range(200):
        allocate_icc(v, ci, 0.0, 0.0, last, steer, 0.0, out)
        last[:] = out
        for i in range(4):
            ci[i, C_FY] = 0.0 if i == Corner.RL else stiffness[i] * steer[0 if i < 2 else 1]
    assert out[Corner.RL] == 0.0
    total = out + ci[:, C_REQUEST]
    total[Corner.RL] = 0.0
    lateral = sum(v[V_X + i] * ci[i, C_FY] for i in range(4))
    assert abs(_moment(v, ci, total) + lateral) < 0.12 * 2000.0 * 0.775  # N·m
    assert abs(ci[:, C_FY].sum()) < 0.05 * 2000.0  # N: hardly a side force
    assert total.sum() == pytest.approx(-2400.0, rel=0.05)


def test_a_corners_lateral_friction_estimate_finds_the_road_without_reading_it() -> None:
    """A wheel rolling at 25 m/s with growing slip angle on roads of μ 0.9, 0.5 and 0.2:
    once the tire leaves its linear range the lateral estimate is the road's μ within 2 %;
    in the linear range it stays at the ceiling (μ not observable). The corner is built
    from a vehicle file that says μ 0.9 every time."""
    from acm_corner_modules.corner_module import CornerModule
    from acm_vehicle_model.exchange import WheelState

    for mu in (0.9, 0.5, 0.2):
        corner = CornerModule(PARAMS, Corner.FL, longitudinal=True, friction=mu)
        estimates = []
        for k in range(400):
            vy = -25.0 * math.tan(math.radians(0.02 * k))  # 0 .. 8° of slip angle
            report = corner.step_wheel(WheelState(k, (0.0, 0.0, 0.0), (25.0, vy), 3800.0, 0.0))
            estimates.append(report.friction)
        assert estimates[5] == PARAMS.slip_control.friction_ceiling  # linear: not observable
        assert estimates[-1] == pytest.approx(mu, rel=0.02)
        assert corner.wheel[W_MU_Y] == friction_of(corner.wheel)


def test_the_laws_index_the_corners_in_their_order() -> None:
    assert [c.label for c in CORNERS] == ["fl", "fr", "rl", "rr"]
    v = stability_vector(PARAMS)
    assert [v[V_Y + i] > 0 for i in range(4)] == [True, False, True, False]  # left, right
    assert [v[V_X + i] > 0 for i in range(4)] == [True, True, False, False]  # front, rear
