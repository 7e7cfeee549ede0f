"""Closed-loop driver and cone courses: ISO layouts by hand, footprint hits, the driver on a
straight line and a circle, ISO 3888-1 clean and hit, find-max-speed, bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from acm_vehicle_model.exchange import ChassisState
from acm_vehicle_model.params import ParameterError, load
from acm_vehicle_sim.cli.main import main
from acm_vehicle_sim.engine.inprocess import RunConfig
from acm_vehicle_sim.studies.course_runs import find_max_speed, run_at
from driver_scenarios import manoeuvres
from driver_scenarios.closed_loop import footprint
from driver_scenarios.courses import (
    CONE_RADIUS,
    Course,
    Footprint,
    cones_hit,
    iso3888_1,
    iso3888_2,
    load_course,
    parse_course,
)
from driver_scenarios.path_driver import PathDriver, load_driver, parse_driver

B = 1.804  # the V70's width [m]


def test_iso3888_1_layout_by_hand() -> None:
    c = iso3888_1(B, start=0.0)
    a, b, e = c.gates
    assert (a.width, b.width, e.width) == pytest.approx((2.2344, 2.4148, 2.5952))
    assert (a.x, a.length, b.x, b.length, e.x, e.length) == (0, 15, 45, 25, 95, 15)
    assert c.length == 125.0
    # lane 2's right edge 3.5 m left of lane 1's centre; lane 3's right edge = lane 1's
    assert b.y - b.width / 2 == pytest.approx(3.5)
    assert e.y - e.width / 2 == pytest.approx(-a.width / 2)
    # cones: start/middle/end of each lane, centres one radius outside the edge
    assert c.cones.shape == (18, 2)
    assert c.cones[0] == pytest.approx((0.0, 2.2344 / 2 + CONE_RADIUS))
    assert c.cones[1] == pytest.approx((0.0, -2.2344 / 2 - CONE_RADIUS))
    assert c.cones[7] == pytest.approx((45.0, 3.5 - CONE_RADIUS))


def test_iso3888_2_layout_by_hand() -> None:
    c = iso3888_2(B, start=0.0)
    a, b, e = c.gates
    assert (a.width, b.width, e.width) == pytest.approx((2.2344, 2.804, 3.0))
    assert (a.x, a.length, b.x, b.length, e.x, e.length) == (0, 12, 25.5, 11, 49, 12)
    assert c.length == 61.0 and e.x + e.length == 61.0
    assert (b.y - b.width / 2) - (a.y + a.width / 2) == pytest.approx(1.0)  # the 1 m gap
    assert e.y - e.width / 2 == pytest.approx(-a.width / 2)


def test_footprint_touching_and_missing_a_cone_by_one_centimetre() -> None:
    # binary-exact values: radius 0.125 m, the left edge 0.875 m from the CG
    course = Course("one", np.array([[0.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0]]), 0.125)
    fp = Footprint(front=2.0, rear=1.0, half_width=0.875)
    # cone one radius beside the left edge: touches; 1 cm further: misses
    for y, hit in ((-1.0, True), (-1.01, False), (-1.0 + 1e-3, True)):
        assert bool(cones_hit(course, fp, np.array([0.0]), np.array([y]),
                              np.array([0.0]))[0]) is hit
    # ahead of the front edge; rotated by 90 degrees the front points +y
    assert cones_hit(course, fp, np.array([-2.125]), np.array([0.0]), np.array([0.0]))[0]
    assert not cones_hit(course, fp, np.array([-2.135]), np.array([0.0]), np.array([0.0]))[0]
    assert cones_hit(course, fp, np.array([0.0]), np.array([-2.125]),
                     np.array([math.pi / 2]))[0]
    assert not cones_hit(course, fp, np.array([0.0]), np.array([-2.135]),
                         np.array([math.pi / 2]))[0]


def _state(x: float, y: float, yaw: float, v: float) -> ChassisState:
    return ChassisState(0, (x, y, 0.5), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)),
                        (v, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_pure_pursuit_by_hand() -> None:
    d = PathDriver(np.array([[0.0, 0.0], [100.0, 0.0]]), 2.763, load_driver())
    assert d.steer(_state(10.0, 0.0, 0.0, 20.0)) == 0.0
    # 1 m left of the line at 20 m/s: L_d = 10 m, goal (10, -1) in body axes
    expected = math.atan(2.763 * 2 * -1.0 / (100.0 + 1.0))
    assert d.steer(_state(10.0, 1.0, 0.0, 20.0)) == pytest.approx(expected, rel=1e-12)
    # heading across the line at 4 m/s: L_d = 4 m, goal (0, -4): atan(-1.38) saturates
    assert d.steer(_state(10.0, 0.0, math.pi / 2, 4.0)) == -d.params.max_steer


def _params(mu: float = 0.9, speed_kmh: float = 60.0):  # type: ignore[no-untyped-def]
    return load().with_overrides(mu=mu, speed=speed_kmh / 3.6)


def _closed(tmp_path: Path, course: str) -> manoeuvres.Manoeuvre:
    f = tmp_path / "course.yaml"
    f.write_text(course)
    return manoeuvres.get("iso3888_1").__class__("course", "", 10.0, course_file=str(f))


def test_driver_follows_a_straight_line_and_a_circle(tmp_path: Path) -> None:
    from acm_vehicle_sim.engine.inprocess import simulate

    line = "centre_line: [[-10, 0.5], [300, 0.5]]\n"  # 0.5 m to the left of the start
    r = simulate(RunConfig(_params(), _closed(tmp_path, line), 6.0))
    assert abs(r.series[-1, 2] - 0.5) < 0.01  # Y converged to the line
    radius = 60.0
    pts = [[-10.0, 0.0]] + [[radius * math.sin(a), radius * (1 - math.cos(a))]
                           for a in np.linspace(0.0, 1.5 * math.pi, 400)]
    circle = "centre_line: " + str(pts) + "\n"
    r = simulate(RunConfig(_params(speed_kmh=40.0), _closed(tmp_path, circle), 12.0))
    x, y = r.series[-200:, 1], r.series[-200:, 2]  # the last second, steady state
    error = np.hypot(x, y - radius) - radius
    assert np.max(np.abs(error)) < 0.15


def test_iso3888_1_clean_at_moderate_speed_hit_at_absurd_speed() -> None:
    config = RunConfig(_params(), manoeuvres.get("iso3888_1"), 1.0)
    clean = run_at(config, 50.0)
    assert clean.cones_hit == 0 and clean.gates_missed == 0
    assert 1.0 < clean.peak_lateral_acceleration < 9.0
    assert run_at(config, 150.0).cones_hit > 0


def test_find_max_speed_within_the_range_and_reproducible() -> None:
    config = RunConfig(_params(), manoeuvres.get("iso3888_2"), 1.0)
    first = find_max_speed(config, 30.0, 70.0)
    again = find_max_speed(config, 30.0, 70.0)
    assert first.speed_kmh is not None and 30.0 <= first.speed_kmh <= 70.0
    assert first.speed_kmh == again.speed_kmh
    assert first.runs[-1].speed_kmh - first.speed_kmh <= 0.5 or first.speed_kmh == 70.0


@pytest.mark.parametrize(("text", "named"), [
    ("gates: [{x: 0, length: 10, y: 0, width: 2}, {x: 5, length: 10, y: 3, width: 2}]",
     "gates[1].x"),
    ("gates: [{x: 0, length: 10, y: 0, width: 0}]", "gates[0].width"),
    ("gates: [{x: 0, length: 10, y: 0, width: 2}]\ncolour: red", "unknown key 'colour'"),
    ("centre_line: [[0, 0]]", "centre_line"),
    ("centre_line: [[0, 0], [0, 0]]", "centre_line"),
    ("cone_radius: -1\ncentre_line: [[0, 0], [1, 0]]", "cone_radius"),
])
def test_bad_course_is_named(text: str, named: str) -> None:
    import yaml

    with pytest.raises(ParameterError, match=named.replace("[", r"\[").replace("]", r"\]")):
        parse_course(yaml.safe_load(text), "c.yaml")


def test_bad_driver_file_is_named() -> None:
    with pytest.raises(ParameterError, match="preview_time"):
        parse_driver({"preview_time": {"value": -1, "unit": "s"},
                      "min_lookahead": {"value": 4, "unit": "m"},
                      "max_steer": {"value": 0.5, "unit": "rad"}})


@pytest.mark.parametrize(("argv", "named"), [
    (["--course", "BAD"], "gates[1].x"),
    (["--find-max-speed", "5:500"], "--find-max-speed"),
    (["--find-max-speed", "a:b"], "--find-max-speed"),
])
def test_cli_bad_input_one_line_exit_2(argv: list[str], named: str, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("gates: [{x: 0, length: 10, y: 0, width: 2}, "
                   "{x: 5, length: 10, y: 3, width: 2}]\n")
    argv = [str(bad) if a == "BAD" else a for a in argv]
    assert main(["simulate", "iso3888_1", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0] and "Traceback" not in err[0]


def test_footprint_of_the_v70() -> None:
    fp = footprint(load())
    assert fp.front + fp.rear == pytest.approx(4.710, abs=1e-3) and fp.half_width == 0.902


@pytest.mark.parametrize("loader", [load_course, load_driver])
@pytest.mark.parametrize(("content", "named"), [
    (None, "cannot read"),
    (b"gates: [unclosed\n", "not valid YAML"),
    (b"\xff\xfe centre_line", "not a UTF-8 text file"),
    (b"[" * 100_000, "nested too deeply"),
    (b"#" * 1_000_001, "1000001 bytes"),
])
def test_course_and_driver_files_are_read_like_the_vehicle_file(
        loader: object, content: bytes | None, named: str, tmp_path: Path) -> None:
    """One reader (``params.read_yaml``) for every parameter file: one line naming the file,
    what it is and why."""
    f = tmp_path / "file.yaml"
    if content is not None:
        f.write_bytes(content)
    with pytest.raises(ParameterError) as info:
        loader(f)  # type: ignore[operator]
    what = "course file" if loader is load_course else "driver file"
    message = str(info.value)
    assert message.startswith(f"{f}: ") and named in message and what in message
    assert "\n" not in message


def test_find_max_speed_scans_past_a_hit_at_walking_pace(monkeypatch: pytest.MonkeyPatch) -> None:
    """A car that clips a cone at 10 km/h, runs clean from 12 to 51.2 km/h and hits above:
    the scan brackets 50..60 after the first clean speed and the bisection ends at 51.2."""
    from acm_vehicle_sim.studies import course_runs

    def fake(config: object, v: float, run: object = None) -> course_runs.CourseMetrics:
        hit = int(v < 12.0 or v > 51.2)
        return course_runs.CourseMetrics(v, hit, (4,) if hit else (), 0, 1.0, np.zeros((1, 3)))

    monkeypatch.setattr(course_runs, "run_at", fake)
    found = course_runs.find_max_speed(None, 10.0, 150.0)  # type: ignore[arg-type]
    assert found.speed_kmh is not None and 50.7 <= found.speed_kmh <= 51.2
    assert [r.speed_kmh for r in found.runs][:7] == [10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 55.0]
    monkeypatch.setattr(course_runs, "run_at", lambda c, v, r=None: fake(c, 0.0))
    assert course_runs.find_max_speed(None, 10.0, 150.0).speed_kmh is None  # type: ignore[arg-type]
