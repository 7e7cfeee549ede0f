"""Property-based fuzzing of the pure cores of the car and its driver (hypothesis): the tire,
the steering actuator, the corner module, the chassis and the manoeuvres give a finite,
bounded output for any state, load, command and parameter set. Each defect fuzzing once
found is pinned by an ``@example``."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from acm_corner_modules.corner_module import CornerModule
from acm_vehicle_model import params as vp
from acm_vehicle_model import tire
from acm_vehicle_model.actuator import ActuatorStep
from acm_vehicle_model.corners import Corner
from acm_vehicle_model.rigid_body import ChassisModel, State, WheelLoad, to_wire
from driver_scenarios import manoeuvres
from driver_scenarios.closed_loop import is_closed_loop  # no δf(t): steers from the state
from tests.strategies import (
    ACTUATORS,
    PARAMS,
    TIRES,
    chassis_cases,
    corner_runs,
    finite,
    fuzz,
    loads,
    mus,
)

# --- tire ------------------------------------------------------------------------------------

@fuzz(500)
@given(TIRES, st.floats(-10.0, 10.0), loads, mus)
def test_lateral_force_finite_bounded_odd(t: vp.Tire, alpha: float, fz: float, mu: float
                                          ) -> None:
    fy = tire.lateral_force(t, alpha, fz, mu)
    assert abs(fy) <= mu * max(fz, 0.0) * (1.0 + 1e-9)  # finite, and 0 for a lifted wheel
    assert tire.lateral_force(t, -alpha, fz, mu) == -fy


@fuzz(300)
@given(finite, st.floats(-1e300, 0.0) | st.floats(1e-300, 1e300), mus)
def test_lateral_force_packaged_tire_any_slip_and_load(alpha: float, fz: float, mu: float
                                                       ) -> None:
    """Any slip, loads short of the under/overflow edges (those are tested below)."""
    fy = tire.lateral_force(PARAMS.tire, alpha, fz, mu)
    assert abs(fy) <= mu * max(fz, 0.0) * (1.0 + 1e-9)
    assert tire.lateral_force(PARAMS.tire, -alpha, fz, mu) == -fy


@fuzz(300)
@given(TIRES, finite, st.floats(100.0, 1e5), st.floats(0.05, 2.0))
def test_cornering_stiffness_finite_and_is_the_slope_at_zero(t: vp.Tire, fz_any: float,
                                                             fz: float, mu: float) -> None:
    k_any = tire.cornering_stiffness(t, fz_any)
    assert 0.0 <= k_any <= t.cornering_stiffness_factor * t.nominal_load * (1.0 + 1e-12)
    assert fz_any > 0.0 or k_any == 0.0
    k = tire.cornering_stiffness(t, fz)
    h = 1e-8
    slope = (tire.lateral_force(t, h, fz, mu) - tire.lateral_force(t, -h, fz, mu)) / (2 * h)
    assert slope == pytest.approx(k, rel=1e-5)


@fuzz(200)
@given(finite, st.floats(0.0, 1e-300, exclude_min=True), st.floats(0.0, 2.0, exclude_min=True))
@example(0.1, 5e-324, 0.3)
def test_lateral_force_tiny_load_or_mu(alpha: float, fz: float, mu: float) -> None:
    assert math.isfinite(tire.lateral_force(PARAMS.tire, alpha, fz, mu))
    assert math.isfinite(tire.lateral_force(PARAMS.tire, alpha, 1.0, mu))


@fuzz(50)
@given(finite, st.floats(1e307, 1.7e308), st.floats(1.0, 2.0))
@example(0.1, 1e308, 2.0)
def test_lateral_force_huge_load(alpha: float, fz: float, mu: float) -> None:
    assert math.isfinite(tire.lateral_force(PARAMS.tire, alpha, fz, mu))


@fuzz(50)
@given(st.floats(0.0, 1.0), st.floats(1e307, 1.7e308))
@example(0.0, 1e308)
def test_lateral_force_huge_slip_non_negative_curvature(e: float, alpha: float) -> None:
    t = dataclasses.replace(PARAMS.tire, curvature_factor=e)
    assert math.isfinite(tire.lateral_force(t, alpha, 4000.0, 0.7))


# --- steering actuator -----------------------------------------------------------------------

@fuzz(500)
@given(ACTUATORS, st.floats(1e-4, 1.0), st.floats(0.0, 1.0), st.floats(allow_nan=False))
def test_actuator_stays_in_range_and_rate_limit(a: vp.Actuator, dt: float, where: float,
                                                command: float) -> None:
    step = ActuatorStep.create(a, dt)
    angle = (2.0 * where - 1.0) * a.max_angle
    # ±inf acts as a huge command; NaN would give NaN: the corner module rejects it first.
    new = step.advance(angle, command)
    assert abs(new) <= a.max_angle
    assert abs(new - angle) <= a.max_rate * dt * (1.0 + 1e-12) + 1e-15
    target = max(-a.max_angle, min(a.max_angle, command))
    lo, hi = sorted((angle, target))
    assert lo - 1e-12 <= new <= hi + 1e-12  # moves towards the command, never past it


# --- corner module ---------------------------------------------------------------------------

@pytest.mark.slow
@fuzz(150)
@given(corner_runs())
def test_corner_module_reports_finite_and_validates_commands(
        run: tuple[vp.VehicleParams, Corner, list[tuple[float | None, State]]]) -> None:
    params, corner, steps = run
    module = CornerModule(params, corner)
    actuator = params.actuator_front if corner.is_front else params.actuator_rear
    dt = params.simulation.dt
    rejected = saturated = 0
    for k, (command, x) in enumerate(steps):
        before = module.command
        if command is not None:
            module.set_command(command)
            if not math.isfinite(command):
                rejected += 1
                assert module.command == before
            elif abs(command) > actuator.max_angle:
                saturated += 1
                assert module.command == math.copysign(actuator.max_angle, command)
            else:
                assert module.command == command
        assert (module.rejected_commands, module.saturated_commands) == (rejected, saturated)
        previous = module.angle
        report = module.step(to_wire(k, x))
        assert report.step == k
        values = (report.steer_angle, report.steer_rate, report.normal_force,
                  report.lateral_force)
        assert all(math.isfinite(v) for v in values), report
        assert abs(report.steer_angle) <= actuator.max_angle
        assert abs(report.steer_angle - previous) <= actuator.max_rate * dt * (1 + 1e-9) + 1e-15
        assert report.normal_force >= 0.0
        mu = params.environment.friction_coefficient
        assert abs(report.lateral_force) <= mu * report.normal_force * (1.0 + 1e-9)


# --- chassis ---------------------------------------------------------------------------------

@fuzz(200)
@given(chassis_cases())
def test_chassis_derivative_and_step_finite(
        case: tuple[vp.VehicleParams, State, list[WheelLoad], int]) -> None:
    params, x, loads_, substeps = case
    model = ChassisModel(params)
    xdot = model.derivative(x, loads_)
    assert len(xdot) == 12 and all(math.isfinite(v) for v in xdot), xdot
    assert xdot[6] == 0.0  # constant forward speed
    x1 = model.step(x, loads_, params.simulation.dt, substeps)
    assert all(math.isfinite(v) for v in x1), x1
    assert x1[6] == x[6]
    assert all(math.isfinite(v) for v in model.specific_force(x, loads_))


# --- driver manoeuvres -----------------------------------------------------------------------

def amplitude(m: object) -> float:
    """The largest ``amplitude`` of a manoeuvre or of the manoeuvres it is built from."""
    if not dataclasses.is_dataclass(m):
        return 0.0
    own = getattr(m, "amplitude", 0.0)
    return max([own, *(amplitude(getattr(m, f.name)) for f in dataclasses.fields(m))])


@fuzz(300)
@given(st.sampled_from(sorted(n for n, m in manoeuvres.SCENARIOS.items()
                              if not is_closed_loop(m))), finite)
def test_manoeuvres_finite_for_any_time(name: str, t: float) -> None:
    m = manoeuvres.get(name)
    delta = m.front_steer(t)
    assert abs(delta) <= amplitude(m)
    if t <= getattr(m, "start", 0.0):  # every run starts straight
        assert delta == 0.0
