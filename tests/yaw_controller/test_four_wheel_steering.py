"""Four-wheel steering (``4ws``) and the zero-sideslip feedforward (``ff``): the feedforward
is the single-track model's inverse (checked on an independent integration of that model),
and on the lane change they meet issue 16's targets against P and the uncontrolled car; hot
swaps through them are bumpless on every wheel."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from acm_vehicle_model import params as vp
from acm_vehicle_model.reference_model import axle_cornering_stiffnesses, reference_for
from acm_vehicle_model.results import RunResult
from acm_vehicle_sim.engine.inprocess import RunConfig, Swap, simulate
from driver_scenarios.manoeuvres import LaneChange
from yaw_controller.design import feedforward

PARAMS = vp.load()


def single_track(params: vp.VehicleParams, delta_f, delta_r):  # type: ignore[no-untyped-def]
    """ẋ of the linear single-track model, x = (vy, r), at the nominal cornering stiffness."""
    b = params.body
    v, m, iz, lf, lr = params.simulation.speed, b.mass, b.inertia_zz, b.cg_to_front_axle, \
        b.cg_to_rear_axle
    c_f, c_r = axle_cornering_stiffnesses(params)

    def f(t: float, x: np.ndarray) -> list[float]:
        vy, r = x
        f_f = c_f * (delta_f(t) - (vy + lf * r) / v)
        f_r = c_r * (delta_r(t) - (vy - lr * r) / v)
        return [(f_f + f_r) / m - v * r, (lf * f_f - lr * f_r) / iz]
    return f


def test_the_feedforward_inverts_the_single_track_model() -> None:
    """Driven by the 4WS feedforward of a smooth r_des(t) (stiffness factor 1: the model's
    own stiffnesses), the single-track model keeps β ≡ 0 and follows r_des."""
    ff = feedforward(PARAMS, reference_for(PARAMS), stiffness_factor=1.0)

    def r_des(t: float) -> float:
        return 0.1 * math.sin(2.0 * t) ** 2

    def r_dot(t: float) -> float:
        return 0.4 * math.sin(2.0 * t) * math.cos(2.0 * t)

    model = single_track(PARAMS, lambda t: ff.front_r * r_des(t) + ff.front_rdot * r_dot(t),
                         lambda t: ff.rear_r * r_des(t) + ff.rear_rdot * r_dot(t))
    t = np.linspace(0.0, 5.0, 501)
    sol = solve_ivp(model, (0.0, 5.0), [0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-12)
    vy, r = sol.y
    assert np.max(np.abs(vy / PARAMS.simulation.speed)) < 1e-7  # β
    assert np.max(np.abs(r - [r_des(x) for x in t])) < 1e-7


def test_the_ff_ratio_gives_zero_steady_sideslip() -> None:
    ratio = feedforward(PARAMS, reference_for(PARAMS)).ratio
    model = single_track(PARAMS, lambda t: 0.01, lambda t: ratio * 0.01)
    sol = solve_ivp(model, (0.0, 20.0), [0.0, 0.0], rtol=1e-10, atol=1e-12)
    assert abs(sol.y[0, -1]) < 1e-9 and sol.y[1, -1] > 0.0
    assert 0.0 < ratio < 1.0  # in phase at 90 km/h, smaller than the front


def test_bad_feedforward_design_values_are_named() -> None:
    for key in ("front_feedback", "stiffness_factor", "max_correction"):
        with pytest.raises(ValueError, match=key):
            feedforward(PARAMS, reference_for(PARAMS), **{key: -1.0})


def lane_change(mu: float, controller: str | None, plant: str = "simple") -> RunResult:
    lc = LaneChange()
    return simulate(RunConfig(PARAMS.with_overrides(mu=mu), lc, lc.duration,
                              controller=controller, plant=plant))


def summary(run: RunResult) -> dict[str, float]:
    s = run.summarize()
    return {"rms": s["yaw_rate_error_rms_deg_s"], "beta": s["beta_peak_deg"],
            "y": s["lateral_offset_m"], "rear": s["rear_steer_peak_deg"],
            "correction": math.degrees(float(np.max(np.abs(run.control[:, 6]), initial=0.0)))}


@pytest.mark.parametrize("plant", ["simple", "multibody"])
def test_4ws_meets_the_lane_change_targets(plant: str) -> None:
    """Issue 16: dry — RMS ΔΨ̇ ≤ P's, β peak ≤ 0.3 × uncontrolled, final Y within 5 cm of
    P's; ice — RMS ≤ 1.2 × P's (1.3 × on the multibody plant), β ≤ 0.5 × uncontrolled (and
    below P's and LQG's), Y within 5 cm, |δr| ≤ 1°, |Δδf| ≤ 0.5°."""
    for mu, rms_factor in ((0.7, 1.0), (0.07, 1.2 if plant == "simple" else 1.3)):
        runs = {c: summary(lane_change(mu, c, plant)) for c in (None, "p", "lqg", "4ws")}
        fws, p, none = runs["4ws"], runs["p"], runs[None]
        assert fws["rms"] <= rms_factor * p["rms"], (mu, runs)
        assert fws["beta"] <= (0.3 if mu == 0.7 else 0.5) * none["beta"], (mu, runs)
        assert fws["beta"] < min(p["beta"], runs["lqg"]["beta"])
        assert abs(fws["y"] - p["y"]) <= 0.05
        assert fws["rear"] <= 1.0 and fws["correction"] <= 0.5


def test_ff_holds_beta_but_not_the_yaw_rate() -> None:
    """The baseline: rear in phase, β small, but the car turns less than Ψ̇des asks."""
    none, ff = summary(lane_change(0.7, None)), summary(lane_change(0.7, "ff"))
    assert ff["beta"] < 0.2 * none["beta"] and ff["rms"] > 2.0 * none["rms"]
    assert ff["correction"] == 0.0


def test_swaps_p_4ws_lqg_are_bumpless_on_every_wheel() -> None:
    """≤ 0.05° of command change on each wheel (front: δf + Δδf; rear: δr) within 10 steps
    of each swap; the correction fades in after P and out after 4WS."""
    lc = LaneChange()
    run = simulate(RunConfig(PARAMS.with_overrides(mu=0.07), lc, lc.duration, controller="p",
                             swaps=(Swap(3.0, "4ws"), Swap(5.0, "lqg")),
                             standby=("4ws", "lqg")))
    rear, correction = run.control[:, 2], run.control[:, 6]
    front = run.front + correction
    for swap in (3.0, 5.0):
        k = round(swap * 200)
        near = slice(k - 10, k + 11)
        for command in (front, rear):
            assert np.degrees(np.max(np.abs(np.diff(command[near])))) <= 0.05, swap
    assert correction[int(3.0 * 200) - 1] == 0.0 and abs(correction[int(5.0 * 200) - 1]) > 0.0
    assert abs(correction[-1]) < 1e-6  # faded out under LQG
