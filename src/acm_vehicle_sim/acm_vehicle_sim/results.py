"""Run results: the recorded time series, the digest and the figures printed by `--json`.

Both the graph run (loaded from the chassis's result file) and the in-process run go through
``summarize``, so the same numbers come out of the same code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from acm_vehicle_model.chassis import STATE_NAMES, to_wire
from acm_vehicle_model.corners import CORNERS, corner_forces, corner_geometry, corner_params
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.tire import cornering_stiffness
from driver_scenarios import manoeuvres
from yaw_controller.reference_model import ReferenceParams, desired_yaw_rate

from .chassis_sim import CORNER_FIELDS

COLUMNS: tuple[str, ...] = (
    "t", *STATE_NAMES, "beta",
    *(f"{c.label}_{f}" for c in CORNERS for f in CORNER_FIELDS),
)
COL = {name: i for i, name in enumerate(COLUMNS)}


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
    # Active controller's outputs per step: t, index, δr cmd, Ψ̇des, ΔΨ̇, β̂ (NaN for P).
    control: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    events: list[dict[str, Any]] = field(default_factory=list)  # scripted swaps, kills, starts
    rear_commands: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # step, δr
    bag: Path | None = None  # the run's rosbag2 recording (graph runs)
    # Wall-clock fallbacks of a graph run (launcher.read_fallbacks + node deaths + bag
    # losses), each {"step", "node", "kind", "detail", "scripted"}, ordered by step.
    fallbacks: list[dict[str, Any]] = field(default_factory=list)

    def column(self, name: str) -> np.ndarray:
        return self.series[:, COL[name]]

    def save(self, path: Path) -> None:
        np.savez(path, series=self.series, digest=self.digest)

    def front_command(self) -> np.ndarray:
        """The driver's δf at every step (the scenario's manoeuvre, evaluated as the driver)."""
        m = manoeuvres.get(self.scenario)
        return np.array([m.front_steer(t) for t in self.column("t")])

    def yaw_rate_desired(self, ref: ReferenceParams | None = None) -> np.ndarray:
        """Ψ̇des (thesis eq. 7.2) from the driver's command, as the controllers compute it."""
        dt = float(self.column("t")[1] - self.column("t")[0])
        return np.array(desired_yaw_rate(ref or ReferenceParams(), dt, self.front_command()))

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

    def summarize(self) -> dict[str, Any]:
        t = self.column("t")
        r = self.column("r")
        delta_f = 0.5 * (self.column("fl_steer_angle") + self.column("fr_steer_angle"))
        final = t >= t[-1] - 1.0  # last second: steady state of a step steer
        mean_df = float(np.mean(delta_f[final]))
        gain = float(np.mean(r[final]) / mean_df) if abs(mean_df) > 1e-9 else math.nan
        friction = friction_use(self)
        demand = linear_demand(self)
        yaw_error = r - self.yaw_rate_desired()
        rear = 0.5 * (self.column("rl_steer_angle") + self.column("rr_steer_angle"))
        return {
            "scenario": self.scenario,
            "mode": self.mode,
            "mu": self.mu,
            "speed_kmh": self.speed * 3.6,
            "rate_hz": self.rate_hz,
            "controller": self.controller or "none",
            "yaw_rate_peak_deg_s": math.degrees(float(np.max(np.abs(r)))),
            "yaw_rate_error_rms_deg_s": math.degrees(float(np.sqrt(np.mean(yaw_error**2)))),
            "rear_steer_peak_deg": math.degrees(float(np.max(np.abs(rear)))),
            "beta_peak_deg": math.degrees(float(np.max(np.abs(self.column("beta"))))),
            "front_steer_peak_deg": math.degrees(float(np.max(np.abs(delta_f)))),
            "lateral_offset_m": float(self.column("Y")[-1]),
            "steady_state_yaw_gain": gain if math.isfinite(gain) else None,
            "friction_use_peak": {k: float(v) for k, v in friction.items()},
            "linear_demand_peak": demand,
            "axles_at_friction_limit": [k for k, v in demand.items() if v > 1.0],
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


def friction_use(result: RunResult) -> dict[str, float]:
    """Peak Σ|F_y| / (μ ΣF_N) per axle: the share of the available friction in use."""
    out: dict[str, float] = {}
    for axle, pair in (("front", ("fl", "fr")), ("rear", ("rl", "rr"))):
        fy = sum(np.abs(result.column(f"{c}_lateral_force")) for c in pair)
        fn = sum(result.column(f"{c}_normal_force") for c in pair)
        out[axle] = float(np.max(fy / (result.mu * fn)))
    return out


def slip_angles(result: RunResult) -> np.ndarray:
    """α per step and corner (FL..RR) [rad], recomputed with the corner modules' own code."""
    params = result.params
    geoms = [corner_geometry(params, c) for c in CORNERS]
    packs = [corner_params(params, g) for g in geoms]
    x = result.series[:, COL["X"]:COL["r"] + 1]
    out = np.empty((len(x), len(CORNERS)))
    for k, row in enumerate(x):
        state = to_wire(k, tuple(row.tolist()))
        for i, (c, g) in enumerate(zip(CORNERS, geoms, strict=True)):
            delta = float(result.series[k, COL[f"{c.label}_steer_angle"]])
            out[k, i] = corner_forces(params, g, state, delta, packs[i]).slip_angle
    return out


def linear_demand(result: RunResult) -> dict[str, float]:
    """Peak Σ K|α| / (μ ΣF_N) per axle: the force a linear tire would need for the slip it
    runs at, over what friction allows. Above 1 the slip asks for more than μ·F_N: the axle
    is at its friction limit (its force saturates on the Magic-Formula curve)."""
    alpha = slip_angles(result)
    out: dict[str, float] = {}
    for axle, idx in (("front", (0, 1)), ("rear", (2, 3))):
        need = np.zeros(len(alpha))
        fn_sum = np.zeros(len(alpha))
        for i in idx:
            c = CORNERS[i].label
            fn = result.column(f"{c}_normal_force")
            stiffness = np.array([cornering_stiffness(result.params.tire, f) for f in fn])
            need += stiffness * np.abs(alpha[:, i])
            fn_sum += fn
        out[axle] = float(np.max(need / (result.mu * fn_sum)))
    return out


def path_deviation(x: np.ndarray, y: np.ndarray, x_ref: np.ndarray, y_ref: np.ndarray) -> float:
    """Largest lateral distance [m] between a path and a reference path, at the same X."""
    inside = (x >= x_ref[0]) & (x <= x_ref[-1])
    return float(np.max(np.abs(y[inside] - np.interp(x[inside], x_ref, y_ref))))
