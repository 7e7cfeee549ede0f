"""The pure model core: tire, actuator, kinematics, equilibrium (thesis chapter 5)."""

from __future__ import annotations

import math

import pytest

from acm_vehicle_model import params as vp
from acm_vehicle_model import tire
from acm_vehicle_model.actuator import ActuatorStep
from acm_vehicle_model.corners import CORNERS, Corner, corner_forces, corner_geometry
from acm_vehicle_model.geometry import euler_to_quaternion, quaternion_to_euler
from acm_vehicle_model.params import Actuator
from acm_vehicle_model.rigid_body import ChassisModel, WheelLoad, initial_state, to_wire

PARAMS = vp.load()


def test_magic_formula_peak_is_mu_fz_and_small_slip_does_not_depend_on_mu() -> None:
    t = PARAMS.tire
    fz = 3900.0
    for mu in (0.7, 0.07):
        peak = max(tire.lateral_force(t, a * 1e-4, fz, mu) for a in range(0, 3000))
        assert peak == pytest.approx(mu * fz, rel=1e-4)
        alpha_peak = tire.peak_slip_angle(t, fz, mu)
        assert tire.lateral_force(t, alpha_peak, fz, mu) == pytest.approx(mu * fz, rel=1e-6)
    small = 1e-4
    assert tire.lateral_force(t, small, fz, 0.07) == pytest.approx(
        tire.lateral_force(t, small, fz, 0.7), rel=2e-3)
    # slope at zero = cornering stiffness, independent of mu; force to the left for α > 0
    assert tire.lateral_force(t, small, fz, 0.7) / small == pytest.approx(
        tire.cornering_stiffness(t, fz), rel=1e-3)
    assert tire.lateral_force(t, -0.01, fz, 0.7) < 0.0
    assert tire.lateral_force(t, 0.01, 0.0, 0.7) == 0.0


def test_actuator_lag_rate_and_angle_limits() -> None:
    dt = 0.005
    lag = ActuatorStep.create(Actuator(max_angle=1.0, max_rate=100.0, time_constant=0.02), dt)
    assert lag.advance(0.0, 0.1) == pytest.approx(0.1 * (1 - math.exp(-dt / 0.02)), rel=1e-12)
    rate = ActuatorStep.create(Actuator(max_angle=1.0, max_rate=0.5, time_constant=0.0), dt)
    assert rate.advance(0.0, 0.3) == pytest.approx(0.5 * dt)
    clamp = ActuatorStep.create(Actuator(max_angle=0.05, max_rate=100.0, time_constant=0.0), dt)
    assert clamp.advance(0.0, 0.3) == 0.05
    assert clamp.advance(0.0, -0.3) == -0.05


def test_quaternion_round_trip() -> None:
    for angles in ((0.01, -0.02, 0.3), (-0.2, 0.1, -2.9), (0.0, 0.0, math.pi / 2)):
        assert quaternion_to_euler(euler_to_quaternion(*angles)) == pytest.approx(angles, abs=1e-12)


def test_static_equilibrium_is_at_rest() -> None:
    model = ChassisModel(PARAMS)
    x = initial_state(PARAMS)
    state = to_wire(0, x)
    loads = []
    for geom in model.geometry:
        f = corner_forces(PARAMS, geom, state, 0.0)
        assert f.normal_force == pytest.approx(geom.static_load)
        assert f.lateral_force == 0.0
        loads.append(WheelLoad(0.0, f.normal_force, f.lateral_force))
    xdot = model.derivative(x, loads)
    assert xdot[0] == PARAMS.simulation.speed
    assert max(abs(v) for v in xdot[1:]) < 1e-9


def test_contact_point_velocity_is_rigid_body_kinematics() -> None:
    """v_i = v + ω × r_i: in a pure left yaw the left wheels are slower than the right ones."""
    r = 0.1
    state = to_wire(0, (0, 0, PARAMS.body.cg_height, 0, 0, 0, 25.0, 0, 0, 0, 0, r))
    alphas = {c: corner_forces(PARAMS, corner_geometry(PARAMS, c), state, 0.0).slip_angle
              for c in CORNERS}
    b = PARAMS.body
    # α = −atan(v_y,i / v_x,i) with v_x,i = vx − r y_i and v_y,i = r x_i
    assert alphas[Corner.FL] == pytest.approx(
        -math.atan2(r * b.cg_to_front_axle, 25.0 - r * b.half_track_front), rel=1e-12)
    assert alphas[Corner.RR] == pytest.approx(
        -math.atan2(-r * b.cg_to_rear_axle, 25.0 + r * b.half_track_rear), rel=1e-12)


def test_roll_lifts_the_left_side_and_unloads_it() -> None:
    x = (0, 0, PARAMS.body.cg_height, 0.01, 0, 0, 25.0, 0, 0, 0, 0, 0)
    state = to_wire(0, x)
    fl = corner_forces(PARAMS, corner_geometry(PARAMS, Corner.FL), state, 0.0)
    fr = corner_forces(PARAMS, corner_geometry(PARAMS, Corner.FR), state, 0.0)
    assert fl.normal_force < corner_geometry(PARAMS, Corner.FL).static_load < fr.normal_force
