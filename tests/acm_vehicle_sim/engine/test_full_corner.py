"""The whole car with the full corner, in-process (the nodes' cores in lockstep order): straight
braking against the closed form, μ-split braking's yaw against the moment of the braking
forces, and the lane change at held speed against the thesis's car."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from acm_corner_modules.corner_wheel import (
    W_E_BRAKE,
    W_E_DRIVE,
    W_E_REGEN,
    W_E_ROLL,
    W_E_SLIP,
    W_OMEGA,
)
from acm_corner_modules.faults import Fault
from acm_vehicle_model import params as vp
from acm_vehicle_model.corners import CORNERS, Corner
from acm_vehicle_model.plant import PLANTS
from acm_vehicle_model.results import RunResult
from acm_vehicle_model.vehicle import constants
from acm_vehicle_sim.engine.inprocess import RunConfig, Swap, simulate
from driver_scenarios.manoeuvres import get
from driver_scenarios.manoeuvres.mu_split_braking import MuSplitBraking
from driver_scenarios.manoeuvres.straight_braking import StraightBraking

PARAMS = vp.load()
V100 = 100.0 / 3.6


def stop_distance(run: RunResult, brake_at: float) -> tuple[float, float]:
    """(distance from the brake command to standstill [m], the speed at the command)."""
    t, vx, x = run.column("t"), run.column("vx"), run.column("X")
    start = int(np.flatnonzero(t >= brake_at)[0])
    stopped = np.flatnonzero((vx <= 0.0) & (t > brake_at))
    assert len(stopped), "never stopped"
    return float(x[stopped[0]] - x[start]), float(vx[start])


def closed_form(mu: float, v0: float) -> float:
    """s* = the brake's lag distance + (m/2k) ln(1 + k v0² / (m g (μ + f_r))), k = ½ρC_dA."""
    assert PARAMS.brake and PARAMS.wheel and PARAMS.road_load and PARAMS.aerodynamics
    m, g = PARAMS.body.mass, PARAMS.environment.gravity
    k = 0.5 * PARAMS.aerodynamics.air_density * PARAMS.road_load.drag_area
    lag = v0 * PARAMS.brake.time_constant
    return lag + m / (2.0 * k) * math.log1p(k * v0 * v0 /
                                             (m * g * (mu + PARAMS.wheel.rolling_resistance)))


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("mu", [0.9, 0.3])
def test_straight_braking_from_100_kmh_with_abs_stops_within_15_percent_of_s_star(
        mu: float, plant: str) -> None:
    params = PARAMS.with_overrides(speed=V100, mu=mu)
    manoeuvre = StraightBraking()
    run = simulate(RunConfig(params, manoeuvre, 14.0, plant=plant))
    distance, v0 = stop_distance(run, manoeuvre.brake_at)
    ratio = distance / closed_form(mu, v0)
    assert 1.0 <= ratio <= 1.15, ratio
    locked = simulate(RunConfig(params, manoeuvre, 20.0, abs_on=False, plant=plant))
    assert stop_distance(locked, manoeuvre.brake_at)[0] > distance
    # The wheel speeds stay finite through the stop and at rest.
    for c in CORNERS:
        assert np.all(np.isfinite(run.column(f"{c.label}_wheel_speed")))
    assert abs(run.column("vx")[-1]) < 1e-3


def test_mu_split_braking_yaws_towards_the_high_friction_side_by_the_braking_moment() -> None:
    params = PARAMS.with_overrides(speed=V100)
    manoeuvre = MuSplitBraking()  # 0.9 left, 0.2 right, steering held straight
    run = simulate(RunConfig(params, manoeuvre, 3.0))
    t, r = run.column("t"), run.column("r")
    # The braking forces' yaw moment, corner by corner (−y_i F_x,i; no steer).
    geometry = constants(params).corners
    moment = sum(-geometry[c].position[1] * run.column(f"{c.label}_longitudinal_force")
                 for c in CORNERS)
    inertia = params.body.inertia_zz
    # Initially, before the yaw rate calls up the tires' side forces (|r| < 0.02 rad/s):
    # the yaw rate gained is the braking moment's, within 15 %.
    start = int(np.flatnonzero(t >= manoeuvre.brake_at)[0])
    end = start + int(np.flatnonzero(np.abs(r[start:]) >= 0.02)[0])
    gained = r[end] - r[start]
    predicted = float(np.sum(moment[start:end])) * params.simulation.dt / inertia
    assert gained > 0.0 and predicted > 0.0  # towards the left, the high-μ side
    assert gained == pytest.approx(predicted, rel=0.15), (gained, predicted)


