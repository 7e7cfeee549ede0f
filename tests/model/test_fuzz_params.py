"""Property-based fuzzing of the pure cores (hypothesis): random commands, states and parameter
sets within and outside their ranges give only the documented validation errors, never a
non-finite output. Each defect fuzzing once found is pinned by an ``@example``."""

from __future__ import annotations

import copy
import dataclasses
import math
import re
from collections.abc import Callable
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from acm_corner_modules.corner_module import CornerModule
from acm_vehicle_model import params as vp
from acm_vehicle_model import tire
from acm_vehicle_model.actuator import ActuatorStep
from acm_vehicle_model.chassis import ChassisModel, State, WheelLoad, initial_state, to_wire
from acm_vehicle_model.corners import CORNERS, Corner
from driver_scenarios import manoeuvres
from yaw_controller import controllers, design
from yaw_controller.controllers import ControllerInput, ControllerOutput
from yaw_controller.gains import Design
from yaw_controller.reference_model import ReferenceParams

Draw = Callable[[st.SearchStrategy[Any]], Any]


def fuzz(n: int) -> settings:
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


DOC: dict[str, Any] = yaml.safe_load(vp.DEFAULT_VEHICLE_FILE.read_text())
PARAMS = vp.parse(DOC)
FIELDS = [f"{s}.{k}" for s, keys in vp.SCHEMA.items() for k in keys]
ORIGIN = "<vehicle parameters>"
RATES = [2, 4, 5, 8, 10, 20, 25, 40, 50, 100, 125, 200, 250, 400, 500, 625, 1000, 1250, 2000,
         2500, 4000, 5000, 8000, 10000]  # Hz that divide 1e9 ns

finite = st.floats(allow_nan=False, allow_infinity=False)
non_finite = st.sampled_from([math.nan, math.inf, -math.inf])
CHARS = "az09 _.:-/*^µ°é\n"


def strings(alphabet: str = CHARS, min_size: int = 0, max_size: int = 6
            ) -> st.SearchStrategy[str]:
    """Text from an explicit alphabet (st.text would cache a unicode table in .hypothesis/)."""
    return st.lists(st.sampled_from(alphabet), min_size=min_size, max_size=max_size).map(
        "".join)


JUNK: st.SearchStrategy[Any] = st.one_of(
    st.floats(), st.integers(-(2**64), 2**64), strings(), st.none(), st.booleans(),
    st.lists(st.floats(), max_size=2),
    st.dictionaries(strings(max_size=3), st.integers(), max_size=2),
)
NAMES = strings("abcxyz_.:- 0", min_size=1)


def spec_of(path: str) -> vp.Spec:
    section, key = path.split(".")
    return vp.SCHEMA[section][key]


def in_range(spec: vp.Spec) -> st.SearchStrategy[float]:
    if spec.integer:
        return st.integers(int(spec.lo), int(spec.hi)).map(float)
    return st.floats(spec.lo, spec.hi, exclude_min=not spec.lo_inclusive)


def valid_per_schema(path: str, value: object) -> bool:
    """The documented rule: a real number (not bool), finite, integer if so declared, in
    range; the exchange rate must give a whole number of nanoseconds."""
    spec = spec_of(path)
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    x = float(value)
    if not math.isfinite(x) or (spec.integer and x != int(x)) or x > spec.hi:
        return False
    if x < spec.lo or (x == spec.lo and not spec.lo_inclusive):
        return False
    return path != "simulation.exchange_rate" or abs(1e9 / x - round(1e9 / x)) <= 1e-3


def inertia_ok(doc: dict[str, Any]) -> bool:
    """The cross-field rule: each principal moment at most the sum of the other two."""
    try:
        j = [float(doc["body"][k]["value"]) for k in ("inertia_xx", "inertia_yy", "inertia_zz")]
    except (TypeError, ValueError, OverflowError, KeyError):
        return True  # a bad value is reported by its field rule first
    return all(j[i] <= sum(j) - j[i] for i in range(3))


def with_value(path: str, value: object, doc: dict[str, Any] = DOC) -> dict[str, Any]:
    out = copy.deepcopy(doc)
    section, key = path.split(".")
    out[section][key]["value"] = value
    return out


