"""Batch sweeps: many in-process runs (μ × speed × controller) through the compiled engine at
once, vehicles spread over the cores. Each vehicle is packed from its ``RunConfig`` exactly
as ``simulate`` packs it, so vehicle i of a sweep computes the bits ``simulate`` computes for
that configuration (tests compare the digests).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from acm_vehicle_model.metrics import run_metrics
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.reference_model import ReferenceParams, reference_for
from acm_vehicle_model.results import yaw_rate_desired
from acm_vehicle_model.series import COL, series_digest
from driver_scenarios.manoeuvres import Manoeuvre
from yaw_controller.design import design
from yaw_controller.gains import Design

from . import engine
from .engine import Batch
from .inprocess import RunConfig, make_controllers, vehicle

CONTROLLERS: tuple[str | None, ...] = (None, "p", "lqg")
SPEEDS_KMH: tuple[float, ...] = (60.0, 75.0, 90.0, 105.0, 120.0)


@dataclass(frozen=True)
class Scenario:
    mu: float
    speed: float  # [m/s]
    controller: str | None


def grid(n: int, *, mu_range: tuple[float, float] = (0.07, 1.0)) -> list[Scenario]:
    """``n`` scenarios over controller × speed × μ: every controller at every speed, then μ
    stepped evenly over ``mu_range`` until there are ``n``."""
    if n < 1:
        raise ValueError(f"n: need at least one scenario, got {n}")
    cells = len(CONTROLLERS) * len(SPEEDS_KMH)
    mus = np.linspace(*mu_range, max(1, math.ceil(n / cells)))
    combos = itertools.product(mus, SPEEDS_KMH, CONTROLLERS)
    return [Scenario(float(mu), kmh / 3.6, ctrl) for mu, kmh, ctrl in itertools.islice(combos, n)]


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
    """Run every scenario (μ, speed and controller overriding ``params``) through the engine."""
    duration = duration or manoeuvre.duration
    designs = {} if designs is None else designs
    t0 = time.perf_counter()
    for s in scenarios:
        if s.controller is not None and s.speed not in designs:
            designs[s.speed] = design(params.with_overrides(speed=s.speed))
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
