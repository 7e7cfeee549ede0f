"""The report card's tests (docs/standard_tests.md): ``TESTS``, each a ``StandardTest`` — how
many runs it takes (for the progress bar's ETA) and a judge that takes a ``Case`` and a
``Runner`` — one run's configuration to its result, in-process (``simulate``) or through the
node graph with a bag (``--graph``) — and returns a ``Verdict``, the test's figure drawn into
the case's directory. `acm-sim report-card` (``report_card``) and a sweep's standard-test tasks
(``sweep.tasks``) call the same judges.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from acm_vehicle_model import metrics
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.results import RunResult
from acm_vehicle_model.standards import step_response as iso7401
from acm_vehicle_model.standards.signals import front_steer, lateral_acceleration
from acm_vehicle_sim.engine.inprocess import RunConfig
from driver_scenarios import manoeuvres
from driver_scenarios.closed_loop import ClosedLoop

from . import course_runs, standard_tests

Runner = Callable[[RunConfig], RunResult]


@dataclass
class Verdict:
    """One test's outcome for one (plant, μ, controller): ``passed`` None where the test sets
    no thresholds (values only)."""

    test: str
    plant: str
    mu: float
    controller: str
    passed: bool | None
    values: dict[str, float]
    thresholds: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)
    runs: list[dict[str, Any]] = field(default_factory=list)  # a multi-run test's each run


@dataclass(frozen=True)
class Case:
    params: VehicleParams  # at the case's μ
    plant: str
    controller: str | None
    quick: bool
    out: Path

    @property
    def label(self) -> str:
        return (f"{self.plant}, μ {self.params.environment.friction_coefficient:g}, "
                f"{self.controller or 'none'}")


@dataclass(frozen=True)
class StandardTest:
    name: str
    title: str
    runs: Callable[[bool], int]  # runs it takes (quick or not)
    judge: Callable[[Case, Runner], Verdict]


def _verdict(test: str, case: Case, passed: bool | None, values: dict[str, float],
             **extra: Any) -> Verdict:
    return Verdict(test, case.plant, case.params.environment.friction_coefficient,
                   case.controller or "none", passed, values, **extra)


def _gust(name: str) -> Callable[[Case, Runner], Verdict]:
    """The side-wind gust ``name`` (steering fixed, or the closed-loop driver holding the lane):
    values only (no standard sets thresholds here), docs/side_wind.md."""
    def judge(case: Case, run: Runner) -> Verdict:
        gust = manoeuvres.get(name)
        wind = manoeuvres.crosswind(gust)
        assert wind is not None
        result = run(RunConfig(case.params, gust, gust.duration, controller=case.controller,
                               plant=case.plant))
        x, y, r, col = result.column("X"), result.column("Y"), result.column("r"), result.column
        values = {"yaw_rate_peak_deg_s": metrics.yaw_rate_peak_deg_s(r),
                  "lateral_drift_m": metrics.lateral_drift_m(x, y, wind.start,
                                                             wind.start + wind.length),
                  "lateral_deviation_max_m": float(np.max(np.abs(y))),
                  "beta_peak_deg": metrics.beta_peak_deg(col("beta")),
                  "front_steer_peak_deg": metrics.front_steer_peak_deg(
                      col("fl_steer_angle"), col("fr_steer_angle")),
                  "rear_steer_peak_deg": metrics.rear_steer_peak_deg(
                      col("rl_steer_angle"), col("rr_steer_angle"))}
        figure = case.out / f"{name}_{case.plant}_mu{values_key(case)}.png"
        _plot_yaw_rate(figure, result, f"{name} {wind.speed:g} m/s, {case.label}")
        return _verdict(name, case, None, values, figures=[str(figure)])
    return judge


def lane_change(case: Case, run: Runner) -> Verdict:
    """The thesis's lane change (its evaluation figures; values only)."""
    lc = manoeuvres.get("lane_change")
    result = run(RunConfig(case.params, lc, lc.duration, controller=case.controller,
                           plant=case.plant))
    summary = result.summarize()
    values = {k: float(summary[k]) for k in ("yaw_rate_peak_deg_s", "yaw_rate_error_rms_deg_s",
                                              "beta_peak_deg", "rear_steer_peak_deg",
                                              "front_steer_peak_deg", "lateral_offset_m")}
    return _verdict("lane_change", case, None, values)


def _runner(case: Case, run: Runner) -> standard_tests.Runner:
    return standard_tests.Runner(case.params, plant=case.plant, run=run)


def _mu(case: Case) -> float:
    return case.params.environment.friction_coefficient


def _sine_with_dwell(name: str, coasting: bool) -> Callable[[Case, Runner], Verdict]:
    def judge(case: Case, run: Runner) -> Verdict:
        return sine_with_dwell(case, run, name=name, coasting=coasting)
    return judge


