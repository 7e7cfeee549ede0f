"""`acm-sim report-card`: every standard test for every controller, plant and μ asked for, with
verdicts where the test sets thresholds (docs/standard_tests.md).

The tests and their judges are ``card_tests.TESTS``; here the cases (plant × μ × controller)
are built, each run is counted on the progress bar, and the verdicts are written:
report_card.json, and report.md with a table per test and the leaderboard. The runs are
in-process (``simulate``) or through the node graph with a bag (``--graph``), the same runs
either way (one digest), so the verdicts are too.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from acm_vehicle_model.params import load
from acm_vehicle_model.results import RunResult
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios import manoeuvres
from yaw_controller.gains import Design
from yaw_controller.schedule import cached_run_design

from .card_tests import TESTS, Case, Runner, Verdict


class Progress:
    """A one-line progress bar with ETA on stderr (rewritten in place on a terminal)."""

    def __init__(self, total: int, stream: Any = None, *, name: str = "report-card",
                 done: int = 0) -> None:
        self.total, self.done = max(1, total), done
        self.first = done  # already done before this process (a resumed sweep): no ETA share
        self.start = time.monotonic()
        self.stream = stream or sys.stderr
        self.name = name

    def step(self, label: str, n: int = 1) -> None:
        before = self.done
        self.done += n
        self.total = max(self.total, self.done)  # the count was an estimate
        elapsed = time.monotonic() - self.start
        eta = elapsed / (self.done - self.first) * (self.total - self.done)
        filled = round(20 * self.done / self.total)
        tty = self.stream.isatty()
        if not tty and self.done < self.total and filled == round(20 * before / self.total):
            return  # a log file gets a line per 5 %, a terminal every run
        end = "\r" if tty and self.done < self.total else "\n"
        self.stream.write(f"{self.name}: [{'#' * filled}{'.' * (20 - filled)}] "
                          f"{self.done}/{self.total} runs, ETA {eta:.0f} s ({label})" + end)
        self.stream.flush()


def report_card(out: Path, *, plants: Sequence[str], controllers: Sequence[str | None],
                mus: Sequence[float], tests: Sequence[str] | None = None, graph: bool = False,
                quick: bool = False, as_json: bool = False,
                runner: Runner | None = None, controller_path: tuple[str, ...] = ()) -> int:
    """Every test of ``tests`` (default: all) for every plant × μ × controller (user
    controllers' modules looked up first in ``controller_path``)."""
    names = list(tests or TESTS)
    for name in names:
        if name not in TESTS:
            raise ValueError(f"test: unknown {name!r}; choose from {', '.join(TESTS)}")
    base = load()
    cases = [Case(base.with_overrides(mu=mu), plant, controller, quick, out)
             for plant in plants for mu in mus for controller in controllers]
    progress = Progress(sum(TESTS[n].runs(quick) for n in names) * len(cases))
    run = runner or (_graph_runner(out) if graph else simulate)

    designs: dict[Any, Design] = {}

    def counted(config: RunConfig) -> RunResult:
        config = replace(config, controller_path=controller_path)
        if config.wheel_torques and not config.full_corner:
            config = with_wheels(config, designs)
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


def with_wheels(config: RunConfig, designs: dict[Any, Design]) -> RunConfig:
    """A held-speed test's run for a controller that acts on the wheel torques: the full
    corner, the driver holding the test's speed (``standard_tests.md``), its design with the
    gain schedule (kept in ``designs`` per μ and speed)."""
    p = config.params
    design = cached_run_design(designs, (p.environment.friction_coefficient,
                                         p.simulation.speed), p, config.controllers,
                               free_speed=True)
    return replace(config, longitudinal=True, design=design)


def _graph_runner(out: Path) -> Runner:
    from acm_vehicle_sim.graph.options import RunOptions
    from acm_vehicle_sim.graph.run import run_graph

    return lambda config: run_graph(RunOptions(config, out=out))


def write_report(out: Path, verdicts: Sequence[Verdict], *, graph: bool, quick: bool) -> Path:
    """report.md: a pass/fail table per test, the values against their thresholds."""
    lines = ["# Report card", "",
             f"Runs {'through the node graph (bags in runs/)' if graph else 'in-process'}"
             f"{', quick amplitude set' if quick else ''}. Tests and thresholds: "
             "docs/standard_tests.md. A controller that acts on the wheel torques (esc, tv, "
             "icc) runs the held-speed tests with the full corner, the driver holding the "
             "speed.", ""]
    for name in dict.fromkeys(v.test for v in verdicts):
        rows = [v for v in verdicts if v.test == name]
        lines += [f"## {TESTS[name].title}", ""]
        keys = list(dict.fromkeys(k for v in rows for k in v.values))
        lines.append("| plant | μ | controller | verdict | " + " | ".join(keys) + " |")
        lines.append("|---" * (4 + len(keys)) + "|")
        for v in rows:
            verdict = "–" if v.passed is None else ("pass" if v.passed else "**fail**")
            cells = [f"{v.values[k]:.4g}" if k in v.values else "–" for k in keys]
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
    lines += leaderboard(verdicts)
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path


# The leaderboard's columns: (test, value key, heading, format); a test's verdict is added
# where it sets thresholds.
BOARD: tuple[tuple[str, str, str, str], ...] = (
    ("lane_change", "yaw_rate_error_rms_deg_s", "lane change RMS ΔΨ̇ °/s", ".4f"),
    ("lane_change", "beta_peak_deg", "peak abs β °", ".3f"),
    ("lane_change", "rear_steer_peak_deg", "peak abs δr °", ".3f"),
    ("lane_change", "front_steer_peak_deg", "peak abs δf+Δδf °", ".3f"),
    ("sine_with_dwell", "first_failure_hw_deg", "sine with dwell: first failure °", ".0f"),
    ("sine_with_dwell_coasting", "first_failure_hw_deg", "coasting: first failure °", ".0f"),
    ("iso3888_1", "max_speed_kmh", "ISO 3888-1 km/h", ".1f"),
    ("iso3888_2", "max_speed_kmh", "ISO 3888-2 km/h", ".1f"),
    ("iso3888_2_coasting", "max_speed_kmh", "ISO 3888-2 coasting km/h", ".1f"),
    ("side_wind", "yaw_rate_peak_deg_s", "side wind peak Ψ̇ °/s", ".3f"),
    ("side_wind_driven", "lateral_drift_m", "driven gust drift m", ".2f"),
)


def leaderboard(verdicts: Sequence[Verdict]) -> list[str]:
    """Markdown: one table per (plant, μ), a row per controller, the BOARD columns of the
    tests that were run (a verdict after the value where the test sets thresholds)."""
    index = {(v.plant, v.mu, v.controller, v.test): v for v in verdicts}
    columns = [c for c in BOARD if any(v.test == c[0] for v in verdicts)]
    if not columns:
        return []
    lines = ["## Leaderboard", ""]
    for plant, mu in dict.fromkeys((v.plant, v.mu) for v in verdicts):
        controllers = list(dict.fromkeys(v.controller for v in verdicts
                                         if (v.plant, v.mu) == (plant, mu)))
        lines += [f"{plant} plant, μ {mu:g}:", "",
                  "| controller | " + " | ".join(c[2] for c in columns) + " |",
                  "|---" * (1 + len(columns)) + "|"]
        for controller in controllers:
            cells = []
            for test, key, _, fmt in columns:
                v = index.get((plant, mu, controller, test))
                if v is None or key not in v.values or not math.isfinite(v.values[key]):
                    cells.append("–" if v is None or v.passed is None
                                 else ("pass" if v.passed else "**fail**"))
                    continue
                cell = format(v.values[key], fmt)
                if v.passed is not None:
                    cell += " pass" if v.passed else " **fail**"
                cells.append(cell)
            lines.append(f"| {controller} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines
