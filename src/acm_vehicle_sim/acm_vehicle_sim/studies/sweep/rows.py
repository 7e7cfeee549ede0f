"""A sweep's runs (pure core): many in-process runs through the compiled engine at once,
vehicles spread over the cores. Each vehicle is packed from its ``RunConfig`` exactly as
``simulate`` packs it, so vehicle i of a sweep computes the bits ``simulate`` computes for that
configuration (tests compare the digests).

``run_rows`` runs a chunk and returns one flat row per scenario — its inputs, the
``acm-sim run --json`` figures (``metrics.summary_metrics``) and the digest — and drops the
series once their figures are taken; ``sweep`` keeps every series (the bench's batch).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from acm_vehicle_model import metrics
from acm_vehicle_model.metrics import run_metrics
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.reference_model import ReferenceParams, reference_for
from acm_vehicle_model.results import yaw_rate_desired
from acm_vehicle_model.series import COL, series_digest
from acm_vehicle_sim.engine import batch as engine
from acm_vehicle_sim.engine.batch import Batch
from acm_vehicle_sim.engine.inprocess import RunConfig, make_controllers, simulate, vehicle
from driver_scenarios.closed_loop import is_closed_loop
from driver_scenarios.manoeuvres import Manoeuvre
from yaw_controller.gains import Design
from yaw_controller.schedule import cached_run_design

from .scenarios import Scenario, config_of, speed_kmh_text


def input_columns(scenarios: Sequence[Scenario]) -> list[str]:
    keys = dict.fromkeys(k for s in scenarios for k, _ in s.overrides)
    return ["index", "manoeuvre", "plant", "mu", "speed_kmh", "controller", *keys]


METRIC_COLUMNS = ("yaw_rate_peak_deg_s", "yaw_rate_error_rms_deg_s", "rear_steer_peak_deg",
                  "beta_peak_deg", "front_steer_peak_deg", "lateral_offset_m",
                  "steady_state_yaw_gain", "friction_use_peak_front", "friction_use_peak_rear")


def columns(scenarios: Sequence[Scenario]) -> list[str]:
    """The CSV header of a sweep of ``scenarios``."""
    return [*input_columns(scenarios), *METRIC_COLUMNS, "digest", "replay"]  # tasks: replay


def flat(figures: Mapping[str, Any]) -> dict[str, Any]:
    """Nested figure dicts flattened, ``friction_use_peak: {front: ..}`` ->
    ``friction_use_peak_front``; None (an undefined figure) as NaN."""
    out: dict[str, Any] = {}
    for key, value in figures.items():
        if isinstance(value, Mapping):
            out.update({f"{key}_{k}": v for k, v in flat(value).items()})
        else:
            out[key] = math.nan if value is None else value
    return out


@dataclass
class Chunk:
    """Where a chunk's time went (the bench reports it)."""

    design_s: float = 0.0
    pack_s: float = 0.0
    run_s: float = 0.0
    metrics_s: float = 0.0
    sim_time_s: float = 0.0  # summed over its scenarios


