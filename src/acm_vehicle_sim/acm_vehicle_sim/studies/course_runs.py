"""Closed-loop course runs (tools layer): cones hit, peak lateral acceleration and the path of
a run, and the largest entry speed without a cone hit (bisection, in-process)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from acm_vehicle_model.params import ParameterError
from acm_vehicle_model.results import RunResult
from acm_vehicle_model.series import COL
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios.closed_loop import ClosedLoop, footprint
from driver_scenarios.courses import Course, cones_hit

SPEED_RANGE_KMH = (10.0, 200.0)  # the bisection's widest entry-speed range [km/h]
TOLERANCE_KMH = 0.5
SCAN_KMH = 10.0  # the upward scan's step before the bisection
RUN_OUT = 10.0  # [m] driven past the course's end


@dataclass(frozen=True)
class CourseMetrics:
    speed_kmh: float
    cones_hit: int
    hit: tuple[int, ...]  # indices of the cones hit
    gates_missed: int  # gates whose lane the CG left while abreast of it (a car off course)
    peak_lateral_acceleration: float  # max |a_y| = |dv_y/dt + r·v_x| [m/s²]
    path: npt.NDArray[np.float64]  # (n, 3): x, y, yaw of the CG per step

    def summary(self) -> dict[str, Any]:
        return {"speed_kmh": self.speed_kmh, "cones_hit": self.cones_hit,
                "hit": list(self.hit), "gates_missed": self.gates_missed,
                "peak_lateral_acceleration": self.peak_lateral_acceleration}


def course_duration(course: Course, speed: float, coasting: bool = False) -> float:
    """Sim time to drive from the start (CG at x = 0) past the course's end [s] at
    ``speed``; twice that for a car that coasts through it (one that stops before the end
    misses the last gate)."""
    return (course.end_x + RUN_OUT) / speed * (COASTING_FACTOR if coasting else 1.0)


COASTING_FACTOR = 2.0


def metrics(config: RunConfig, result: RunResult) -> CourseMetrics:
    manoeuvre = config.manoeuvre
    assert isinstance(manoeuvre, ClosedLoop)
    course = manoeuvre.layout(config.params)
    s = result.series
    x, y, yaw = s[:, COL["X"]], s[:, COL["Y"]], s[:, COL["yaw"]]
    hit = cones_hit(course, footprint(config.params), x, y, yaw)
    t = s[:, COL["t"]]
    ay = (np.gradient(s[:, COL["vy"]], t) + s[:, COL["r"]] * s[:, COL["vx"]]
          if len(t) > 1 else np.zeros(1))
    missed = sum(1 for g in course.gates
                 if np.any(np.abs(y[(x >= g.x) & (x <= g.x + g.length)] - g.y) > g.width / 2.0)
                 or not np.any(x >= g.x + g.length))
    return CourseMetrics(config.params.simulation.speed * 3.6, int(hit.sum()),
                         tuple(int(i) for i in np.flatnonzero(hit)), missed,
                         float(np.max(np.abs(ay))), np.column_stack([x, y, yaw]))


def run_at(config: RunConfig, speed_kmh: float,
           run: Callable[[RunConfig], RunResult] = simulate) -> CourseMetrics:
    """The course of ``config`` at entry speed ``speed_kmh``, run past its end."""
    params = config.params.with_overrides(speed=speed_kmh / 3.6)
    assert isinstance(config.manoeuvre, ClosedLoop)
    course = config.manoeuvre.layout(params)
    duration = course_duration(course, speed_kmh / 3.6, config.manoeuvre.coast)
    config_at = dataclasses.replace(config, params=params, duration=duration)
    return metrics(config_at, run(config_at))


def check_range(lo: float, hi: float) -> None:
    a, b = SPEED_RANGE_KMH
    if not (math.isfinite(lo) and math.isfinite(hi) and a <= lo < hi <= b):
        raise ParameterError(f"--find-max-speed: range {lo:g}..{hi:g} km/h must satisfy "
                             f"{a:g} <= lo < hi <= {b:g}")


@dataclass(frozen=True)
class MaxSpeed:
    speed_kmh: float | None  # the largest speed found clean (None: even lo hits a cone)
    lo_kmh: float
    hi_kmh: float
    runs: tuple[CourseMetrics, ...]

    def summary(self) -> dict[str, Any]:
        return {"max_speed_kmh": self.speed_kmh, "range_kmh": [self.lo_kmh, self.hi_kmh],
                "tolerance_kmh": TOLERANCE_KMH, "runs": [r.summary() for r in self.runs]}


def find_max_speed(config: RunConfig, lo: float = 30.0, hi: float = 150.0,
                   run: Callable[[RunConfig], RunResult] = simulate) -> MaxSpeed:
    """The largest entry speed in [lo, hi] km/h with no cone hit and no gate missed: a scan
    upward in SCAN_KMH steps from ``lo`` brackets the first hit above the lowest clean speed
    (a car may clip a cone at walking pace and run clean faster: the driver's preview is
    speed-dependent), then bisection inside the bracket to ``TOLERANCE_KMH`` (assuming one
    clean/hit boundary there)."""
    check_range(lo, hi)
    runs: list[CourseMetrics] = []

    def clean(v: float) -> bool:
        runs.append(run_at(config, v, run))
        return runs[-1].cones_hit == 0 and runs[-1].gates_missed == 0

    speeds = [*(lo + SCAN_KMH * i for i in range(math.ceil((hi - lo) / SCAN_KMH))), hi]
    best: float | None = None
    for v in speeds:
        if clean(v):
            best = v
        elif best is not None:
            a, b = best, v
            break
    else:
        return MaxSpeed(best, lo, hi, tuple(runs))  # none clean, or clean up to hi
    while b - a > TOLERANCE_KMH:
        mid = 0.5 * (a + b)
        if clean(mid):
            a = mid
        else:
            b = mid
    return MaxSpeed(a, lo, hi, tuple(runs))
