"""A recorded run rebuilt from its bag (pure): per-step signals keyed by header stamps, the
``RunResult`` of the run, its summary and the evaluation metrics, and flattened exports.

Every signal is keyed by its exchange step k = round(stamp / dt) from the header stamp (sim
time), never by the bag's receive time; the first message of a step wins (a hot swap may
publish a step twice). The series columns are ``acm_vehicle_model.series.COLUMNS``: t from the
odometry stamps, X..r and β = atan2(vy, vx) from /vehicle/odom (Euler angles through
``quaternion_to_euler``) and per corner δ, F_N, F_y from /corner/<c>/state (δ as every reader
of the topic gets it, ``steer_angle`` of the joint rotation), one row per step present on all
of them. The summary then comes from
``RunResult.summarize()`` — the code behind ``acm-sim run --json``. What cannot come back
bit-exact: the Euler angles (quaternion round trip, ~1e-16 rad), hence not the digest either
(``digest`` is None); ``wall_time_s`` is the odometry's receive-time span.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

from acm_vehicle_model.corners import CORNERS
from acm_vehicle_model.exchange import ChassisState
from acm_vehicle_model.geometry import quaternion_to_euler, steer_angle
from acm_vehicle_model.metrics import corner_slip_angles
from acm_vehicle_model.params import ParameterError, VehicleParams, load
from acm_vehicle_model.protocol import contract
from acm_vehicle_model.reference_model import desired_yaw_rate, reference_for
from acm_vehicle_model.results import RunResult
from acm_vehicle_model.series import COL, COLUMNS, N_FULL_COLUMNS
from driver_scenarios import manoeuvres
from driver_scenarios.closed_loop import is_closed_loop

from .bag_reader import BagError, custom_data, read_messages, stamp_ns, topic_names
from .topics import CONTROLLER_NODES

ODOM = contract.ODOM.name
FRONT_CMD = contract.FRONT_STEER_CMD.name
REAR_CMD = contract.REAR_STEER_CMD.name
IMU = contract.IMU.name


def corner_topic(c: str) -> str:
    return contract.corner_state(c).name


def signals_topic(node: str) -> str:
    return contract.controller_signals(node).name


REQUIRED = (ODOM, *(corner_topic(c.label) for c in CORNERS))
OPTIONAL = (FRONT_CMD, REAR_CMD, IMU, *(signals_topic(n) for n in CONTROLLER_NODES))
# Columns of a corner-state signal (the last two the full corner's).
CORNER_ANGLE, CORNER_RATE, CORNER_LATERAL, CORNER_NORMAL, CORNER_LONGITUDINAL, CORNER_SPIN = (
    range(6))


def _values(topic: str, msg: Any) -> tuple[float, ...]:
    """The numbers the analysis needs from one message of a known topic."""
    if topic == ODOM:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        v, w = msg.twist.twist.linear, msg.twist.twist.angular
        return (p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z)
    if topic == IMU:
        return (msg.angular_velocity.z,)
    if hasattr(msg, "transforms"):  # MultiDOFJointState of a corner: δ, δ̇, F_y, F_N
        q, force = msg.transforms[0].rotation, msg.wrench[0].force
        values = (steer_angle((q.x, q.y, q.z, q.w)), msg.twist[0].angular.z, force.y, force.z)
        if len(msg.twist) > 1:  # the full corner's: F_x and the wheel's spin Ω
            return (*values, force.x, msg.twist[1].angular.y)
        return values
    if hasattr(msg, "position"):  # JointState: angle (and rate)
        pos = [float(x) for x in msg.position]
        vel = [float(x) for x in msg.velocity]
        return (pos[0] if pos else math.nan, vel[0] if vel else math.nan)
    return (msg.vector.x, msg.vector.y, msg.vector.z)  # Vector3Stamped


@dataclass
class Signal:
    """One topic by exchange step: steps (sorted), values (n, m), receive times [ns]."""

    steps: np.ndarray
    values: np.ndarray
    receive_ns: np.ndarray
    stamps_ns: np.ndarray  # header stamps (int64)

    def at(self, steps: np.ndarray, column: int = 0) -> np.ndarray:
        """Values at the given steps (NaN where the topic has none)."""
        idx = np.searchsorted(self.steps, steps)
        idx = np.clip(idx, 0, max(len(self.steps) - 1, 0))
        out = np.full(len(steps), math.nan)
        if len(self.steps):
            hit = self.steps[idx] == steps
            out[hit] = self.values[idx[hit], column]
        return out


@dataclass
class BagRun:
    path: Path
    custom: dict[str, str]
    params: VehicleParams
    scenario: str
    controller: str | None
    dt_ns: int
    signals: dict[str, Signal] = field(default_factory=dict)

    @property
    def label(self) -> str:
        mu = self.params.environment.friction_coefficient
        return f"μ = {mu:g}, {self.controller or 'no controller'}"

    def steps(self) -> np.ndarray:
        """The steps present on every topic the series needs (one row each)."""
        common: np.ndarray | None = None
        for topic in REQUIRED:
            if topic not in self.signals:
                raise BagError(f"{self.path}: topic {topic} missing from the bag")
            s = self.signals[topic].steps
            common = s if common is None else np.intersect1d(common, s)
        assert common is not None
        return common


def _float(custom: Mapping[str, str], key: str) -> float | None:
    text = custom.get(key, "")
    if text in ("", "0", "0.0"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise BagError(f"custom data {key}: {text!r} is not a number") from None
    return value if value > 0.0 else None


def run_params(custom: Mapping[str, str]) -> VehicleParams:
    """Vehicle parameters as the nodes had them: the file, then the overrides (> 0)."""
    vehicle = custom.get("vehicle_file", "")
    try:
        return load(Path(vehicle) if vehicle else None).with_overrides(
            mu=_float(custom, "mu"), speed=_float(custom, "speed"),
            exchange_rate=_float(custom, "exchange_rate"))
    except (ParameterError, ValueError, OSError) as exc:
        raise BagError(f"vehicle parameters from the bag's custom data: {exc}") from None


def load_run(path: Path, overrides: Mapping[str, str] | None = None) -> BagRun:
    """Decode the analysis topics of one bag; ``overrides`` replace custom-data entries."""
    custom = {**custom_data(path), **(overrides or {})}
    params = run_params(custom)
    dt_ns = params.simulation.dt_ns
    controller = custom.get("controller", "none")
    run = BagRun(path, custom, params, custom.get("scenario", ""),
                 None if controller in ("", "none") else controller, dt_ns)
    present = set(topic_names(path))
    wanted = [t for t in (*REQUIRED, *OPTIONAL) if t in present]
    raw: dict[str, dict[int, tuple[tuple[float, ...], int, int]]] = {t: {} for t in wanted}
    for topic, receive_ns, msg in read_messages(path, wanted):
        ns = stamp_ns(msg)
        if ns is None:
            continue
        raw[topic].setdefault(round(ns / dt_ns), (_values(topic, msg), receive_ns, ns))
    for topic, by_step in raw.items():
        if not by_step:
            continue
        steps = np.array(sorted(by_step), dtype=np.int64)
        run.signals[topic] = Signal(
            steps, np.array([by_step[k][0] for k in steps], dtype=np.float64),
            np.array([by_step[k][1] for k in steps], dtype=np.int64),
            np.array([by_step[k][2] for k in steps], dtype=np.int64))
    return run


def series(run: BagRun) -> np.ndarray:
    """(steps, len(COLUMNS)) exactly as the chassis records it (Euler angles aside); with the
    full corner (its corner states carry F_x and the spin) the wheel columns too."""
    steps = run.steps()
    full = all(run.signals[corner_topic(c.label)].values.shape[1] > CORNER_SPIN
               for c in CORNERS)
    out = np.empty((len(steps), N_FULL_COLUMNS if full else len(COLUMNS)))
    odom = run.signals[ODOM]
    idx = np.searchsorted(odom.steps, steps)
    o = odom.values[idx]
    out[:, COL["t"]] = [int(ns) * 1e-9 for ns in odom.stamps_ns[idx].tolist()]
    out[:, COL["X"]:COL["Z"] + 1] = o[:, 0:3]
    out[:, COL["roll"]:COL["yaw"] + 1] = [quaternion_to_euler((q[0], q[1], q[2], q[3]))
                                          for q in o[:, 3:7].tolist()]
    out[:, COL["vx"]:COL["r"] + 1] = o[:, 7:13]
    out[:, COL["beta"]] = [math.atan2(vy, vx) for vx, vy in o[:, 7:9].tolist()]
    for c in CORNERS:
        label, corner = c.label, run.signals[corner_topic(c.label)]
        out[:, COL[f"{label}_steer_angle"]] = corner.at(steps, CORNER_ANGLE)
        out[:, COL[f"{label}_lateral_force"]] = corner.at(steps, CORNER_LATERAL)
        out[:, COL[f"{label}_normal_force"]] = corner.at(steps, CORNER_NORMAL)
        if full:
            out[:, COL[f"{label}_longitudinal_force"]] = corner.at(steps, CORNER_LONGITUDINAL)
            out[:, COL[f"{label}_wheel_speed"]] = corner.at(steps, CORNER_SPIN)
    return out


DIGEST_NOTE = ("not reproducible from a bag: the Euler angles come back through the odometry "
               "quaternion (quaternion_to_euler), not bit-exact")


def run_result(run: BagRun) -> RunResult:
    if not run.scenario:
        raise BagError(f"{run.path}: no 'scenario' in the bag's custom data "
                       f"(give it with --set scenario=NAME)")
    data = series(run)
    if len(data) < 2:
        raise BagError(f"{run.path}: fewer than two complete exchange steps in the bag")
    odom = run.signals[ODOM]
    wall = float(odom.receive_ns[-1] - odom.receive_ns[0]) * 1e-9
    p = run.params
    rear = np.zeros((0, 2))
    if REAR_CMD in run.signals:
        cmd = run.signals[REAR_CMD]
        rear = np.column_stack([cmd.steps.astype(np.float64), cmd.values[:, 0]])
    try:
        manoeuvre = manoeuvres.get(run.scenario)
    except ValueError as exc:
        raise BagError(f"{run.path}: {exc}") from None
    if is_closed_loop(manoeuvre):  # its driver steered from the state: as it published
        front = (run.signals[FRONT_CMD].at(run.steps(), 0) if FRONT_CMD in run.signals
                 else np.full(len(data), math.nan))
    else:
        front = np.array([manoeuvre.front_steer(t) for t in data[:, COL["t"]].tolist()])
    return RunResult(series=data, digest="", wall_time_s=wall, scenario=run.scenario,
                     mode="bag", params=p, mu=p.environment.friction_coefficient,
                     speed=p.simulation.speed, rate_hz=p.simulation.exchange_rate,
                     controller=run.controller, plant=run.custom.get("plant", "simple"),
                     front=front, rear_commands=rear)


def bag_metrics(path: Path, reference: Path | None = None,
                overrides: Mapping[str, str] | None = None) -> dict[str, Any]:
    result = run_result(load_run(path, overrides))
    ref = None if reference is None else run_result(load_run(reference, overrides))
    summary = result.summarize()
    summary["digest"] = None
    summary["digest_note"] = DIGEST_NOTE
    summary["wall_time_note"] = "receive-time span of /vehicle/odom in the bag"
    summary["bag"] = str(path)
    summary["evaluation"] = result.evaluation(ref)
    if reference is not None:
        summary["reference_bag"] = str(reference)
    return summary


# --- figures' signals ------------------------------------------------------------------------

def yaw_rate_desired(run: BagRun, result: RunResult) -> tuple[np.ndarray, str]:
    """Ψ̇des per series row: the controller's own topic if recorded, else eq. 7.2 from the
    driver's /driver/front_steer_cmd (as the controllers compute it)."""
    steps = run.steps()
    nodes = [f"yaw_{run.controller}"] if run.controller else []
    for node in (*nodes, *CONTROLLER_NODES):
        topic = signals_topic(node)
        if topic in run.signals:
            values = run.signals[topic].at(steps, 0)
            if not np.isnan(values).any():
                return values, topic
    if FRONT_CMD in run.signals:
        cmd = run.signals[FRONT_CMD]
        ks = np.arange(int(steps[0]), int(steps[-1]) + 1)
        front = np.nan_to_num(cmd.at(ks, 0))
        r_des = np.array(desired_yaw_rate(reference_for(run.params), run.dt_ns * 1e-9,
                                          front.tolist()))
        return r_des[np.searchsorted(ks, steps)], FRONT_CMD
    return result.yaw_rate_desired(), f"scenario {run.scenario}"