class Buffers(threading.local):
    """The engine's output arrays, reused chunk after chunk (one set per thread): a fresh
    (N, steps, columns) array costs its page faults on first touch (the first N = 1000 pass
    of a process was 5× slower than a repeat)."""

    def __init__(self) -> None:
        self._held: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}

    def get(self, n: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
        key = (n, steps)
        if key not in self._held:
            self._held.clear()  # one size held at a time: memory bounded by the chunk
            self._held[key] = engine.outputs(n, steps)
        return self._held[key]


_BUFFERS = Buffers()


# One engine call at a time (it spreads over every core itself; numba's workqueue layer
# does not take concurrent parallel calls), but the Python around it (packing, figures,
# digests) of another chunk may run meanwhile: two chunks in flight keep both cores busy.
ENGINE_LOCK = threading.Lock()


# Ψ̇des per (manoeuvre, dt, reference): a Python loop over the steps, ~9 ms.
_R_DES: dict[tuple[str, int, ReferenceParams], np.ndarray] = {}


def run_rows(nominal: VehicleParams, indexed: Sequence[tuple[int, Scenario]], *,
             designs: dict[float, Design] | None = None, timing: Chunk | None = None
             ) -> list[dict[str, Any]]:
    """One flat row per (index, scenario), in the order given. The simple plant's open-loop
    runs go through the compiled engine together (one batch per manoeuvre); the others
    (multibody plant, closed-loop driver, the full corner) one by one through ``simulate``."""
    designs = {} if designs is None else designs
    timing = timing or Chunk()
    rows: dict[int, dict[str, Any]] = {}
    t0 = time.perf_counter()
    configs = [config_of(nominal, s, designs) for _, s in indexed]
    timing.design_s += time.perf_counter() - t0
    batched: dict[str, list[int]] = {}
    for k, ((_, s), c) in enumerate(zip(indexed, configs, strict=True)):
        if s.plant == "simple" and not is_closed_loop(c.manoeuvre) and not c.full_corner:
            batched.setdefault(s.manoeuvre, []).append(k)
        else:
            result = simulate(c)
            t1 = time.perf_counter()
            figures = metrics.summary_metrics(result.series, result.yaw_rate_desired(), s.mu)
            rows[k] = _row(indexed[k], figures, result.digest)
            timing.metrics_s += time.perf_counter() - t1
            timing.sim_time_s += float(result.series[-1, COL["t"]])
    for ks in batched.values():
        group = [configs[k] for k in ks]
        t1 = time.perf_counter()
        front = group[0].front_commands()  # depends on time only: once per manoeuvre
        batch = Batch.stack([vehicle(c, make_controllers(c), front=front) for c in group])
        series, control = _BUFFERS.get(len(group), len(front))
        t2 = time.perf_counter()
        with ENGINE_LOCK:
            engine.run_into(batch, series, control)
        t3 = time.perf_counter()
        t = series[0, :, COL["t"]]
        dt_ns = group[0].params.simulation.dt_ns
        for j, (k, c) in enumerate(zip(ks, group, strict=True)):
            key = (indexed[k][1].manoeuvre, dt_ns, reference_for(c.params))
            if key not in _R_DES:
                if len(_R_DES) > 10_000:  # a sample over continuous speeds: bounded
                    _R_DES.clear()
                _R_DES[key] = yaw_rate_desired(t, front, key[2])
            figures = metrics.summary_metrics(series[j], _R_DES[key], indexed[k][1].mu)
            rows[k] = _row(indexed[k], figures, series_digest(series[j]))
        timing.pack_s += t2 - t1
        timing.run_s += t3 - t2
        timing.metrics_s += time.perf_counter() - t3
        timing.sim_time_s += len(group) * float(t[-1])
    return [rows[k] for k in range(len(indexed))]


def _row(item: tuple[int, Scenario], figures: Mapping[str, Any], digest: str
         ) -> dict[str, Any]:
    index, s = item
    return {"index": index, "manoeuvre": s.manoeuvre, "plant": s.plant, "mu": s.mu,
            "speed_kmh": float(speed_kmh_text(s.speed)), "controller": s.controller or "none",
            **dict(s.overrides), **flat(figures), "digest": digest}


@dataclass
class SweepResult:
    scenarios: list[Scenario]
    series: np.ndarray  # (N, steps + 1, len(COLUMNS)), as RunResult.series
    control: np.ndarray  # (N, steps + 1, lockstep.N_CONTROL); NaN where no controller acts
    front: np.ndarray  # (steps + 1,) the driver's δf, the same for every scenario
    sim_time_s: float  # per scenario
    pack_time_s: float  # building the inputs (designs excluded: see design_time_s)
    run_time_s: float  # the compiled engine
    design_time_s: float  # one controller design per speed
    references: list[ReferenceParams]  # per scenario: Ψ̇des at its speed (reference_for)

    def digest(self, i: int) -> str:
        return series_digest(self.series[i])

    def metrics(self) -> dict[str, np.ndarray]:
        """Per scenario, the figures of ``acm-sim run --json`` (``metrics.run_metrics``)."""
        t = self.series[0, :, COL["t"]]
        r_des = {ref: yaw_rate_desired(t, self.front, ref) for ref in set(self.references)}
        rows = [run_metrics(series, r_des[ref])
                for series, ref in zip(self.series, self.references, strict=True)]
        return {key: np.array([row[key] for row in rows]) for key in rows[0]}


def sweep(params: VehicleParams, manoeuvre: Manoeuvre, scenarios: Sequence[Scenario], *,
          duration: float | None = None, designs: dict[float, Design] | None = None
          ) -> SweepResult:
    """Run every scenario (μ, speed and controller overriding ``params``; its manoeuvre,
    plant and perturbations not used) through the engine, every series kept."""
    duration = duration or manoeuvre.duration
    designs = {} if designs is None else designs
    t0 = time.perf_counter()
    controllers = {s.controller for s in scenarios}
    free_speed = RunConfig(params, manoeuvre, duration).full_corner
    for s in scenarios:
        if s.controller is not None:
            cached_run_design(designs, s.speed, params.with_overrides(speed=s.speed),
                              controllers, free_speed=free_speed)
    t1 = time.perf_counter()
    configs = [RunConfig(params.with_overrides(mu=s.mu, speed=s.speed), manoeuvre, duration,
                         controller=s.controller, design=designs.get(s.speed))
               for s in scenarios]
    # The driver's command depends on time only: evaluate it once for the whole batch.
    dt_ns = configs[0].params.simulation.dt_ns
    front = configs[0].front_commands()
    batch = Batch.stack([vehicle(c, make_controllers(c), front=front) for c in configs])
    t2 = time.perf_counter()
    series, control = engine.run(batch)
    t3 = time.perf_counter()
    return SweepResult(list(scenarios), series, control, front,
                       configs[0].steps * dt_ns * 1e-9,
                       pack_time_s=t2 - t1, run_time_s=t3 - t2, design_time_s=t1 - t0,
                       references=[reference_for(c.params) for c in configs])
