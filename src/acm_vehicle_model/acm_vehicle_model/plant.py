"""The plant behind the lockstep step: the body the corner modules stand on.

What the lockstep step needs of a plant (``Plant``): out, the state each corner answers for
(``corner_inputs``); in, the four corners' loads of step k, held over the exchange step
(zero-order hold); then one exchange step of integration. ``RigidBodyPlant`` is the thesis's
chapter-5 body on compiled kernels; the compiled engine (``acm_vehicle_sim.engine.batch``) calls the
very kernels it calls (``corner_inputs``, ``rk4_into``), so both paths integrate the same bits.
``multibody.MultibodyPlant`` is the car in MuJoCo; its corners get a ``WheelState`` each
(``wheel_states``) instead of computing their contact from the body's state.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import numpy.typing as npt

from .aero import Crosswind
from .exchange import ChassisState, WheelState
from .geometry import Vec3
from .params import VehicleParams
from .rigid_body import (
    N_STATES,
    Road,
    chassis_params,
    corner_inputs,
    initial_state,
    rk4_into,
)
from .rigid_body import specific_force as _specific_force

Array = npt.NDArray[np.float64]


PLANTS = ("simple", "multibody")


class DivergenceError(RuntimeError):
    """The integration left the physical range (a numerical blow-up); the message names the
    step and the quantity."""


# How a node's error line starts when its plant diverged (then the ``DivergenceError``'s
# message): the launcher reports that line alone.
DIVERGED = "the plant diverged"


class Plant(Protocol):
    step: int
    kind: str

    @property
    def state(self) -> Array:
        """The body's 12 states of the current step."""

    @property
    def digest_state(self) -> Array:
        """What the digest covers: the body's 12 states, then any joint states."""

    def wheel_states(self) -> tuple[WheelState, ...] | None:
        """Each corner's wheel state (multibody plant); None where the corners compute their
        contact from the body's state themselves (simple plant)."""

    def corner_inputs(self) -> ChassisState:
        """The state of the current step as the corner modules receive it."""

    def integrate(self, loads: Array) -> None:
        """Advance one exchange step with the corners' (δ, F_N, F_y) rows (4, 3) held
        (with a fourth column F_x where the speed is free)."""

    def specific_force(self, loads: Array) -> Vec3:
        """What an accelerometer at the CG reads with ``loads`` acting [m/s²]."""


class RigidBodyPlant:
    """The thesis's 3-D rigid body (chapter 5), RK4 with ``physics_substeps`` per step."""

    kind = "simple"

    def __init__(self, params: VehicleParams, wind: Crosswind | None = None,
                 road: Road | None = None, start_speed: float | None = None) -> None:
        self.packed = chassis_params(params, wind, road)  # road: free speed on it
        self.dt = params.simulation.dt
        self.substeps = params.simulation.physics_substeps
        # float64, little-endian like the digest
        self.x = np.array(initial_state(params, start_speed))
        self.step = 0
        self._forces = np.empty((5, 3))
        self._scratch = np.empty((5, N_STATES))

    @property
    def state(self) -> Array:
        return self.x

    @property
    def digest_state(self) -> Array:
        return self.x

    def wheel_states(self) -> None:
        return None

    def corner_inputs(self) -> ChassisState:
        position, orientation, velocity, omega = corner_inputs(self.x)
        return ChassisState(self.step, position, orientation, velocity, omega)

    def integrate(self, loads: Array) -> None:
        rk4_into(self.packed, self.x, loads, self.dt, self.substeps, self._forces,
                 self._scratch)
        self.step += 1

    def specific_force(self, loads: Array) -> Vec3:
        return _specific_force(self.packed, self.x, loads)
