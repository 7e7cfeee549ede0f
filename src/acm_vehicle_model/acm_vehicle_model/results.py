"""Run results: the recorded series, the digest and the figures printed by ``--json``.

The graph run (from the chassis's result file), the in-process run and a bag go through
``summarize``, so the same numbers come out of the same code (``metrics``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics
from .params import VehicleParams
from .reference_model import ReferenceParams, desired_yaw_rate, reference_for
from .series import COL, N_FULL_COLUMNS


def yaw_rate_desired(t: np.ndarray, front: np.ndarray, ref: ReferenceParams
                     ) -> np.ndarray:
    """Ψ̇des (thesis eq. 7.2) per step of the times ``t`` from the driver's δf per step, as
    the controllers compute it."""
    dt = float(t[1] - t[0])
    return np.array(desired_yaw_rate(ref, dt, front.tolist()))


@dataclass
class RunResult:
    series: np.ndarray  # (steps + 1, len(COLUMNS))
    digest: str
    wall_time_s: float
    scenario: str
    mode: str  # "graph" or "inprocess"
    params: VehicleParams
    mu: float
    speed: float
    rate_hz: float
    controller: str | None = None
    plant: str = "simple"  # acm_vehicle_model.plant.PLANTS
    # The driver's δf command per step [rad] (the controllers' input, Ψ̇des comes from it).
    front: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # Active controller's outputs per step: t, index, δr cmd, Ψ̇des, ΔΨ̇, β̂ (NaN but for
    # LQG and the stability laws), Δδf (the front correction; 0 for the rear-only laws), the
    # four corners' torque changes ΔT (FL..RR), the friction estimate μ̂ (NaN: none read).
    control: np.ndarray = field(default_factory=lambda: np.zeros((0, 12)))
    events: list[dict[str, Any]] = field(default_factory=list)  # scripted swaps, kills, starts
    rear_commands: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # step, δr
    bag: Path | None = None  # the run's rosbag2 recording (graph runs)
    # Wall-clock fallbacks of a graph run (launcher.read_fallbacks + node deaths + bag
    # losses), each {"step", "node", "kind", "detail", "scripted"}, ordered by step.
    fallbacks: list[dict[str, Any]] = field(default_factory=list)
    # The full corner's (in-process runs): each corner's final wheel state (rows in corner
    # order, acm_corner_modules.corner_wheel W_* columns: its energies, its spin).
    wheels: np.ndarray | None = None

    def column(self, name: str) -> np.ndarray:
        return self.series[:, COL[name]]

    def save(self, path: Path) -> None:
        np.savez(path, series=self.series, digest=self.digest)

    def yaw_rate_desired(self, ref: ReferenceParams | None = None) -> np.ndarray:
        """Ψ̇des (thesis eq. 7.2) from the driver's command, as the controllers compute it."""
        if len(self.front) != len(self.series):
            raise ValueError(f"run result: {len(self.front)} front-steer commands for "
                             f"{len(self.series)} steps")
        return yaw_rate_desired(self.column("t"), self.front, ref or reference_for(self.params))

    def command_series(self) -> np.ndarray:
        """Rear-steer commands seen on the topic, one per step (first seen wins), by step."""
        seen: dict[int, float] = {}
        for step, angle in self.rear_commands:
            seen.setdefault(int(step), float(angle))
        return np.array(sorted(seen.items()), dtype=np.float64).reshape(-1, 2)

    def event_summary(self) -> dict[str, Any]:
        """Scripted events and, for swaps, the largest step-to-step rear-command change within
        ±5 steps of the swap (the "jump"), next to the largest change anywhere in the run."""
        if not self.events:
            return {}
        cmds = self.command_series()
        out: dict[str, Any] = {"events": self.events}
        if len(cmds) > 1:
            jumps = np.abs(np.diff(cmds[:, 1]))
            dt = 1.0 / self.rate_hz
            swap_jumps = []
            for event in self.events:
                if event["action"] != "swap":
                    continue
                k = event["sim_time_s"] / dt
                near = np.abs(cmds[1:, 0] - k) <= 5
                swap_jumps.append(math.degrees(float(np.max(jumps[near]))) if near.any()
                                  else math.nan)
            out["swap_jumps_deg"] = swap_jumps
            out["command_step_change_max_deg"] = math.degrees(float(np.max(jumps)))
        return out

    def evaluation(self, reference: RunResult | None) -> dict[str, float]:
        """The thesis's evaluation row (``acm-sim evaluate``), path deviations measured
        against ``reference``'s path."""
        ref = None if reference is None else (reference.column("X"), reference.column("Y"))
        col = self.column
        return metrics.evaluation_metrics(
            col("r"), self.yaw_rate_desired(), col("beta"), col("rl_steer_angle"),
            col("rr_steer_angle"), col("X"), col("Y"), ref)

    def summarize(self) -> dict[str, Any]:
        t = self.column("t")
        demand = metrics.linear_demand_peak(self.series, self.params, self.mu)
        return {
            "scenario": self.scenario,
            "mode": self.mode,
            "plant": self.plant,
            "mu": self.mu,
            "speed_kmh": self.speed * 3.6,
            "rate_hz": self.rate_hz,
            "controller": self.controller or "none",
            **metrics.summary_metrics(self.series, self.yaw_rate_desired(), self.mu),
            "linear_demand_peak": demand,
            "axles_at_friction_limit": [k for k, v in demand.items() if v > 1.0],
            **({"longitudinal": metrics.longitudinal_metrics(self.series)}
               if self.series.shape[1] == N_FULL_COLUMNS else {}),
            **self.event_summary(),
            "wall_clock_fallbacks": {
                "count": len(self.fallbacks),
                "first": [{k: e[k] for k in ("step", "node", "kind", "scripted") if k in e}
                          for e in self.fallbacks[:10]]},
            "sim_time_s": float(t[-1]),
            "wall_time_s": self.wall_time_s,
            "steps": int(len(t) - 1),
            "digest": self.digest,
        }