def sine_with_dwell(case: Case, run: Runner, *, name: str = "sine_with_dwell",
                    coasting: bool = False) -> Verdict:
    """FMVSS 126 / UN R140: A found on μ 0.9 with this controller, the series on this μ
    (``coasting``: throttle released at the start of steer, the full corner)."""
    runner = _runner(case, run)
    a_deg = standard_tests.slowly_increasing_steer(
        runner, mu=standard_tests.SWD_MUS[0], controller=case.controller)["a_deg"]
    out = standard_tests.sine_with_dwell(runner, controllers=(case.controller,),
                                         mus=(_mu(case),), a_deg=a_deg, quick=case.quick,
                                         coasting=coasting)
    series = out["series"][-1]
    runs = series["runs"]
    values = {"a_hw_deg": series["a_deg"],
              "first_failure_hw_deg": _number(series["first_failure_hw_deg"]),
              "ratio_1s_max": max(_number(r["ratio_1s"]) for r in runs),
              "ratio_175s_max": max(_number(r["ratio_175s"]) for r in runs),
              "displacement_min_m": min((_number(r["lateral_displacement_m"]) for r in runs
                                         if r["displacement_required"]), default=math.nan),
              "amplitudes": float(len(runs))}
    limited = [r["amplitude_hw_deg"] for r in runs if r["rate_limited"]]
    notes = [out["note"]]
    if limited:
        notes.append(f"rate-limited (front actuator {out['front_max_rate_deg_s']:.0f} °/s "
                     f"road-wheel) from {min(limited):.0f}° hand-wheel")
    figure = case.out / f"{name}_{case.plant}_mu{values_key(case)}.png"
    _plot_ratios(figure, runs, f"{name.replace('_', ' ')}, {case.label}")
    return _verdict(name, case, bool(series["passed"]), values,
                    thresholds={"ratio_1s_max": "≤ 0.35", "ratio_175s_max": "≤ 0.20",
                                "displacement_min_m": f"≥ {runs[0]['displacement_limit_m']:.2f} "
                                                      "(amplitudes ≥ 5·A)"},
                    notes=notes, figures=[str(figure)], runs=runs)


def _step_level(case: Case) -> float:
    """ISO 7401's 4 m/s², or half of what the surface carries (μ·g) where that is less."""
    return min(standard_tests.STEP_AY, 0.5 * _mu(case) * case.params.environment.gravity)


def _step_notes(case: Case) -> list[str]:
    level = _step_level(case)
    return [] if level == standard_tests.STEP_AY else [
        f"steady-state level {level:.2f} m/s² (0.5·μ·g) instead of 4 m/s² on μ {_mu(case):g}"]


def _recording(run: Runner) -> tuple[Runner, list[RunResult]]:
    """``run`` that also keeps each result (a test's figure draws its last run)."""
    kept: list[RunResult] = []

    def recording(config: RunConfig) -> RunResult:
        kept.append(run(config))
        return kept[-1]
    return recording, kept


def iso7401_step(case: Case, run: Runner) -> Verdict:
    run, kept = _recording(run)
    runner = _runner(case, run)
    amplitude = standard_tests.step_amplitude(runner, mu=_mu(case), ay=_step_level(case))
    out = standard_tests.iso7401_step(runner, mu=_mu(case), controller=case.controller,
                                      amplitude=amplitude)
    yaw = out["yaw_rate"]
    values = {"amplitude_hw_deg": out["amplitude_hw_deg"],
              "response_time_s": _number(yaw["response_time_s"]),
              "peak_response_time_s": _number(yaw["peak_response_time_s"]),
              "overshoot": _number(yaw["overshoot"]), "gain_1_s": _number(yaw["gain"]),
              "ay_response_time_s": _number(out["lateral_acceleration"]["response_time_s"])}
    figure = case.out / f"iso7401_step_{case.plant}_mu{values_key(case)}.png"
    _plot_step(figure, kept[-1], f"ISO 7401 step steer, {case.label}")
    return _verdict("iso7401_step", case, None, values, notes=_step_notes(case),
                    figures=[str(figure)])


def iso7401_frequency(case: Case, run: Runner) -> Verdict:
    runner = _runner(case, run)
    amplitude = standard_tests.step_amplitude(runner, mu=_mu(case), ay=_step_level(case))
    out = standard_tests.iso7401_frequency(runner, mu=_mu(case), controller=case.controller,
                                           amplitude=amplitude)
    values = {"steady_gain_1_s": _number(out["steady_gain"]),
              "resonance_hz": _number(out["resonance_hz"]),
              "peak_gain_ratio": _number(out["peak_gain_ratio"]),
              "phase_1hz_deg": _number(out["phase_1hz_deg"])}
    return _verdict("iso7401_frequency", case, None, values, notes=_step_notes(case))


