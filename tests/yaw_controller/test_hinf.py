"""The H∞ controller (``hinf``): the mixed-sensitivity synthesis meets its weights and closes
a stable loop on the design model, its Tustin discretisation keeps the controller's
response, it is scheduled like the others, and on the lane change it holds on both plants."""

from __future__ import annotations

import control
import numpy as np
import pytest

from acm_vehicle_model import params as vp
from acm_vehicle_model.reference_model import reference_for
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios.manoeuvres import LaneChange
from yaw_controller.design import design, error_system, hinf
from yaw_controller.gains import HinfGains, HinfWeights
from yaw_controller.linearize import linearize
from yaw_controller.schedule import scheduled_design

PARAMS = vp.load()


def response(h: HinfGains, f_hz: np.ndarray, dt: float) -> np.ndarray:
    """ΔΨ̇ → −δr of the discrete controller."""
    a, b, c = np.array(h.a), np.array(h.b), np.array(h.c)
    eye = np.eye(len(b))
    return np.array([c @ np.linalg.solve(z * eye - a, b) + h.d
                     for z in np.exp(2j * np.pi * f_hz * dt)])


def test_the_synthesis_meets_its_weights_and_closes_a_stable_loop() -> None:
    es = error_system(linearize(PARAMS), reference_for(PARAMS))
    h = hinf(es, PARAMS.simulation.dt)
    assert 0.0 < h.gamma < 1.0  # ‖[W1·S; W2·K·S]‖∞ < 1: the weights are met
    # the discrete loop: the design model sampled (ZOH) at dt with the controller, F = K
    dt = PARAMS.simulation.dt
    gd = control.sample_system(control.ss(control.minreal(es.tf(1, "r"), verbose=False)), dt)
    kd = control.ss(np.array(h.a), np.array(h.b).reshape(-1, 1), np.array(h.c).reshape(1, -1),
                    h.d, dt)
    loop = control.feedback(control.ss([], [], [], [[1.0]], dt), gd * kd)
    assert np.max(np.abs(loop.poles())) < 1.0
    # integral-like action, on the P law's side (F < 0 at low frequency, as F = −P)
    low = response(h, np.array([0.01]), dt)[0]
    assert abs(low) > 50.0 and np.real(low) < 0.0


def test_weights_are_validated() -> None:
    with pytest.raises(ValueError, match=r"hinf\.bandwidth"):
        HinfWeights(bandwidth=0.0)


@pytest.mark.slow
def test_the_scheduled_hinf_is_close_to_the_exact_design() -> None:
    q = PARAMS.with_overrides(speed=85.0 / 3.6)
    f = np.logspace(-1, 1.3, 30)
    s_h, e_h = scheduled_design(q, with_hinf=True).hinf, design(q, with_hinf=True).hinf
    assert s_h is not None and e_h is not None
    g_s, g_e = response(s_h, f, q.simulation.dt), response(e_h, f, q.simulation.dt)
    assert np.max(np.abs(g_s - g_e) / np.abs(g_e)) < 0.03


@pytest.mark.parametrize("plant", ["simple", "multibody"])
def test_hinf_on_the_lane_change(plant: str) -> None:
    lc = LaneChange()
    for mu in (0.7, 0.07):
        runs = {c: simulate(RunConfig(PARAMS.with_overrides(mu=mu), lc, lc.duration,
                                      controller=c, plant=plant)).summarize()
                for c in (None, "hinf")}
        cut = 1.0 - (runs["hinf"]["yaw_rate_error_rms_deg_s"]
                     / runs[None]["yaw_rate_error_rms_deg_s"])
        assert cut >= 0.75, (plant, mu, runs)
        assert runs["hinf"]["rear_steer_peak_deg"] <= 0.5