def slip_angles(run: BagRun) -> np.ndarray:
    """α per row and corner (FL..RR) [rad] with the corner modules' own ``corner_forces``,
    from the odometry exactly as the corners received it (quaternion, not Euler angles) and
    each corner's published angle (within 2 ulp of the one the corner used)."""
    steps = run.steps()
    odom = run.signals[ODOM]
    o = odom.values[np.searchsorted(odom.steps, steps)].tolist()
    states = [ChassisState(k, (v[0], v[1], v[2]), (v[3], v[4], v[5], v[6]),
                           (v[7], v[8], v[9]), (v[10], v[11], v[12]))
              for k, v in zip(steps.tolist(), o, strict=True)]
    angles = np.column_stack([run.signals[corner_topic(c.label)].at(steps, CORNER_ANGLE)
                              for c in CORNERS])
    return corner_slip_angles(run.params, states, angles)


# --- export ----------------------------------------------------------------------------------

def flatten(msg: Any, prefix: str = "") -> dict[str, float]:
    """Numeric leaves of a decoded message: ``pose.pose.position.x``, ``position[0]``, ...
    (strings are skipped; bools become 0/1)."""
    out: dict[str, float] = {}
    if is_dataclass(msg):
        for f in fields(msg):
            if not f.name.startswith("__"):
                out.update(flatten(getattr(msg, f.name), f"{prefix}{f.name}."))
        return out
    name = prefix[:-1]
    if isinstance(msg, bool | int | float | np.integer | np.floating | np.bool_):
        out[name] = float(msg)
    elif isinstance(msg, np.ndarray):
        if msg.dtype.kind in "biuf":
            for i, x in enumerate(msg.reshape(-1).tolist()):
                out[f"{name}[{i}]"] = float(x)
    elif isinstance(msg, list | tuple):
        for i, item in enumerate(msg):
            out.update(flatten(item, f"{name}[{i}]."))
    return out