def assert_finite_and_in_range(p: vp.VehicleParams) -> None:
    for path in FIELDS:
        section, key = path.split(".")
        value = getattr(getattr(p, section), key)
        assert valid_per_schema(path, value), (path, value)
    assert math.isfinite(p.body.wheelbase) and p.simulation.dt > 0.0


@st.composite
def valid_params(draw: Draw, min_mu: float = 0.0) -> vp.VehicleParams:
    doc = copy.deepcopy(DOC)
    for path in FIELDS:
        section, key = path.split(".")
        if path == "simulation.exchange_rate":
            value: float = draw(st.sampled_from(RATES))
        elif path == "environment.friction_coefficient":
            value = draw(st.floats(max(min_mu, 1e-300), 2.0))
        else:
            value = draw(st.just(doc[section][key]["value"]) | in_range(spec_of(path)))
        doc[section][key]["value"] = value
    moment = st.floats(10.0, 1e5, exclude_min=True)  # a realisable body (see inertia_ok)
    a, b = draw(moment), draw(moment)
    c = draw(st.floats(max(abs(a - b), math.nextafter(10.0, 11.0)), min(a + b, 1e5)))
    for key, value in zip(("inertia_xx", "inertia_yy", "inertia_zz"),
                          draw(st.permutations([a, b, c])), strict=True):
        doc["body"][key]["value"] = value
    return vp.parse(doc)


# --- vehicle parameter file ------------------------------------------------------------------

def field_values(path: str) -> st.SearchStrategy[object]:
    spec = spec_of(path)
    edges = [spec.lo, spec.hi, -spec.hi, math.nextafter(spec.lo, -math.inf),
             math.nextafter(spec.hi, math.inf), spec.hi * 1e300, 0.0, -0.0, 1e-320]
    return st.one_of(JUNK, in_range(spec), st.floats(spec.lo - 1.0, spec.hi + 1.0),
                     st.sampled_from(edges), st.integers(int(spec.lo) - 2, int(spec.hi) + 2),
                     st.sampled_from([*RATES, 3, 300, 7e3, 1e4 + 1]))


@fuzz(400)
@given(st.sampled_from(FIELDS).flatmap(lambda f: st.tuples(st.just(f), field_values(f))))
def test_parse_one_field_accepts_exactly_the_documented_range(case: tuple[str, object]) -> None:
    path, value = case
    doc = with_value(path, value)
    if valid_per_schema(path, value) and not inertia_ok(doc):
        with pytest.raises(vp.ParameterError, match=r"^body\.inertia_.*: .* exceeds the sum"):
            vp.parse(doc)
    elif valid_per_schema(path, value):
        p = vp.parse(doc)
        section, key = path.split(".")
        got = getattr(getattr(p, section), key)
        assert got == value and type(got) is (int if spec_of(path).integer else float)
        assert_finite_and_in_range(p)
    else:
        with pytest.raises(vp.ParameterError) as info:
            vp.parse(doc)
        assert str(info.value).startswith(f"{path}:"), str(info.value)


@st.composite
def edited_documents(draw: Draw) -> tuple[dict[str, Any], set[str]]:
    """Random edits of the packaged document; also the prefixes an error may start with."""
    doc = copy.deepcopy(DOC)
    allowed = {*FIELDS, *vp.SCHEMA, "schema_version", ORIGIN}
    for _ in range(draw(st.integers(1, 4))):
        section = draw(st.sampled_from(list(vp.SCHEMA)))
        key = draw(st.sampled_from(list(vp.SCHEMA[section])))
        name = draw(NAMES)
        kind = draw(st.sampled_from(["value", "value", "unit", "drop_key", "drop_value",
                                     "drop_section", "extra_top", "extra_key", "extra_field",
                                     "junk_entry", "junk_section", "schema_version"]))
        sec = doc.get(section)
        entry = sec.get(key) if isinstance(sec, dict) else None
        if kind == "value" and isinstance(entry, dict):
            entry["value"] = draw(field_values(f"{section}.{key}"))
        elif kind == "unit" and isinstance(entry, dict):
            entry["unit"] = draw(JUNK | st.sampled_from(["m", "kg", "rad", "1", "N", "Hz", 1]))
        elif kind == "drop_key" and isinstance(sec, dict):
            sec.pop(key, None)
        elif kind == "drop_value" and isinstance(entry, dict):
            entry.pop("value", None)
        elif kind == "drop_section":
            doc.pop(section, None)
        elif kind == "extra_top":
            doc[name] = draw(JUNK)
            allowed.add(name)
        elif kind == "extra_key" and isinstance(sec, dict):
            sec[name] = draw(JUNK)
            allowed.add(f"{section}.{name}")
        elif kind == "extra_field" and isinstance(entry, dict):
            entry[name] = draw(JUNK)
            allowed.add(f"{section}.{key}.{name}")
        elif kind == "junk_entry" and isinstance(sec, dict):
            sec[key] = draw(JUNK)
        elif kind == "junk_section":
            doc[section] = draw(JUNK)
            if isinstance(doc[section], dict):
                allowed.update(f"{section}.{k}" for k in doc[section])
        elif kind == "schema_version":
            doc["schema_version"] = draw(JUNK | st.just(1))
    return doc, allowed


