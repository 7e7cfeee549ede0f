"""The lockstep exchange of N vehicles, compiled: what ``simulate`` and the batch sweeps run.

Every vehicle runs ``lockstep.run_vehicle`` — the kernels the nodes call, in the graph's
order — so a vehicle here computes the bits a node graph computes (tests compare the
digests). Vehicles are independent and run in parallel over the cores (``prange``); the
per-step loop allocates nothing but the LQG estimate update.

Inputs are stacked over a leading vehicle axis; ``Batch.stack`` builds them from per-vehicle
``Vehicle`` packs, and ``run`` returns per vehicle the recorded series
(``acm_vehicle_model.series``) and one controller row per step.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from acm_vehicle_model.jit import parallel_kernel, prange
from acm_vehicle_model.series import N_COLUMNS, N_FULL_COLUMNS
from yaw_controller.stability import N_STABILITY

from .lockstep import N_CONTROL, run_vehicle

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass
class Vehicle:
    """One vehicle's inputs (arrays without the vehicle axis)."""

    chassis: Array  # chassis_params
    corners: Array  # (4, N_CORNER_PARAMS) corner_params
    actuators: Array  # (4, 3) gain, max step, max angle of each corner's ActuatorStep
    x0: Array  # (12,) initial state
    front: Array  # (steps + 1,) driver's δf per step
    yaw_noise: Array  # (steps + 1,) gyro noise added to r per step
    fault_kind: IntArray  # (4,) FaultKind.code
    fault_value: Array  # (4,)
    fault_step: IntArray  # (4,) first step the fault acts in
    law: IntArray  # (C,) per controller: P_LAW or LQG_LAW
    n_estimate: IntArray  # (C,) LQG estimate size (0 for P)
    gains: Array  # (C, W) each law's gain vector (controllers.law_gains), zero-padded
    # Each controller's gain table for free speed (controllers.schedule): (C, G, W) the
    # vectors at the grid speeds (C, G) [km/h], NaN-padded (none: all NaN); (C, N_KR_MODEL)
    # its Kr(v) (reference_model.kr_model; NaN: the fixed Kr of ``ref``).
    table: Array
    speeds_kmh: Array
    kr_model: Array
    ref: Array  # (C, 6): ref_a, Kr, handover decay, max angle, max front correction, dt
    handovers: IntArray  # (H, 3): step, controller becoming active, previous (-1: none)
    dt_ns: int
    substeps: int
    # The full corner (0: held speed; the rest then unused): its wheels' initial states and
    # constants, the driver's requests per step (pedals) or speed holding (``hold``).
    full: int = 0
    wheels: Array = field(default_factory=lambda: np.zeros((4, 1)))  # (4, N_WHEEL_STATE)
    wheel_packs: Array = field(default_factory=lambda: np.zeros((4, 1)))  # (4, N_WHEEL_PARAMS)
    requests: Array = field(default_factory=lambda: np.zeros((1, 4)))  # (steps + 1, 4); NaN:
    hold: Array = field(default_factory=lambda: np.zeros(5))  # hold the speed (SpeedHold)
    # The driver's front toe per step [rad] (the fronts steer δf ∓ toe: maximum toe braking);
    # none past its end.
    toe: Array = field(default_factory=lambda: np.zeros(1))
    # Each controller's stability constants (C, N_STABILITY: yaw_controller.stability), and
    # each corner's health bits once its fault acts (from ``fault_step`` on).
    stability: Array = field(default_factory=lambda: np.zeros((0, N_STABILITY)))
    fault_health: IntArray = field(default_factory=lambda: np.zeros(4, dtype=np.int64))


def pad_stack(values: Sequence[npt.ArrayLike], fill: float = 0, shape: tuple[int, ...] = ()
              ) -> npt.NDArray[Any]:
    """Stack arrays of one rank along a new leading axis, padded with ``fill`` to the largest
    size (at least ``shape``) in every dimension."""
    arrays = [np.asarray(v) for v in values]
    dims = [a.shape for a in arrays] + ([shape] if shape else [])
    size = tuple(max(d) for d in zip(*dims, strict=True)) if dims else shape
    dtype = arrays[0].dtype if arrays else np.float64
    out = np.full((len(arrays), *size), fill, dtype=dtype)
    for i, a in enumerate(arrays):
        index: tuple[int | slice, ...] = (i, *(slice(0, n) for n in a.shape))
        out[index] = a
    return out