def test_the_full_corner_lane_change_at_held_speed_is_the_thesis_car_without_resistance(
        ) -> None:
    """Without drag and rolling resistance nothing needs driving: the full corner's lane
    change is the held-speed car's (the tread's relaxation, the spin, the sub-steps and the
    combined slip change it by < 0.3 % and < 1 cm)."""
    assert PARAMS.wheel is not None and PARAMS.road_load is not None
    for mu in (0.7, 0.07):
        base = PARAMS.with_overrides(mu=mu)
        free = dataclasses.replace(
            base, wheel=dataclasses.replace(base.wheel, rolling_resistance=0.0),
            road_load=dataclasses.replace(base.road_load, drag_area=0.0))
        held = simulate(RunConfig(base, get("lane_change"), 10.0))
        full = simulate(RunConfig(free, get("lane_change"), 10.0, longitudinal=True))
        peak_held = np.max(np.abs(held.column("r")))
        assert np.max(np.abs(full.column("r"))) == pytest.approx(peak_held, rel=0.003)
        assert full.column("Y")[-1] == pytest.approx(held.column("Y")[-1], abs=0.01)
        assert np.ptp(full.column("vx")) < 0.01


def test_speed_holding_keeps_the_speed_through_the_lane_change() -> None:
    run = simulate(RunConfig(PARAMS, get("lane_change"), 10.0, longitudinal=True))
    assert np.max(np.abs(run.column("vx") - PARAMS.simulation.speed)) < 0.01
    # The drive that holds it: positive torque at every wheel against drag and rolling.
    for c in CORNERS:
        assert np.median(run.column(f"{c.label}_longitudinal_force")) > 0.0


def test_the_held_speed_run_has_no_wheel_columns_and_the_full_one_digests_its_wheels(
        ) -> None:
    held = simulate(RunConfig(PARAMS, get("lane_change"), 2.0))
    full = simulate(RunConfig(PARAMS, get("lane_change"), 2.0, longitudinal=True))
    assert full.series.shape[1] == held.series.shape[1] + 8
    again = simulate(RunConfig(PARAMS, get("lane_change"), 2.0, longitudinal=True))
    assert again.digest == full.digest and full.digest != held.digest


@pytest.mark.parametrize(("scenario", "options"), [
    ("straight_braking", {}), ("mu_split_braking", {}), ("braking_in_turn", {}),
    ("lane_change", {"longitudinal": True}),
    ("lane_change", {"longitudinal": True, "controller": "lqg", "abs_on": False}),
    # the gains scheduled at every step while the car slows, on a table per controller
    ("braking_in_turn", {"controller": "4ws", "swaps": (Swap(1.5, "hinf"),),
                         "standby": ("p",)}),
    ("straight_braking", {"faults": ((Corner.FL, Fault.parse("dead@0.5")),
                                     (Corner.RR, Fault.parse("brake_stuck@1.5")))}),
    ("lane_change", {"longitudinal": True, "faults": ((Corner.RL, Fault.parse("brake_failed")),
                                                      (Corner.FR, Fault.parse("motor_failed")))}),
])
def test_the_compiled_engine_gives_the_nodes_cores_bits_with_the_full_corner(
        scenario: str, options: dict[str, object]) -> None:
    from acm_vehicle_sim.engine.inprocess import simulate_cores

    config = RunConfig(PARAMS.with_overrides(speed=V100), get(scenario), 4.0,
                       **options)  # type: ignore[arg-type]
    compiled, cores = simulate(config), simulate_cores(config)
    assert compiled.digest == cores.digest
    assert np.array_equal(compiled.series, cores.series)


def corner_heights(run: RunResult) -> np.ndarray:
    """(steps + 1, 4): each corner's contact height above its static position, from the
    recorded body state (the suspension's H, computed here independently of the model)."""
    s = run.series
    roll, pitch, z = (run.column(n) for n in ("roll", "pitch", "Z"))
    out = np.empty((len(s), 4))
    for i, geometry in enumerate(constants(PARAMS).corners):
        x, y, h = geometry.position
        # z of R(Φ,Θ,Ψ)·(x, y, h): the third row of Rz Ry Rx.
        out[:, i] = z + (-np.sin(pitch) * x + np.cos(pitch) * np.sin(roll) * y
                         + np.cos(pitch) * np.cos(roll) * h)
    return out


