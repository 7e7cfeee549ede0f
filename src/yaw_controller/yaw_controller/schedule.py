"""Speed scheduling: every controller's gains designed at 60, 70, …, 130 km/h and interpolated
linearly in the speed in between; below 60 km/h the 60 km/h design, above 130 km/h the
130 km/h one. The reference is always the run speed's own Kr(v) (``reference_for``).

At a grid speed the scheduled design *is* the design there (90 km/h: the thesis's), so only
off-grid speeds differ from a design at the exact speed. At held speed the interpolation
happens once per run, which makes a sweep over random speeds cost eight designs, not one per
row. A run whose speed is free (the full corner) carries the grid itself (``GainSchedule``)
and interpolates at every step, at the speed its wheels measure, as a car's gain table does
(``controllers.schedule_gains``: the bits of this module's interpolation at that speed).

Interpolating the LQG's matrices entry by entry presumes that neighbouring designs share a
state basis: ``minreal`` of the linearisation gives one that varies smoothly with the speed
(tests/yaw_controller/test_schedule.py compares the interpolated controller's frequency response
with a design at the exact speed).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Hashable, Iterable
from typing import Any

import numpy as np

from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.reference_model import ReferenceParams, kr_model, reference_for

from .gains import Design, Feedforward, GainSchedule, HinfGains, LqgWeights

GRID_KMH: tuple[float, ...] = (60.0, 70.0, 80.0, 90.0, 100.0, 110.0, 120.0, 130.0)


def run_design(params: VehicleParams, controllers: Iterable[str | None], *,
               free_speed: bool = False) -> Design:
    """The design a run uses when it is given none — the one rule every path follows
    (docs/control.md#the-design-a-run-uses): the speed-scheduled design for the vehicle the
    controllers know (``params``: the vehicle file at the run's μ and speed, without ``--set``
    perturbations), with the H∞ synthesis only when one of ``controllers`` is hinf; with its
    grid (``GainSchedule``) when the run's speed is ``free_speed``."""
    return scheduled_design(params, with_hinf="hinf" in set(controllers),
                            with_schedule=free_speed)


def cached_run_design(cache: dict[Any, Design], key: Hashable, params: VehicleParams,
                      controllers: Iterable[str | None], *, free_speed: bool = False) -> Design:
    """``run_design``, kept in ``cache`` under ``key`` (a speed, a μ); made again with the H∞
    synthesis or the grid once a controller or a run needs it (every other gain is the same
    bits either way)."""
    names = set(controllers)
    held = cache.get(key)
    if held is None or ("hinf" in names and held.hinf is None) or (
            free_speed and held.schedule is None):
        cache[key] = held = run_design(params, names, free_speed=free_speed)
    return held


def scheduled_design(params: VehicleParams, *, ref: ReferenceParams | None = None,
                     p_gain: float = 1.3, weights: LqgWeights | None = None,
                     with_hinf: bool = False, with_schedule: bool = False) -> Design:
    """The design for the speed of ``params`` from the grid designs (see the module); the
    H∞ controller in it only ``with_hinf`` (``design.design``), the grid only
    ``with_schedule`` (its Kr(v) the vehicle's unless ``ref`` gives a Kr)."""
    design = _scheduled_design(params, ref, p_gain, weights, with_hinf)
    if not with_schedule:
        return design
    table = GainSchedule(
        list(GRID_KMH), [_grid_design(_at_grid(params, g), p_gain, weights, with_hinf)
                         for g in GRID_KMH],
        kr_model(params) if ref is None or ref.kr == reference_for(params).kr else None)
    return dataclasses.replace(design, schedule=table)


def _scheduled_design(params: VehicleParams, ref: ReferenceParams | None, p_gain: float,
                      weights: LqgWeights | None, with_hinf: bool) -> Design:
    kmh = params.simulation.speed * 3.6
    reference = ref or reference_for(params)
    on_grid = [g for g in GRID_KMH if abs(kmh - g) < 1e-9]
    if on_grid:  # the design at this very speed (km/h ↔ m/s conversions left out)
        return dataclasses.replace(_grid_design(params, p_gain, weights, with_hinf),
                                   reference=reference)
    clamped = min(max(kmh, GRID_KMH[0]), GRID_KMH[-1])
    hi = next(i for i, g in enumerate(GRID_KMH) if g >= clamped)
    lo = max(hi - 1, 0)
    upper = _grid_design(_at_grid(params, GRID_KMH[hi]), p_gain, weights, with_hinf)
    if GRID_KMH[hi] == clamped:  # clamped to the grid's end
        return dataclasses.replace(upper, reference=reference)
    lower = _grid_design(_at_grid(params, GRID_KMH[lo]), p_gain, weights, with_hinf)
    w = (clamped - GRID_KMH[lo]) / (GRID_KMH[hi] - GRID_KMH[lo])
    return interpolate(lower, upper, w, reference)


def interpolate(lower: Design, upper: Design, w: float, reference: ReferenceParams) -> Design:
    """(1 − w)·lower + w·upper, field by field (the reference given)."""
    if not 0.0 <= w <= 1.0:
        raise ValueError(f"interpolation weight must be in [0, 1], got {w!r}")
    if lower.dt != upper.dt or lower.weights != upper.weights:
        raise ValueError("designs to interpolate need the same dt and LQG weights")

    def mix(a: Any, b: Any) -> Any:
        return ((1.0 - w) * np.asarray(a, dtype=np.float64)
                + w * np.asarray(b, dtype=np.float64)).tolist()

    ff = None
    if lower.feedforward is not None and upper.feedforward is not None:
        ff = Feedforward(**{f.name: mix(getattr(lower.feedforward, f.name),
                                        getattr(upper.feedforward, f.name))
                            for f in dataclasses.fields(Feedforward)})
    hinf = None
    if lower.hinf is not None and upper.hinf is not None:
        hinf = HinfGains(a=mix(lower.hinf.a, upper.hinf.a), b=mix(lower.hinf.b, upper.hinf.b),
                         c=mix(lower.hinf.c, upper.hinf.c), d=mix(lower.hinf.d, upper.hinf.d),
                         gamma=mix(lower.hinf.gamma, upper.hinf.gamma),
                         weights=lower.hinf.weights)
    return Design(
        dt=lower.dt, reference=reference, p_gain=mix(lower.p_gain, upper.p_gain),
        weights=lower.weights, kalman_gain=mix(lower.kalman_gain, upper.kalman_gain),
        lq_gain=mix(lower.lq_gain, upper.lq_gain),
        estimator_a=mix(lower.estimator_a, upper.estimator_a),
        estimator_b=mix(lower.estimator_b, upper.estimator_b),
        beta_row=mix(lower.beta_row, upper.beta_row), poles=[],
        dc_gain_yaw=mix(lower.dc_gain_yaw, upper.dc_gain_yaw), feedforward=ff, hinf=hinf)


def _at_grid(params: VehicleParams, kmh: float) -> VehicleParams:
    return params.with_overrides(speed=kmh / 3.6)


@functools.lru_cache(maxsize=64)
def _grid_design(params: VehicleParams, p_gain: float, weights: LqgWeights | None,
                 with_hinf: bool) -> Design:
    from .design import design  # python-control: only when a design is computed

    if not math.isfinite(p_gain):
        raise ValueError(f"p_gain: must be finite, got {p_gain!r}")
    return design(params, p_gain=p_gain, weights=weights, with_hinf=with_hinf)
