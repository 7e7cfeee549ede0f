"""The open-loop standard tests' procedures (docs/standard_tests.md): the runs each standard
asks for, in-process, and their metrics (``acm_vehicle_model.standards``), returned as plain
JSON-able dicts (non-finite figures as None) for a report card.

- ``slowly_increasing_steer``: FMVSS 126 S7.6 — A, the hand-wheel angle at 0.3 g;
- ``sine_with_dwell``: FMVSS 126 S7.9 / UN R140 — A on μ 0.9, then amplitudes 1.5·A to
  max(6.5·A, 270°) (at most 300°) in 0.5·A steps on each μ, per controller;
- ``iso7401_step`` and ``iso7401_frequency``: ISO 7401 step steer to 4 m/s², sweep 0.1–3 Hz;
- ``iso4138``: ISO 4138 constant-speed method (slowly increasing steer to the limit).

All at 80 km/h and the model's constant forward speed: where a standard's car coasts (the
sine with dwell, throttle released at the start of steer), this one holds its speed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.reference_model import single_track_yaw_gain
from acm_vehicle_model.results import RunResult
from acm_vehicle_model.standards import sine_with_dwell as swd
from acm_vehicle_model.standards import steady_state_circular as circular
from acm_vehicle_model.standards import step_response as iso7401
from acm_vehicle_model.standards.signals import front_steer, lateral_acceleration
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios.manoeuvres import Manoeuvre, spec
from driver_scenarios.manoeuvres.chirp import Chirp
from driver_scenarios.manoeuvres.sine_with_dwell import SineWithDwell, SineWithDwellCoasting
from driver_scenarios.manoeuvres.slowly_increasing_steer import SlowlyIncreasingSteer
from driver_scenarios.manoeuvres.step_steer import StepSteer
from yaw_controller.gains import Design

SPEED = 80.0 / 3.6  # m/s: FMVSS 126 S7.6/S7.9, ISO 7401 (80 km/h)
G = 9.80665  # m/s²
A_LEVEL = 0.3 * G  # S7.6: A is the hand-wheel angle at 0.3 g
SWD_MUS = (0.9, 0.3)
SWD_FINAL = math.radians(270.0)  # hand-wheel: the last amplitude at least this ...
SWD_CAP = math.radians(300.0)  # ... and at most this (S7.9.4)
STEP_AY = 4.0  # m/s²: ISO 7401 step steer
CONSTANT_SPEED = ("constant speed where the test coasts: the model holds vx (80 km/h) through "
                  "the manoeuvre; FMVSS 126 releases the throttle at the start of steer")
COASTING = ("as FMVSS 126 S7.9.2 runs it: the full corner, 80 km/h held until the start of "
            "steer, then the throttle released (the car coasts); A from the slowly "
            "increasing steer at a held 80 km/h (S7.6)")


def clean(figures: dict[str, Any]) -> dict[str, Any]:
    """``figures`` with non-finite floats as None and numpy scalars as Python numbers."""
    return {str(k): _clean(v) for k, v in figures.items()}


def _clean(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def ratio_of(params: VehicleParams) -> float:
    if params.steering is None:
        raise ValueError("steering: missing section (ratio): the standard tests are given in "
                         "hand-wheel angles")
    return params.steering.ratio


class Runner:
    """Runs manoeuvres on one vehicle, designing each controller once per (μ, speed)."""

    def __init__(self, params: VehicleParams, *, plant: str = "simple",
                 run: Callable[[RunConfig], RunResult] = simulate) -> None:
        self.params = params.with_overrides(speed=SPEED)
        self.plant = plant
        self._run = run  # in-process, or through the graph (acm-sim report-card --graph)
        self._designs: dict[float, Design] = {}

    def at(self, mu: float) -> VehicleParams:
        return self.params.with_overrides(mu=mu)

    def run(self, manoeuvre: Manoeuvre, *, mu: float, controller: str | None = None,
            duration: float | None = None) -> RunResult:
        params = self.at(mu)
        config = RunConfig(params, manoeuvre, duration or manoeuvre.duration,
                           controller=controller, plant=self.plant)
        if controller is not None:
            from yaw_controller.schedule import cached_run_design
            config = dataclasses.replace(config, design=cached_run_design(
                self._designs, mu, params, [controller], free_speed=config.full_corner))
        return self._run(config)


def hand_wheel_at(result: RunResult, ay_level: float) -> float:
    """The hand-wheel angle [rad] at which the run's a_y first reaches ``ay_level``
    (linear interpolation between samples; NaN if it never does)."""
    col = result.column
    t = col("t")
    ay = lateral_acceleration(t, col("vx"), col("vy"), col("r"))
    hand = front_steer(result) * ratio_of(result.params)
    s = 1.0 if float(np.sum(hand)) >= 0.0 else -1.0
    above = np.nonzero(s * ay >= ay_level)[0]
    if len(above) == 0:
        return math.nan
    i = int(above[0])
    if i == 0:
        return float(abs(hand[0]))
    a0, a1 = s * ay[i - 1], s * ay[i]
    return float(abs(hand[i - 1] + (hand[i] - hand[i - 1]) * (ay_level - a0) / (a1 - a0)))


def slowly_increasing_steer(runner: Runner, *, mu: float = 0.9, controller: str | None = None,
                            directions: Sequence[float] = (1.0, -1.0)) -> dict[str, Any]:
    """FMVSS 126 S7.6: A = the mean over ``directions`` of the hand-wheel angle at 0.3 g."""
    ratio = ratio_of(runner.params)
    per = []
    for direction in directions:
        m = SlowlyIncreasingSteer(ratio=ratio, direction=direction)
        result = runner.run(m, mu=mu, controller=controller)
        per.append({"direction": direction, "scenario": spec(m),
                    "a_deg": math.degrees(hand_wheel_at(result, A_LEVEL))})
    a = float(np.mean([p["a_deg"] for p in per]))
    return clean({"test": "FMVSS 126 S7.6 slowly increasing steer", "mu": mu,
                  "controller": controller or "none", "speed_kmh": SPEED * 3.6,
                  "a_deg": a, "runs": per})


def swd_amplitudes(a_hw: float) -> list[float]:
    """S7.9.4: 1.5·A, 2·A, ... in 0.5·A steps up to max(6.5·A, 270°) (at most 300°); the last
    one exactly that (hand-wheel rad)."""
    final = min(max(6.5 * a_hw, SWD_FINAL), SWD_CAP)
    out, k = [], 3
    while 0.5 * k * a_hw < final - 1e-9:
        out.append(0.5 * k * a_hw)
        k += 1
    return [*out, final]


def sine_with_dwell(runner: Runner, *, controllers: Iterable[str | None] = (None,),
                    mus: Sequence[float] = SWD_MUS, directions: Sequence[float] = (1.0,),
                    a_deg: float | None = None, quick: bool = False,
                    coasting: bool = False) -> dict[str, Any]:
    """FMVSS 126 S7.9 per controller: A from its slowly increasing steer on μ ``mus[0]``
    (``a_deg`` given: that A for all), then the sine-with-dwell series on each μ, at held
    speed or (``coasting``) coasting from the start of steer as the standard runs it."""
    manoeuvre = SineWithDwellCoasting if coasting else SineWithDwell
    ratio = ratio_of(runner.params)
    max_rate = runner.params.actuator_front.max_rate
    out: dict[str, Any] = {
        "test": "FMVSS 126 S7.9 / UN R140 sine with dwell", "speed_kmh": SPEED * 3.6,
        "note": COASTING if coasting else CONSTANT_SPEED, "steering_ratio": ratio,
        "front_max_rate_deg_s": math.degrees(max_rate),
        "rate_limited_from_hw_deg": math.degrees(max_rate * ratio / (2.0 * math.pi * 0.7)),
        "series": []}
    for controller in controllers:
        a = (math.radians(a_deg) if a_deg is not None else math.radians(
            slowly_increasing_steer(runner, mu=mus[0], controller=controller)["a_deg"]))
        for mu in mus:
            runs = []
            amplitudes = swd_amplitudes(a)
            if quick:  # the first, the middle and the last amplitude
                amplitudes = sorted({amplitudes[0], amplitudes[len(amplitudes) // 2],
                                     amplitudes[-1]})
            for amplitude in amplitudes:
                for direction in directions:
                    m = manoeuvre(amplitude=amplitude / ratio, direction=direction)
                    verdict = swd.evaluate_result(runner.run(m, mu=mu, controller=controller),
                                                  a_hw=a)
                    runs.append({"scenario": spec(m), "direction": direction,
                                 **verdict.to_dict()})
            out["series"].append({
                "controller": controller or "none", "mu": mu, "a_deg": math.degrees(a),
                "passed": all(r["passed"] for r in runs),
                "passed_unlimited": all(r["passed"] for r in runs if not r["rate_limited"]),
                "first_failure_hw_deg": next((r["amplitude_hw_deg"] for r in runs
                                              if not r["passed"]), math.nan),
                "runs": runs})
    return clean(out)


def step_amplitude(runner: Runner, *, mu: float = 0.9, ay: float = STEP_AY) -> float:
    """The road-wheel step [rad] to a steady a_y of ``ay``: from the linear single-track gain
    (a_y = v·G(v)·δ), corrected once by the nonlinear car's own step response."""
    params = runner.at(mu)
    delta = ay / (SPEED * single_track_yaw_gain(params, SPEED))
    result = runner.run(StepSteer(amplitude=delta, ramp=0.1, duration=6.0), mu=mu)
    steady = iso7401.step_result(result)["lateral_acceleration"].steady_state
    return delta * ay / steady


