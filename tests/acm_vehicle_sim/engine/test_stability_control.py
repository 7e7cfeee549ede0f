"""Stability control on the whole car, in-process on both plants: the sine with dwell as
FMVSS 126 runs it, μ-split braking, braking and the ISO 3888-2 course with a dead corner,
the course's highest clean speed against the thesis's controllers, the compiled engine
against the cores, and bumpless swaps of the wheel torques."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from acm_corner_modules.faults import Fault, FaultKind
from acm_vehicle_model import params as vp
from acm_vehicle_model.corners import Corner
from acm_vehicle_model.plant import PLANTS
from acm_vehicle_model.results import RunResult
from acm_vehicle_sim.engine.inprocess import RunConfig, Swap, simulate, simulate_cores
from acm_vehicle_sim.studies import course_runs, standard_tests
from acm_vehicle_sim.studies.card_tests import COURSE_RANGE_KMH
from driver_scenarios.manoeuvres import get
from driver_scenarios.manoeuvres.mu_split_braking import MuSplitBraking
from driver_scenarios.manoeuvres.straight_braking import StraightBraking
from yaw_controller.controllers import create
from yaw_controller.schedule import run_design
from yaw_controller.stability import V_TORQUE_STEP, stability_vector

PARAMS = vp.load()
V100 = 100.0 / 3.6
DEAD_RL = ((Corner.RL, Fault(FaultKind.DEAD)),)
PEDAL_06G = 0.35  # the brake pedal that decelerates the healthy car at 0.6 g (MFDD 0.606 g)


def braking_figures(run: RunResult, brake_at: float) -> dict[str, float]:
    """Heading change and lateral deviation [°, m] up to standstill, and the stopping
    distance from the brake command [m]."""
    t, vx, x = run.column("t"), run.column("vx"), run.column("X")
    start = int(np.flatnonzero(t >= brake_at)[0])
    stopped = np.flatnonzero((vx <= 0.0) & (t > brake_at))
    end = int(stopped[0]) if len(stopped) else len(t) - 1
    return {"heading_deg": math.degrees(float(np.max(np.abs(run.column("yaw")[:end + 1])))),
            "lateral_m": float(np.max(np.abs(run.column("Y")[:end + 1]))),
            "stop_m": float(x[end] - x[start]) if len(stopped) else math.inf}


@pytest.mark.slow
@pytest.mark.parametrize("plant", PLANTS)
def test_esc_and_icc_pass_the_sine_with_dwell_where_the_car_without_fails(plant: str) -> None:
    """FMVSS 126 / UN R140 as the standard runs it (coasting from the start of steer, 80
    km/h, μ 0.9), every amplitude from 1.5·A to 270° hand-wheel: the yaw-rate ratios and
    the lateral displacement within the limits for ESC and ICC; the uncontrolled car
    fails. A is the uncontrolled car's (the slowly increasing steer at 0.3 g)."""
    runner = standard_tests.Runner(PARAMS, plant=plant)
    a = standard_tests.slowly_increasing_steer(runner, mu=0.9)["a_deg"]
    out = standard_tests.sine_with_dwell(runner, controllers=(None, "esc", "icc"),
                                         mus=(0.9,), a_deg=a, coasting=True)
    verdicts = {s["controller"]: s for s in out["series"]}
    assert not verdicts["none"]["passed"]
    for name in ("esc", "icc"):
        series = verdicts[name]
        assert series["passed"], (name, series["first_failure_hw_deg"])
        assert max(r["amplitude_hw_deg"] for r in series["runs"]) >= 270.0 - 1e-9
        for r in series["runs"]:
            assert r["ratio_1s"] <= 0.35 and r["ratio_175s"] <= 0.20
            if r["displacement_required"]:
                assert r["lateral_displacement_m"] >= 1.83


@pytest.mark.parametrize("plant", PLANTS)
def test_icc_brakes_straight_on_a_mu_split(plant: str) -> None:
    """From 100 km/h on μ 0.9 left / 0.2 right, the steering held: ICC keeps the heading
    within ±5° and the car within 0.5 m of its lane and stops within 90 m (1.25 ×
    v²/(2·μ̄·g), μ̄ = 0.55); the uncontrolled ABS car spins; a select-low stop, every wheel
    held to the low side's friction, would take v²/(2·0.2·g) = 197 m."""
    params = PARAMS.with_overrides(speed=V100, mu=0.9)
    m = MuSplitBraking(duration=10.0)
    icc = braking_figures(simulate(RunConfig(params, m, m.duration, controller="icc",
                                             plant=plant)), m.brake_at)
    none = braking_figures(simulate(RunConfig(params, m, m.duration, plant=plant)),
                           m.brake_at)
    g = PARAMS.environment.gravity
    assert icc["heading_deg"] <= 5.0 and icc["lateral_m"] <= 0.5, icc
    assert icc["stop_m"] <= 1.25 * V100**2 / (2.0 * 0.55 * g), icc
    assert none["heading_deg"] > 90.0  # it spins
    assert icc["stop_m"] < 0.5 * V100**2 / (2.0 * 0.2 * g)  # less than half select-low's


