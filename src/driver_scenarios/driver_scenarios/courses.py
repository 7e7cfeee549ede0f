"""Cone courses (pure core): the built-in ISO 3888-1 double lane change and ISO 3888-2
obstacle avoidance, course files, and the cone-hit test of the body's footprint.

A course is its cones (x, y) [m, earth frame "odom"], their base radius, and the centre line
the driver follows. It is written either as **gates** (lanes of cones: start x, length,
centre y, width; cones at the start, middle and end of each lane on both sides, their centres
one cone radius outside the lane edge so the lane's clear width is its width; the centre line
through the lane centres with half-cosine transitions between lanes) or as explicit
**cones** and **centre_line** points. The vehicle starts with its CG at (0, 0), heading +x.
Layouts of the ISO courses as in Project Chrono's double-lane-change demo
(demo_VEH_HMMWV_DoubleLaneChange, ``ISO3888_Helper``, left turn); docs/courses.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from acm_vehicle_model.jit import kernel
from acm_vehicle_model.params import ParameterError, read_yaml

CONE_RADIUS = 0.1  # [m] default base radius of a cone (a 0.2 m base footprint)
START_X = 10.0  # [m] the first gate's entry ahead of the CG's start for the built-ins
RUN_OUT = 100.0  # [m] the centre line goes on straight this far past the last gate
SAMPLE = 0.5  # [m] spacing of the centre line's points in a transition


@dataclass(frozen=True)
class Gate:
    x: float  # entry [m]
    length: float  # [m]
    y: float  # lane centre [m]
    width: float  # clear width between the cones' inner edges [m]


@dataclass(frozen=True)
class Course:
    name: str
    cones: npt.NDArray[np.float64]  # (n, 2)
    centre_line: npt.NDArray[np.float64]  # (m, 2)
    cone_radius: float
    gates: tuple[Gate, ...] = ()
    length: float = 0.0  # [m] from the first gate's entry to the course end

    @property
    def end_x(self) -> float:
        """x of the course's end (the last gate's exit, or the last cone)."""
        if self.gates:
            return self.gates[0].x + self.length
        return float(self.cones[:, 0].max()) if len(self.cones) else 0.0


def iso3888_1(width: float, start: float = START_X) -> Course:
    """ISO 3888-1 double lane change for a vehicle of ``width`` b [m]: sections 15/30/25/25/
    15/15 m (lane 1, change, lane 2, change, lane 3, run-out); widths 1.1·b+0.25,
    1.2·b+0.25, 1.3·b+0.25 m; lane 2's right edge 3.5 m left of lane 1's centre line (Chrono),
    lane 3's right edge in line with lane 1's."""
    wa, wb, wc = 1.1 * width + 0.25, 1.2 * width + 0.25, 1.3 * width + 0.25
    gates = (Gate(start, 15.0, 0.0, wa), Gate(start + 45.0, 25.0, wb / 2.0 + 3.5, wb),
             Gate(start + 95.0, 15.0, (wc - wa) / 2.0, wc))
    return from_gates("iso3888_1", gates, CONE_RADIUS, length=125.0)


def iso3888_2(width: float, start: float = START_X) -> Course:
    """ISO 3888-2 obstacle avoidance for a vehicle of ``width`` b [m]: sections 12/13.5/11/
    12.5/12 m; widths 1.1·b+0.25, b+1, 3 m; a 1 m gap between lane 1's left edge and lane 2's
    right edge; lane 3's right edge in line with lane 1's (Chrono)."""
    wa, wb, wc = 1.1 * width + 0.25, width + 1.0, 3.0
    gates = (Gate(start, 12.0, 0.0, wa), Gate(start + 25.5, 11.0, wa / 2.0 + 1.0 + wb / 2.0, wb),
             Gate(start + 49.0, 12.0, (wc - wa) / 2.0, wc))
    return from_gates("iso3888_2", gates, CONE_RADIUS, length=61.0)


def straight(width: float, length: float = 5000.0) -> Course:
    """A straight lane, no cones: the centre line y = 0 from behind the start to ``length``
    ahead (``side_wind_driven``: the driver holds the lane through a gust)."""
    return Course("straight", np.empty((0, 2)), np.array([[-10.0, 0.0], [length, 0.0]]),
                  CONE_RADIUS)


BUILT_IN = {"iso3888_1": iso3888_1, "iso3888_2": iso3888_2, "straight": straight}


def check_gates(gates: Sequence[Gate], origin: str = "gates") -> None:
    """Every lane has a positive width and length; lanes follow one another without overlap."""
    if not gates:
        raise ParameterError(f"{origin}: no gate")
    for i, g in enumerate(gates):
        for key in ("x", "length", "y", "width"):
            if not math.isfinite(getattr(g, key)):
                raise ParameterError(f"{origin}[{i}].{key}: must be finite")
        if g.width <= 0.0:
            raise ParameterError(f"{origin}[{i}].width: must be > 0 m, got {g.width:g}")
        if g.length <= 0.0:
            raise ParameterError(f"{origin}[{i}].length: must be > 0 m, got {g.length:g}")
        if i and g.x < gates[i - 1].x + gates[i - 1].length:
            raise ParameterError(
                f"{origin}[{i}].x: {g.x:g} m overlaps gate {i - 1}, which ends at "
                f"{gates[i - 1].x + gates[i - 1].length:g} m")


def from_gates(name: str, gates: Sequence[Gate], cone_radius: float, *,
               length: float | None = None) -> Course:
    check_gates(gates)
    cones: list[tuple[float, float]] = []
    for g in gates:
        for x in (g.x, g.x + g.length / 2.0, g.x + g.length):
            cones.append((x, g.y + g.width / 2.0 + cone_radius))
            cones.append((x, g.y - g.width / 2.0 - cone_radius))
    line: list[tuple[float, float]] = [(min(0.0, gates[0].x) - 10.0, gates[0].y)]
    for i, g in enumerate(gates):
        if i:
            prev = gates[i - 1]
            x0, x1 = prev.x + prev.length, g.x
            n = max(math.ceil((x1 - x0) / SAMPLE), 1)
            for j in range(1, n):
                u = j / n
                line.append((x0 + u * (x1 - x0),
                             prev.y + (g.y - prev.y) * 0.5 * (1.0 - math.cos(math.pi * u))))
        line.append((g.x, g.y))
        line.append((g.x + g.length, g.y))
    last = gates[-1]
    line.append((last.x + last.length + RUN_OUT, last.y))
    total = length if length is not None else last.x + last.length - gates[0].x
    return Course(name, np.array(cones), _dedupe(line), cone_radius, tuple(gates), total)


def _dedupe(points: list[tuple[float, float]]) -> npt.NDArray[np.float64]:
    out = [points[0]]
    for p in points[1:]:
        if p != out[-1]:
            out.append(p)
    return np.array(out)


def built_in(name: str, width: float) -> Course:
    try:
        return BUILT_IN[name](width)
    except KeyError:
        raise ParameterError(f"course: unknown {name!r}; choose one of {', '.join(BUILT_IN)} "
                             "or a course file") from None


COURSE_KEYS = ("name", "cone_radius", "gates", "cones", "centre_line")
GATE_KEYS = ("x", "length", "y", "width")


def parse_course(document: object, origin: str = "<course>") -> Course:
    """A course from its parsed YAML (docs/courses.md); ParameterError naming the field."""
    if not isinstance(document, Mapping):
        raise ParameterError(f"{origin}: expected a mapping with keys {', '.join(COURSE_KEYS)}")
    for key in document:
        if key not in COURSE_KEYS:
            raise ParameterError(f"{origin}: unknown key {key!r}; expected "
                                 f"{', '.join(COURSE_KEYS)}")
    radius = _number(document.get("cone_radius", CONE_RADIUS), f"{origin}: cone_radius")
    if not 0.0 < radius <= 1.0:
        raise ParameterError(f"{origin}: cone_radius: must be in (0, 1] m, got {radius:g}")
    name = str(document.get("name", Path(origin).stem))
    if "gates" in document:
        if "cones" in document or "centre_line" in document:
            raise ParameterError(f"{origin}: gates: give either gates or cones + centre_line")
        raw = document["gates"]
        if not isinstance(raw, list):
            raise ParameterError(f"{origin}: gates: expected a list of {{x, length, y, width}}")
        gates = []
        for i, g in enumerate(raw):
            where = f"{origin}: gates[{i}]"
            if not isinstance(g, Mapping) or set(g) != set(GATE_KEYS):
                raise ParameterError(f"{where}: expected exactly the keys {', '.join(GATE_KEYS)}")
            gates.append(Gate(*(_number(g[k], f"{where}.{k}") for k in GATE_KEYS)))
        check_gates(gates, f"{origin}: gates")
        return from_gates(name, gates, radius)
    cones = _points(document.get("cones", []), f"{origin}: cones", minimum=0)
    line = _points(document.get("centre_line"), f"{origin}: centre_line", minimum=2)
    if np.any(np.hypot(*np.diff(line, axis=0).T) <= 0.0):
        raise ParameterError(f"{origin}: centre_line: two consecutive points are equal")
    return Course(name, cones.reshape(-1, 2), line, radius)


def load_course(path: str | Path) -> Course:
    file = Path(path)
    return parse_course(read_yaml(file, "course file"), str(file))


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) \
            or not math.isfinite(float(value)):
        raise ParameterError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _points(value: object, where: str, *, minimum: int) -> npt.NDArray[np.float64]:
    if value is None or not isinstance(value, list):
        raise ParameterError(f"{where}: expected a list of [x, y] pairs")
    if len(value) < minimum:
        raise ParameterError(f"{where}: needs at least {minimum} points, got {len(value)}")
    out = []
    for i, p in enumerate(value):
        if not isinstance(p, list) or len(p) != 2:
            raise ParameterError(f"{where}[{i}]: expected [x, y], got {p!r}")
        out.append((_number(p[0], f"{where}[{i}]"), _number(p[1], f"{where}[{i}]")))
    return np.array(out, dtype=np.float64).reshape(-1, 2)


@dataclass(frozen=True)
class Footprint:
    """The body's rectangle around the CG: ``front`` ahead, ``rear`` behind, ``half_width``
    either side [m] (front = a + front overhang, rear = b + rear overhang)."""

    front: float
    rear: float
    half_width: float


@kernel
def footprint_hits(cones: npt.NDArray[np.float64], radius: float, x: float, y: float,
                   yaw: float, front: float, rear: float, half_width: float,
                   hit: npt.NDArray[np.bool_]) -> None:
    """Mark in ``hit`` every cone whose base circle (``radius``) touches the footprint
    rectangle of the body at (x, y, yaw) (distance from the rectangle <= radius)."""
    c = math.cos(yaw)
    s = math.sin(yaw)
    for i in range(cones.shape[0]):
        dx = cones[i, 0] - x
        dy = cones[i, 1] - y
        xb = c * dx + s * dy
        yb = -s * dx + c * dy
        ex = max(xb - front, -rear - xb, 0.0)
        ey = max(abs(yb) - half_width, 0.0)
        if ex * ex + ey * ey <= radius * radius:
            hit[i] = True


def cones_hit(course: Course, footprint: Footprint, x: npt.NDArray[np.float64],
              y: npt.NDArray[np.float64], yaw: npt.NDArray[np.float64]
              ) -> npt.NDArray[np.bool_]:
    """Per cone: touched by the footprint at any of the poses (x, y, yaw)."""
    hit = np.zeros(len(course.cones), dtype=np.bool_)
    if len(course.cones):
        for i in range(len(x)):
            footprint_hits(course.cones, course.cone_radius, float(x[i]), float(y[i]),
                           float(yaw[i]), footprint.front, footprint.rear,
                           footprint.half_width, hit)
    return hit