@fuzz(400)
@given(edited_documents())
def test_parse_random_edits_only_named_parameter_errors(case: tuple[dict[str, Any], set[str]]
                                                        ) -> None:
    doc, allowed = case
    try:
        p = vp.parse(doc)
    except vp.ParameterError as exc:
        message = str(exc)
        assert any(message.startswith(f"{prefix}:") for prefix in allowed), message
    else:
        assert_finite_and_in_range(p)


@fuzz(30)
@given(valid_params())
def test_random_valid_documents_give_finite_parameters(p: vp.VehicleParams) -> None:
    assert_finite_and_in_range(p)


@fuzz(50)
@given(JUNK)
def test_parse_non_mapping_document_names_the_origin(document: object) -> None:
    if isinstance(document, dict):
        document = [document]
    with pytest.raises(vp.ParameterError, match=r"^<vehicle parameters>: expected a mapping"):
        vp.parse(document)


@fuzz(400)
@given(st.sampled_from(["mu", "speed"]), field_values("environment.friction_coefficient")
       | field_values("simulation.speed") | st.none())
def test_with_overrides_validates_like_the_file(name: str, value: object) -> None:
    path = {"mu": "environment.friction_coefficient", "speed": "simulation.speed"}[name]
    if value is None or valid_per_schema(path, value):
        p = PARAMS.with_overrides(**{name: value})  # type: ignore[arg-type]
        assert_finite_and_in_range(p)
    else:
        with pytest.raises(vp.ParameterError) as info:
            PARAMS.with_overrides(**{name: value})  # type: ignore[arg-type]
        assert str(info.value).startswith(f"{path}:")


@fuzz(100)
@given(field_values("simulation.exchange_rate"))
@example(300.0)
def test_with_overrides_exchange_rate_same_rule_as_parse(value: object) -> None:
    path = "simulation.exchange_rate"
    if value is None:  # None means "no override"
        assert PARAMS.with_overrides(exchange_rate=None) == PARAMS
    elif valid_per_schema(path, value):
        p = PARAMS.with_overrides(exchange_rate=value)  # type: ignore[arg-type]
        assert p.simulation.exchange_rate == value
    else:
        with pytest.raises(vp.ParameterError, match=f"^{re.escape(path)}:"):
            PARAMS.with_overrides(exchange_rate=value)  # type: ignore[arg-type]


@fuzz(20)
@given(st.sampled_from(FIELDS), st.integers(2**1024, 2**1100) | st.integers(-(2**1100),
                                                                           -(2**1024)))
@example("body.mass", 10**400)
def test_huge_integers_are_parameter_errors(path: str, value: int) -> None:
    with pytest.raises(vp.ParameterError, match=f"^{re.escape(path)}:"):
        vp.parse(with_value(path, value))
    with pytest.raises(vp.ParameterError, match=r"^environment\.friction_coefficient:"):
        PARAMS.with_overrides(mu=value)


@fuzz(20)
@given(st.sampled_from([None, *vp.SCHEMA]), st.integers(-5, 5), NAMES)
@example(None, 1, "foo")
def test_unknown_keys_of_mixed_types_are_parameter_errors(section: str | None, a: int, b: str
                                                          ) -> None:
    doc: dict[Any, Any] = copy.deepcopy(DOC)
    target: dict[Any, Any] = doc if section is None else doc[section]
    target[a] = "x"
    target[f"unknown {b}"] = "y"
    with pytest.raises(vp.ParameterError):
        vp.parse(doc)


