"""The full corner's free-speed scenarios in-process: acceleration from rest (dry and ice,
with and without traction control), a car parked on a 10 % grade, a banked road, and the
coasting variants of FMVSS 126 and ISO 3888-2."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acm_corner_modules.corner_module import CornerModule
from acm_corner_modules.corner_wheel import W_KAPPA
from acm_vehicle_model import params as vp
from acm_vehicle_model.plant import PLANTS
from acm_vehicle_model.results import RunResult
from acm_vehicle_model.tire_combined import peak_slip
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate, simulate_cores
from driver_scenarios.manoeuvres import get

PARAMS = vp.load()
G = PARAMS.environment.gravity
KMH30 = 30.0 / 3.6


def time_to(run: RunResult, speed: float, start: float) -> float:
    """Time [s] from ``start`` until vx first reaches ``speed`` (inf if it never does)."""
    t, vx = run.column("t"), run.column("vx")
    reached = np.flatnonzero(vx >= speed)
    return float(t[reached[0]] - start) if len(reached) else math.inf


def tread_slips(config: RunConfig, monkeypatch: pytest.MonkeyPatch) -> np.ndarray:
    """(steps + 1, 4): each corner's tread slip κ' (the tire's: its force is made from it)
    at every step of ``config`` run by the nodes' cores, read off the corners as they
    answer."""
    rows: list[float] = []
    answer = CornerModule._report

    def recording(self: CornerModule, *args: object, **kwargs: object) -> object:
        rows.append(float(self.wheel[W_KAPPA]))
        return answer(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(CornerModule, "_report", recording)
    simulate_cores(config)
    monkeypatch.undo()
    return np.array(rows).reshape(-1, 4)


def longest_above(values: np.ndarray, limit: float) -> float:
    """The longest time [s] any column of ``values`` stays above ``limit``."""
    longest = 0
    for column in values.T:
        run = 0
        for above in column > limit:
            run = run + 1 if above else 0
            longest = max(longest, run)
    return longest * PARAMS.simulation.dt


@pytest.mark.parametrize("plant", PLANTS)
def test_a_start_on_ice_with_traction_control_takes_what_the_friction_gives(
        monkeypatch: pytest.MonkeyPatch, plant: str) -> None:
    params = PARAMS.with_overrides(mu=0.07)
    manoeuvre = get("acceleration")
    with_tcs = simulate(RunConfig(params, manoeuvre, 16.0, plant=plant))
    without = simulate(RunConfig(params, manoeuvre, 16.0, tcs_on=False, plant=plant))
    ideal = KMH30 / (0.07 * G)  # the friction's whole force, nothing else
    t_tcs = time_to(with_tcs, KMH30, manoeuvre.start)  # type: ignore[attr-defined]
    assert ideal < t_tcs < 1.03 * ideal, (t_tcs, ideal)
    # Without it the wheels spin up: the slip passes the peak and the car is far slower.
    assert time_to(without, KMH30, 0.5) > 1.5 * t_tcs
    peak = peak_slip(PARAMS.tire_longitudinal, 0.07)  # type: ignore[arg-type]
    up_to_30 = RunConfig(params, manoeuvre, t_tcs + 0.6, plant=plant)
    assert longest_above(np.abs(tread_slips(up_to_30, monkeypatch)), peak) <= 0.1
    spinning = tread_slips(RunConfig(params, manoeuvre, 6.0, tcs_on=False, plant=plant),
                           monkeypatch)
    assert longest_above(spinning, 10.0 * peak) > 3.0


def test_on_dry_road_traction_control_costs_nothing() -> None:
    manoeuvre = get("acceleration")
    params = PARAMS.with_overrides(mu=0.9)
    with_tcs = simulate(RunConfig(params, manoeuvre, 6.0))
    without = simulate(RunConfig(params, manoeuvre, 6.0, tcs_on=False))
    assert np.array_equal(with_tcs.series, without.series)  # the motors limit, not the road
    assert time_to(with_tcs, 100.0 / 3.6, 0.5) < 6.0
    assert with_tcs.column("vx")[0] == 0.0 and np.all(np.isfinite(with_tcs.series))


@pytest.mark.parametrize("plant", PLANTS)
def test_a_car_parked_on_a_10_percent_grade_with_the_brake_held_creeps_less_than_1_cm(
        plant: str) -> None:
    held = simulate(RunConfig(PARAMS, get("parked_on_grade"), 10.0, plant=plant))
    x = held.column("X")
    assert np.max(np.abs(x - x[0])) < 0.01
    assert abs(held.column("vx")[-1]) < 1e-6
    # Without the brake the same car rolls back down the grade.
    rolling = simulate(RunConfig(PARAMS, get("parked_on_grade:pedal=0.0"), 3.0, plant=plant))
    assert rolling.column("X")[-1] < -1.0


def test_a_banked_road_pushes_the_car_down_the_slope_and_the_rear_steering_takes_some_out(
        ) -> None:
    """Bank 0.05 rad rising to the left, steering straight, 90 km/h held: gravity's
    m g sin(φ) ≈ 0.05 g acts to the right; the car drifts right and turns right."""
    plain = simulate(RunConfig(PARAMS, get("banked_road"), 6.0))
    controlled = simulate(RunConfig(PARAMS, get("banked_road"), 6.0, controller="lqg"))
    assert plain.column("Y")[-1] < -1.0 and plain.column("yaw")[-1] < 0.0
    assert abs(controlled.column("Y")[-1]) < 0.5 * abs(plain.column("Y")[-1])
    assert abs(plain.column("vx")[-1] - PARAMS.simulation.speed) < 0.01  # speed held
    flat = simulate(RunConfig(PARAMS, get("banked_road:bank=0.0"), 6.0))
    assert np.all(flat.column("Y") == 0.0)


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("scenario", ["sine_with_dwell_coasting", "iso3888_2_coasting"])
def test_the_coasting_variants_hold_the_speed_then_release_the_throttle(scenario: str,
                                                                         plant: str) -> None:
    params = PARAMS.with_overrides(speed=80.0 / 3.6)
    manoeuvre = get(scenario)
    run = simulate(RunConfig(params, manoeuvre, manoeuvre.duration, plant=plant))
    held = simulate(RunConfig(params, get(scenario.removesuffix("_coasting")),
                              manoeuvre.duration, plant=plant))
    t, vx = run.column("t"), run.column("vx")
    release = 1.0 if scenario.startswith("sine") else float(t[np.flatnonzero(
        run.column("X") >= manoeuvre.release_x(params))[0]])  # type: ignore[attr-defined]
    before = t < release
    assert np.max(np.abs(vx[before] - params.simulation.speed)) < 0.02  # held to the release
    assert vx[-1] < params.simulation.speed - 0.5  # then coasting: drag, rolling, the turn
    if plant == "simple":  # (the multibody plant's drive holds it within a feedback)
        assert np.all(held.column("vx") == params.simulation.speed)
