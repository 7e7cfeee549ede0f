"""The full corner's wheel phase (corner_wheel.py) on a quarter car: a quarter of the body's
mass on one corner, its speed integrated with the corner's force held over each exchange
step as the chassis holds it. Braking against the closed form, ABS against a locked wheel,
the sub-steps' convergence, standstill, a grade, a start on ice, the energy books."""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np
import pytest

from acm_corner_modules.corner_wheel import (
    K_RE,
    W_BRAKE,
    W_E_BRAKE,
    W_E_DRIVE,
    W_E_REGEN,
    W_E_ROLL,
    W_E_SLIP,
    W_KAPPA,
    W_MOTOR,
    W_MU,
    W_OMEGA,
    initial_wheel,
    wheel_params,
    wheel_phase,
)
from acm_corner_modules.faults import FaultKind
from acm_vehicle_model import params as vp
from acm_vehicle_model.corners import P_MU, Corner, corner_geometry, corner_params
from acm_vehicle_model.tire_combined import peak_slip

PARAMS = vp.load()
G = PARAMS.environment.gravity
QUARTER = PARAMS.body.mass / 4.0
V100 = 100.0 / 3.6


@dataclass
class Run:
    t: np.ndarray
    speed: np.ndarray
    distance: np.ndarray
    kappa: np.ndarray
    motor: np.ndarray
    brake: np.ndarray
    wheel: np.ndarray  # the final wheel state
    wheel_speed: np.ndarray  # Ω R_e

    def stop_distance(self) -> float:
        """Distance to the first step at which the speed is no longer positive."""
        stopped = np.flatnonzero(self.speed <= 0.0)
        assert len(stopped), "never stopped"
        return float(self.distance[stopped[0]])


def quarter_car(mu: float, v0: float, *, request: float = 0.0, duration: float = 12.0,
                abs_on: bool = True, tcs_on: bool = True, substeps: int | None = None,
                grade: float = 0.0, fault: FaultKind = FaultKind.NONE) -> Run:
    """The corner's wheel under a quarter of the car, straight on a road of friction ``mu``
    rising at ``grade`` (tan of the angle), the torque ``request`` held from t = 0, the
    wheel's ``fault`` acting from t = 0."""
    params = PARAMS
    if substeps is not None:
        assert params.wheel is not None
        params = dataclasses.replace(params, wheel=dataclasses.replace(params.wheel,
                                                                       substeps=substeps))
    cp = corner_params(params, corner_geometry(params, Corner.FL))
    cp[P_MU] = mu
    wp = wheel_params(params, Corner.FL, abs_on=abs_on, tcs_on=tcs_on)
    w = initial_wheel(wp, v0)
    theta = math.atan(grade)
    load, pull = QUARTER * G * math.cos(theta), -QUARTER * G * math.sin(theta)
    dt = params.simulation.dt
    steps = round(duration / dt)
    rows = np.empty((steps + 1, 7))
    v = x = 0.0
    v = v0
    for k in range(steps + 1):
        rows[k] = (k * dt, v, x, w[W_KAPPA], w[W_MOTOR], w[W_BRAKE], w[W_OMEGA] * wp[K_RE])
        fx, _ = wheel_phase(w, wp, cp, v, 0.0, load, request, dt, fault.code)
        a = (fx + pull) / QUARTER
        x += v * dt + 0.5 * a * dt * dt
        v += a * dt
    return Run(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], rows[:, 4], rows[:, 5], w,
               rows[:, 6])


def closed_form_stop(mu: float, v0: float) -> float:
    """s* = the brake's lag distance + v0²/(2 g (μ + f_r)) (no drag on a quarter car)."""
    assert PARAMS.brake is not None and PARAMS.wheel is not None
    lag = v0 * PARAMS.brake.time_constant
    return lag + v0 * v0 / (2.0 * G * (mu + PARAMS.wheel.rolling_resistance))