# Padding that means "none" (``Batch.stack``): a handover that never fires, no grid, no Kr(v).
FILLS: dict[str, float] = {"handovers": -1, "speeds_kmh": np.nan, "kr_model": np.nan}


@dataclass
class Batch:
    """``Vehicle`` fields stacked over a leading vehicle axis (padded where sizes differ)."""

    arrays: dict[str, Any]

    @classmethod
    def stack(cls, vehicles: Sequence[Vehicle]) -> Batch:
        if not vehicles:
            raise ValueError("batch: no vehicles")
        steps = {len(v.front) for v in vehicles}
        if len(steps) != 1:
            raise ValueError(f"batch: every vehicle needs the same step count, got {steps}")
        # Padded handover rows never fire (step -1); padded controllers are never active.
        return cls({f.name: pad_stack([getattr(v, f.name) for v in vehicles],
                                      fill=FILLS.get(f.name, 0))
                    for f in fields(Vehicle)})

    def __len__(self) -> int:
        return len(self.arrays["x0"])


def outputs(n: int, steps: int, columns: int = N_COLUMNS) -> tuple[Array, Array]:
    """Output arrays for ``n`` vehicles of ``steps`` recorded steps (steps + 1 of a run)."""
    return np.full((n, steps, columns), np.nan), np.full((n, steps, N_CONTROL), np.nan)


def run(batch: Batch) -> tuple[Array, Array]:
    """(series (N, steps+1, N_COLUMNS), control (N, steps+1, N_CONTROL)) of every vehicle;
    N_FULL_COLUMNS if a vehicle has the full corner."""
    columns = N_FULL_COLUMNS if np.any(batch.arrays["full"]) else N_COLUMNS
    n, steps = batch.arrays["front"].shape
    series, control = outputs(n, steps, columns)
    return run_into(batch, series, control)


def run_into(batch: Batch, series: Array, control: Array) -> tuple[Array, Array]:
    """``run`` into arrays from ``outputs`` (reused: every series row is written, the
    control rows are reset to NaN here)."""
    a = batch.arrays
    if series.shape[:2] != a["front"].shape or control.shape[:2] != a["front"].shape:
        raise ValueError(f"engine: outputs of shape {series.shape[:2]} for a batch of "
                         f"{a['front'].shape}")
    control.fill(np.nan)
    _run_all(a["chassis"], a["corners"], a["actuators"], a["x0"], a["front"], a["yaw_noise"],
             a["fault_kind"], a["fault_value"], a["fault_step"], a["law"], a["n_estimate"],
             a["gains"], a["table"], a["speeds_kmh"], a["kr_model"], a["ref"], a["handovers"],
             a["dt_ns"], a["substeps"], a["full"], a["wheels"], a["wheel_packs"],
             a["requests"], a["hold"], a["toe"], a["stability"], a["fault_health"], series,
             control)
    return series, control


@parallel_kernel
def _run_all(chassis: Array, corners: Array, actuators: Array, x0: Array, front: Array,
             yaw_noise: Array, fault_kind: IntArray, fault_value: Array, fault_step: IntArray,
             law: IntArray, n_estimate: IntArray, gains: Array, table: Array,
             speeds_kmh: Array, kr_model: Array, ref: Array, handovers: IntArray,
             dt_ns: IntArray, substeps: IntArray, full: IntArray, wheels: Array,
             wheel_packs: Array, requests: Array, hold: Array, toe: Array, stability: Array,
             fault_health: IntArray, series: Array, control: Array) -> None:
    for v in prange(x0.shape[0]):
        run_vehicle(chassis[v], corners[v], actuators[v], x0[v], front[v], yaw_noise[v],
                    fault_kind[v], fault_value[v], fault_step[v], law[v], n_estimate[v],
                    gains[v], table[v], speeds_kmh[v], kr_model[v], ref[v], handovers[v],
                    dt_ns[v], substeps[v], full[v], wheels[v], wheel_packs[v], requests[v],
                    hold[v], toe[v], stability[v], fault_health[v], series[v], control[v])