ISO4138_AY_HIGH = 4.0  # m/s²: the top of the gradient fit (standards.steady_state_circular)


def iso4138(case: Case, run: Runner) -> Verdict:
    limit = _mu(case) * case.params.environment.gravity
    if limit < 1.1 * ISO4138_AY_HIGH:  # the fit window would lie past the friction limit
        return _verdict("iso4138", case, None, dict.fromkeys(
            ("understeer_gradient_deg_g", "sideslip_gradient_deg_g", "ay_max"), math.nan),
            notes=[f"not run on μ {_mu(case):g}: the gradients are fitted up to "
                   f"{ISO4138_AY_HIGH:g} m/s², past μ·g = {limit:.2f} m/s²"])
    out = standard_tests.iso4138(_runner(case, run), mu=_mu(case), controller=case.controller)
    values = {"understeer_gradient_deg_g": _number(out["understeer_gradient_deg_g"]),
              "sideslip_gradient_deg_g": _number(out["sideslip_gradient_deg_g"]),
              "ay_max": _number(out["ay_max"])}
    return _verdict("iso4138", case, None, values)


def _course(name: str) -> Callable[[Case, Runner], Verdict]:
    def judge(case: Case, run: Runner) -> Verdict:
        config = RunConfig(case.params, manoeuvres.get(name), 1.0, controller=case.controller,
                           plant=case.plant)
        found = course_runs.find_max_speed(config, *COURSE_RANGE_KMH, run=run)
        best = [r for r in found.runs if found.speed_kmh is not None
                and r.speed_kmh == found.speed_kmh]
        values = {"max_speed_kmh": _number(found.speed_kmh),
                  "peak_ay_at_max": best[0].peak_lateral_acceleration if best else math.nan,
                  "runs": float(len(found.runs))}
        figure = case.out / f"{name}_{case.plant}_mu{values_key(case)}.png"
        _plot_course(figure, config, found, f"{name}, {case.label}")
        return _verdict(name, case, None, values, figures=[str(figure)], notes=[
            f"entry speeds {COURSE_RANGE_KMH[0]:g}-{COURSE_RANGE_KMH[1]:g} km/h: a "
            f"{course_runs.SCAN_KMH:g} km/h scan up to the first hit above a clean speed, then "
            f"bisection to {course_runs.TOLERANCE_KMH:g} km/h; clean = no cone hit, no gate "
            "missed; – : not one clean speed"])
    return judge


COURSE_RANGE_KMH = (10.0, 150.0)


def _number(value: Any) -> float:
    return math.nan if value is None else float(value)


def _plot_ratios(path: Path, runs: Sequence[dict[str, Any]], title: str) -> None:
    fig, ax = plt.subplots(figsize=(6, 3.2))
    amps = [r["amplitude_hw_deg"] for r in runs]
    ax.plot(amps, [_number(r["ratio_1s"]) for r in runs], "o-", label="Ψ̇(T0+1.00 s)/peak")
    ax.plot(amps, [_number(r["ratio_175s"]) for r in runs], "s-", label="Ψ̇(T0+1.75 s)/peak")
    ax.axhline(0.35, color="C0", ls="--", lw=0.8)
    ax.axhline(0.20, color="C1", ls="--", lw=0.8)
    ax.set(xlabel="Hand-wheel amplitude (deg)", ylabel="Yaw-rate ratio (-)", title=title)
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    _save(fig, path)


def values_key(case: Case) -> str:
    return f"{case.params.environment.friction_coefficient:g}_{case.controller or 'none'}"


def _plot_yaw_rate(path: Path, result: RunResult, title: str) -> None:
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.plot(result.column("t"), [math.degrees(v) for v in result.column("r")])
    ax.set(xlabel="Time (s)", ylabel="Yaw rate (deg/s)", title=title)
    ax.grid(True, alpha=0.3)
    _save(fig, path)


