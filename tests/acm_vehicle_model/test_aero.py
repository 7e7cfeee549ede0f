"""Crosswind (aero.py, the side_wind scenario): the force by hand, its ramp in and out, its
direction, no wind = no change, and what the yaw controllers do against it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acm_vehicle_model import aero, metrics
from acm_vehicle_model import params as vp
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios import manoeuvres

PARAMS = vp.load()


def _state(x: float, vx: float = 25.0, vy: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    s = np.zeros(12)
    s[0], s[5], s[6], s[7] = x, yaw, vx, vy
    return s


def test_the_side_force_by_hand() -> None:
    wind = aero.Crosswind(10.0, 0.0, 100.0)
    wp = aero.crosswind_params(PARAMS, wind)
    a = PARAMS.aerodynamics
    assert a is not None
    # Whole car inside, straight: β_a = atan(10/25), |v_rel|² = 25² + 10².
    expected = -0.5 * a.air_density * a.frontal_area * a.side_force_derivative \
        * math.atan2(10.0, 25.0) * (25.0 ** 2 + 10.0 ** 2)
    assert aero.crosswind_force(wp, _state(50.0)) == pytest.approx(expected, rel=1e-12)
    assert expected < 0.0  # wind from the left pushes to the right
    assert wp[aero.W_ARM] == pytest.approx(PARAMS.body.wheelbase * 0.9 / 3.0)


def test_the_force_grows_with_the_share_of_the_car_in_the_section() -> None:
    wp = aero.crosswind_params(PARAMS, aero.Crosswind(10.0, 100.0, 50.0))
    front, rear = wp[aero.W_FRONT], wp[aero.W_REAR]
    full = aero.crosswind_force(wp, _state(120.0))
    assert aero.crosswind_force(wp, _state(100.0 - front)) == 0.0  # nose at the entry
    half = 100.0 - front + 0.5 * (front + rear)
    assert aero.crosswind_force(wp, _state(half)) == pytest.approx(0.5 * full, rel=1e-12)
    assert aero.crosswind_force(wp, _state(150.0 + rear + 0.01)) == 0.0  # left it


def test_no_wind_changes_no_bit() -> None:
    calm = simulate(RunConfig(PARAMS, manoeuvres.get("side_wind:wind_speed=0"), 4.0))
    straight = simulate(RunConfig(PARAMS, manoeuvres.get("straight"), 4.0))
    assert calm.digest == straight.digest


@pytest.mark.parametrize("plant", ["simple", "multibody"])
def test_the_gust_turns_the_nose_away_and_the_yaw_controllers_hold_it(plant: str) -> None:
    gust = manoeuvres.get("side_wind")
    runs = {c: simulate(RunConfig(PARAMS, gust, gust.duration, controller=c, plant=plant))
            for c in (None, "p")}
    r = runs[None].column("r")
    assert r.min() < 0.0 and abs(r.min()) > abs(r.max())  # from the left: nose right
    peak = {c: metrics.yaw_rate_peak_deg_s(run.column("r")) for c, run in runs.items()}
    assert peak["p"] < 0.3 * peak[None]
    side = manoeuvres.crosswind(gust)
    assert side is not None
    drift = {c: metrics.lateral_drift_m(run.column("X"), run.column("Y"), side.start,
                                        side.start + side.length) for c, run in runs.items()}
    assert drift[None] < drift["p"] < 0.0


def test_a_crosswind_needs_the_aerodynamics_section() -> None:
    import dataclasses

    bare = dataclasses.replace(PARAMS, aerodynamics=None)
    with pytest.raises(vp.ParameterError, match=r"^aerodynamics: missing section"):
        aero.crosswind_params(bare, aero.Crosswind(10.0, 0.0, 10.0))


@pytest.mark.parametrize("text", ["side_wind:wind_speed=100", "side_wind:length=0",
                                  "side_wind_driven:wind_speed=-61", "side_wind_driven:start=-1"])
def test_an_impossible_gust_is_refused(text: str) -> None:
    with pytest.raises(ValueError, match=rf"^scenario {text.partition(':')[0]}: "):
        manoeuvres.get(text)


def test_the_driven_gust_is_the_fixed_one_with_a_driver() -> None:
    """Same wind section; the driver steers against it, so the car drifts less."""
    fixed, driven = manoeuvres.get("side_wind"), manoeuvres.get("side_wind_driven")
    assert manoeuvres.crosswind(fixed) == manoeuvres.crosswind(driven)
    runs = [simulate(RunConfig(PARAMS, m, m.duration)) for m in (fixed, driven)]
    drift = [abs(r.column("Y")[-1]) for r in runs]
    assert drift[1] < 0.1 * drift[0]