@pytest.mark.parametrize("plant", PLANTS)
def test_icc_brakes_straight_with_a_dead_rear_left_corner(plant: str) -> None:
    """Braking at 0.6 g from 100 km/h on μ 0.9, the rear left corner dead (no steering, no
    drive, no brake) from the start: ICC keeps the heading within ±3° and the car within
    0.5 m, and the uncontrolled car is at least 3 × worse on both."""
    params = PARAMS.with_overrides(speed=V100, mu=0.9)
    m = StraightBraking(pedal=PEDAL_06G, duration=8.0)
    icc = braking_figures(simulate(RunConfig(params, m, m.duration, controller="icc",
                                             plant=plant, faults=DEAD_RL)), m.brake_at)
    none = braking_figures(simulate(RunConfig(params, m, m.duration, plant=plant,
                                              faults=DEAD_RL)), m.brake_at)
    assert icc["heading_deg"] <= 3.0 and icc["lateral_m"] <= 0.5, icc
    assert none["heading_deg"] >= 3.0 * icc["heading_deg"], (none, icc)
    assert none["lateral_m"] >= 3.0 * icc["lateral_m"], (none, icc)


def _max_speed(controller: str | None, mu: float, faults: tuple = ()) -> float:
    config = RunConfig(PARAMS.with_overrides(mu=mu), get("iso3888_2_coasting"), 1.0,
                       controller=controller, faults=faults)
    found = course_runs.find_max_speed(config, *COURSE_RANGE_KMH)
    assert found.speed_kmh is not None
    return found.speed_kmh


@pytest.mark.slow
@pytest.mark.parametrize("mu", [0.9, 0.3])
def test_on_the_iso3888_2_course_esc_and_icc_enter_faster_than_four_wheel_steering(
        mu: float) -> None:
    """ISO 3888-2 as the standard runs it (throttle released at the entry gate): ESC's and
    ICC's highest clean entry speeds are at least 4WS's, the best of the thesis's
    controllers on dry road (docs/results.md)."""
    best = _max_speed("4ws", mu)
    for name in ("esc", "icc"):
        assert _max_speed(name, mu) >= best, name


@pytest.mark.slow
def test_icc_drives_the_iso3888_2_course_with_a_dead_corner() -> None:
    """The dead rear left corner on the course: ICC's highest clean entry speed stays
    within 1 km/h of its healthy car's and above the uncontrolled car's."""
    dead = _max_speed("icc", 0.9, DEAD_RL)
    assert dead >= _max_speed("icc", 0.9) - 1.0
    assert dead > _max_speed(None, 0.9, DEAD_RL)


def test_the_compiled_engine_gives_the_cores_bits_with_the_stability_laws() -> None:
    """μ-split braking with P swapped to ICC, then ESC, the rear left's brake failing, TV on
    standby: the compiled engine's series and commands are the nodes' cores' bit for bit."""
    params = PARAMS.with_overrides(speed=V100, mu=0.9)
    m = MuSplitBraking(duration=4.0)
    config = RunConfig(params, m, m.duration, controller="p",
                       swaps=(Swap(1.2, "icc"), Swap(2.5, "esc")), standby=("tv",),
                       faults=((Corner.RL, Fault(FaultKind.BRAKE_FAILED, start=1.5)),))
    compiled, cores = simulate(config), simulate_cores(config)
    assert compiled.digest == cores.digest
    np.testing.assert_array_equal(compiled.control, cores.control)


@pytest.mark.parametrize("plant", PLANTS)
def test_swaps_between_the_stability_laws_and_the_thesiss_are_bumpless(plant: str) -> None:
    """The ice lane change (μ 0.07) with the full corner, swaps P → ICC → ESC → TV → LQG
    (the thesis's swap test, the torque laws in it): within 10 steps of each swap no
    steering command moves by more than 0.05° a step, and no torque change by more than
    the actuators' rate allows (the brake's 40 kN·m/s: 200 N·m a step)."""
    params = PARAMS.with_overrides(mu=0.07)
    m = get("lane_change")
    swaps = (Swap(2.0, "icc"), Swap(3.0, "esc"), Swap(4.0, "tv"), Swap(5.0, "lqg"))
    run = simulate(RunConfig(params, m, m.duration, controller="p", swaps=swaps,
                             plant=plant, longitudinal=True))
    control, t = run.control, run.control[:, 0]
    step = stability_vector(params)[V_TORQUE_STEP]
    moved = False
    for swap in swaps:
        k = int(np.flatnonzero(t >= swap.time - 1e-9)[0])
        near = slice(k - 1, k + 10)
        assert np.max(np.abs(np.diff(np.degrees(control[near, 2])))) <= 0.05, swap
        assert np.max(np.abs(np.diff(np.degrees(control[near, 6])))) <= 0.05, swap
        torques = np.abs(np.diff(control[near, 7:11], axis=0))
        assert np.max(torques) <= step + 1e-9, swap
        moved = moved or np.max(torques) > 1.0
    assert moved  # the torques did change around the swaps