def _plot_step(path: Path, result: RunResult, title: str) -> None:
    """Yaw rate and lateral acceleration over their steady states (ISO 7401's 90 % and the
    peak marked), with the steer over its own."""
    figures = iso7401.step_result(result)
    t, steer = result.column("t"), front_steer(result)
    ay = lateral_acceleration(t, result.column("vx"), result.column("vy"), result.column("r"))
    fig, ax = plt.subplots(figsize=(6, 3.4))
    ax.plot(t, steer / figures["yaw_rate"].steer_ss, color="0.5", lw=1, label="δf / δf,ss")
    for (key, label), y in zip((("yaw_rate", "Ψ̇ / Ψ̇ss"),
                                ("lateral_acceleration", "a_y / a_y,ss")),
                               (result.column("r"), ay), strict=True):
        f = figures[key]
        line, = ax.plot(t, y / f.steady_state, label=label)
        ax.plot([f.reference_time_s + f.response_time_s], [0.9], "o", color=line.get_color())
        ax.plot([f.reference_time_s + f.peak_response_time_s], [f.peak / f.steady_state], "v",
                color=line.get_color())
    ax.axhline(0.9, color="k", ls=":", lw=0.8)
    ax.axvline(figures["yaw_rate"].reference_time_s, color="k", ls=":", lw=0.8)
    ax.set(xlabel="Time (s)", ylabel="Over steady state (-)", title=title,
           xlim=(0.0, min(float(t[-1]), figures["yaw_rate"].reference_time_s + 3.0)))
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(True, alpha=0.3)
    _save(fig, path)


def _plot_course(path: Path, config: RunConfig, found: course_runs.MaxSpeed,
                 title: str) -> None:
    """The cones, the driver's centre line and the path of the CG at the highest clean speed
    and at the lowest speed that hit a cone (the cones it hit in red)."""
    assert isinstance(config.manoeuvre, ClosedLoop)
    course = config.manoeuvre.layout(config.params)
    fig, ax = plt.subplots(figsize=(8, 3.2))
    shown = course.centre_line[:, 0] <= course.end_x + course_runs.RUN_OUT
    ax.plot(*course.centre_line[shown].T, "--", color="0.6", lw=1, label="centre line")
    ax.plot(*course.cones.T, "o", color="tab:orange", ms=4, label="cones")
    clean = [r for r in found.runs if r.cones_hit == 0 and r.gates_missed == 0]
    dirty = [r for r in found.runs if r.cones_hit or r.gates_missed]
    for runs, pick, colour, style, what in ((dirty, min, "tab:red", "--", "hit"),
                                            (clean, max, "tab:green", "-", "clean")):
        if runs:
            r = pick(runs, key=lambda m: m.speed_kmh)
            ax.plot(r.path[:, 0], r.path[:, 1], style, color=colour, lw=1.2,
                    label=f"{r.speed_kmh:.1f} km/h ({what}: {r.cones_hit} cones)")
            if r.hit:
                ax.plot(*course.cones[list(r.hit)].T, "x", color="tab:red", ms=7)
    ax.set(xlabel="X (m)", ylabel="Y (m)", title=title,
           xlim=(-5.0, course.end_x + course_runs.RUN_OUT))
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(True, alpha=0.3)
    _save(fig, path)


def _save(fig: Any, path: Path) -> None:
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


TESTS: dict[str, StandardTest] = {t.name: t for t in (
    StandardTest("lane_change", "thesis lane change, 90 km/h (open loop)", lambda q: 1,
                 lane_change),
    StandardTest("side_wind", "side-wind gust, steering fixed, 90 km/h", lambda q: 1,
                 _gust("side_wind")),
    StandardTest("side_wind_driven", "side-wind gust, closed-loop driver holding the lane, "
                                     "90 km/h", lambda q: 1, _gust("side_wind_driven")),
    StandardTest("sine_with_dwell", "FMVSS 126 / UN R140 sine with dwell, 80 km/h",
                 lambda q: 2 + (3 if q else 26), sine_with_dwell),
    StandardTest("sine_with_dwell_coasting", "FMVSS 126 sine with dwell as the standard runs "
                                             "it: 80 km/h, throttle released at the start of "
                                             "steer (full corner)",
                 lambda q: 2 + (3 if q else 26),
                 _sine_with_dwell("sine_with_dwell_coasting", True)),
    StandardTest("iso7401_step", "ISO 7401 step steer, 80 km/h, 4 m/s²", lambda q: 2,
                 iso7401_step),
    StandardTest("iso7401_frequency", "ISO 7401 frequency response (0.1-3 Hz sweep), 80 km/h",
                 lambda q: 2, iso7401_frequency),
    StandardTest("iso4138", "ISO 4138 steady-state circular, constant speed 80 km/h",
                 lambda q: 1, iso4138),  # (none on low μ: the estimate stays an upper bound)
    StandardTest("iso3888_1", "ISO 3888-1 double lane change, closed loop: highest clean "
                              "entry speed", lambda q: 16, _course("iso3888_1")),
    StandardTest("iso3888_2", "ISO 3888-2 obstacle avoidance, closed loop: highest clean "
                              "entry speed", lambda q: 16, _course("iso3888_2")),
    StandardTest("iso3888_2_coasting", "ISO 3888-2 obstacle avoidance, throttle released at "
                                       "the entry gate (full corner): highest clean entry "
                                       "speed", lambda q: 16, _course("iso3888_2_coasting")),
)}