@pytest.mark.parametrize(("scenario", "mu", "speed", "duration"), [
    ("straight_braking", 0.9, V100, 14.0), ("straight_braking", 0.3, V100, 16.0),
    # FMVSS 126 coasting at 6.5·A (the car spins: the tires' side slip takes the most)
    ("sine_with_dwell_coasting:amplitude=0.0872", 0.9, 80.0 / 3.6, 7.0),
])
def test_the_energy_books_balance_within_1_percent(scenario: str, mu: float, speed: float,
                                                    duration: float) -> None:
    """Kinetic energy (body and wheels) lost = brake heat + regenerated + drag + rolling +
    tire slip + damper work and stored spring energy (the suspension's held forces' work),
    gravity's included; the speed holding's drive before the release counted as spent."""
    assert PARAMS.wheel and PARAMS.road_load and PARAMS.aerodynamics
    params = PARAMS.with_overrides(speed=speed, mu=mu)
    run = simulate(RunConfig(params, get(scenario), duration))
    assert run.wheels is not None
    m, dt, g = params.body.mass, params.simulation.dt, params.environment.gravity
    body = params.body
    vx, vy, vz = run.column("vx"), run.column("vy"), run.column("vz")
    p, q, r = run.column("p"), run.column("q"), run.column("r")
    kinetic = 0.5 * m * (vx**2 + vy**2 + vz**2) + 0.5 * (
        body.inertia_xx * p**2 + body.inertia_yy * q**2 + body.inertia_zz * r**2)
    inertia = np.array([PARAMS.wheel.inertia_front] * 2 + [PARAMS.wheel.inertia_rear] * 2)
    spin0 = speed / PARAMS.wheel.rolling_radius
    wheels_lost = 0.5 * float(np.sum(inertia * (spin0**2 - run.wheels[:, W_OMEGA]**2)))
    lost = float(kinetic[0] - kinetic[-1]) + wheels_lost
    k = 0.5 * PARAMS.aerodynamics.air_density * PARAMS.road_load.drag_area
    drag = float(np.sum(k * np.sqrt(vx**2 + vy**2 + vz**2) * vx**2)) * dt
    heights = corner_heights(run)
    normal = np.column_stack([run.column(f"{c.label}_normal_force") for c in CORNERS])
    suspension = -float(np.sum(normal[:-1] * np.diff(heights, axis=0)))  # work it took
    gravity = m * g * float(run.column("Z")[0] - run.column("Z")[-1])
    w = run.wheels
    spent = float(np.sum(w[:, W_E_BRAKE] + w[:, W_E_REGEN] + w[:, W_E_ROLL] + w[:, W_E_SLIP]
                         - w[:, W_E_DRIVE])) + drag + suspension - gravity
    initial = float(kinetic[0]) + 0.5 * float(np.sum(inertia)) * spin0**2
    assert abs(lost - spent) <= 0.01 * initial, (lost, spent, initial)
    if scenario.startswith("straight_braking"):
        assert float(np.sum(w[:, W_E_BRAKE])) > 0.8 * lost  # the brakes took most of it
    else:
        assert float(np.sum(w[:, W_E_SLIP])) > 0.5 * lost and np.all(w[:, W_E_BRAKE] == 0.0)


def test_braking_in_a_turn_holds_the_speed_then_tucks_in_and_stops() -> None:
    manoeuvre = get("braking_in_turn")
    run = simulate(RunConfig(PARAMS, manoeuvre, manoeuvre.duration))
    t, vx, r = run.column("t"), run.column("vx"), run.column("r")
    before = (t > 2.0) & (t < manoeuvre.brake_at)  # type: ignore[attr-defined]
    assert np.max(np.abs(vx[before] - PARAMS.simulation.speed)) < 0.1  # the speed held
    at_brake = float(np.interp(manoeuvre.brake_at, t, r))  # type: ignore[attr-defined]
    # Braking moves load to the front axle: the car turns in, its yaw rate grows although
    # the speed falls (≈ 0.15 → 0.21 rad/s within 0.5 s) ...
    assert np.max(r[t > manoeuvre.brake_at]) > 1.2 * at_brake  # type: ignore[attr-defined]
    assert vx[-1] < 1.0  # ... and it comes to rest, the steering held