def test_the_controllers_never_read_the_roads_friction() -> None:
    """ICC and ESC made from a vehicle file that says μ 0.3 and from one that says μ 0.9,
    fed the same corner states (the sine with dwell's on μ 0.9): the same commands, torques
    and μ̂, bit for bit — nothing in a controller reads the vehicle's or the scenario's μ,
    its μ̂ comes from the corners' tires."""
    from acm_vehicle_sim.studies.bench_measurements import stability_inputs

    right, wrong = PARAMS.with_overrides(mu=0.9), PARAMS.with_overrides(mu=0.3)
    design = run_design(right, ["icc"], free_speed=True)
    inputs = stability_inputs(right, 1400)
    for name in ("icc", "esc"):
        cores = [create(name, design, max_angle=p.actuator_rear.max_angle, params=p)
                 for p in (right, wrong)]
        for inp in inputs:
            a, b = (core.step(inp) for core in cores)
            assert a == b or (math.isnan(a.friction) and dataclasses.replace(
                a, friction=0.0) == dataclasses.replace(b, friction=0.0))


MU_HAT = 11  # RunResult.control's column of μ̂


def friction_used(run: RunResult) -> np.ndarray:
    """The share of the load the four tires' forces are, per step: Σ|F_i| / ΣF_N,i."""
    force = load = 0.0
    for c in ("fl", "fr", "rl", "rr"):
        force = force + np.hypot(run.column(f"{c}_longitudinal_force"),
                                 run.column(f"{c}_lateral_force"))
        load = load + run.column(f"{c}_normal_force")
    return np.asarray(force / load)


@pytest.mark.parametrize(("scenario", "mu", "expected"), [
    ("sine_with_dwell_coasting:amplitude=0.17", 0.9, 0.9),
    ("sine_with_dwell_coasting:amplitude=0.09", 0.3, 0.3),
    ("mu_split_braking", 0.9, 0.55)])
def test_the_friction_estimate_finds_the_road_where_the_tires_are_not_linear(
        scenario: str, mu: float, expected: float) -> None:
    """The car's μ̂ (the corners' load-weighted estimate, ICC driving) against the road's
    μ (the μ-split's: its mean, 0.55): at the ceiling (1.2) while every tire is linear — μ
    is not observable there — and within 3 % (median) over the steps where the tires use
    more than 80 % of the road's friction."""
    params = PARAMS.with_overrides(speed=standard_tests.SPEED, mu=mu)
    m = get(scenario)
    run = simulate(RunConfig(params, m, m.duration, controller="icc"))
    estimate = run.control[:, MU_HAT]
    assert estimate[0] == PARAMS.slip_control.friction_ceiling
    hard = friction_used(run) > 0.8 * expected
    assert np.count_nonzero(hard) > 20
    assert np.median(np.abs(estimate[hard] / expected - 1.0)) < 0.03, np.median(
        estimate[hard])


def reference_speed(run: RunResult) -> np.ndarray:
    """v̂ per step as the controllers make it (``controllers.speed_fade``): the faster rear
    wheel's Ω·R_e, never falling faster than 15 m/s²."""
    assert PARAMS.wheel is not None
    wheels = np.maximum(run.column("rl_wheel_speed"), run.column("rr_wheel_speed"))
    out = np.empty(len(wheels))
    last = math.nan
    for k, omega in enumerate(wheels * PARAMS.wheel.rolling_radius):
        last = omega if math.isnan(last) else max(omega, last - 15.0 * PARAMS.simulation.dt)
        out[k] = last
    return out


def test_the_bounded_reference_holds_any_controllers_desired_yaw_rate() -> None:
    """The sine with dwell at 200° with P and H∞ on ``bounded_reference``: Ψ̇des never
    exceeds 0.85·μ̂·g/v̂ (Rajamani) with the μ̂ the controller used, while the thesis's linear
    reference of the same run exceeds it; without the option the run is the linear one."""
    params = PARAMS.with_overrides(speed=standard_tests.SPEED, mu=0.9)
    m = dataclasses.replace(
        get("sine_with_dwell_coasting"),
        amplitude=math.radians(200.0) / standard_tests.ratio_of(params))
    g = PARAMS.environment.gravity
    for name in ("p", "hinf"):
        bounded = simulate(RunConfig(params, m, m.duration, controller=name,
                                     bounded_reference=True))
        linear = simulate(RunConfig(params, m, m.duration, controller=name))
        control = bounded.control
        bound = 0.85 * control[:, MU_HAT] * g / np.maximum(reference_speed(bounded), 5.0)
        # Ψ̇des of step k is bounded with the μ̂ and v̂ of step k − 1
        assert np.all(np.abs(control[1:, 3]) <= bound[:-1] * (1.0 + 1e-9)), name
        assert np.max(np.abs(linear.control[:, 3])) > 1.3 * np.max(np.abs(control[:, 3]))
        assert np.all(np.isnan(linear.control[:, MU_HAT]))