# --- tire ------------------------------------------------------------------------------------

TIRES = st.just(PARAMS.tire) | st.builds(
    vp.Tire, *(in_range(vp.SCHEMA["tire"][f.name]) for f in dataclasses.fields(vp.Tire)))
loads = st.floats(-1e7, 0.0) | st.floats(1e-3, 1e7)  # lifted wheel, or a load of 1 mN..10 MN
mus = st.floats(1e-3, 2.0)


@fuzz(500)
@given(TIRES, st.floats(-10.0, 10.0), loads, mus)
def test_lateral_force_finite_bounded_odd(t: vp.Tire, alpha: float, fz: float, mu: float
                                          ) -> None:
    fy = tire.lateral_force(t, alpha, fz, mu)
    assert math.isfinite(fy)
    assert abs(fy) <= mu * max(fz, 0.0) * (1.0 + 1e-9)
    assert tire.lateral_force(t, -alpha, fz, mu) == -fy
    if fz <= 0.0:
        assert fy == 0.0


@fuzz(300)
@given(finite, st.floats(-1e300, 0.0) | st.floats(1e-300, 1e300), mus)
def test_lateral_force_packaged_tire_any_slip_and_load(alpha: float, fz: float, mu: float
                                                       ) -> None:
    """Any slip, loads short of the under/overflow edges (those are tested below)."""
    fy = tire.lateral_force(PARAMS.tire, alpha, fz, mu)
    assert math.isfinite(fy) and abs(fy) <= mu * max(fz, 0.0) * (1.0 + 1e-9)
    assert tire.lateral_force(PARAMS.tire, -alpha, fz, mu) == -fy


@fuzz(300)
@given(TIRES, finite, st.floats(100.0, 1e5), st.floats(0.05, 2.0))
def test_cornering_stiffness_finite_and_is_the_slope_at_zero(t: vp.Tire, fz_any: float,
                                                             fz: float, mu: float) -> None:
    k_any = tire.cornering_stiffness(t, fz_any)
    assert math.isfinite(k_any)
    assert 0.0 <= k_any <= t.cornering_stiffness_factor * t.nominal_load * (1.0 + 1e-12)
    assert fz_any > 0.0 or k_any == 0.0
    k = tire.cornering_stiffness(t, fz)
    h = 1e-8
    slope = (tire.lateral_force(t, h, fz, mu) - tire.lateral_force(t, -h, fz, mu)) / (2 * h)
    assert slope == pytest.approx(k, rel=1e-5)


@fuzz(200)
@given(finite, st.floats(0.0, 1e-300, exclude_min=True), st.floats(0.0, 2.0, exclude_min=True))
@example(0.1, 5e-324, 0.3)
def test_lateral_force_tiny_load_or_mu(alpha: float, fz: float, mu: float) -> None:
    assert math.isfinite(tire.lateral_force(PARAMS.tire, alpha, fz, mu))
    assert math.isfinite(tire.lateral_force(PARAMS.tire, alpha, 1.0, mu))


@fuzz(50)
@given(finite, st.floats(1e307, 1.7e308), st.floats(1.0, 2.0))
@example(0.1, 1e308, 2.0)
def test_lateral_force_huge_load(alpha: float, fz: float, mu: float) -> None:
    assert math.isfinite(tire.lateral_force(PARAMS.tire, alpha, fz, mu))


@fuzz(50)
@given(st.floats(0.0, 1.0), st.floats(1e307, 1.7e308))
@example(0.0, 1e308)
def test_lateral_force_huge_slip_non_negative_curvature(e: float, alpha: float) -> None:
    t = dataclasses.replace(PARAMS.tire, curvature_factor=e)
    assert math.isfinite(tire.lateral_force(t, alpha, 4000.0, 0.7))


# --- steering actuator -----------------------------------------------------------------------

ACTUATORS = st.builds(
    vp.Actuator, *(in_range(vp.SCHEMA["actuator_rear"][f.name])
                   for f in dataclasses.fields(vp.Actuator)))