def iso7401_step(runner: Runner, *, mu: float = 0.9, controller: str | None = None,
                 amplitude: float | None = None) -> dict[str, Any]:
    """ISO 7401 step steer (ramp 0.1 s, held 5 s) to 4 m/s² at 80 km/h."""
    delta = amplitude if amplitude is not None else step_amplitude(runner, mu=mu)
    m = StepSteer(amplitude=delta, ramp=0.1, duration=6.0)
    figures = iso7401.step_result(runner.run(m, mu=mu, controller=controller))
    return clean({"test": "ISO 7401 step steer", "mu": mu, "controller": controller or "none",
                  "speed_kmh": SPEED * 3.6, "scenario": spec(m),
                  "amplitude_road_deg": math.degrees(delta),
                  "amplitude_hw_deg": math.degrees(delta) * ratio_of(runner.params),
                  **{k: v.to_dict() for k, v in figures.items()}})


def iso7401_frequency(runner: Runner, *, mu: float = 0.9, controller: str | None = None,
                      amplitude: float | None = None) -> dict[str, Any]:
    """ISO 7401 frequency response: a 0.1–3 Hz log sweep of the step's amplitude (4 m/s² at
    steady state), 60 s."""
    delta = amplitude if amplitude is not None else step_amplitude(runner, mu=mu)
    m = Chirp(amplitude=delta)
    summary = iso7401.frequency_result(runner.run(m, mu=mu, controller=controller))
    return clean({"test": "ISO 7401 frequency response", "mu": mu,
                  "controller": controller or "none", "speed_kmh": SPEED * 3.6,
                  "scenario": spec(m), "amplitude_road_deg": math.degrees(delta),
                  "peak_steer_rate_deg_s": math.degrees(2.0 * math.pi * m.f_end * delta),
                  **summary.to_dict()})


