"""Signals the standard tests share, from the recorded columns (``series.COL``)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..corners import axle_angle
from ..results import RunResult

Array = npt.NDArray[np.float64]


def lateral_acceleration(t: Array, vx: Array, vy: Array, r: Array) -> Array:
    """The CG's lateral acceleration in body axes [m/s²]: a_y = v̇y + r·vx (the kinematic
    form; v̇y by second-order central differences, ``np.gradient``). At the model's constant
    forward speed this equals V·(ψ̇ + β̇)·cos β + … to first order, the ISO 8855 a_y; gravity
    (roll) is not in it, unlike an accelerometer's reading."""
    return np.asarray(np.gradient(vy, t) + r * vx, dtype=np.float64)


def front_steer(result: RunResult) -> Array:
    """The driver's road-wheel steer per step [rad]: the command (``result.front``, what a
    steering robot sets: the standards' steering-wheel angle over the ratio); the front axle's
    reported angle if a result carries no command."""
    if len(result.front) == len(result.series):
        return np.asarray(result.front, dtype=np.float64)
    return np.asarray(axle_angle(result.column("fl_steer_angle"),
                                 result.column("fr_steer_angle")), dtype=np.float64)


def steering_ratio(result: RunResult) -> float:
    steering = result.params.steering
    if steering is None:
        raise ValueError("steering: missing section (ratio): the standard tests are given in "
                         "hand-wheel angles")
    return steering.ratio


def first_crossing(t: Array, y: Array, level: float, start: int = 0) -> float:
    """The first time at or after sample ``start`` that ``y`` reaches ``level`` (rising
    through it from below), linearly interpolated; NaN if it never does."""
    above = np.nonzero(y[start:] >= level)[0]
    if len(above) == 0:
        return math.nan
    i = start + int(above[0])
    if i == 0 or y[i] == level:
        return float(t[i])
    y0, y1 = float(y[i - 1]), float(y[i])
    return float(t[i - 1] + (t[i] - t[i - 1]) * (level - y0) / (y1 - y0))


def peak_rate(t: Array, y: Array) -> float:
    """The largest |dy/dt| between samples."""
    if len(t) < 2:
        return 0.0
    return float(np.max(np.abs(np.diff(y) / np.diff(t))))
