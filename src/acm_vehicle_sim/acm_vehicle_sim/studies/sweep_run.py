"""`acm-sim sweep`: thousands of runs, embedded (the compiled engine on the local cores) or on
a Dask cluster (``--scheduler``), written chunk by chunk so memory stays bounded in N and an
interrupted sweep continues where it stopped (``--resume``). docs/sweeps.md.

Layout of ``--out DIR``: ``plan.json`` (everything the sweep runs, for ``--resume``),
``chunks/`` (one file per finished chunk, written atomically: a chunk is done or absent),
then, once every chunk is done, ``sweep.csv`` (one row per scenario, by index), the standard
tests' ``standard_tests.csv`` and ``standard_test_runs.csv``, ``heatmap_*.png`` and
``summary.md``.

A task is one chunk: scenario rows (``sweep.run_rows``) or one standard-test case (the
report card's judge, ``report_card.TESTS``). The same task function runs embedded and on a
worker, and every row depends only on its scenario, so both give the same files.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import sys
import time
import uuid
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from acm_vehicle_model.params import ParameterError, VehicleParams, load
from acm_vehicle_model.protocol import contract
from acm_vehicle_model.results import RunResult
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios import manoeuvres
from yaw_controller.design import needs_hinf
from yaw_controller.gains import Design
from yaw_controller.schedule import scheduled_design

from . import sweep
from .sweep import Scenario

PLAN_FORMAT = "acm-sweep-plan-1"
DEFAULT_CHUNK = 256  # scenarios per task: ~130 MB of series for the 10 s lane change
SCHEDULER_TIMEOUT_S = 5.0  # a scheduler that does not answer: refused within 10 s in all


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
        header = sweep.columns(self.scenarios)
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
        _atomic_write(path, json.dumps(doc))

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
        from .report_card import TESTS

        return len(self.scenarios) + sum(TESTS[t.test].runs(t.quick) for t in self.tests)


def test_cases(scenarios: Sequence[Scenario], tests: Sequence[str], *, quick: bool
               ) -> list[TestCase]:
    """Each test once per distinct (μ, controller, plant, perturbations) of ``scenarios``."""
    from .report_card import TESTS

    for name in tests:
        if name not in TESTS:
            raise ParameterError(f"--test: unknown {name!r}; choose from {', '.join(TESTS)}")
    cells = dict.fromkeys((s.mu, s.controller, s.plant, s.overrides) for s in scenarios)
    return [TestCase(i, name, mu, ctrl, plant, over, quick)
            for i, (name, (mu, ctrl, plant, over)) in enumerate(
                (n, cell) for n in tests for cell in cells)]


# --- tasks (embedded and on a worker) --------------------------------------------------------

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
    gains = scheduled_design(params)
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
        rows = sweep.run_rows(params, items, vehicle_file=file, design_dir=design_dir,
                              designs=designs)
        text = _csv_text(header, rows)
        used = {s.speed for _, s in items if s.controller is not None}
    else:
        doc = run_test(params, payload, file, Path(out), designs)
        text = json.dumps(doc)
        used = set(doc.pop("speeds"))
    _DESIGNS.update({(vehicle_file, speed): d for speed, d in designs.items()})
    return Done(name, text, {sweep.design_file(design_dir, v).name: designs[v].dumps()
                             for v in used}, time.process_time() - cpu)


def run_test(params: VehicleParams, case: TestCase, vehicle_file: Path | None,
             out: Path, designs: dict[float, Design]) -> dict[str, Any]:
    """The report card's judge of ``case.test`` on the perturbed vehicle, every controller
    designed on the nominal vehicle at the run's speed; each run's scenario and digest kept
    (the table of runs, each replayable)."""
    from . import report_card

    sets = sweep.perturbed(params, case.overrides)
    vehicle = params.with_overrides(mu=case.mu)
    if sets:
        vehicle = vehicle.with_values(dict(sets))
    runs: list[dict[str, Any]] = []
    speeds: set[float] = set()

    def run(config: RunConfig) -> RunResult:
        speed = config.params.simulation.speed
        if config.controller is not None:
            hinf = needs_hinf(config.controllers)
            if speed not in designs or (hinf and designs[speed].hinf is None):
                designs[speed] = scheduled_design(params.with_overrides(speed=speed),
                                                  with_hinf=hinf)
            config = dataclasses.replace(config, design=designs[speed])
            speeds.add(speed)
        result = simulate(config)
        mu = config.params.environment.friction_coefficient
        scenario = Scenario(mu, speed, config.controller, manoeuvres.spec(config.manoeuvre),
                            config.plant, case.overrides)
        runs.append({"scenario": scenario.manoeuvre, "mu": mu,
                     "speed_kmh": float(sweep.speed_kmh_text(speed)),
                     "controller": config.controller or "none", "digest": result.digest,
                     "replay": sweep.replay_command(params, scenario, vehicle_file,
                                                    out / "designs")})
        return result

    case_out = out / "figures" / f"test-{case.index:06d}"
    verdict = report_card.TESTS[case.test].judge(
        report_card.Case(vehicle, case.plant, case.controller, case.quick, case_out), run)
    by_scenario = {r["scenario"]: r for r in verdict.runs}
    for r in runs:  # a multi-run test's own per-run verdict, where it gives one
        r.update({k: v for k, v in by_scenario.get(r["scenario"], {}).items()
                  if k != "scenario"})
    return {"case": dataclasses.asdict(case), "passed": verdict.passed,
            "values": verdict.values, "notes": verdict.notes, "runs": runs,
            "speeds": sorted(speeds)}


def _csv_text(header: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> str:
    """CSV lines of ``rows`` without the header (floats as ``repr``: they read back
    exactly; a perturbation a row does not have: empty)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    for row in rows:
        writer.writerow([_cell(row.get(k)) for k in header])
    return buf.getvalue()


