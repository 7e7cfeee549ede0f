"""Speed scheduling (yaw_controller/schedule.py): the grid designs themselves at grid speeds
(90 km/h: today's), an interpolated controller close to the exact design in between, the
60 km/h design below 60 km/h; and the scheduled controllers on the ice lane change at 60 and
130 km/h."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from acm_vehicle_model import params as vp
from acm_vehicle_model.reference_model import reference_for
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios.manoeuvres import LaneChange
from yaw_controller.design import design
from yaw_controller.gains import Design
from yaw_controller.schedule import GRID_KMH, interpolate, scheduled_design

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
