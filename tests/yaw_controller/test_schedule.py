"""Speed scheduling (yaw_controller/schedule.py): the grid designs themselves at grid speeds
(90 km/h: today's), an interpolated controller close to the exact design in between, the
60 km/h design below 60 km/h; the scheduled controllers on the ice lane change at 60 and
130 km/h; and with free speed the schedule at every step: the bits of the design at the
speed the wheels measure, Kr(v) with it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from acm_vehicle_model import params as vp
from acm_vehicle_model.reference_model import kr_at, kr_model, reference_for, reference_update
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios.manoeuvres import LaneChange
from yaw_controller.controllers import CONTROLLERS, ControllerInput, create, law_gains
from yaw_controller.design import design
from yaw_controller.gains import Design
from yaw_controller.schedule import GRID_KMH, interpolate, run_design, scheduled_design

PARAMS = vp.load()


def at(kmh: float, mu: float = 0.7) -> vp.VehicleParams:
    return PARAMS.with_overrides(speed=kmh / 3.6, mu=mu)


def lqg_response(d: Design, f_hz: np.ndarray) -> np.ndarray:
    """ΔΨ̇ → δr of the discrete LQG controller, its δr fed back into the estimator."""
    ad, bd, lq = np.array(d.estimator_a), np.array(d.estimator_b), np.array(d.lq_gain)
    a = ad - np.outer(bd[:, 0], lq)
    z = np.exp(2j * np.pi * f_hz * d.dt)
    eye = np.eye(len(a))
    return np.array([-lq @ np.linalg.solve(zi * eye - a, bd[:, 1]) for zi in z])


def test_the_grid_designs_are_the_designs_there() -> None:
    assert scheduled_design(PARAMS) == design(PARAMS)  # 90 km/h: the thesis's
    for kmh in GRID_KMH:
        assert scheduled_design(at(kmh)) == design(at(kmh)), kmh


@pytest.mark.parametrize("kmh", [65.0, 85.0, 115.0])
def test_between_grid_speeds_the_controller_is_close_to_the_exact_design(kmh: float) -> None:
    f = np.logspace(-1, 1.3, 40)
    scheduled, exact = scheduled_design(at(kmh)), design(at(kmh))
    assert scheduled.reference == exact.reference == reference_for(at(kmh))  # Kr(v) exact
    g_s, g_e = lqg_response(scheduled, f), lqg_response(exact, f)
    assert np.max(np.abs(g_s - g_e) / np.abs(g_e)) < 0.02
    assert scheduled.p_gain == exact.p_gain
    assert scheduled.feedforward is not None and exact.feedforward is not None
    for field in ("rear_r", "front_r"):  # their 1/v terms: ≈ 1.3 % off at 65 km/h
        assert getattr(scheduled.feedforward, field) == pytest.approx(
            getattr(exact.feedforward, field), rel=0.02)


def test_outside_the_grid_the_end_designs_with_the_speeds_own_reference() -> None:
    low, sixty = scheduled_design(at(40.0)), design(at(60.0))
    assert low.lq_gain == sixty.lq_gain and low.estimator_a == sixty.estimator_a
    assert low.reference == reference_for(at(40.0)) != sixty.reference
    assert scheduled_design(at(150.0)).lq_gain == design(at(130.0)).lq_gain


def test_interpolation_refuses_mismatched_designs() -> None:
    a, b = design(at(60.0)), design(at(70.0))
    with pytest.raises(ValueError, match="weight"):
        interpolate(a, b, 1.5, a.reference)
    with pytest.raises(ValueError, match="dt"):
        interpolate(a, dataclasses.replace(b, dt=0.001), 0.5, a.reference)


def rms_cut(kmh: float, controller: str) -> tuple[float, dict[str, float]]:
    lc = LaneChange()
    runs = [simulate(RunConfig(at(kmh, 0.07), lc, lc.duration, controller=c)).summarize()
            for c in (None, controller)]
    return (1.0 - runs[1]["yaw_rate_error_rms_deg_s"] / runs[0]["yaw_rate_error_rms_deg_s"],
            runs[0]["friction_use_peak"])


def test_scheduled_controllers_on_ice_at_60_and_130_kmh() -> None:
    """60 km/h: each cuts RMS ΔΨ̇ by ≥ 50 %. 130 km/h: the manoeuvre asks for more than the
    ice gives (the uncontrolled car uses all of it, and spins): P and LQG cannot help there
    (docs/control.md gives their figures); 4WS still cuts by ≥ 50 %."""
    for controller in ("p", "lqg", "4ws"):
        cut, _ = rms_cut(60.0, controller)
        assert cut >= 0.5, controller
    cut, friction = rms_cut(130.0, "4ws")
    assert min(friction.values()) > 0.99 and cut >= 0.5


def test_one_design_rule_with_or_without_a_user_controller() -> None:
    """Off the grid (75 km/h), a run with a user controller designs as every other run does
    (``run_design``: the scheduled design), so P's digest does not depend on whether a user
    class stands by beside it (it did when the user's check designed unscheduled)."""
    from acm_vehicle_sim.cli.parser import build_parser
    from acm_vehicle_sim.cli.run import configure
    from yaw_controller.schedule import run_design

    argv = ["simulate", "lane_change", "--speed-kmh", "75", "--controller", "p",
            "--duration", "1.5"]
    alone = configure(build_parser().parse_args(argv))
    beside = configure(build_parser().parse_args(
        [*argv, "--standby", "tests.user_toys:Misbehaving"]))
    assert beside.design == run_design(alone.params, ["p"])
    assert beside.design != design(alone.params)  # off the grid: not the unscheduled one
    assert simulate(alone).digest == simulate(beside).digest


SPEEDS_KMH = [30.0, 60.0, 64.9, 72.3, 90.0, 97.5, 130.0, 145.0]


def test_the_free_speed_design_carries_the_grid_and_survives_its_file() -> None:
    held, free = run_design(PARAMS, ["hinf"]), run_design(PARAMS, ["hinf"], free_speed=True)
    assert held.schedule is None and free.schedule is not None
    assert dataclasses.replace(free, schedule=None) == held  # the run speed's gains unchanged
    assert free.schedule.speeds_kmh == list(GRID_KMH)
    assert free.schedule.designs == [scheduled_design(at(g), with_hinf=True) for g in GRID_KMH]
    assert Design.loads(free.dumps()) == free
    with pytest.raises(ValueError, match="not a valid design"):
        Design.loads(free.dumps().replace('"speeds_kmh"', '"speeds"'))


@pytest.mark.parametrize("law", sorted(CONTROLLERS))
def test_at_every_step_the_gains_are_the_design_at_the_speed_measured(law: str) -> None:
    """A free-speed controller fed the wheel speed v gives, step for step, the bits of the
    controller designed at v (held speed): its gains and Kr(v) there, on the grid, between
    and beyond it."""
    free = run_design(PARAMS, [law], free_speed=True)
    rng = np.random.default_rng(7)
    for kmh in SPEEDS_KMH:
        v = kmh / 3.6
        fixed = create(law, run_design(at(kmh), [law]), max_angle=0.1, params=at(kmh))
        scheduled = create(law, free, max_angle=0.1, params=PARAMS)
        # 4WS's bound on Δδf, the same 0.5° at every speed (not scheduled), is 1 ulp off
        # where ``interpolate`` mixes it with itself
        assert fixed.max_correction == pytest.approx(scheduled.max_correction, rel=1e-15)
        fixed.max_correction = scheduled.max_correction
        assert kr_at(np.array(kr_model(PARAMS)), v) == reference_for(at(kmh)).kr
        for k in range(40):
            r, front, rear = rng.normal(0.0, [0.1, 0.02, 0.005])
            a = fixed.step(ControllerInput(k, r, front, rear))
            b = scheduled.step(ControllerInput(k, r, front, rear, v))
            assert (a.rear_command, a.front_correction, a.yaw_rate_desired) == (
                b.rear_command, b.front_correction, b.yaw_rate_desired), (kmh, k)
        assert np.array_equal(scheduled.gains, law_gains(law, fixed.law, fixed.design)[1])


def test_while_the_car_slows_the_gains_and_kr_follow_the_speed() -> None:
    """Braking from 130 to 15 km/h at 8 m/s² in 4 s under a steady δf: Ψ̇des is the
    reference filter of Kr(v)·δf with v the speed the wheels measure at every step (Kr falls
    with v), and the LQG gains are the design at v all the way down to 60 km/h, whose design
    they keep below it."""
    free = run_design(PARAMS, ["lqg"], free_speed=True)
    core = create("lqg", free, max_angle=0.1)
    model = np.array(kr_model(PARAMS))
    dt, front, desired = free.dt, 0.01, 0.0
    for k in range(round(4.0 / dt)):
        v = 130.0 / 3.6 - 8.0 * k * dt
        out = core.step(ControllerInput(k, 0.0, front, 0.0, v))
        assert out.yaw_rate_desired == desired, k
        desired = reference_update(core.ref_a, kr_at(model, v), desired, front)
        if k % 50 == 0:
            there = scheduled_design(PARAMS.with_overrides(speed=max(v, 60.0 / 3.6)))
            assert np.array_equal(core.gains, law_gains("lqg", core.law, there)[1]), k
    assert kr_at(model, v) < 0.5 * kr_at(model, 130.0 / 3.6)
