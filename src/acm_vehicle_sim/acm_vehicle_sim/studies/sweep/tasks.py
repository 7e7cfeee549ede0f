"""A sweep's plan and its tasks. A task is one chunk: scenario rows (``rows.run_rows``, each
with the ``acm-sim simulate`` command that replays it) or one standard-test case (the report
card's judge, ``card_tests.TESTS``). The same task function runs embedded and on a worker,
and every row depends only on its scenario, so both give the same files.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import shlex
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from acm_vehicle_model.params import ParameterError, VehicleParams, load
from acm_vehicle_model.results import RunResult
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios import manoeuvres
from yaw_controller.gains import Design
from yaw_controller.schedule import cached_run_design, run_design

from .rows import columns, run_rows
from .scenarios import Scenario, design_file, perturbed, speed_kmh_text

PLAN_FORMAT = "acm-sweep-plan-1"


DEFAULT_CHUNK = 256  # scenarios per task: ~130 MB of series for the 10 s lane change


@dataclass(frozen=True)
class TestCase:
    """One standard test on one vehicle: the report card's ``test`` at (μ, controller,
    plant, perturbations); the speed is the standard's (80 km/h)."""

    index: int
    test: str
    mu: float
    controller: str | None
    plant: str
    overrides: tuple[tuple[str, float], ...]
    quick: bool


@dataclass(frozen=True)
class Plan:
    scenarios: list[Scenario]
    tests: list[TestCase]
    vehicle_file: Path | None
    chunk: int

    def tasks(self) -> list[tuple[str, Any]]:
        """(name, payload) of every task: ``rows-NNNNNN`` (a chunk of scenarios by index)
        and ``test-NNNNNN`` (one standard-test case)."""
        out: list[tuple[str, Any]] = []
        header = columns(self.scenarios)
        indexed = list(enumerate(self.scenarios))
        for start in range(0, len(indexed), self.chunk):
            out.append((f"rows-{start // self.chunk:06d}",
                        (header, indexed[start:start + self.chunk])))
        out += [(f"test-{t.index:06d}", t) for t in self.tests]
        return out

    def save(self, path: Path) -> None:
        doc = {"format": PLAN_FORMAT, "chunk": self.chunk,
               "vehicle_file": None if self.vehicle_file is None else str(self.vehicle_file),
               "scenarios": [dataclasses.astuple(s) for s in self.scenarios],
               "tests": [dataclasses.astuple(t) for t in self.tests]}
        atomic_write(path, json.dumps(doc))

    @classmethod
    def load(cls, path: Path) -> Plan:
        try:
            doc = json.loads(path.read_text())
            if doc.get("format") != PLAN_FORMAT:
                raise ValueError("not a sweep plan")
            scenarios = [Scenario(mu, speed, ctrl, m, plant, tuple((k, v) for k, v in over))
                         for mu, speed, ctrl, m, plant, over in doc["scenarios"]]
            tests = [TestCase(i, name, mu, ctrl, plant, tuple((k, v) for k, v in over), quick)
                     for i, name, mu, ctrl, plant, over, quick in doc["tests"]]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ParameterError(f"--resume {path.parent}: no sweep to resume ({exc})") from None
        vehicle = doc["vehicle_file"]
        return cls(scenarios, tests, None if vehicle is None else Path(vehicle), doc["chunk"])

    def runs(self) -> int:
        """Runs in total (for the progress bar): a test case counts its report-card runs."""
        from ..card_tests import TESTS

        return len(self.scenarios) + sum(TESTS[t.test].runs(t.quick) for t in self.tests)


def test_cases(scenarios: Sequence[Scenario], tests: Sequence[str], *, quick: bool
               ) -> list[TestCase]:
    """Each test once per distinct (μ, controller, plant, perturbations) of ``scenarios``."""
    from ..card_tests import TESTS

    for name in tests:
        if name not in TESTS:
            raise ParameterError(f"--test: unknown {name!r}; choose from {', '.join(TESTS)}")
    cells = dict.fromkeys((s.mu, s.controller, s.plant, s.overrides) for s in scenarios)
    return [TestCase(i, name, mu, ctrl, plant, over, quick)
            for i, (name, (mu, ctrl, plant, over)) in enumerate(
                (n, cell) for n in tests for cell in cells)]


_NOMINAL: dict[str | None, VehicleParams] = {}


_DESIGNS: dict[tuple[str | None, float], Design] = {}


def nominal(vehicle_file: Path | None) -> VehicleParams:
    """The vehicle file, loaded once per process (and per worker)."""
    key = None if vehicle_file is None else str(vehicle_file)
    if key not in _NOMINAL:
        _NOMINAL[key] = load(vehicle_file)
    return _NOMINAL[key]


def warm(vehicle_file: str | None = None) -> str:
    """Load the vehicle file and the engine's compiled kernels (numba's cache) once: run by
    ``client.run`` on every worker before the first task, so no task pays it."""
    params = nominal(None if vehicle_file is None else Path(vehicle_file))
    gains = run_design(params, ["lqg"])
    simulate(RunConfig(params, manoeuvres.get("lane_change"), 0.05, controller="lqg",
                       design=gains))
    return f"pid {os.getpid()}"