@fuzz(500)
@given(ACTUATORS, st.floats(1e-4, 1.0), st.floats(0.0, 1.0), st.floats(allow_nan=False))
def test_actuator_stays_in_range_and_rate_limit(a: vp.Actuator, dt: float, where: float,
                                                command: float) -> None:
    step = ActuatorStep.create(a, dt)
    angle = (2.0 * where - 1.0) * a.max_angle
    # ±inf acts as a huge command; NaN would give NaN: the corner module rejects it first.
    new = step.advance(angle, command)
    assert math.isfinite(new) and abs(new) <= a.max_angle
    assert abs(new - angle) <= a.max_rate * dt * (1.0 + 1e-12) + 1e-15
    target = max(-a.max_angle, min(a.max_angle, command))
    lo, hi = sorted((angle, target))
    assert lo - 1e-12 <= new <= hi + 1e-12  # moves towards the command, never past it


# --- corner module ---------------------------------------------------------------------------

def draw_state(draw: Draw, params: vp.VehicleParams) -> State:
    x0 = initial_state(params)

    def near(v: float, bound: float) -> float:
        offset: float = draw(st.floats(-bound, bound))
        return v + offset

    return (near(x0[0], 1e4), near(x0[1], 1e3), near(x0[2], 0.3),
            near(0.0, 0.5), near(0.0, 0.5), near(0.0, 0.5),
            draw(st.floats(1.0, 60.0)), near(0.0, 3.0), near(0.0, 3.0),
            near(0.0, 3.0), near(0.0, 3.0), near(0.0, 3.0))


COMMANDS = st.none() | finite | non_finite | st.floats(-2.0, 2.0) | st.sampled_from(
    [1e308, -1e308, 0.0873, -0.0873, 0.6109, -0.6109, math.nextafter(0.0873, 1.0), 5e-324])


@st.composite
def corner_runs(draw: Draw) -> tuple[vp.VehicleParams, Corner, list[tuple[float | None, State]]]:
    params = draw(st.just(PARAMS) | valid_params(min_mu=1e-3))
    corner = draw(st.sampled_from(CORNERS))
    n = draw(st.integers(1, 25))
    return params, corner, [(draw(COMMANDS), draw_state(draw, params)) for _ in range(n)]


@fuzz(150)
@given(corner_runs())
def test_corner_module_reports_finite_and_validates_commands(
        run: tuple[vp.VehicleParams, Corner, list[tuple[float | None, State]]]) -> None:
    params, corner, steps = run
    module = CornerModule(params, corner)
    actuator = params.actuator_front if corner.is_front else params.actuator_rear
    dt = params.simulation.dt
    rejected = saturated = 0
    for k, (command, x) in enumerate(steps):
        before = module.command
        if command is not None:
            module.set_command(command)
            if not math.isfinite(command):
                rejected += 1
                assert module.command == before
            elif abs(command) > actuator.max_angle:
                saturated += 1
                assert module.command == math.copysign(actuator.max_angle, command)
            else:
                assert module.command == command
        assert (module.rejected_commands, module.saturated_commands) == (rejected, saturated)
        previous = module.angle
        report = module.step(to_wire(k, x))
        assert report.step == k
        values = (report.steer_angle, report.steer_rate, report.normal_force,
                  report.lateral_force)
        assert all(math.isfinite(v) for v in values), report
        assert abs(report.steer_angle) <= actuator.max_angle
        assert abs(report.steer_angle - previous) <= actuator.max_rate * dt * (1 + 1e-9) + 1e-15
        assert report.normal_force >= 0.0
        mu = params.environment.friction_coefficient
        assert abs(report.lateral_force) <= mu * report.normal_force * (1.0 + 1e-9)


# --- chassis ---------------------------------------------------------------------------------

WHEEL_LOADS = st.builds(WheelLoad, st.floats(-0.6, 0.6), st.floats(0.0, 2e4),
                        st.floats(-1e4, 1e4))


@st.composite
def realisable(draw: Draw, p: vp.VehicleParams) -> vp.VehicleParams:
    """Principal moments as a real body has them: each at most the sum of the other two."""
    moment = st.floats(10.0, 1e5, exclude_min=True)
    a, b = draw(moment), draw(moment)
    c = draw(st.floats(max(abs(a - b), math.nextafter(10.0, 11.0)), min(a + b, 1e5)))
    jx, jy, jz = draw(st.permutations([a, b, c]))
    return dataclasses.replace(p, body=dataclasses.replace(
        p.body, inertia_xx=jx, inertia_yy=jy, inertia_zz=jz))