@pytest.mark.parametrize("mu", [0.9, 0.3])
def test_abs_stops_within_15_percent_of_the_closed_form_and_shorter_than_locked(
        mu: float) -> None:
    brake = -2500.0  # more than any wheel can transmit: the friction decides
    with_abs = quarter_car(mu, V100, request=brake, duration=20.0)
    locked = quarter_car(mu, V100, request=brake, duration=25.0, abs_on=False)
    s_star = closed_form_stop(mu, V100)
    ratio = with_abs.stop_distance() / s_star
    assert 1.0 <= ratio <= 1.15, ratio
    assert locked.stop_distance() > 1.2 * with_abs.stop_distance()
    # Without ABS the wheel locks at once (κ → −1) while the car still moves fast.
    fast = locked.speed > 5.0
    assert np.min(locked.kappa[fast]) < -0.99
    assert np.all(np.abs(locked.wheel_speed[fast][200:]) < 1e-9)
    # With it, the slip stays near the peak slip of the road it found (never knowing μ).
    peak = peak_slip(PARAMS.tire_longitudinal, mu)  # type: ignore[arg-type]
    held = (with_abs.t > 1.0) & (with_abs.speed > 3.0)
    assert np.all(np.abs(with_abs.kappa[held]) < peak)
    assert np.median(np.abs(with_abs.kappa[held])) > 0.8 * peak


def test_the_sub_steps_converge_at_first_order_and_one_is_stable() -> None:
    reference = quarter_car(0.9, V100, request=-2500.0, substeps=80, duration=6.0)
    errors = []
    for n in (1, 2, 4, 8, 16):
        run = quarter_car(0.9, V100, request=-2500.0, substeps=n, duration=6.0)
        errors.append(abs(run.stop_distance() - reference.stop_distance()))
    assert errors[0] < 0.01 * reference.stop_distance()  # one sub-step: stable, < 1 %
    ratios = [a / b for a, b in itertools.pairwise(errors)]
    assert all(1.5 < r < 3.0 for r in ratios), ratios  # halving h halves the error


def test_a_stop_and_a_standstill_give_finite_numbers_and_the_car_stays() -> None:
    run = quarter_car(0.9, V100, request=-2500.0, duration=20.0)
    assert np.all(np.isfinite(run.speed)) and np.all(np.isfinite(run.kappa))
    assert np.all(np.isfinite(run.wheel))
    stopped = run.t > 8.0
    assert np.max(np.abs(run.speed[stopped])) < 1e-3
    # After the stop it rocks back by at most the tread's deflection at the peak slip.
    assert np.ptp(run.distance[stopped]) < 0.03


def test_a_braked_car_on_a_10_percent_grade_creeps_less_than_1_cm_in_10_s() -> None:
    run = quarter_car(0.9, 0.0, request=-1000.0, duration=10.0, grade=0.10)
    assert abs(run.distance[-1]) < 0.01, run.distance[-1]
    free = quarter_car(0.9, 0.0, duration=3.0, grade=0.10)  # no brake: it rolls down
    assert free.distance[-1] < -1.0


def test_traction_control_starts_on_ice_without_spinning_the_wheel() -> None:
    mu = 0.07
    peak = peak_slip(PARAMS.tire_longitudinal, mu)  # type: ignore[arg-type]
    dt = PARAMS.simulation.dt
    with_tcs = quarter_car(mu, 0.0, request=700.0, duration=14.0)
    # 30 km/h within 3 % of the time the road's friction allows (v / (μ g)) ...
    reached = with_tcs.t[np.flatnonzero(with_tcs.speed >= 30.0 / 3.6)[0]]
    assert reached <= 1.03 * (30.0 / 3.6) / (mu * G), reached
    # ... the tread's slip above the peak for at most 0.1 s where the speed no longer caps it.
    assert PARAMS.tire_transient is not None
    free = with_tcs.speed > PARAMS.tire_transient.low_speed_limit
    over = np.sum(with_tcs.kappa[free] > peak) * dt
    assert over <= 0.1, over
    spinning = quarter_car(mu, 0.0, request=700.0, duration=3.0, tcs_on=False)
    assert np.max(spinning.kappa) > 3.0 * peak
    assert with_tcs.speed[600] > spinning.speed[600]


def test_energy_books_balance_within_1_percent_of_the_initial_kinetic_energy() -> None:
    # A full stop under ABS; regeneration alone for 4 s; regeneration and the brake to rest.
    for request, duration in ((-2500.0, 12.0), (-400.0, 4.0), (-700.0, 10.0)):
        run = quarter_car(0.9, V100, request=request, duration=duration)
        w = run.wheel
        assert PARAMS.wheel is not None
        inertia = PARAMS.wheel.inertia_front
        kinetic = 0.5 * QUARTER * V100**2 + 0.5 * inertia * (V100 / PARAMS.wheel.rolling_radius)**2
        final = 0.5 * QUARTER * run.speed[-1]**2 + 0.5 * inertia * w[W_OMEGA]**2
        spent = w[W_E_BRAKE] + w[W_E_ROLL] + w[W_E_SLIP] + w[W_E_REGEN] - w[W_E_DRIVE]
        assert abs(kinetic - final - spent) <= 0.01 * kinetic, (kinetic - final, spent)
        if request > -1000.0:
            assert w[W_E_REGEN] > 0.3 * (kinetic - final)  # the motor recovered energy
        assert all(w[i] >= 0.0 for i in (W_E_BRAKE, W_E_ROLL, W_E_REGEN, W_E_DRIVE))