def _cell(value: Any) -> Any:
    if isinstance(value, float | np.floating):
        return repr(float(value))
    if value is None:
        return ""
    return value


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text)
    tmp.replace(path)


# --- the command ---------------------------------------------------------------------------

@dataclass
class Outcome:
    out: Path
    rows: int
    wall_time_s: float  # everything: tasks, then sweep.csv, heat maps, summary
    sim_time_s: float  # of the rows (the standard tests' runs not counted)
    files: list[Path]
    tasks_time_s: float = 0.0  # the runs and their chunk files only
    # CPU time of the runs: this process, plus the worker processes' (local or Dask) over
    # their tasks; a figure the machine's other load does not inflate as it does the wall.
    cpu_time_s: float = 0.0
    ran: int = 0  # rows run by this invocation (a resumed sweep: the rest)


def start(out: Path, plan: Plan) -> None:
    """A new sweep directory with its plan (refused if one is there: resume it instead)."""
    if (out / "plan.json").exists():
        raise ParameterError(f"--out {out}: holds a sweep already; continue it with "
                             f"`acm-sim sweep --resume {out}` or choose another --out")
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    plan.save(out / "plan.json")


def execute(out: Path, plan: Plan, *, scheduler: str | None = None,
            workers: int | None = None, quiet: bool = False) -> Outcome:
    """Run every task of ``plan`` not yet in ``out/chunks``, then write the results. Ctrl-C
    keeps every finished chunk (KeyboardInterrupt reaches the caller)."""
    from .report_card import TESTS, Progress

    begin, cpu = time.perf_counter(), time.process_time()
    chunks = out / "chunks"
    chunks.mkdir(parents=True, exist_ok=True)
    every = plan.tasks()
    pending = [(n, p) for n, p in every if not (chunks / n).exists()]

    def size(name: str, payload: Any) -> int:
        return len(payload[1]) if name.startswith("rows-") else TESTS[payload.test].runs(
            payload.quick)

    done = sum(size(n, p) for n, p in every) - sum(size(n, p) for n, p in pending)
    progress = Progress(plan.runs(), open(os.devnull, "w") if quiet else None, name="sweep",
                        done=done)
    vehicle = None if plan.vehicle_file is None else str(plan.vehicle_file)
    where = str(out.resolve())
    local = local_workers(len(pending), workers)
    results = (_dask(scheduler, pending, vehicle, where) if scheduler is not None
               else _processes(pending, vehicle, where, local) if local > 0
               else _embedded(pending, vehicle, where))
    sizes = dict((n, size(n, p)) for n, p in pending)
    (out / "designs").mkdir(exist_ok=True)
    elsewhere = scheduler is not None or local > 0
    worker_cpu = 0.0
    for task in results:
        worker_cpu += task.cpu_s if elsewhere else 0.0
        for file, text in task.designs.items():  # the same bits but for the H∞ part: keep
            path = out / "designs" / file        # the first, or the first with it
            if not path.exists() or (json.loads(text).get("hinf") is not None
                                     and json.loads(path.read_text()).get("hinf") is None):
                _atomic_write(path, text)
        _atomic_write(chunks / task.name, task.text)
        progress.step(task.name, sizes[task.name])
    tasks = time.perf_counter() - begin
    cpu_total = time.process_time() - cpu + worker_cpu
    files = finish(out, plan)
    wall = time.perf_counter() - begin
    ran = [s for n, p in pending if n.startswith("rows-") for _, s in p[1]]  # this time
    durations = {m: manoeuvres.get(m).duration for m in {s.manoeuvre for s in ran}}
    sim = sum(durations[s.manoeuvre] for s in ran)
    return Outcome(out, len(plan.scenarios), wall, sim, files, tasks, cpu_total, len(ran))