@st.composite
def chassis_cases(draw: Draw) -> tuple[vp.VehicleParams, State, list[WheelLoad], int]:
    params = draw(st.just(PARAMS) | valid_params().flatmap(realisable))
    loads_ = draw(st.lists(WHEEL_LOADS, min_size=4, max_size=4))
    return params, draw_state(draw, params), loads_, draw(st.integers(1, 4))


@fuzz(200)
@given(chassis_cases())
def test_chassis_derivative_and_step_finite(
        case: tuple[vp.VehicleParams, State, list[WheelLoad], int]) -> None:
    params, x, loads_, substeps = case
    model = ChassisModel(params)
    xdot = model.derivative(x, loads_)
    assert len(xdot) == 12 and all(math.isfinite(v) for v in xdot), xdot
    assert xdot[6] == 0.0  # constant forward speed
    x1 = model.step(x, loads_, params.simulation.dt, substeps)
    assert all(math.isfinite(v) for v in x1), x1
    assert x1[6] == x[6]
    assert all(math.isfinite(v) for v in model.specific_force(x, loads_))


@fuzz(30)
@given(st.floats(2e4, 1e5), st.sampled_from([2, 4, 5]))
@example(40213.0, 2)
def test_unrealisable_inertia_is_refused(jz: float, rate: int) -> None:
    """Once found by fuzzing: Jz > Jx + Jy was accepted and the chassis step then blew up."""
    with pytest.raises(vp.ParameterError, match=r"^body\.inertia_zz: .* exceeds the sum"):
        vp.parse(with_value("simulation.exchange_rate", rate,
                            with_value("body.inertia_zz", jz)))


# --- yaw controllers -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def gains() -> Design:
    return design.design(PARAMS)


def run_controller(c: controllers.YawController, inputs: list[ControllerInput]
                   ) -> list[ControllerOutput]:
    return [c.step(inp) for inp in inputs]


def inputs_of(values: st.SearchStrategy[float], n: int = 40
              ) -> st.SearchStrategy[list[ControllerInput]]:
    row = st.tuples(values, values, values)
    return st.lists(row, min_size=1, max_size=n).map(
        lambda rows: [ControllerInput(k, *r) for k, r in enumerate(rows)])


MAX_ANGLES = st.just(PARAMS.actuator_rear.max_angle) | st.floats(1e-6, 1.2)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy overflow / NaN
@fuzz(150)
@given(st.sampled_from(["p", "lqg"]), MAX_ANGLES, inputs_of(finite),
       st.none() | st.tuples(st.integers(0, 40), st.floats(-1.2, 1.2)))
def test_controller_any_finite_input_bounded_command(gains: Design, name: str, max_angle: float,
                                                     inputs: list[ControllerInput],
                                                     handover: tuple[int, float] | None) -> None:
    c = controllers.create(name, gains, max_angle=max_angle)
    for inp in inputs:
        if handover is not None and inp.step == handover[0]:
            c.handover(handover[1])
        out = c.step(inp)
        assert out.step == inp.step
        assert math.isfinite(out.rear_command) and abs(out.rear_command) <= max_angle


@fuzz(150)
@given(st.sampled_from(["p", "lqg"]), MAX_ANGLES,
       st.lists(st.tuples(st.floats(-3.0, 3.0), st.floats(-0.7, 0.7), st.floats(-0.1, 0.1)),
                min_size=1, max_size=200))
def test_controller_physical_inputs_all_outputs_finite(gains: Design, name: str,
                                                       max_angle: float,
                                                       rows: list[tuple[float, float, float]]
                                                       ) -> None:
    c = controllers.create(name, gains, max_angle=max_angle)
    for k, (r, front, rear) in enumerate(rows):
        out = c.step(ControllerInput(k, r, front, rear))
        assert math.isfinite(out.yaw_rate_desired)
        assert out.yaw_rate_error == r - out.yaw_rate_desired
        assert abs(out.rear_command) <= max_angle
        if name == "p":
            law = gains.p_gain * out.yaw_rate_error
            assert out.rear_command == max(-max_angle, min(max_angle, law))
            assert out.beta_estimate is None
        else:
            assert out.beta_estimate is not None and math.isfinite(out.beta_estimate)