@dataclass(frozen=True)
class Done:
    """A finished task: its file's text and the designs it ran (``Design.save`` text by file
    name, for the rows' ``--design`` replays)."""

    name: str
    text: str
    designs: dict[str, str]
    cpu_s: float = 0.0  # CPU time of the process that ran it, over the task (all threads)


def run_task(name: str, payload: Any, vehicle_file: str | None, out: str) -> Done:
    """One task: a chunk's CSV rows (``payload``: header, indexed scenarios) or a test
    case's JSON (its figures written under ``out``/figures)."""
    cpu = time.process_time()
    file = None if vehicle_file is None else Path(vehicle_file)
    params = nominal(file)
    design_dir = Path(out) / "designs"
    # Designs depend on the nominal vehicle and the speed only: kept across tasks.
    designs = {speed: d for (vf, speed), d in _DESIGNS.items() if vf == vehicle_file}
    used: set[float] = set()
    if name.startswith("rows-"):
        header, items = payload
        rows = run_rows(params, items, designs=designs)
        for row, (_, s) in zip(rows, items, strict=True):
            row["replay"] = replay_command(params, s, file, design_dir)
        text = csv_text(header, rows)
        used = {s.speed for _, s in items if s.controller is not None}
    else:
        doc = run_test(params, payload, file, Path(out), designs)
        text = json.dumps(doc)
        used = set(doc.pop("speeds"))
    _DESIGNS.update({(vehicle_file, speed): d for speed, d in designs.items()})
    return Done(name, text, {design_file(design_dir, v).name: designs[v].dumps()
                             for v in used}, time.process_time() - cpu)


def run_test(params: VehicleParams, case: TestCase, vehicle_file: Path | None,
             out: Path, designs: dict[float, Design]) -> dict[str, Any]:
    """The report card's judge of ``case.test`` on the perturbed vehicle, every controller
    designed on the nominal vehicle at the run's speed; each run's scenario and digest kept
    (the table of runs, each replayable)."""
    from .. import card_tests

    sets = perturbed(params, case.overrides)
    vehicle = params.with_overrides(mu=case.mu)
    if sets:
        vehicle = vehicle.with_values(dict(sets))
    runs: list[dict[str, Any]] = []
    speeds: set[float] = set()

    def run(config: RunConfig) -> RunResult:
        speed = config.params.simulation.speed
        if config.controller is not None:
            design = cached_run_design(designs, speed, params.with_overrides(speed=speed),
                                       config.controllers, free_speed=config.full_corner)
            config = dataclasses.replace(config, design=design)
            speeds.add(speed)
        result = simulate(config)
        mu = config.params.environment.friction_coefficient
        scenario = Scenario(mu, speed, config.controller, manoeuvres.spec(config.manoeuvre),
                            config.plant, case.overrides)
        runs.append({"scenario": scenario.manoeuvre, "mu": mu,
                     "speed_kmh": float(speed_kmh_text(speed)),
                     "controller": config.controller or "none", "digest": result.digest,
                     "replay": replay_command(params, scenario, vehicle_file,
                                                    out / "designs")})
        return result

    case_out = out / "figures" / f"test-{case.index:06d}"
    verdict = card_tests.TESTS[case.test].judge(
        card_tests.Case(vehicle, case.plant, case.controller, case.quick, case_out), run)
    by_scenario = {r["scenario"]: r for r in verdict.runs}
    for r in runs:  # a multi-run test's own per-run verdict, where it gives one
        r.update({k: v for k, v in by_scenario.get(r["scenario"], {}).items()
                  if k != "scenario"})
    return {"case": dataclasses.asdict(case), "passed": verdict.passed,
            "values": verdict.values, "notes": verdict.notes, "runs": runs,
            "speeds": sorted(speeds)}


def replay_command(nominal: VehicleParams, s: Scenario, vehicle_file: Path | None,
                   design_dir: Path | None = None) -> str:
    """The ``acm-sim simulate`` command that runs ``s`` again, bit for bit (``--design``:
    the sweep's design at that speed; ``simulate`` alone would design at the run's μ, which
    moves the linearisation's last bits)."""
    words = ["acm-sim", "simulate", s.manoeuvre, "--mu", repr(s.mu), "--speed-kmh",
             speed_kmh_text(s.speed), "--controller", s.controller or "none"]
    if s.plant != "simple":
        words += ["--plant", s.plant]
    if vehicle_file is not None:
        words += ["--vehicle", str(vehicle_file)]
    if s.controller is not None and design_dir is not None:
        words += ["--design", str(design_file(design_dir, s.speed))]
    for key, value in perturbed(nominal, s.overrides):
        words += ["--set", f"{key}={value!r}"]
    return " ".join(shlex.quote(w) for w in words)


def csv_text(header: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> str:
    """CSV lines of ``rows`` without the header (floats as ``repr``: they read back
    exactly; a perturbation a row does not have: empty)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    for row in rows:
        writer.writerow([cell(row.get(k)) for k in header])
    return buf.getvalue()


def cell(value: Any) -> Any:
    if isinstance(value, float | np.floating):
        return repr(float(value))
    if value is None:
        return ""
    return value


def atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text)
    tmp.replace(path)