def _embedded(pending: Sequence[tuple[str, Any]], vehicle: str | None, out: str
              ) -> Iterator[Done]:
    """Every pending task here, two in flight (``sweep.ENGINE_LOCK``: one in the engine on
    every core while the other packs or takes its figures), results in task order."""
    from concurrent.futures import ThreadPoolExecutor

    yield from _windowed(ThreadPoolExecutor(max_workers=IN_FLIGHT), pending, IN_FLIGHT,
                         vehicle, out)


IN_FLIGHT = 2


def _worker_init(vehicle: str | None) -> None:
    """A local worker process: one core (numba's threads too), kernels warmed once."""
    import numba

    numba.set_num_threads(1)
    warm(vehicle)


def _processes(pending: Sequence[tuple[str, Any]], vehicle: str | None, out: str,
               workers: int) -> Iterator[Done]:
    """Every pending task on ``workers`` local processes of one core each, results in task
    order: the Python around the engine (packing, figures, digests) then runs on every core
    too, which two threads in one process cannot do (the GIL)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["acm_vehicle_sim.studies.sweep_run"])  # imported once, forked
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=_worker_init, initargs=(vehicle,))
    # 2 tasks a worker submitted ahead: bounded memory, no idle worker
    yield from _windowed(pool, pending, 2 * workers, vehicle, out)


def _windowed(pool: Executor, pending: Sequence[tuple[str, Any]], window: int,
              vehicle: str | None, out: str) -> Iterator[Done]:
    """``run_task`` of every pending task on ``pool``, at most ``window`` submitted ahead,
    results in task order; the pool is shut down at the end (or when the caller stops)."""
    try:
        futures = [pool.submit(run_task, n, p, vehicle, out) for n, p in pending[:window]]
        for i in range(len(pending)):
            task = futures[i].result()
            if i + window < len(pending):
                n, p = pending[i + window]
                futures.append(pool.submit(run_task, n, p, vehicle, out))
            yield task
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def local_workers(tasks: int, workers: int | None) -> int:
    """Processes for ``tasks`` embedded: ``workers`` if given (0: this process), else one
    per core once the sweep is long enough to repay their start (~2 s each, in parallel)."""
    if workers is not None:
        return workers
    cores = os.cpu_count() or 1
    return cores if cores > 1 and tasks >= 4 * cores else 0


def _dask(address: str, pending: Sequence[tuple[str, Any]], vehicle: str | None,
          out: str) -> Iterator[Done]:
    """Every pending task on the cluster at ``address``, results as they come (a task lost
    with its worker is rerun by the scheduler)."""
    client = connect(address)
    try:
        client.run(warm, vehicle)  # once per worker, before any task
        run = uuid.uuid4().hex[:12]  # keys unique per sweep: a key the scheduler still
        # holds from an earlier sweep of this process would return that sweep's result
        futures = [client.submit(run_task, n, p, vehicle, out, key=f"acm-sweep-{run}-{n}",
                                 pure=False, retries=2)
                   for n, p in pending]
        from distributed import as_completed

        for future in as_completed(futures, loop=client.loop):  # type: ignore[no-untyped-call]
            yield future.result()
            future.release()
    finally:
        client.close()


def connect(address: str) -> Any:
    """A Dask client on ``address`` (tcp://HOST:PORT); one that does not answer within
    SCHEDULER_TIMEOUT_S is refused (ParameterError naming it)."""
    host, _, port = address.removeprefix("tcp://").rpartition(":")
    if not address.startswith("tcp://") or not host or not port.isdigit():
        raise ParameterError(f"--scheduler {address}: expected tcp://HOST:PORT")
    import logging

    from distributed import Client

    logging.getLogger("distributed").setLevel(logging.CRITICAL)  # one line of ours instead
    try:
        return Client(address, timeout=SCHEDULER_TIMEOUT_S,  # type: ignore[no-untyped-call]
                      set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ParameterError(f"--scheduler {address}: no Dask scheduler answered within "
                             f"{SCHEDULER_TIMEOUT_S:g} s ({type(exc).__name__})") from None


def finish(out: Path, plan: Plan) -> list[Path]:
    """sweep.csv (chunks in index order), the standard tests' tables, heat maps, summary."""
    chunks = out / "chunks"
    files = []
    table = out / "sweep.csv"
    header = sweep.columns(plan.scenarios)
    with table.open("w", newline="") as fh:
        fh.write(",".join(header) + "\n")
        for name, _ in plan.tasks():
            if name.startswith("rows-"):
                fh.write((chunks / name).read_text())
    files.append(table)
    tests = [json.loads((chunks / f"test-{t.index:06d}").read_text()) for t in plan.tests]
    if tests:
        files += write_tests(out, tests)
        files += pass_maps(out, tests)
    files += heatmaps(out, table)
    files.append(write_summary(out, table, tests))
    return files


def write_tests(out: Path, tests: Sequence[Mapping[str, Any]]) -> list[Path]:
    over = list(dict.fromkeys(k for t in tests for k, _ in t["case"]["overrides"]))
    values = list(dict.fromkeys(k for t in tests for k in t["values"]))
    head = ["case", "test", "plant", "mu", "controller", *over, "verdict", *values, "notes"]
    rows = []
    run_rows = []
    run_keys: dict[str, None] = {}
    for t in tests:
        c = t["case"]
        sets = dict((k, v) for k, v in c["overrides"])
        verdict = "" if t["passed"] is None else ("pass" if t["passed"] else "fail")
        rows.append([c["index"], c["test"], c["plant"], c["mu"], c["controller"] or "none",
                     *(sets.get(k, "") for k in over), verdict,
                     *(t["values"].get(k, math.nan) for k in values), "; ".join(t["notes"])])
        for j, r in enumerate(t["runs"]):
            run_keys.update(dict.fromkeys(r))
            run_rows.append({"case": c["index"], "test": c["test"], "run": j, **r})
    first = ["case", "test", "run", "scenario", "mu", "speed_kmh", "controller", "digest"]
    run_head = [*first, *(k for k in run_keys if k not in first and k != "replay"), "replay"]
    paths = [out / "standard_tests.csv", out / "standard_test_runs.csv"]
    with paths[0].open("w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(head)
        writer.writerows([[_cell(v) for v in row] for row in rows])
    with paths[1].open("w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(run_head)
        writer.writerows([[_cell(r.get(k)) for k in run_head] for r in run_rows])
    return paths


def read_table(path: Path, keys: Sequence[str]) -> dict[str, list[str]]:
    """The named columns of a CSV (streamed: only these columns are held)."""
    out: dict[str, list[str]] = {k: [] for k in keys}
    with path.open(newline="") as fh:
        for row in csv.DictReader(fh):
            for k in keys:
                out[k].append(row.get(k, ""))
    return out


HEATMAP_METRICS = (("yaw_rate_error_rms_deg_s", "RMS ΔΨ̇ (°/s)"),
                   ("beta_peak_deg", "peak |β| (°)"))
MAX_LEVELS = 12  # more distinct values than this (a random sample): binned


def _levels(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cell index per value, cell centres): the distinct values, or 10 even bins."""
    distinct = np.unique(values)
    if len(distinct) <= MAX_LEVELS:
        return np.searchsorted(distinct, values), distinct
    edges = np.linspace(distinct[0], distinct[-1], 11)
    index = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, 9)
    return index, 0.5 * (edges[:-1] + edges[1:])


def heatmaps(out: Path, table: Path) -> list[Path]:
    """Per manoeuvre and metric: the metric's mean over μ × speed, one panel per controller
    (mean over whatever else varies: perturbations, plants)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize

    keys = ["manoeuvre", "controller", "mu", "speed_kmh", *(k for k, _ in HEATMAP_METRICS)]
    data = read_table(table, keys)
    if not data["mu"]:
        return []
    man, ctrl = np.array(data["manoeuvre"]), np.array(data["controller"])
    mu, kmh = np.array(data["mu"], dtype=float), np.array(data["speed_kmh"], dtype=float)
    files = []
    for m in dict.fromkeys(man):
        sel = man == m
        mi, mc = _levels(mu[sel])
        si, sc = _levels(kmh[sel])
        controllers = list(dict.fromkeys(ctrl[sel]))
        for key, label in HEATMAP_METRICS:
            value = np.array(data[key], dtype=float)[sel]
            grids = []
            for c in controllers:
                total = np.zeros((len(sc), len(mc)))
                count = np.zeros((len(sc), len(mc)))
                pick = ctrl[sel] == c
                np.add.at(total, (si[pick], mi[pick]), value[pick])
                np.add.at(count, (si[pick], mi[pick]), 1.0)
                with np.errstate(invalid="ignore"):
                    grids.append(total / count)
            finite = np.concatenate([g[np.isfinite(g)] for g in grids])
            top = float(finite.max()) if finite.size else 1.0
            low = float(finite[finite > 0].min()) if (finite > 0).any() else top
            # A spin (ice, high speed) is ~100× a tracked lane change: log colours show both.
            norm: Any = (LogNorm(vmin=max(low, top * 1e-4), vmax=top) if top > 50.0 * low
                         else Normalize(vmin=0.0, vmax=top))
            fig, axes = plt.subplots(1, len(controllers),
                                     figsize=(3.4 * len(controllers) + 1.0, 3.4),
                                     squeeze=False, sharey=True, layout="constrained")
            for ax, c, g in zip(axes[0], controllers, grids, strict=True):
                image = ax.imshow(g, origin="lower", aspect="auto", norm=norm, cmap="viridis")
                ax.set_xticks(range(len(mc)), [f"{v:.2g}" for v in mc], fontsize=7,
                              rotation=45)
                ax.set_yticks(range(len(sc)), [f"{v:.0f}" for v in sc], fontsize=7)
                ax.set(title=f"controller {c}", xlabel="μ")
                for (y, x), v in np.ndenumerate(g):
                    if math.isfinite(v) and len(mc) * len(sc) <= 64:
                        ax.text(x, y, f"{v:.2g}", ha="center", va="center", fontsize=6,
                                color="w" if norm(v) < 0.6 else "k")
            axes[0][0].set_ylabel("speed (km/h)")
            fig.colorbar(image, ax=axes[0].tolist(), label=label)
            fig.suptitle(f"{label}, {m}", fontsize=9)
            path = out / f"heatmap_{key}_{_slug(m)}.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            files.append(path)
    return files


def pass_maps(out: Path, tests: Sequence[Mapping[str, Any]]) -> list[Path]:
    """Per test with verdicts: the share of its cases that pass over μ × controller (over
    the perturbations and plants); the speed is the standard's own."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for name in dict.fromkeys(t["case"]["test"] for t in tests):
        judged = [t for t in tests if t["case"]["test"] == name and t["passed"] is not None]
        if not judged:
            continue
        mus = sorted({t["case"]["mu"] for t in judged})
        ctrls = list(dict.fromkeys(t["case"]["controller"] or "none" for t in judged))
        share = np.full((len(ctrls), len(mus)), np.nan)
        for i, c in enumerate(ctrls):
            for j, mu in enumerate(mus):
                cell = [bool(t["passed"]) for t in judged
                        if (t["case"]["controller"] or "none") == c and t["case"]["mu"] == mu]
                if cell:
                    share[i, j] = sum(cell) / len(cell)
        fig, ax = plt.subplots(figsize=(max(4.0, 1.6 + 0.7 * len(mus)), 1.4 + 0.5 * len(ctrls)),
                               layout="constrained")
        image = ax.imshow(share, origin="lower", aspect="auto", vmin=0.0, vmax=1.0,
                          cmap="RdYlGn")
        ax.set_xticks(range(len(mus)), [f"{m:g}" for m in mus], fontsize=7)
        ax.set_yticks(range(len(ctrls)), ctrls, fontsize=7)
        for (y, x), v in np.ndenumerate(share):
            if math.isfinite(v):
                ax.text(x, y, f"{100 * v:.0f} %", ha="center", va="center", fontsize=7)
        ax.set(xlabel="μ", ylabel="controller", title=f"{name}: cases passed")
        fig.colorbar(image, ax=ax, label="share passed")
        path = out / f"heatmap_pass_{_slug(name)}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        files.append(path)
    return files


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in text)[:60]


def write_summary(out: Path, table: Path, tests: Sequence[Mapping[str, Any]]) -> Path:
    """summary.md: per manoeuvre and controller the spread of the main figures, the worst
    rows with the command that replays them, the standard tests' pass counts."""
    keys = ["manoeuvre", "controller", "yaw_rate_error_rms_deg_s", "beta_peak_deg",
            "rear_steer_peak_deg", "replay"]
    data = read_table(table, keys)
    lines = ["# Sweep summary", "", f"{len(data['replay'])} runs; every row of sweep.csv "
             "replays with its `replay` command (same digest). Figures: docs/usage.md#json-output.",
             "", "| manoeuvre | controller | runs | RMS ΔΨ̇ median / p95 / max (°/s) | "
             "peak β p95 / max (°) | peak δr max (°) |", "|---|---|---|---|---|---|"]
    man, ctrl = np.array(data["manoeuvre"]), np.array(data["controller"])
    num = {k: np.array(data[k], dtype=float) for k in keys[2:5]}
    for m in dict.fromkeys(man):
        for c in dict.fromkeys(ctrl[man == m]):
            sel = (man == m) & (ctrl == c)
            e, b, r = (num[k][sel] for k in keys[2:5])
            lines.append(f"| {m} | {c} | {int(sel.sum())} | {np.median(e):.4g} / "
                         f"{np.percentile(e, 95):.4g} / {e.max():.4g} | "
                         f"{np.percentile(b, 95):.4g} / {b.max():.4g} | {r.max():.4g} |")
    if len(man):
        worst = np.argsort(-num["yaw_rate_error_rms_deg_s"], kind="stable")[:5]
        lines += ["", "Largest RMS ΔΨ̇:", ""]
        lines += [f"- {num['yaw_rate_error_rms_deg_s'][i]:.4g} °/s: `{data['replay'][i]}`"
                  for i in worst]
    if tests:
        lines += ["", "## Standard tests", "", "| test | controller | cases | pass | fail |",
                  "|---|---|---|---|---|"]
        groups: dict[tuple[str, str], list[bool | None]] = {}
        for t in tests:
            c = t["case"]
            groups.setdefault((c["test"], c["controller"] or "none"), []).append(t["passed"])
        for (name, c), verdicts in groups.items():
            lines.append(f"| {name} | {c} | {len(verdicts)} | "
                         f"{sum(v is True for v in verdicts)} | "
                         f"{sum(v is False for v in verdicts)} |")
        lines += ["", "Per case: standard_tests.csv; every run: standard_test_runs.csv."]
    figures = sorted(out.glob("heatmap_*.png"))
    lines += ["", *(f"![{f.stem}]({f.name})" for f in figures), ""]
    path = out / "summary.md"
    path.write_text("\n".join(lines))
    return path


def interrupted_message(out: Path, plan: Plan) -> str:
    done = sum(f.read_text().count("\n") for f in (out / "chunks").glob("rows-*")
               if not f.name.endswith(".part"))
    return (f"interrupted; the finished chunks are kept in {out / 'chunks'} "
            f"({done} of {len(plan.scenarios)} rows); "
            f"continue with: acm-sim sweep --resume {out}")


def print_outcome(outcome: Outcome, as_json: bool, stream: Any = None) -> None:
    rtf = outcome.sim_time_s / outcome.wall_time_s if outcome.wall_time_s > 0 else math.inf
    doc = {"out": str(outcome.out), "rows": outcome.rows, "rows_run": outcome.ran,
           "wall_time_s": outcome.wall_time_s,
           "aggregate_real_time_factor": rtf, "files": [str(f) for f in outcome.files]}
    stream = stream or sys.stdout
    if as_json:
        print(json.dumps(doc), file=stream)
    else:
        done = "" if outcome.ran == outcome.rows else f" ({outcome.ran} run now)"
        print(f"sweep: {outcome.rows} rows{done} in {outcome.wall_time_s:.1f} s "
              f"({rtf:.0f}x real time aggregate); {outcome.out / 'summary.md'}", file=stream)


EXIT_INTERRUPTED = contract.EXIT_INTERRUPTED


GRID_OPTIONS = ("mu", "speed_kmh", "controller", "manoeuvre", "amplitude", "plant")


def _numbers(flag: str, items: Sequence[str]) -> list[float]:
    out = []
    for item in items:
        try:
            value = float(item)
        except ValueError:
            raise ParameterError(f"{flag}: {item!r} is not a number") from None
        out.append(value)
    return list(dict.fromkeys(out))


def _vary(text: str) -> tuple[str, list[float]]:
    key, eq, values = text.partition("=")
    if not eq:
        raise ParameterError(f"--vary {text}: expected KEY=V1,V2,...")
    items = [v.strip() for v in values.split(",") if v.strip()]
    if not items:
        raise ParameterError(f"--vary {key}: empty list of values")
    return key.strip(), _numbers(f"--vary {key}", items)


def plan_of(args: Any) -> Plan:
    """The sweep the options ask for, every value checked (ParameterError naming it)."""
    given = [k for k in GRID_OPTIONS if getattr(args, k) is not None] + (
        ["vary"] if args.vary else [])
    if args.spec is not None:
        if given:
            raise ParameterError(f"--spec: give --{given[0].replace('_', '-')} in the spec "
                                 "file, not on the command line")
        scenarios = sweep.sample(_spec_file(args.spec))
    else:
        perturbations = dict(_vary(v) for v in args.vary)
        axes = sweep.Axes(
            mu=_numbers("--mu", args.mu or ["0.7"]),
            speed_kmh=_numbers("--speed-kmh", args.speed_kmh or ["90"]),
            controller=list(dict.fromkeys(args.controller or ["none"])),
            manoeuvre=list(dict.fromkeys(args.manoeuvre or ["lane_change"])),
            amplitude=_numbers("--amplitude", args.amplitude) if args.amplitude else [None],
            plant=list(dict.fromkeys(args.plant or ["simple"])),
            perturbations=perturbations)
        scenarios = sweep.expand(axes)
    vehicle = None if args.vehicle is None else args.vehicle.resolve()
    params = load(vehicle)
    for s in dict.fromkeys((s.overrides, s.mu, s.speed) for s in scenarios):
        over, mu, speed = s  # the perturbed vehicle exists (cross-field checks)
        params.with_overrides(mu=mu, speed=speed).with_values(
            dict(sweep.perturbed(params, over)))
    if "multibody" in {s.plant for s in scenarios}:
        from acm_vehicle_model.multibody import layout

        layout(params)
    tests = test_cases(scenarios, args.test, quick=args.quick)
    return Plan(scenarios, tests, vehicle, args.chunk or DEFAULT_CHUNK)


def _spec_file(path: Path) -> Mapping[str, Any]:
    import yaml

    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParameterError(f"--spec {path}: cannot read ({exc.strerror})") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        reason = " ".join(str(exc).split())
        raise ParameterError(f"--spec {path}: not a YAML file ({reason})") from None
    if not isinstance(doc, Mapping):
        raise ParameterError(f"--spec {path}: expected a mapping (n, seed, mu, ...)")
    return doc


def sweep_command(args: Any) -> int:
    """`acm-sim sweep`: plan (or the plan to resume), run, write; exit 2 on bad input."""
    if args.resume is not None:
        extra = [k for k in (*GRID_OPTIONS, "spec", "vehicle", "out", "chunk")
                 if getattr(args, k) is not None] + (["vary"] if args.vary else []) + (
            ["test"] if args.test else [])
        if extra:
            raise ParameterError(f"--resume: the sweep's plan is in {args.resume}; "
                                 f"--{extra[0].replace('_', '-')} cannot change it")
        out = args.resume
        plan = Plan.load(out / "plan.json")
    else:
        out = args.out or Path("out") / "sweep"
        plan = plan_of(args)
        if args.scheduler is not None:
            connect(args.scheduler).close()  # refused before anything is written
        start(out, plan)
    try:
        outcome = execute(out, plan, scheduler=args.scheduler, workers=args.workers)
    except KeyboardInterrupt:
        print(f"acm-sim sweep: {interrupted_message(out, plan)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    print_outcome(outcome, args.json)
    return 0
