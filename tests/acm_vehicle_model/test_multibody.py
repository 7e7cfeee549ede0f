"""The multibody plant (MuJoCo): equilibrium, consistency with the simple plant, what each added
effect does, its parameters' validation and its blow-up detection (pure cores, in-process)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from acm_corner_modules.faults import Fault, FaultKind
from acm_vehicle_model import multibody as mbp
from acm_vehicle_model import params as vp
from acm_vehicle_model import tire
from acm_vehicle_model.corners import Corner, corner_geometry, corner_params, wheel_forces
from acm_vehicle_model.metrics import load_transfer_peak, roll_peak_deg
from acm_vehicle_model.plant import DivergenceError
from acm_vehicle_model.series import series_digest
from acm_vehicle_sim.engine.inprocess import RunConfig, Swap, simulate, simulate_cores
from driver_scenarios.manoeuvres import get

PARAMS = vp.load()
LANE_CHANGE = get("lane_change")
STEP = get("step_steer")


def effects_off(params: vp.VehicleParams) -> vp.VehicleParams:
    """The multibody plant reduced to the simple one: negligible unsprung mass, a stiff tire,
    no relaxation, roll centres at the ground, no anti-roll bar, no camber."""
    assert params.multibody is not None
    mb = dataclasses.replace(
        params.multibody, unsprung_mass_front=2.0, unsprung_mass_rear=2.0,
        tire_vertical_stiffness=2e6, tire_vertical_damping=0.0,
        roll_centre_height_front=0.0, roll_centre_height_rear=0.0,
        anti_roll_stiffness_front=0.0, anti_roll_stiffness_rear=0.0, camber_gain_front=0.0,
        camber_gain_rear=0.0, camber_stiffness_factor=0.0, timestep=2.5e-4)
    assert params.tire_transient is not None
    transient = dataclasses.replace(params.tire_transient, lateral_relaxation_length=0.0)
    return dataclasses.replace(params, multibody=mb, tire_transient=transient)


def with_multibody(params: vp.VehicleParams, **changes: float) -> vp.VehicleParams:
    assert params.multibody is not None
    return dataclasses.replace(params, multibody=dataclasses.replace(params.multibody,
                                                                     **changes))


@pytest.mark.parametrize("mu", [0.7, 0.07])
def test_with_its_effects_off_the_multibody_plant_reproduces_the_simple_plant(mu: float) -> None:
    params = PARAMS.with_overrides(mu=mu)
    simple = simulate(RunConfig(params, LANE_CHANGE, LANE_CHANGE.duration))
    multi = simulate(RunConfig(effects_off(params), LANE_CHANGE, LANE_CHANGE.duration,
                               plant="multibody"))
    peak_s = np.max(np.abs(simple.column("r")))
    peak_m = np.max(np.abs(multi.column("r")))
    assert abs(peak_m / peak_s - 1.0) < 0.01  # issue: within 1 % (measured: 0.01 %)
    assert abs(multi.column("Y")[-1] - simple.column("Y")[-1]) < 0.02  # within 2 cm


def test_at_rest_the_multibody_plant_stays_in_its_static_equilibrium() -> None:
    plant = mbp.MultibodyPlant(PARAMS)
    start = plant.digest_state.copy()
    loads = np.zeros((4, 3))
    for _ in range(400):  # 2 s
        plant.integrate(loads)
    state = plant.digest_state
    assert state[0] == pytest.approx(2.0 * PARAMS.simulation.speed, rel=1e-9)  # X = v·t
    np.testing.assert_allclose(state[1:], start[1:], atol=1e-9)
    static = [corner_geometry(PARAMS, c).static_load for c in Corner]
    np.testing.assert_allclose([w.vertical_load for w in plant.wheel_states()], static,
                               rtol=1e-9)
    assert plant.specific_force(loads) == pytest.approx((0.0, 0.0, 9.81), abs=1e-9)


def test_the_cores_loop_computes_the_engines_bits_on_the_simple_plant() -> None:
    # simulate_cores is how the multibody plant runs in-process: on the simple plant it must
    # give the compiled engine's digest (swap, fault, noise included).
    config = RunConfig(PARAMS.with_overrides(mu=0.07), LANE_CHANGE, 6.0, controller="p",
                       swaps=(Swap(2.0, "lqg"),), gyro_noise_std=1e-4, noise_seed=3,
                       faults=((Corner.RR, Fault(FaultKind.OFFSET, 0.002, 1.0)),))
    engine, cores = simulate(config), simulate_cores(config)
    assert cores.digest == engine.digest
    np.testing.assert_array_equal(cores.series, engine.series)
    np.testing.assert_array_equal(cores.control, engine.control)


def test_multibody_runs_repeat_bit_for_bit_and_the_digest_covers_the_joints() -> None:
    config = RunConfig(PARAMS.with_overrides(mu=0.07), LANE_CHANGE, 4.0, controller="lqg",
                       plant="multibody")
    first, second = simulate(config), simulate(config)
    assert first.digest == second.digest
    assert first.digest != series_digest(first.series)  # body states and joint states


def test_default_multibody_lane_change_is_close_to_the_simple_plant() -> None:
    simple = simulate(RunConfig(PARAMS, LANE_CHANGE, LANE_CHANGE.duration)).summarize()
    multi = simulate(RunConfig(PARAMS, LANE_CHANGE, LANE_CHANGE.duration,
                               plant="multibody")).summarize()
    assert multi["yaw_rate_peak_deg_s"] == pytest.approx(simple["yaw_rate_peak_deg_s"],
                                                         rel=0.05)
    assert multi["lateral_offset_m"] == pytest.approx(simple["lateral_offset_m"], abs=0.2)


def _step_steer(params: vp.VehicleParams) -> np.ndarray:
    return simulate(RunConfig(params, STEP, 3.0, plant="multibody")).series


def test_roll_centres_and_anti_roll_bars_take_roll_out_of_the_body() -> None:
    base = effects_off(PARAMS)
    flat = _step_steer(base)
    raised = _step_steer(with_multibody(base, roll_centre_height_front=0.3,
                                        roll_centre_height_rear=0.3))
    stiff = _step_steer(with_multibody(base, anti_roll_stiffness_front=40000.0,
                                       anti_roll_stiffness_rear=20000.0))
    assert roll_peak_deg(raised) < 0.6 * roll_peak_deg(flat)  # (h − h_rc)/h = 0.45
    assert roll_peak_deg(stiff) < 0.8 * roll_peak_deg(flat)
    # The total lateral load transfer is statics (m a_y h): a higher roll centre only moves
    # it from the springs to the links; an anti-roll bar shifts it to its axle.
    front_flat = load_transfer_peak(flat)["front"]
    front_stiff = load_transfer_peak(stiff)["front"]
    assert front_stiff > front_flat


def test_camber_thrust_pushes_towards_the_lean_and_vanishes_without_camber() -> None:
    t = PARAMS.tire
    coeffs = tire.coefficients(t)
    fz = 4000.0
    for alpha in (0.0, 0.01, -0.03):
        assert tire.mf_lateral_force_cambered(alpha, 0.0, fz, 0.7, *coeffs, 0.8) == \
            tire.mf_lateral_force(alpha, fz, 0.7, *coeffs)
    thrust = tire.mf_lateral_force_cambered(0.0, 0.02, fz, 0.7, *coeffs, 0.8)
    assert thrust == pytest.approx(-0.8 * fz * 0.02, rel=0.02)  # −K_γ·γ at α = 0
    assert abs(tire.mf_lateral_force_cambered(0.5, -1.0, fz, 0.7, *coeffs, 0.8)) <= 0.7 * fz


def test_the_body_roll_leans_the_wheels_and_travel_adds_the_camber_gain() -> None:
    plant = mbp.MultibodyPlant(PARAMS)
    plant.data.qpos[mbp.Q_ROLL] = 0.01  # rolled right
    plant.data.qpos[mbp.Q_SUSPENSION + Corner.FR] = 0.02  # right front in bump
    plant.integrate(np.zeros((4, 3)))
    mb = PARAMS.multibody
    assert mb is not None
    wheels = plant.wheel_states()
    roll = plant.state[3]
    travel = plant.digest_state[12 + Corner.FR]
    assert wheels[Corner.FR].inclination == pytest.approx(roll + mb.camber_gain_front * travel)
    assert wheels[Corner.RL].inclination == pytest.approx(
        roll - mb.camber_gain_rear * plant.digest_state[12 + Corner.RL])


def test_the_slip_angle_relaxes_over_the_relaxation_length() -> None:
    cp = corner_params(PARAMS, corner_geometry(PARAMS, Corner.FL))
    dt, vx, sigma = PARAMS.simulation.dt, 25.0, cp[-1]
    assert sigma == PARAMS.tire_transient.lateral_relaxation_length  # type: ignore[union-attr]
    _, alpha = wheel_forces(cp, 0.01, vx, 0.0, 4000.0, 0.0, 0.0, dt)
    assert alpha == pytest.approx(0.01 * (1.0 - math.exp(-vx * dt / sigma)), rel=1e-12)
    _, first = wheel_forces(cp, 0.01, vx, 0.0, 4000.0, 0.0, math.nan, dt)
    assert first == 0.01  # the first step starts settled


def test_a_missing_multibody_section_is_refused_naming_it() -> None:
    simple_only = dataclasses.replace(PARAMS, multibody=None)
    with pytest.raises(vp.ParameterError, match=r"^multibody: missing section"):
        mbp.MultibodyPlant(simple_only)


@pytest.mark.parametrize(("changes", "message"), [
    ({"timestep": 0.0015}, "multibody.timestep: 0.0015 s does not divide"),
    ({"timestep": 0.005, "tire_vertical_stiffness": 5e6},
     "multibody.timestep: 0.005 s is too long for the front wheel-hop mode"),
    ({"roll_centre_height_rear": 0.6}, "multibody.roll_centre_height_rear: 0.6 m is not below"),
    ({"unsprung_mass_front": 200.0}, "multibody.unsprung_mass_front: 200 kg per corner"),
])
def test_inconsistent_multibody_values_are_refused_naming_the_field(
        changes: dict[str, float], message: str) -> None:
    with pytest.raises(vp.ParameterError, match=f"^{message}"):
        mbp.MultibodyPlant(with_multibody(PARAMS, **changes))


def test_an_out_of_range_multibody_value_is_refused_at_load_naming_field_and_range(
        tmp_path: object) -> None:
    text = vp.DEFAULT_VEHICLE_FILE.read_text().replace(
        "lateral_relaxation_length: {value: 0.45", "lateral_relaxation_length: {value: -0.1")
    path = tmp_path / "vehicle.yaml"  # type: ignore[operator]
    path.write_text(text)
    with pytest.raises(vp.ParameterError,
                       match=r"^tire_transient.lateral_relaxation_length: -0.1 is outside the "
                             r"allowed range \[0, 5\] m"):
        vp.load(path)


def test_a_file_with_the_old_multibody_keys_is_told_where_they_moved(tmp_path: Path) -> None:
    text = vp.DEFAULT_VEHICLE_FILE.read_text().replace(
        "  timestep: {value: 0.001", "  wheel_radius: {value: 0.3, unit: m}\n"
        "  timestep: {value: 0.001")
    path = tmp_path / "vehicle.yaml"
    path.write_text(text)
    with pytest.raises(vp.ParameterError, match=r"^multibody.wheel_radius: moved to "
                                                r"wheel.loaded_radius"):
        vp.load(path)


def test_the_multibody_plant_needs_the_wheel_and_tire_transient_sections() -> None:
    for section in ("wheel", "tire_transient"):
        with pytest.raises(vp.ParameterError, match=f"^{section}: missing section \\(the "
                                                    "multibody plant needs it"):
            mbp.MultibodyPlant(dataclasses.replace(PARAMS, **{section: None}))


def test_a_blow_up_stops_the_plant_naming_the_step_and_the_quantity() -> None:
    plant = mbp.MultibodyPlant(PARAMS)
    loads = np.zeros((4, 3))
    plant.integrate(loads)
    plant.data.qvel[mbp.Q_ROLL] = math.nan
    with pytest.raises(DivergenceError, match=r"^step 2: MuJoCo: Nan, Inf or huge value in "
                                              r"QVEL at DOF 5 \(roll\)$"):
        plant.integrate(loads)
    tilted = mbp.MultibodyPlant(PARAMS)
    tilted.data.qpos[mbp.Q_PITCH] = 1.2
    with pytest.raises(DivergenceError, match=r"^step 1: pitch 1.2 rad is beyond ±1 rad"):
        tilted.integrate(loads)