def iso4138(runner: Runner, *, mu: float = 0.9, controller: str | None = None,
            rate_hw_deg_s: float = 0.5, max_hw_deg: float = 110.0) -> dict[str, Any]:
    """ISO 4138 constant-speed method: hand-wheel ramp of ``rate_hw_deg_s`` (quasi-steady:
    a_y rises ≈ 0.1 m/s² per second in the linear range) to ``max_hw_deg``, past the limit."""
    ratio = ratio_of(runner.params)
    rate, top = math.radians(rate_hw_deg_s), math.radians(max_hw_deg)
    m = SlowlyIncreasingSteer(rate=rate, max_angle=top, ratio=ratio,
                              duration=1.0 + top / rate + 2.0)
    result = runner.run(m, mu=mu, controller=controller)
    grads = circular.evaluate_result(result)
    return clean({"test": "ISO 4138 steady-state circular, constant speed", "mu": mu,
                  "controller": controller or "none", "speed_kmh": SPEED * 3.6,
                  "scenario": spec(m), **grads.to_dict()})


def all_tests(params: VehicleParams, *, controllers: Iterable[str | None] = (None,),
              plant: str = "simple") -> dict[str, Any]:
    """Every open-loop standard test of this module, per controller."""
    runner = Runner(params, plant=plant)
    names = list(controllers)
    return {
        "sine_with_dwell": sine_with_dwell(runner, controllers=names),
        "iso7401_step": [iso7401_step(runner, controller=c) for c in names],
        "iso7401_frequency": [iso7401_frequency(runner, controller=c) for c in names],
        "iso4138": [iso4138(runner, controller=c) for c in names],
    }


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m acm_vehicle_sim.studies.standard_tests [--controllers none,p,lqg] [--plant P]
    [--out FILE]``: every test, JSON on stdout (or to FILE) and a one-line-per-result
    summary on stderr (the figures of docs/standard_tests.md)."""
    import argparse
    import json
    import sys

    from acm_vehicle_model.params import load

    parser = argparse.ArgumentParser(prog="python -m acm_vehicle_sim.studies.standard_tests")
    parser.add_argument("--controllers", default="none",
                        help="comma-separated: none, p, lqg (default none)")
    parser.add_argument("--plant", default="simple")
    parser.add_argument("--vehicle", default=None, help="vehicle YAML (default: packaged)")
    parser.add_argument("--out", default=None, help="write the JSON here instead of stdout")
    args = parser.parse_args(argv)
    names = [None if c == "none" else c for c in args.controllers.split(",")]
    out = all_tests(load(args.vehicle), controllers=names, plant=args.plant)
    text = json.dumps(out, indent=1, allow_nan=False)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    else:
        print(text)
    for series in out["sine_with_dwell"]["series"]:
        print(f"SWD {series['controller']:>4} mu={series['mu']}: A={series['a_deg']:.2f} deg, "
              f"passed={series['passed']}, first failure at "
              f"{series['first_failure_hw_deg']} deg hand-wheel", file=sys.stderr)
    for step in out["iso7401_step"]:
        y = step["yaw_rate"]
        print(f"ISO 7401 step {step['controller']:>4}: T90={y['response_time_s']:.3f} s, "
              f"Tpeak={y['peak_response_time_s']}, overshoot={y['overshoot']:.4f}, "
              f"gain={y['gain']:.3f} 1/s", file=sys.stderr)
    for freq in out["iso7401_frequency"]:
        print(f"ISO 7401 freq {freq['controller']:>4}: gain0={freq['steady_gain']:.3f} 1/s, "
              f"resonance={freq['resonance_hz']} Hz, phase(1 Hz)={freq['phase_1hz_deg']:.1f} "
              f"deg", file=sys.stderr)
    for c in out["iso4138"]:
        print(f"ISO 4138 {c['controller']:>4}: U={c['understeer_gradient_deg_g']:.3f} deg/g, "
              f"dbeta/day={c['sideslip_gradient_deg_g']:.3f} deg/g, "
              f"ay_max={c['ay_max']:.2f} m/s^2", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
