"""The yaw controllers in closed loop with the in-process engine on ice: they cut the yaw-rate
error with small rear angles, a hot swap is bumpless, the LQG copes with a stuck actuator."""

from __future__ import annotations

import numpy as np
import pytest

from acm_corner_modules.faults import Fault
from acm_vehicle_model import params as vp
from acm_vehicle_model.corners import Corner
from acm_vehicle_sim.engine.inprocess import RunConfig, Swap, simulate
from driver_scenarios.manoeuvres import LaneChange
from yaw_controller.design import design

PARAMS = vp.load()


@pytest.fixture(scope="module")
def ice_runs() -> dict[str, dict]:
    gains = design(PARAMS)
    ice = PARAMS.with_overrides(mu=0.07)
    return {name: simulate(RunConfig(ice, LaneChange(), 10.0, controller=name,
                                     design=gains)).summarize()
            for name in (None, "p", "lqg")}


def test_controllers_cut_the_yaw_error_on_ice_with_small_rear_steer(ice_runs) -> None:  # type: ignore[no-untyped-def]
    none = ice_runs[None]["yaw_rate_error_rms_deg_s"]
    for name in ("p", "lqg"):
        run = ice_runs[name]
        assert run["yaw_rate_error_rms_deg_s"] <= 0.5 * none
        assert run["rear_steer_peak_deg"] <= 0.5
    p, lqg = ice_runs["p"]["yaw_rate_error_rms_deg_s"], ice_runs["lqg"]["yaw_rate_error_rms_deg_s"]
    assert 0.5 < p / lqg < 2.0  # similar, the thesis's finding


def test_hot_swap_in_process_is_bumpless() -> None:
    gains = design(PARAMS)
    ice = PARAMS.with_overrides(mu=0.07)
    for handover in (0.1, 0.0):  # with and without the fade of the command offset
        run = simulate(RunConfig(ice, LaneChange(), 10.0, controller="p",
                                 swaps=(Swap(4.0, "lqg"),), design=gains,
                                 handover_time=handover))
        t, active, cmd = run.control[:, 0], run.control[:, 1], run.control[:, 2]
        k = int(np.argmax(active > 0))
        assert t[k] == pytest.approx(4.0)
        assert np.degrees(abs(cmd[k] - cmd[k - 1])) <= 0.05


def test_lqg_copes_with_a_stuck_rear_left_actuator_on_ice() -> None:
    """Showcase: RL stuck from t = 2 s; the LQG steers with RR alone."""
    ice = PARAMS.with_overrides(mu=0.07)
    gains = design(PARAMS)
    base = simulate(RunConfig(ice, LaneChange(), 10.0)).summarize()
    healthy = simulate(RunConfig(ice, LaneChange(), 10.0, controller="lqg", design=gains))
    faulty = simulate(RunConfig(ice, LaneChange(), 10.0, controller="lqg", design=gains,
                                faults=((Corner.RL, Fault.parse("stuck@2")),)))
    rms = {k: r.summarize()["yaw_rate_error_rms_deg_s"] for k, r in
           (("healthy", healthy), ("stuck", faulty))}
    assert rms["healthy"] < rms["stuck"] < 0.5 * base["yaw_rate_error_rms_deg_s"]
    rl, rr = faulty.column("rl_steer_angle"), faulty.column("rr_steer_angle")
    t = faulty.column("t")
    assert np.ptp(rl[t > 2.01]) == 0.0  # stuck
    assert np.max(np.abs(rr[t > 2.0])) > np.max(np.abs(healthy.column("rr_steer_angle")))


def test_every_law_fades_out_towards_standstill() -> None:
    """The share of its commands a law gives at the reference speed the rear wheels measure:
    all at held speed (none measured) and from 5 m/s, none below 2 m/s, linear between; the
    reference speed falls no faster than 15 m/s² when the wheels lock."""
    import math

    from yaw_controller.controllers import N_MEMORY, S_SPEED, speed_fade

    memory = np.full(N_MEMORY, math.nan)
    assert speed_fade(memory, math.nan, 0.005) == 1.0 and math.isnan(memory[S_SPEED])
    assert [speed_fade(np.full(N_MEMORY, math.nan), v, 0.005)
            for v in (20.0, 5.0, 3.5, 2.0, 0.0)] == [1.0, 1.0, 0.5, 0.0, 0.0]
    memory = np.full(N_MEMORY, math.nan)
    speed_fade(memory, 20.0, 0.005)
    fades = [speed_fade(memory, 0.0, 0.005) for _ in range(400)]  # both rear wheels locked
    assert memory[S_SPEED] == 0.0 and fades[0] == 1.0
    # 20 m/s at 15 m/s² reaches 5 m/s after 1 s (200 steps) and 2 m/s after 1.2 s
    assert fades[198] == 1.0 > fades[200] and fades[238] > 0.0 == fades[240]