def test_the_motor_keeps_its_torque_and_power_limits() -> None:
    assert PARAMS.motor is not None
    run = quarter_car(0.9, 5.0, request=5000.0, duration=6.0)
    assert np.max(run.motor) <= PARAMS.motor.max_torque + 1e-9
    power = run.motor * run.wheel_speed / PARAMS.wheel.rolling_radius  # type: ignore[union-attr]
    # The limit acts at each sub-step's starting speed; the wheel speeds up within it.
    assert np.max(power) <= PARAMS.motor.max_power * 1.001
    assert np.max(power) > 0.95 * PARAMS.motor.max_power  # it reached the power limit


def test_the_friction_estimate_finds_the_road_and_rises_where_it_cannot_see() -> None:
    for mu in (0.9, 0.3):
        run = quarter_car(mu, V100, request=-2500.0, duration=3.0)
        assert run.wheel[W_MU] == pytest.approx(mu, rel=0.02)
    cruising = quarter_car(0.3, V100, duration=1.0)  # no slip: μ not observable
    assert cruising.wheel[W_MU] == PARAMS.slip_control.friction_ceiling  # type: ignore[union-attr]


def test_the_full_corner_refuses_a_vehicle_file_without_its_sections() -> None:
    with pytest.raises(vp.ParameterError, match=r"^motor: missing section \(the full corner"):
        wheel_params(dataclasses.replace(PARAMS, motor=None), Corner.FL)
    assert PARAMS.wheel is not None
    bad = dataclasses.replace(PARAMS, wheel=dataclasses.replace(PARAMS.wheel,
                                                                loaded_radius=0.4))
    with pytest.raises(vp.ParameterError, match=r"^wheel.loaded_radius: 0.4 m exceeds"):
        wheel_params(bad, Corner.FL)


def test_each_wheel_fault_takes_what_it_says_from_the_corner() -> None:
    """A stuck brake locks the wheel whatever ABS asks; a failed brake leaves regeneration
    only; a failed motor neither drives nor regenerates (the brake takes every braking
    request); a dead corner neither drives nor brakes, its tire rolling freely."""
    brake, drive = -2500.0, 400.0
    healthy = quarter_car(0.9, V100, request=brake, duration=20.0)
    stuck = quarter_car(0.9, V100, request=0.0, duration=20.0, fault=FaultKind.BRAKE_STUCK)
    fast = stuck.speed > 5.0
    assert np.min(stuck.kappa[fast]) < -0.99 and stuck.wheel[W_E_DRIVE] == 0.0
    assert stuck.stop_distance() > 1.2 * healthy.stop_distance()  # ABS cannot release it
    assert PARAMS.brake is not None
    assert np.max(stuck.brake) == pytest.approx(PARAMS.brake.max_torque_front)
    no_brake = quarter_car(0.9, V100, request=brake, duration=3.0,
                           fault=FaultKind.BRAKE_FAILED)
    assert np.all(no_brake.brake == 0.0) and no_brake.wheel[W_E_BRAKE] == 0.0
    assert no_brake.wheel[W_E_REGEN] > 0.0  # the motor still slows it
    assert no_brake.speed[-1] > healthy.speed[round(3.0 / PARAMS.simulation.dt)]
    no_motor = quarter_car(0.9, V100, request=brake, duration=20.0,
                           fault=FaultKind.MOTOR_FAILED)
    assert np.all(no_motor.motor == 0.0) and no_motor.wheel[W_E_REGEN] == 0.0
    assert no_motor.stop_distance() == pytest.approx(healthy.stop_distance(), rel=0.02)
    stalled = quarter_car(0.9, 0.0, request=drive, duration=2.0, fault=FaultKind.MOTOR_FAILED)
    assert np.all(stalled.speed == 0.0) and stalled.wheel[W_E_DRIVE] == 0.0
    for request in (brake, drive):
        dead = quarter_car(0.9, V100, request=request, duration=3.0, fault=FaultKind.DEAD)
        assert np.all(dead.motor == 0.0) and np.all(dead.brake == 0.0)
        assert np.max(np.abs(dead.kappa[10:])) < 0.01  # rolls freely
        assert V100 - dead.speed[-1] < 0.5  # rolling resistance only
