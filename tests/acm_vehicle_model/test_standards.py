"""The open-loop standard tests (docs/standard_tests.md): every threshold and formula on a
hand-computed synthetic series, then one real in-process run per test (simple plant)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import signal

from acm_vehicle_model.params import load
from acm_vehicle_model.reference_model import single_track_yaw_gain
from acm_vehicle_model.standards import sine_with_dwell as swd
from acm_vehicle_model.standards import steady_state_circular as circular
from acm_vehicle_model.standards import step_response as iso7401
from acm_vehicle_model.standards.signals import first_crossing, lateral_acceleration
from acm_vehicle_sim.studies import standard_tests as st
from driver_scenarios import manoeuvres
from driver_scenarios.manoeuvres import Chirp, SineWithDwell, SlowlyIncreasingSteer

RATIO = 15.5
MAX_RATE = 0.6981  # rad/s, the front actuator's (vehicle.yaml)


# --- manoeuvres ------------------------------------------------------------------------------

def test_sine_with_dwell_shape_follows_fmvss_126_s7_9() -> None:
    m = SineWithDwell(amplitude=0.1, start=1.0)
    f = 0.7
    assert m.front_steer(1.0) == 0.0
    assert m.front_steer(1.0 + 0.25 / f) == pytest.approx(0.1)  # first peak
    assert m.front_steer(1.0 + 0.5 / f) == pytest.approx(0.0, abs=1e-12)  # sign change
    for tau in (0.75 / f, 0.75 / f + 0.25, 0.75 / f + 0.4999):  # the 0.5 s dwell
        assert m.front_steer(1.0 + tau) == -0.1
    assert m.front_steer(1.0 + 0.75 / f + 0.5 + 1e-9) == pytest.approx(-0.1)  # continuous
    assert m.end_of_steer == pytest.approx(1.0 + 1.0 / f + 0.5)  # T0: 2.929 s
    assert m.front_steer(m.end_of_steer - 1e-9) == pytest.approx(0.0, abs=1e-8)
    assert m.front_steer(m.end_of_steer) == 0.0 and m.front_steer(10.0) == 0.0
    right = SineWithDwell(amplitude=0.1, direction=-1.0)
    assert right.front_steer(1.2) == -m.front_steer(1.2)
    assert manoeuvres.get(manoeuvres.spec(right)) == right


def test_slowly_increasing_steer_is_the_hand_wheel_ramp_over_the_ratio() -> None:
    m = SlowlyIncreasingSteer()
    assert m.front_steer(1.0) == 0.0
    assert m.front_steer(2.0) == pytest.approx(math.radians(13.5) / 15.5)
    assert m.hand_wheel(3.0) == pytest.approx(math.radians(27.0))
    assert m.front_steer(1e6) == pytest.approx(math.radians(270.0) / 15.5)
    assert manoeuvres.spec(manoeuvres.get("slowly_increasing_steer:ratio=16")) == \
        "slowly_increasing_steer:ratio=16.0"


def test_chirp_sweeps_log_frequency() -> None:
    m = Chirp(amplitude=0.01, f_start=0.1, f_end=3.0, sweep=60.0, start=1.0)
    assert m.front_steer(1.0) == 0.0 and m.front_steer(61.0) == 0.0
    # instantaneous frequency f0·k^(τ/T): from the phase's derivative at τ = 30 s
    phase = [2 * math.pi * 0.1 * 60 / math.log(30) * (30 ** (tau / 60) - 1) for tau in (
        30 - 1e-4, 30 + 1e-4)]
    assert (phase[1] - phase[0]) / 2e-4 / (2 * math.pi) == pytest.approx(0.1 * 30 ** 0.5)
    assert m.front_steer(31.0) == pytest.approx(0.01 * math.sin(
        2 * math.pi * 0.1 * 60 / math.log(30) * (30 ** 0.5 - 1)))


# --- sine with dwell: the criteria on a built trace -------------------------------------------

def swd_case(r_at_1s: float, r_at_175s: float, y_end: float, amplitude: float = 0.1,
             psi0: float = 0.0) -> dict[str, np.ndarray]:
    """A run with the sine with dwell's steer and a yaw-rate trace of plateaus: ψ̇_peak =
    0.5 rad/s at t = 2.0 s (opposite to the first lobe), −ψ̇ = ``r_at_1s`` over
    [3.8, 4.0] s ∋ T0 + 1 (T0 = 2.93 s) and ``r_at_175s`` over [4.6, 4.8] s ∋ T0 + 1.75;
    the CG at y_end sideways (relative to the heading psi0) over [1.9, 2.5] s ∋ BOS + 1.07."""
    t = np.arange(1201) / 200.0
    m = SineWithDwell(amplitude=amplitude)
    steer = np.array([m.front_steer(v) for v in t])
    r = np.interp(t, [0, 1.0, 1.5, 2.0, 3.8, 4.0, 4.6, 4.8, 6.0],
                  [0, 0, 0.3, -0.5, -r_at_1s, -r_at_1s, -r_at_175s, -r_at_175s, 0])
    lateral = np.interp(t, [0, 1.1, 1.9, 2.5, 6.0], [0, 0, y_end, y_end, y_end])
    along = 22.0 * t
    x = along * math.cos(psi0) - lateral * math.sin(psi0)
    y = along * math.sin(psi0) + lateral * math.cos(psi0)
    return {"t": t, "steer": steer, "r": r, "x": x, "y": y, "yaw": np.full_like(t, psi0)}


def verdict(case: dict[str, np.ndarray], a_hw: float | None = None) -> swd.SineWithDwellVerdict:
    return swd.evaluate(case["t"], case["steer"], case["r"], case["x"], case["y"], case["yaw"],
                        ratio=RATIO, max_rate=MAX_RATE, a_hw=a_hw, t0=2.93)


@pytest.mark.parametrize(("r1", "r175", "passes"), [
    (0.175, 0.1, True),  # exactly 35 % and 20 %: "must not exceed" -> pass
    (0.18, 0.1, False),  # 36 %
    (0.175, 0.105, False),  # 21 %
    (0.0, 0.0, True),
])
def test_yaw_rate_ratios_at_the_boundary(r1: float, r175: float, passes: bool) -> None:
    v = verdict(swd_case(r1, r175, 2.0))
    assert v.yaw_rate_peak_deg_s == pytest.approx(math.degrees(0.5))
    assert v.ratio_1s == r1 / 0.5 and v.ratio_175s == r175 / 0.5
    assert v.lateral_stability is passes and v.passed is passes
    assert (v.ratio_1s_limit, v.ratio_175s_limit) == (0.35, 0.20)


def test_the_car_that_keeps_turning_the_first_way_fails() -> None:
    case = swd_case(0.1, 0.05, 2.0)
    case["r"] = np.abs(case["r"])  # never yaws back: no opposite peak
    v = verdict(case)
    assert math.isnan(v.yaw_rate_peak_deg_s) and math.isnan(v.ratio_1s)
    assert not v.lateral_stability


@pytest.mark.parametrize("psi0", [0.0, 0.3])
def test_lateral_displacement_at_bos_plus_1_07_s(psi0: float) -> None:
    amplitude_hw = 0.1 * RATIO
    # BOS: |δ_hw| = 5°, on the sine: τ = asin(5° / A_hw) / (2π·0.7)
    bos = 1.0 + math.asin(math.radians(5.0) / amplitude_hw) / (2 * math.pi * 0.7)
    ok = verdict(swd_case(0.1, 0.05, 1.83, psi0=psi0), a_hw=amplitude_hw / 5.0)
    assert ok.beginning_of_steer_s == pytest.approx(bos, abs=1e-4)
    assert ok.displacement_required and ok.amplitude_over_a == pytest.approx(5.0)
    assert ok.lateral_displacement_m == pytest.approx(1.83, abs=1e-12)
    assert ok.responsiveness and ok.passed
    short = verdict(swd_case(0.1, 0.05, 1.82, psi0=psi0), a_hw=amplitude_hw / 5.0)
    assert not short.responsiveness and not short.passed
    below_5a = verdict(swd_case(0.1, 0.05, 1.82, psi0=psi0), a_hw=amplitude_hw / 4.9)
    assert not below_5a.displacement_required and below_5a.passed


def test_rate_limited_when_the_command_outruns_the_front_actuator() -> None:
    # peak rate of the sine 2π·0.7·A: 40 °/s road-wheel is reached at A = 0.1587 rad
    assert not verdict(swd_case(0.0, 0.0, 2.0, amplitude=0.15)).rate_limited
    v = verdict(swd_case(0.0, 0.0, 2.0, amplitude=0.17))
    assert v.rate_limited
    assert v.steer_rate_peak_deg_s == pytest.approx(math.degrees(2 * math.pi * 0.7 * 0.17),
                                                    rel=1e-3)


def test_amplitudes_of_the_series() -> None:
    a = math.radians(20.0)
    amps = [round(math.degrees(x), 6) for x in st.swd_amplitudes(a)]
    assert amps[:3] == [30.0, 40.0, 50.0] and amps[-2:] == [260.0, 270.0]
    big = [round(math.degrees(x), 6) for x in st.swd_amplitudes(math.radians(50.0))]
    assert big[:2] == [75.0, 100.0] and big[-2:] == [275.0, 300.0]  # 6.5·A = 325°: 300°


# --- ISO 7401 ---------------------------------------------------------------------------------

def step_input(t: np.ndarray) -> np.ndarray:
    return 0.02 * np.clip((t - 1.0) / 0.1, 0.0, 1.0)  # 50 % at t = 1.05 s


def test_first_order_step_response_time() -> None:
    t = np.arange(10001) / 1000.0
    tau = 0.1
    y = 0.2 * np.where(t > 1.05, 1.0 - np.exp(-(t - 1.05) / tau), 0.0)
    resp = iso7401.step_response(t, step_input(t), y)
    assert resp.reference_time_s == pytest.approx(1.05, abs=1e-9)
    assert resp.response_time_s == pytest.approx(tau * math.log(10.0), abs=1e-5)  # 0.2303 s
    assert resp.gain == pytest.approx(10.0) and resp.overshoot == 0.0
    assert math.isnan(resp.peak_response_time_s)


def test_second_order_peak_time_and_overshoot() -> None:
    t = np.arange(10001) / 1000.0
    zeta, wn = 0.5, 10.0
    wd = wn * math.sqrt(1 - zeta ** 2)
    s = np.clip(t - 1.05, 0.0, None)
    y = -0.3 * (1 - np.exp(-zeta * wn * s) * (np.cos(wd * s) + zeta / math.sqrt(1 - zeta ** 2)
                                              * np.sin(wd * s)))
    resp = iso7401.step_response(t, -step_input(t), y)  # a step to the right: signs follow
    assert resp.peak_response_time_s == pytest.approx(math.pi / wd, abs=1e-3)  # 0.3628 s
    assert resp.overshoot == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)),
                                           abs=1e-5)  # 16.30 %
    assert resp.steady_state == pytest.approx(-0.3) and resp.gain == pytest.approx(15.0)


def chirp_series() -> tuple[np.ndarray, np.ndarray]:
    m = Chirp(amplitude=0.02)
    t = np.arange(round(m.duration * 200) + 1) / 200.0
    return t, np.array([m.front_steer(v) for v in t])


def test_frequency_response_of_a_pure_delay() -> None:
    t, steer = chirp_series()
    delay = 0.05
    y = 7.0 * np.interp(t - delay, t, steer)
    fr = iso7401.frequency_response(t, steer, y)
    assert np.allclose(fr.gain, 7.0, rtol=0.01)
    assert np.allclose(fr.phase_deg, -360.0 * np.array(fr.frequency_hz) * delay, atol=1.0)
    assert fr.at(1.0)[1] == pytest.approx(-18.0, abs=0.5)
    summary = iso7401.summarize_frequency(fr, fr)
    assert math.isnan(summary.resonance_hz)  # a flat gain has no resonance


def test_frequency_response_finds_the_resonance() -> None:
    t, steer = chirp_series()
    zeta, fn = 0.3, 1.5
    wn = 2 * math.pi * fn
    system = signal.lti([5.0 * wn ** 2], [1.0, 2 * zeta * wn, wn ** 2])
    _, y, _ = signal.lsim(system, steer, t)
    summary = iso7401.summarize_frequency(iso7401.frequency_response(t, steer, y),
                                          iso7401.frequency_response(t, steer, y))
    resonance = fn * math.sqrt(1 - 2 * zeta ** 2)  # 1.358 Hz
    assert summary.resonance_hz == pytest.approx(resonance, rel=0.12)  # within a band
    assert summary.steady_gain == pytest.approx(5.0, rel=0.01)
    assert summary.peak_gain_ratio == pytest.approx(1 / (2 * zeta * math.sqrt(1 - zeta ** 2)),
                                                    rel=0.05)  # 1.747
    w = 2 * math.pi
    expected = -math.degrees(math.atan2(2 * zeta * wn * w, wn ** 2 - w ** 2))
    assert summary.phase_1hz_deg == pytest.approx(expected, abs=1.0)  # −33.9°


# --- ISO 4138 ---------------------------------------------------------------------------------

def test_lateral_acceleration_is_vy_dot_plus_r_vx() -> None:
    t = np.arange(1001) / 100.0
    vy = 0.05 * t ** 2
    ay = lateral_acceleration(t, np.full_like(t, 20.0), vy, np.full_like(t, 0.1))
    assert np.allclose(ay[1:-1], 0.1 * t[1:-1] + 2.0)


def test_understeer_and_sideslip_gradients_of_a_linear_car() -> None:
    wheelbase, u, k_beta = 2.763, 0.001, -0.004
    ay = np.linspace(0.0, 8.0, 2001)
    vx = np.full_like(ay, 22.0)
    beta = k_beta * ay
    vy = vx * np.tan(beta)
    r = ay / vx
    steer = wheelbase * r / np.hypot(vx, vy) + u * ay
    g = circular.gradients(steer, r, vx, vy, ay, beta, wheelbase=wheelbase)
    assert g.understeer_gradient == pytest.approx(u, rel=1e-9)
    assert g.understeer_gradient_deg_g == pytest.approx(math.degrees(u) * 9.80665)  # 0.562
    assert g.sideslip_gradient == pytest.approx(k_beta, rel=1e-9)
    assert g.ay_max == 8.0
    assert all(p["understeer_gradient"] == pytest.approx(u) for p in g.local)
    left = circular.gradients(-steer, -r, vx, -vy, -ay, -beta, wheelbase=wheelbase)
    assert left.understeer_gradient == pytest.approx(u)  # a right-hand run: the same values


def test_first_crossing_interpolates() -> None:
    t = np.array([0.0, 1.0, 2.0])
    assert first_crossing(t, np.array([0.0, 1.0, 3.0]), 2.0) == 1.5
    assert math.isnan(first_crossing(t, np.zeros(3), 1.0))


# --- real runs (simple plant, 80 km/h) --------------------------------------------------------

@pytest.fixture(scope="module")
def runner() -> st.Runner:
    return st.Runner(load())


def test_a_and_the_uncontrolled_sine_with_dwell_on_dry(runner: st.Runner) -> None:
    sis = st.slowly_increasing_steer(runner, directions=(1.0,))
    a = sis["a_deg"]
    assert 10.0 < a < 40.0  # the hand-wheel angle at 0.3 g (measured 19.3°)
    ratio = runner.params.steering.ratio if runner.params.steering else 15.5
    for k in (1.5, 3.0):
        m = SineWithDwell(amplitude=math.radians(k * a) / ratio)
        v = swd.evaluate_result(runner.run(m, mu=0.9), a_hw=math.radians(a))
        assert v.passed and v.ratio_1s < 0.05 and not v.rate_limited
        assert v.yaw_rate_peak_deg_s > 10.0 and v.lateral_displacement_m > 1.0
    top = SineWithDwell(amplitude=math.radians(270.0) / ratio)
    v = swd.evaluate_result(runner.run(top, mu=0.9), a_hw=math.radians(a))
    assert v.rate_limited and v.displacement_required


def test_iso7401_step_and_frequency_response(runner: st.Runner) -> None:
    step = st.iso7401_step(runner)
    json.dumps(step, allow_nan=False)
    assert step["lateral_acceleration"]["steady_state"] == pytest.approx(4.0, abs=0.05)
    yaw = step["yaw_rate"]
    assert 0.1 < yaw["response_time_s"] < 0.5 and yaw["overshoot"] < 0.1
    freq = st.iso7401_frequency(runner, amplitude=step["amplitude_road_deg"] * math.pi / 180)
    json.dumps(freq, allow_nan=False)
    assert freq["steady_gain"] == pytest.approx(yaw["gain"], rel=0.01)
    assert -90.0 < freq["phase_1hz_deg"] < -10.0


def test_iso4138_gradients_near_the_single_track_car(runner: st.Runner) -> None:
    out = st.iso4138(runner, rate_hw_deg_s=2.0, max_hw_deg=100.0)
    json.dumps(out, allow_nan=False)
    params = runner.params
    v = params.simulation.speed
    k_us = 1.0 / single_track_yaw_gain(params, v) - params.body.wheelbase / v  # δ/r − L/v
    k_us *= 1.0 / v  # per a_y = v·r: K_us [rad/(m/s²)]
    assert out["understeer_gradient"] == pytest.approx(k_us, rel=0.15)
    assert out["sideslip_gradient"] < 0.0 and out["ay_max"] > 7.0


def test_the_sine_with_dwell_procedure(runner: st.Runner) -> None:
    """The full series without a controller: JSON-able, A at 0.3 g, the verdicts of
    docs/standard_tests.md, rate-limited exactly above 40 °/s / (2π·0.7 Hz) road-wheel."""
    out = st.sine_with_dwell(runner)
    json.dumps(out, allow_nan=False)
    assert "constant speed" in out["note"]
    limit_hw = out["rate_limited_from_hw_deg"]
    assert limit_hw == pytest.approx(math.degrees(MAX_RATE) * RATIO / (2 * math.pi * 0.7),
                                     rel=1e-9)  # 140.96°
    dry, wet = out["series"]
    assert (dry["mu"], wet["mu"]) == (0.9, 0.3) and dry["a_deg"] == wet["a_deg"]
    a = dry["a_deg"]
    for series in (dry, wet):
        amps = [r["amplitude_hw_deg"] for r in series["runs"]]
        assert amps[0] == pytest.approx(1.5 * a) and amps[-1] == pytest.approx(270.0)
        for r in series["runs"]:
            assert r["rate_limited"] is (r["amplitude_hw_deg"] > limit_hw + 1e-6)
            assert r["displacement_required"] is (r["amplitude_hw_deg"] >= 5 * a - 1e-9)
    # measured (docs/standard_tests.md): dry passes up to 3.5·A, spins from 4·A
    assert all(r["passed"] for r in dry["runs"] if r["amplitude_over_a"] < 3.75)
    assert dry["first_failure_hw_deg"] == pytest.approx(4.0 * a)
    assert wet["first_failure_hw_deg"] == pytest.approx(1.5 * a)
    assert not dry["passed"] and not wet["passed"]


@pytest.mark.parametrize(("gvwr", "limit"), [(2100.0, 1.83), (3500.0, 1.83), (3500.1, 1.52)])
def test_the_displacement_limit_follows_the_gvwr(gvwr: float, limit: float) -> None:
    """S5.3.1/S5.3.2: 1.83 m up to 3 500 kg GVWR, 1.52 m above; D = 1.60 m passes only the
    heavy vehicle's criterion."""
    amplitude_hw = 0.1 * RATIO
    case = swd_case(0.1, 0.05, 1.60)
    v = swd.evaluate(case["t"], case["steer"], case["r"], case["x"], case["y"], case["yaw"],
                     ratio=RATIO, max_rate=MAX_RATE, a_hw=amplitude_hw / 5.0, t0=2.93,
                     gvwr=gvwr)
    assert v.displacement_limit_m == limit
    assert v.responsiveness is (limit == 1.52)
