"""`acm-sim report-card`: every standard test for every controller, plant and μ asked for, with
verdicts where the test sets thresholds (docs/standard_tests.md).

A test is a ``StandardTest``: how many runs it takes (for the progress bar's ETA) and a
function that takes a ``Runner`` — one run's configuration to its result, in-process
(``simulate``) or through the node graph with a bag (``--graph``) — and returns a ``Verdict``.
The runs are the same either way (one digest), so the verdicts are too.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from acm_vehicle_model import metrics
from acm_vehicle_model.params import VehicleParams, load
from acm_vehicle_model.results import RunResult
from driver_scenarios import manoeuvres

from .inprocess import RunConfig, simulate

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


def side_wind(case: Case, run: Runner) -> Verdict:
    """Values only (no standard sets thresholds here): docs/side_wind.md."""
    gust = manoeuvres.get("side_wind")
    wind = manoeuvres.crosswind(gust)
    assert wind is not None
    result = run(RunConfig(case.params, gust, gust.duration, controller=case.controller,
                           plant=case.plant))
    x, y, r = result.column("X"), result.column("Y"), result.column("r")
    values = {"yaw_rate_peak_deg_s": metrics.yaw_rate_peak_deg_s(r),
              "lateral_drift_m": metrics.lateral_drift_m(x, y, wind.start,
                                                         wind.start + wind.length),
              "beta_peak_deg": metrics.beta_peak_deg(result.column("beta")),
              "rear_steer_peak_deg": metrics.rear_steer_peak_deg(
                  result.column("rl_steer_angle"), result.column("rr_steer_angle"))}
    figure = case.out / f"side_wind_{case.plant}_mu{values_key(case)}.png"
    _plot_yaw_rate(figure, result, f"side wind {wind.speed:g} m/s, {case.label}")
    return _verdict("side_wind", case, None, values, figures=[str(figure)])


def lane_change(case: Case, run: Runner) -> Verdict:
    """The thesis's lane change (its evaluation figures; values only)."""
    lc = manoeuvres.get("lane_change")
    result = run(RunConfig(case.params, lc, lc.duration, controller=case.controller,
                           plant=case.plant))
    summary = result.summarize()
    values = {k: float(summary[k]) for k in ("yaw_rate_peak_deg_s", "yaw_rate_error_rms_deg_s",
                                              "beta_peak_deg", "rear_steer_peak_deg",
                                              "lateral_offset_m")}
    return _verdict("lane_change", case, None, values)


def values_key(case: Case) -> str:
    return f"{case.params.environment.friction_coefficient:g}_{case.controller or 'none'}"


def _plot_yaw_rate(path: Path, result: RunResult, title: str) -> None:
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.plot(result.column("t"), [math.degrees(v) for v in result.column("r")])
    ax.set(xlabel="Time (s)", ylabel="Yaw rate (deg/s)", title=title)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


TESTS: dict[str, StandardTest] = {t.name: t for t in (
    StandardTest("lane_change", "thesis lane change, 90 km/h (open loop)", lambda q: 1,
                 lane_change),
    StandardTest("side_wind", "side-wind gust, steering fixed, 90 km/h", lambda q: 1,
                 side_wind),
)}


class Progress:
    """A one-line progress bar with ETA on stderr (rewritten in place on a terminal)."""

    def __init__(self, total: int, stream: Any = None) -> None:
        self.total, self.done = max(1, total), 0
        self.start = time.monotonic()
        self.stream = stream or sys.stderr

    def step(self, label: str) -> None:
        self.done += 1
        elapsed = time.monotonic() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        filled = round(20 * self.done / self.total)
        tty = self.stream.isatty()
        if not tty and self.done < self.total and filled == round(20 * (self.done - 1)
                                                                     / self.total):
            return  # a log file gets a line per 5 %, a terminal every run
        end = "\r" if tty and self.done < self.total else "\n"
        self.stream.write(f"report-card: [{'#' * filled}{'.' * (20 - filled)}] "
                          f"{self.done}/{self.total} runs, ETA {eta:.0f} s ({label})" + end)
        self.stream.flush()


def report_card(out: Path, *, plants: Sequence[str], controllers: Sequence[str | None],
                mus: Sequence[float], tests: Sequence[str] | None = None, graph: bool = False,
                quick: bool = False, as_json: bool = False,
                runner: Runner | None = None) -> int:
    """Every test of ``tests`` (default: all) for every plant × μ × controller."""
    names = list(tests or TESTS)
    for name in names:
        if name not in TESTS:
            raise ValueError(f"test: unknown {name!r}; choose from {', '.join(TESTS)}")
    base = load()
    cases = [Case(base.with_overrides(mu=mu), plant, controller, quick, out)
             for plant in plants for mu in mus for controller in controllers]
    progress = Progress(sum(TESTS[n].runs(quick) for n in names) * len(cases))
    run = runner or (_graph_runner(out) if graph else simulate)

    def counted(config: RunConfig) -> RunResult:
        result = run(config)
        progress.step(f"{manoeuvres.spec(config.manoeuvre)}, {config.plant}")
        return result

    verdicts = [TESTS[name].judge(case, counted) for case in cases for name in names]
    out.mkdir(parents=True, exist_ok=True)
    (out / "report_card.json").write_text(json.dumps([asdict(v) for v in verdicts], indent=1))
    report = write_report(out, verdicts, graph=graph, quick=quick)
    if as_json:
        print(json.dumps({"report": str(report), "verdicts": [asdict(v) for v in verdicts]}))
    else:
        print(f"wrote {report}")
    return 0


def _graph_runner(out: Path) -> Runner:
    from .graph_run import run_graph
    from .run_options import RunOptions

    return lambda config: run_graph(RunOptions(config, out=out))


def write_report(out: Path, verdicts: Sequence[Verdict], *, graph: bool, quick: bool) -> Path:
    """report.md: a pass/fail table per test, the values against their thresholds."""
    lines = ["# Report card", "",
             f"Runs {'through the node graph (bags in runs/)' if graph else 'in-process'}"
             f"{', quick amplitude set' if quick else ''}. Tests and thresholds: "
             "docs/standard_tests.md.", ""]
    for name in dict.fromkeys(v.test for v in verdicts):
        rows = [v for v in verdicts if v.test == name]
        lines += [f"## {TESTS[name].title}", ""]
        keys = list(rows[0].values)
        lines.append("| plant | μ | controller | verdict | " + " | ".join(keys) + " |")
        lines.append("|---" * (4 + len(keys)) + "|")
        for v in rows:
            verdict = "–" if v.passed is None else ("pass" if v.passed else "**fail**")
            cells = [f"{v.values[k]:.4g}" for k in keys]
            lines.append(f"| {v.plant} | {v.mu:g} | {v.controller} | {verdict} | "
                         + " | ".join(cells) + " |")
        thresholds = {k: t for v in rows for k, t in v.thresholds.items()}
        if thresholds:
            lines += ["", "Thresholds: " + "; ".join(f"{k} {t}" for k, t in thresholds.items())]
        notes = sorted({n for v in rows for n in v.notes})
        lines += [f"- {n}" for n in notes]
        for v in rows:
            lines += [f"![{name} {v.plant} {v.mu:g} {v.controller}]({Path(f).name})"
                      for f in v.figures]
        lines.append("")
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path
