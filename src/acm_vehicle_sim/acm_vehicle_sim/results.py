"""Run results: the recorded time series, the digest and the figures printed by `--json`.

Both the graph run (loaded from the chassis's result file) and the in-process run go through
``summarize``, so the same numbers come out of the same code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from acm_vehicle_model.chassis import STATE_NAMES
from acm_vehicle_model.corners import CORNERS

from .chassis_sim import CORNER_FIELDS

COLUMNS: tuple[str, ...] = (
    "t", *STATE_NAMES, "beta",
    *(f"{c.label}_{f}" for c in CORNERS for f in CORNER_FIELDS),
)
COL = {name: i for i, name in enumerate(COLUMNS)}
# An axle is "at its friction limit" when its lateral force is within 5 % of μ·ΣF_N: the
# Magic-Formula curve is flat there, more slip adds almost no force.
FRICTION_LIMIT = 0.95


@dataclass
class RunResult:
    series: np.ndarray  # (steps + 1, len(COLUMNS))
    digest: str
    wall_time_s: float
    scenario: str
    mode: str  # "graph" or "inprocess"
    mu: float
    speed: float
    rate_hz: float

    def column(self, name: str) -> np.ndarray:
        return self.series[:, COL[name]]

    def save(self, path: Path) -> None:
        np.savez(path, series=self.series, digest=self.digest)

    def summarize(self) -> dict[str, Any]:
        t = self.column("t")
        r = self.column("r")
        delta_f = 0.5 * (self.column("fl_steer_angle") + self.column("fr_steer_angle"))
        final = t >= t[-1] - 1.0  # last second: steady state of a step steer
        mean_df = float(np.mean(delta_f[final]))
        gain = float(np.mean(r[final]) / mean_df) if abs(mean_df) > 1e-9 else math.nan
        friction = friction_use(self)
        return {
            "scenario": self.scenario,
            "mode": self.mode,
            "mu": self.mu,
            "speed_kmh": self.speed * 3.6,
            "rate_hz": self.rate_hz,
            "yaw_rate_peak_deg_s": math.degrees(float(np.max(np.abs(r)))),
            "beta_peak_deg": math.degrees(float(np.max(np.abs(self.column("beta"))))),
            "front_steer_peak_deg": math.degrees(float(np.max(np.abs(delta_f)))),
            "lateral_offset_m": float(self.column("Y")[-1]),
            "steady_state_yaw_gain": gain if math.isfinite(gain) else None,
            "friction_use_peak": {k: float(v) for k, v in friction.items()},
            "axles_at_friction_limit": [k for k, v in friction.items() if v >= FRICTION_LIMIT],
            "sim_time_s": float(t[-1]),
            "wall_time_s": self.wall_time_s,
            "steps": int(len(t) - 1),
            "digest": self.digest,
        }


def friction_use(result: RunResult) -> dict[str, float]:
    """Peak |F_y| / (μ F_N) per axle (1.0 = tire at its friction limit)."""
    out: dict[str, float] = {}
    for axle, pair in (("front", ("fl", "fr")), ("rear", ("rl", "rr"))):
        fy = sum(np.abs(result.column(f"{c}_lateral_force")) for c in pair)
        fn = sum(result.column(f"{c}_normal_force") for c in pair)
        out[axle] = float(np.max(fy / (result.mu * fn)))
    return out