def test_a_dead_front_corner_while_braking_pulls_the_car_to_the_healthy_side() -> None:
    """Front left dead (no drive, no brake, the steering free): the three other wheels
    brake, their moment turns the car right; the stop is longer; the corner reports its
    health bits from the fault on."""
    params = PARAMS.with_overrides(speed=V100)
    manoeuvre = StraightBraking()
    healthy = simulate(RunConfig(params, manoeuvre, 8.0))
    dead = simulate(RunConfig(params, manoeuvre, 8.0, faults=((Corner.FL, Fault.parse("dead")),)))
    assert np.all(dead.column("fl_longitudinal_force")[1:] > -200.0)  # rolling only
    assert stop_distance(dead, manoeuvre.brake_at)[0] > stop_distance(healthy,
                                                                      manoeuvre.brake_at)[0]
    assert np.all(healthy.column("r") == 0.0)  # symmetric: not a trace of yaw
    assert np.min(dead.column("r")) < -0.1 and dead.column("yaw")[-1] < -0.3


@pytest.mark.parametrize("controller", ["p", "lqg", "ff", "4ws", "hinf"])
def test_every_controller_brakes_to_standstill_and_fades_out(controller: str) -> None:
    """Braking from 100 km/h to standstill on a μ-split of snow and ice with the steering
    held and a controller active: every command finite, none once the reference speed is
    below 2 m/s (the rear wheels lock below ABS's release speed: the reference falls at
    15 m/s² from there), and the compiled engine gives the nodes' cores' bits."""
    from acm_vehicle_sim.engine.inprocess import simulate_cores

    params = PARAMS.with_overrides(speed=V100)
    config = RunConfig(params, get("mu_split_braking:mu_left=0.3,mu_right=0.1"), 25.0,
                       controller=controller)
    run = simulate(config)
    assert np.array_equal(run.series, simulate_cores(config).series)
    t, vx = run.column("t"), run.column("vx")
    assert vx[-1] < 0.01 and np.all(np.isfinite(run.series))
    rear, front = run.control[:, 2], run.control[:, 6]  # the commands, δr and Δδf
    assert np.all(np.isfinite(run.control[:, [2, 6]]))
    if controller != "ff":  # (a feedforward from δf, which is held at 0: nothing to do)
        assert max(np.max(np.abs(rear)), np.max(np.abs(front))) > 1e-5  # it acted
    slow = run.control[:, 0] > t[np.flatnonzero(vx < 2.0)[0]]
    assert np.all(rear[slow] == 0.0) and np.all(front[slow] == 0.0)


@pytest.mark.parametrize("toe", [0.05, 0.1])
def test_maximum_toe_brakes_by_the_front_tires_side_forces(toe: float) -> None:
    """The ACM's third brake: the front wheels toed in by ``toe`` (left −toe, right +toe),
    no pedal. Each rolls at the slip angle toe, and its side force F_y(toe) ⟂ to it brakes
    the car by F_y sin(toe); both together add 2 F_y(toe) sin(toe)/m (loads at the measured
    F_N) to the deceleration of the car without toe, within 5 %; the car stays straight."""
    from acm_vehicle_model import tire

    params = PARAMS.with_overrides(speed=V100, mu=0.9)
    plain = simulate(RunConfig(params, get("straight_braking:pedal=0.0"), 3.0))
    toed = simulate(RunConfig(params, get(f"straight_braking:pedal=0.0,toe={toe!r}"), 3.0))
    t = toed.column("t")
    window = (t >= 2.0) & (t <= 3.0)  # after the actuators and the treads have settled
    decel = float(np.polyfit(t[window], toed.column("vx")[window], 1)[0])
    base = float(np.polyfit(t[window], plain.column("vx")[window], 1)[0])
    c, e, ky1, ky2, fz0 = tire.coefficients(params.tire)
    side = sum(tire.mf_lateral_force(toe, float(np.mean(toed.column(f"{w}_normal_force")[window])),
                                     0.9, c, e, ky1, ky2, fz0) for w in ("fl", "fr"))
    predicted = base - side * math.sin(toe) / params.body.mass
    assert decel == pytest.approx(predicted, rel=0.05), (decel, predicted, base)
    assert np.max(np.abs(toed.column("yaw"))) < 1e-9
    assert toed.column("fl_steer_angle")[-1] == pytest.approx(-toe, abs=1e-6)
    assert toed.column("fr_steer_angle")[-1] == pytest.approx(toe, abs=1e-6)
