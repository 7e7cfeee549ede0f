"""``acm-sim sweep``'s execution: the plan's tasks embedded (the compiled engine on the local
cores) or on a Dask cluster (``--scheduler``), written chunk by chunk so memory stays bounded
in N and an interrupted sweep continues where it stopped (``--resume``). docs/sweeps.md.

Layout of ``--out DIR``: ``plan.json`` (everything the sweep runs, for ``--resume``),
``chunks/`` (one file per finished chunk, written atomically: a chunk is done or absent),
then, once every chunk is done, ``sweep.csv`` (one row per scenario, by index), the standard
tests' ``standard_tests.csv`` and ``standard_test_runs.csv``, ``heatmap_*.png`` and
``summary.md`` (``figures``).
"""

from __future__ import annotations

import csv
import json
import math
import os
import pickle
import time
import uuid
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from acm_vehicle_model.params import ParameterError
from driver_scenarios import manoeuvres

from .figures import heatmaps, pass_maps, write_summary
from .rows import columns
from .tasks import Done, Plan, atomic_write, cell, run_task, warm

SCHEDULER_TIMEOUT_S = 5.0  # a scheduler that does not answer: refused within 10 s in all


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
    from ..card_tests import TESTS
    from ..report_card import Progress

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
                atomic_write(path, text)
        atomic_write(chunks / task.name, task.text)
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
    """Every pending task here, two in flight (``rows.ENGINE_LOCK``: one in the engine on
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
    # imported once, then forked
    context.set_forkserver_preload(["acm_vehicle_sim.studies.sweep.execute"])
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


class _Task:
    """``run_task(*args)`` as the bytes of a pickle: the scheduler, which unpickles every
    task graph it is sent, then holds only ``pickle.loads`` and bytes, so it needs nothing of
    this project; the worker's ``pickle.loads`` imports ``run_task`` and calls it."""

    def __init__(self, *args: Any) -> None:
        self.args = args

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return run_task, self.args


def _dask(address: str, pending: Sequence[tuple[str, Any]], vehicle: str | None,
          out: str) -> Iterator[Done]:
    """Every pending task on the cluster at ``address``, results as they come (a task lost
    with its worker is rerun by the scheduler)."""
    client = connect(address)
    try:
        client.run(warm, vehicle)  # once per worker, before any task
        run = uuid.uuid4().hex[:12]  # keys unique per sweep: a key the scheduler still
        # holds from an earlier sweep of this process would return that sweep's result
        futures = [client.submit(pickle.loads, pickle.dumps(_Task(n, p, vehicle, out)),
                                 key=f"acm-sweep-{run}-{n}", pure=False, retries=2)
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
    header = columns(plan.scenarios)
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
        writer.writerows([[cell(v) for v in row] for row in rows])
    with paths[1].open("w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(run_head)
        writer.writerows([[cell(r.get(k)) for k in run_head] for r in run_rows])
    return paths


def interrupted_message(out: Path, plan: Plan) -> str:
    done = sum(f.read_text().count("\n") for f in (out / "chunks").glob("rows-*")
               if not f.name.endswith(".part"))
    return (f"interrupted; the finished chunks are kept in {out / 'chunks'} "
            f"({done} of {len(plan.scenarios)} rows); "
            f"continue with: acm-sim sweep --resume {out}")
