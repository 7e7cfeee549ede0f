"""Path-following driver (pure core): pure pursuit with a speed-dependent preview.

Pure pursuit (Coulter 1992, *Implementation of the Pure Pursuit Path Tracking Algorithm*,
CMU-RI-TR-92-01): the goal point lies a look-ahead distance L_d along the path beyond the
path point nearest to the CG; the arc through the CG tangent to the body's heading and through
the goal point has curvature κ = 2·y_b / (x_b² + y_b²) (goal in body axes); the kinematic
road-wheel angle of that arc is δf = atan(L·κ), L the wheelbase, saturated at ±max_steer.
The preview is speed-dependent: L_d = max(min_lookahead, preview_time·v), v = |(vx, vy)|.

The input is the odometry of step k as the driver node decodes it (``ChassisState``); the
output is δf for step k (road-wheel rad, + = left), applied by the front corners from k+1.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from acm_vehicle_model.exchange import ChassisState
from acm_vehicle_model.jit import kernel
from acm_vehicle_model.params import ParameterError, Spec, read_yaml

DEFAULT_DRIVER_FILE = Path(__file__).parent / "data" / "driver.yaml"

SCHEMA: dict[str, Spec] = {
    "preview_time": Spec("s", 0.0, 5.0),
    "min_lookahead": Spec("m", 0.0, 100.0),
    "max_steer": Spec("rad", 0.0, 1.2),
}


@dataclass(frozen=True)
class DriverParams:
    preview_time: float
    min_lookahead: float
    max_steer: float


def parse_driver(document: object, origin: str = "<driver parameters>") -> DriverParams:
    """Validate a parsed driver YAML (each entry ``{value, unit, source}``); ParameterError
    naming the field."""
    if not isinstance(document, Mapping):
        raise ParameterError(f"{origin}: expected a mapping of {', '.join(SCHEMA)}")
    unknown = sorted(set(document) - set(SCHEMA))
    if unknown:
        raise ParameterError(f"{origin}: unknown key {unknown[0]!r}; expected "
                             f"{', '.join(SCHEMA)}")
    values: dict[str, float] = {}
    for key, spec in SCHEMA.items():
        entry = document.get(key)
        if not isinstance(entry, Mapping) or "value" not in entry:
            raise ParameterError(f"{origin}: {key}: missing (expected {{value, unit, source}})")
        if entry.get("unit") != spec.unit:
            raise ParameterError(f"{origin}: {key}: unit must be {spec.unit!r}, "
                                 f"got {entry.get('unit')!r}")
        value = entry["value"]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f"{origin}: {key}: expected a number in {spec.describe()}, "
                                 f"got {value!r}")
        number = float(value)
        if not math.isfinite(number) or number <= spec.lo or number > spec.hi:
            raise ParameterError(f"{origin}: {key}: {value!r} is outside the allowed range "
                                 f"{spec.describe()}")
        values[key] = number
    return DriverParams(**values)


def load_driver(path: str | Path | None = None) -> DriverParams:
    """The driver parameters of ``path`` (default: the packaged driver.yaml)."""
    file = Path(path) if path else DEFAULT_DRIVER_FILE
    return parse_driver(read_yaml(file, "driver file"), str(file))


def yaw_of(orientation: tuple[float, float, float, float]) -> float:
    """Yaw ψ [rad] of the body-to-earth quaternion (x, y, z, w) (Z-Y-X Euler angles)."""
    x, y, z, w = orientation
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@kernel
def pure_pursuit(path: npt.NDArray[np.float64], arc: npt.NDArray[np.float64], x: float,
                 y: float, yaw: float, lookahead: float, wheelbase: float,
                 max_steer: float) -> float:
    """δf [rad] of pure pursuit on the polyline ``path`` (n, 2) with cumulative arc length
    ``arc`` (n,), for the CG at (x, y) with heading ``yaw``; beyond the last point the path
    continues along its last segment."""
    n = path.shape[0]
    best = math.inf
    s_near = 0.0
    for i in range(n - 1):
        ex = path[i + 1, 0] - path[i, 0]
        ey = path[i + 1, 1] - path[i, 1]
        seg = arc[i + 1] - arc[i]
        t = ((x - path[i, 0]) * ex + (y - path[i, 1]) * ey) / (seg * seg)
        t = min(max(t, 0.0), 1.0)
        dx = path[i, 0] + t * ex - x
        dy = path[i, 1] + t * ey - y
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
            s_near = arc[i] + t * seg
    s_goal = s_near + lookahead
    j = n - 2
    for i in range(n - 1):
        if arc[i + 1] >= s_goal:
            j = i
            break
    seg = arc[j + 1] - arc[j]
    t = (s_goal - arc[j]) / seg
    gx = path[j, 0] + t * (path[j + 1, 0] - path[j, 0]) - x
    gy = path[j, 1] + t * (path[j + 1, 1] - path[j, 1]) - y
    c = math.cos(yaw)
    s = math.sin(yaw)
    xb = c * gx + s * gy
    yb = -s * gx + c * gy
    d2 = xb * xb + yb * yb
    if d2 == 0.0:
        return 0.0
    delta = math.atan(wheelbase * 2.0 * yb / d2)
    return min(max(delta, -max_steer), max_steer)


def arc_length(path: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Cumulative arc length of a polyline (n, 2); ValueError if two points coincide."""
    steps = np.hypot(np.diff(path[:, 0]), np.diff(path[:, 1]))
    if len(path) < 2 or not np.all(steps > 0.0):
        raise ValueError("centre_line: needs at least two points, no two consecutive equal")
    return np.concatenate(([0.0], np.cumsum(steps)))


class PathDriver:
    """Pure pursuit on ``path`` for a vehicle of ``wheelbase``: ``steer(state)`` is δf of the
    step of ``state`` (stateless: the same state gives the same bits)."""

    def __init__(self, path: npt.NDArray[np.float64], wheelbase: float,
                 params: DriverParams) -> None:
        self.path = np.ascontiguousarray(path, dtype=np.float64)
        self.arc = arc_length(self.path)
        self.wheelbase = wheelbase
        self.params = params

    def lookahead(self, speed: float) -> float:
        return max(self.params.min_lookahead, self.params.preview_time * speed)

    def steer(self, state: ChassisState) -> float:
        vx, vy, _ = state.linear_velocity
        return float(pure_pursuit(self.path, self.arc, state.position[0], state.position[1],
                                  yaw_of(state.orientation), self.lookahead(math.hypot(vx, vy)),
                                  self.wheelbase, self.params.max_steer))