BAD_INPUTS = st.tuples(st.sampled_from(["p", "lqg"]), st.integers(0, 2), non_finite)


def one_bad_input(field: int, bad: float, n: int = 6) -> list[ControllerInput]:
    values = [0.0, 0.0, 0.0]
    values[field] = bad
    return [ControllerInput(0, *values)] + [ControllerInput(k, 0.0, 0.0, 0.0)
                                            for k in range(1, n)]


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy overflow / NaN
@fuzz(30)
@given(BAD_INPUTS)
def test_controller_non_finite_input_keeps_the_command_bounded(gains: Design,
                                                               case: tuple[str, int, float]
                                                               ) -> None:
    """The node drops non-finite inputs before the core; the core's clamp still bounds the
    command: the core skips a non-finite input and repeats its last command."""
    name, field, bad = case
    m = PARAMS.actuator_rear.max_angle
    for out in run_controller(controllers.create(name, gains, max_angle=m),
                              one_bad_input(field, bad)):
        assert math.isfinite(out.rear_command) and abs(out.rear_command) <= m


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy overflow / NaN
@fuzz(30)
@given(BAD_INPUTS)
@example(("lqg", 0, math.nan))
def test_controller_recovers_after_one_non_finite_input(gains: Design,
                                                        case: tuple[str, int, float]) -> None:
    name, field, bad = case
    outs = run_controller(controllers.create(name, gains, max_angle=0.0873),
                          one_bad_input(field, bad))
    for out in outs[2:]:
        assert math.isfinite(out.yaw_rate_desired) and math.isfinite(out.yaw_rate_error)
        assert out.beta_estimate is None or math.isfinite(out.beta_estimate)
        assert abs(out.rear_command) < 0.0873


@fuzz(20)
@given(st.sampled_from(["p", "lqg"]), st.floats(max_value=0.0) | non_finite)
@example("p", math.nan)
def test_controller_rejects_bad_max_angle(gains: Design, name: str, max_angle: float) -> None:
    with pytest.raises(ValueError, match="max_angle"):
        controllers.create(name, gains, max_angle=max_angle)


# --- driver manoeuvres and reference model ---------------------------------------------------

def amplitude(m: object) -> float:
    """The largest ``amplitude`` of a manoeuvre or of the manoeuvres it is built from."""
    if not dataclasses.is_dataclass(m):
        return 0.0
    own = getattr(m, "amplitude", 0.0)
    return max([own, *(amplitude(getattr(m, f.name)) for f in dataclasses.fields(m))])


@fuzz(300)
@given(st.sampled_from(sorted(manoeuvres.SCENARIOS)), finite)
def test_manoeuvres_finite_for_any_time(name: str, t: float) -> None:
    m = manoeuvres.get(name)
    delta = m.front_steer(t)
    assert math.isfinite(delta)
    assert abs(delta) <= amplitude(m)
    if t <= getattr(m, "start", 0.0):  # every run starts straight
        assert delta == 0.0


positive = st.floats(min_value=0.0, exclude_min=True, allow_infinity=False)
bad_number = st.floats(max_value=0.0) | non_finite


@fuzz(300)
@given(positive | bad_number, positive | bad_number)
def test_reference_params_validation(kr: float, tau_r: float) -> None:
    kr_ok, tau_ok = (math.isfinite(v) and v > 0.0 for v in (kr, tau_r))
    if kr_ok and tau_ok:
        assert ReferenceParams(kr, tau_r) == ReferenceParams(kr=kr, tau_r=tau_r)
        return
    with pytest.raises(ValueError, match="^kr:" if not kr_ok else "^tau_r:"):
        ReferenceParams(kr, tau_r)


@fuzz(20)
@given(strings(max_size=3) | st.none() | st.lists(st.integers(), max_size=1))
@example("8")
def test_reference_params_non_numbers_are_value_errors(value: object) -> None:
    with pytest.raises(ValueError, match=r"^kr:"):
        ReferenceParams(kr=value)  # type: ignore[arg-type]