@dataclass
class Table:
    columns: list[str]
    rows: np.ndarray  # (n, len(columns)) float64


def topic_table(path: Path, topic: str) -> Table:
    """One row per message: t (header stamp [s]; receive time [s] for header-less types),
    receive_time_s (wall clock, epoch), then the flattened numeric fields (NaN where a
    message has fewer, e.g. shorter arrays)."""
    records: list[dict[str, float]] = []
    for _, receive_ns, msg in read_messages(path, [topic]):
        ns = stamp_ns(msg)
        rec = {"t": (receive_ns if ns is None else ns) * 1e-9,
               "receive_time_s": receive_ns * 1e-9}
        rec.update(flatten(msg))
        records.append(rec)
    return _table(records)


def _table(records: Sequence[Mapping[str, float]]) -> Table:
    columns: dict[str, None] = {}
    for rec in records:
        for key in rec:
            columns.setdefault(key, None)
    names = list(columns)
    rows = np.full((len(records), len(names)), math.nan)
    index = {n: i for i, n in enumerate(names)}
    for r, rec in enumerate(records):
        for key, value in rec.items():
            rows[r, index[key]] = value
    return Table(names, rows)


def joined_table(path: Path, topics: Iterable[str]) -> Table:
    """Several topics side by side, one row per header stamp (first message per stamp wins);
    columns ``<topic>/<field>``."""
    by_stamp: dict[int, dict[str, float]] = {}
    for topic, _, msg in read_messages(path, list(topics)):
        ns = stamp_ns(msg)
        if ns is None:
            raise BagError(f"{topic}: messages without a header stamp cannot be joined; "
                           f"export that topic alone")
        rec = by_stamp.setdefault(ns, {"t": ns * 1e-9})
        for key, value in flatten(msg).items():
            rec.setdefault(f"{topic}/{key}", value)
    return _table([by_stamp[k] for k in sorted(by_stamp)])

