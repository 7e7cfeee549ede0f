"""In-process runs of the composed cores against the thesis's figures and a coupled reference."""

from __future__ import annotations

import numpy as np
import pytest

from acm_vehicle_model import params as vp
from acm_vehicle_model.reference import simulate_reference
from acm_vehicle_model.reference_model import THESIS_KR
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios.manoeuvres import LaneChange, StepSteer, get
from yaw_controller.design import design

PARAMS = vp.load()


def run(scenario: str, mu: float = 0.7) -> dict:
    m = get(scenario)
    return simulate(RunConfig(PARAMS.with_overrides(mu=mu), m, m.duration)).summarize()


def test_step_steer_gain_equals_thesis_kr() -> None:
    s = run("step_steer")
    assert s["steady_state_yaw_gain"] == pytest.approx(THESIS_KR, rel=1e-3)  # as calibrated


def test_lane_change_matches_thesis_figures() -> None:
    dry = run("lane_change", 0.7)
    assert dry["front_steer_peak_deg"] == pytest.approx(0.2, abs=0.025)
    assert 1.4 <= dry["yaw_rate_peak_deg_s"] <= 2.0
    assert 3.0 <= dry["lateral_offset_m"] <= 4.0
    ice = run("lane_change", 0.07)
    assert ice["yaw_rate_peak_deg_s"] < dry["yaw_rate_peak_deg_s"]
    assert ice["beta_peak_deg"] > dry["beta_peak_deg"]
    assert dry["axles_at_friction_limit"] == []
    assert ice["axles_at_friction_limit"]  # at least one axle saturates on ice


def test_same_run_same_digest_and_noise_is_seeded() -> None:
    m = LaneChange()
    a = simulate(RunConfig(PARAMS, m, 2.0)).digest
    assert a == simulate(RunConfig(PARAMS, m, 2.0)).digest
    assert a != simulate(RunConfig(PARAMS.with_overrides(mu=0.07), m, 2.0)).digest
    gains = design(PARAMS)

    def with_noise(std: float, seed: int) -> str:
        """The gyro noise reaches the run through the controller's yaw-rate input."""
        return simulate(RunConfig(PARAMS, m, 2.0, gyro_noise_std=std, noise_seed=seed,
                                  controller="p", design=gains)).digest

    seeded = with_noise(0.01, 1)
    assert seeded == with_noise(0.01, 1)  # the seed fixes the noise
    assert seeded != with_noise(0.01, 2)  # another seed, other noise
    assert seeded != with_noise(0.0, 1)  # the noise changed the run


@pytest.mark.parametrize("mu", [0.7, 0.07])
def test_lockstep_matches_fully_coupled_reference(mu: float) -> None:
    """Exchange at 200 Hz (ZOH forces, one-step actuation delay) vs solve_ivp rtol 1e-10."""
    params = PARAMS.with_overrides(mu=mu)
    m = LaneChange()
    t, x = simulate_reference(params, m.front_steer, m.duration, rtol=1e-10)
    result = simulate(RunConfig(params, m, m.duration))
    assert np.allclose(result.column("t"), t, rtol=0, atol=1e-12)
    ref_peak = float(np.max(np.abs(x[:, 11])))
    peak = float(np.max(np.abs(result.column("r"))))
    assert abs(peak - ref_peak) < 0.01 * ref_peak
    assert abs(result.column("Y")[-1] - x[-1, 1]) < 0.02


def test_step_steer_reference_gain() -> None:
    m = StepSteer()
    t, x = simulate_reference(PARAMS, m.front_steer, m.duration)
    final = t >= t[-1] - 1.0
    gain = np.mean(x[final, 11]) / np.mean(0.5 * (x[final, 12] + x[final, 13]))
    assert gain == pytest.approx(THESIS_KR, rel=0.01)


def test_batch_sweep_vehicles_compute_the_bits_of_single_runs() -> None:
    """Vehicle i of a sweep (other μ, speed and controller beside it, padded arrays) gives
    the digest ``simulate`` gives for its configuration alone."""
    from acm_vehicle_sim.studies.sweep.rows import sweep
    from acm_vehicle_sim.studies.sweep.scenarios import grid

    m = LaneChange(duration=2.0)
    scenarios = grid(20)  # all three controllers at five speeds, two μ
    designs: dict[float, object] = {}
    result = sweep(PARAMS, m, scenarios, designs=designs)  # type: ignore[arg-type]
    assert result.series.shape == (20, 401, len(result.series[0, 0]))
    metrics = result.metrics()
    assert set(metrics) >= {"yaw_rate_error_rms_deg_s", "rear_steer_peak_deg"}
    for i in (0, 1, 2, 8, 19):
        s = scenarios[i]
        config = RunConfig(PARAMS.with_overrides(mu=s.mu, speed=s.speed), m, 2.0,
                           controller=s.controller, design=designs.get(s.speed))  # type: ignore[arg-type]
        single = simulate(config)
        assert result.digest(i) == single.digest, s
        assert np.array_equal(result.series[i], single.series, equal_nan=True)
        summary = single.summarize()  # the figures of `acm-sim run --json`, bit for bit
        assert {k: float(v[i]) for k, v in metrics.items()} == {k: summary[k] for k in metrics}
    assert scenarios[0].controller is None and metrics["yaw_rate_error_rms_deg_s"][0] > 0.0
    with pytest.raises(ValueError, match="at least one"):
        grid(0)
