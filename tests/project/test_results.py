"""docs/results.md against the code: one row of each of its tables recomputed in-process and
compared with the row as the page prints it (parsed from the page, so an edited number fails).

The graph tables (`acm-sim demo`, the nonlinear rows of `acm-sim evaluate`) are recomputed
in-process: the page states that the graph gives the in-process digests. The multibody tables
take the multibody plant; their rows are the cheapest whole rows (one report card case, ~10 s).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from acm_vehicle_model.metrics import evaluation_metrics
from acm_vehicle_model.params import load
from acm_vehicle_model.results import RunResult, yaw_rate_desired
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from acm_vehicle_sim.engine.linear import simulate_linear
from acm_vehicle_sim.studies import report_card
from acm_vehicle_sim.studies.evaluation import plant_comparison
from driver_scenarios import manoeuvres
from yaw_controller.design import design
from yaw_controller.linearize import linearize

DOC = Path(__file__).resolve().parents[2] / "docs" / "results.md"
NUMBER = re.compile(r"[-−]?\d+(?:\.\d+)?")


def section(heading: str) -> str:
    """The text of results.md under ``## heading`` (up to the next ``## ``)."""
    text = DOC.read_text()
    start = text.index(f"\n## {heading}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end >= 0 else len(text)]


def table_lines(heading: str, caption: str | None = None) -> list[str]:
    """The lines of the first table under ``heading``, or of the first one after the line
    starting with ``caption``, as printed (header and rule left out)."""
    text = section(heading)
    if caption is not None:
        text = text[text.index("\n" + caption):]
    lines = text[text.index("\n|") + 1:].split("\n")[2:]
    end = next((i for i, line in enumerate(lines) if not line.startswith("|")), len(lines))
    return lines[:end]


def table(heading: str, caption: str | None = None) -> list[list[str]]:
    """The rows of that table, cells stripped."""
    return [[cell.strip() for cell in line.strip("|").split("|")]
            for line in table_lines(heading, caption)]


def row(rows: list[list[str]], *keys: str) -> list[str]:
    """The one row whose first cells are ``keys``."""
    (found,) = [r for r in rows if r[:len(keys)] == list(keys)]
    return found


def values(cell: str) -> list[tuple[float, int] | None]:
    """The number of each part of a cell (" / " or ", " separated) with its decimal places;
    None for a part without one ("–")."""
    out: list[tuple[float, int] | None] = []
    for part in re.split(r" / |, ", cell):
        match = NUMBER.search(part)
        if match is None:
            out.append(None)
            continue
        text = match.group().replace("−", "-")
        out.append((float(text), len(text.split(".")[1]) if "." in text else 0))
    return out


def check(cell: str, *computed: float) -> None:
    """Each number the cell prints is ``computed`` rounded to the cell's digits; "–" where
    the computed value is NaN. Some were rounded by hand from a command's output, which prints
    one digit more (`demo`'s 1.295 is the page's 1.30, `evaluate`'s 0.0485 its 0.049): half a
    unit of that digit more is allowed."""
    printed = values(cell)
    assert len(printed) == len(computed), (cell, computed)
    for shown, value in zip(printed, computed, strict=True):
        if shown is None:
            assert math.isnan(value), (cell, value)
        else:
            assert abs(value - shown[0]) <= 0.55 * 10.0 ** -shown[1] + 1e-9, (cell, value)


LANE_CHANGE = manoeuvres.get("lane_change")


def lane_change(mu: float, controller: str | None = None, **kwargs: Any) -> RunResult:
    """``acm-sim simulate lane_change --mu MU --controller C`` (what `demo` runs, in-process)."""
    params = load().with_overrides(mu=mu)
    return simulate(RunConfig(params, LANE_CHANGE, LANE_CHANGE.duration, controller=controller,
                              **kwargs))


def test_every_table_names_its_command_and_commit() -> None:
    text = DOC.read_text()
    assert text.startswith("# ") and "Back to the [README](../README.md)" in text
    for part in text.split("\n## ")[1:]:
        if "\n|" in part:
            assert re.search(r"Command: `(acm-sim|bag-tools) [^`]+`", part), part[:60]
            assert re.search(r"measured at commit `[0-9a-f]{7,40}`", part), part[:60]


def test_demo_table_is_the_in_process_lane_change() -> None:
    """Every row of `acm-sim demo`'s table (dry and ice; two in-process runs, < 1 s)."""
    rows = table("The lane change on dry road and on ice")
    for column, mu in ((1, 0.7), (2, 0.07)):
        summary = lane_change(mu).summarize()
        check(row(rows, "front steer peak")[column], summary["front_steer_peak_deg"])
        check(row(rows, "yaw-rate peak")[column], summary["yaw_rate_peak_deg_s"])
        check(row(rows, "body slip peak")[column], summary["beta_peak_deg"])
        check(row(rows, "lateral offset (final Y)")[column], summary["lateral_offset_m"])
        use, demand = summary["friction_use_peak"], summary["linear_demand_peak"]
        check(row(rows, "friction use front / rear")[column], use["front"], use["rear"])
        cell = row(rows, "linear demand front / rear")[column].split("(")[0]
        check(cell, demand["front"], demand["rear"])
        digest = re.search(r"`([0-9a-f]+)…`", row(rows, "digest")[column])
        assert digest is not None and summary["digest"].startswith(digest.group(1))
    kr = re.search(r"steady-state yaw-rate gain \*\*([\d.]+) 1/s\*\*", section(
        "The lane change on dry road and on ice"))
    assert kr is not None
    step = manoeuvres.get("step_steer")
    gain = simulate(RunConfig(load(), step, step.duration)).summarize()["steady_state_yaw_gain"]
    check(kr.group(1), gain)


def test_evaluation_rows_of_p_on_ice() -> None:
    """`acm-sim evaluate`, P on ice: the nonlinear row (in-process, the graph's digest) and the
    linear row, each with its μ 0.7 reference path (four runs, ~2 s)."""
    rows = table("Evaluation (thesis section 7.4)")
    params = load()
    gains = design(params, with_hinf=True)  # as `acm-sim evaluate` designs them
    keys = ("yaw_rate_peak_deg_s", "yaw_rate_error_rms_deg_s", "beta_peak_deg",
            "rear_steer_peak_deg", "path_deviation_max_m", "final_y_m")
    reference = lane_change(0.7, design=gains)
    nonlinear = lane_change(0.07, "p", design=gains).evaluation(reference)
    for cell, key in zip(row(rows, "nonlinear (graph)", "0.07", "p")[3:], keys, strict=True):
        check(cell, nonlinear[key])

    def linear(mu: float, controller: str | None) -> Any:
        config = RunConfig(params.with_overrides(mu=mu), LANE_CHANGE, LANE_CHANGE.duration,
                           controller=controller, design=gains)
        return simulate_linear(config, linearize(config.params))

    ref, run = linear(0.7, None), linear(0.07, "p")
    front = np.array([LANE_CHANGE.front_steer(t) for t in run.t])
    r_des = yaw_rate_desired(run.t, front, gains.reference)
    lin = evaluation_metrics(run.yaw_rate, r_des, run.beta, run.rear, run.rear, run.x, run.y,
                             (ref.x, ref.y))
    for cell, key in zip(row(rows, "linear", "0.07", "p")[3:], keys, strict=True):
        check(cell, lin[key])


def test_multibody_comparison_row_on_ice() -> None:
    """`acm-sim evaluate --plant multibody`'s comparison table, the multibody plant on ice
    (one multibody lane change, ~1 s)."""
    (computed,) = plant_comparison({"multibody": [lane_change(0.07, plant="multibody")]})
    cells = row(table("The multibody plant"), "multibody", "0.07")[2:]
    for cell, key in zip(cells[:4], ("yaw_rate_peak_deg_s", "beta_peak_deg", "roll_peak_deg",
                                     "final_y_m"), strict=True):
        check(cell, computed[key])
    check(cells[4], computed["load_transfer_front"], computed["load_transfer_rear"])
    check(cells[5], computed["friction_use_front"], computed["friction_use_rear"])


# The leaderboard's tests (the report card runs only these where no report card row is checked).
BOARD_TESTS = tuple(dict.fromkeys(test for test, *_ in report_card.BOARD))
_CARDS: dict[tuple[str, float, str | None], tuple[dict[str, Any], str]] = {}


@pytest.fixture(scope="module")
def card(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """The report card of one (plant, μ, controller), in-process as `acm-sim report-card`
    runs it: its verdicts by test and its report.md (one card per case in this module)."""
    def get(plant: str, mu: float, controller: str | None,
            tests: Sequence[str] | None = None) -> tuple[dict[str, Any], str]:
        key = (plant, mu, controller)
        if key not in _CARDS:
            out = tmp_path_factory.mktemp(f"card_{plant}_{mu:g}_{controller}")
            report_card.report_card(out, plants=[plant], controllers=[controller], mus=[mu],
                                    tests=tests)
            verdicts = json.loads((out / "report_card.json").read_text())
            _CARDS[key] = ({v["test"]: v for v in verdicts}, (out / "report.md").read_text())
        return _CARDS[key]
    return get


@pytest.mark.slow
def test_report_card_row_dry_without_control(card: Any) -> None:
    """`acm-sim report-card --mu 0.9,0.07`, μ 0.9 without control: every test (~4 s)."""
    verdicts, _ = card("simple", 0.9, None)

    def v(test: str, key: str) -> float:
        value = verdicts[test]["values"][key]
        return math.nan if value is None else float(value)

    cells = row(table("Report card (standard tests)"), "0.9", "none")[2:]
    assert cells[0].startswith("**fail**") == (verdicts["sine_with_dwell"]["passed"] is False)
    check(cells[0], v("sine_with_dwell", "a_hw_deg"), v("sine_with_dwell", "first_failure_hw_deg"))
    check(cells[1], v("iso7401_step", "response_time_s"))
    check(cells[2], v("iso7401_frequency", "phase_1hz_deg"))
    check(cells[3], v("iso4138", "understeer_gradient_deg_g"))
    check(cells[4], v("iso3888_1", "max_speed_kmh"), v("iso3888_2", "max_speed_kmh"))
    for cell, test in zip(cells[5:], ("side_wind", "side_wind_driven"), strict=True):
        check(cell, v(test, "yaw_rate_peak_deg_s"), v(test, "lateral_drift_m"))


# The leaderboard's rows are report.md's own lines: compared as printed. The multibody rows need
# the multibody plant for every test (no in-process equivalent to fall back on): one whole row
# of its table, the cheapest (~10 s).
@pytest.mark.parametrize(("plant", "mu", "controller", "caption"), [
    ("simple", 0.9, None, "Simple plant, μ 0.9:"),
    ("simple", 0.07, "p", "Simple plant, μ 0.07:"),
    ("multibody", 0.07, "p", "Multibody plant, μ 0.07:"),
])
@pytest.mark.slow
def test_leaderboard_row(card: Any, plant: str, mu: float, controller: str | None,
                         caption: str) -> None:
    tests = None if (plant, mu, controller) == ("simple", 0.9, None) else BOARD_TESTS
    _, report = card(plant, mu, controller, tests)
    name = controller or "none"
    (printed,) = [ln for ln in table_lines("Leaderboard", caption)
                  if ln.startswith(f"| {name} |")]
    board = report[report.index("## Leaderboard"):]
    (computed,) = [ln for ln in board.split("\n") if ln.startswith(f"| {name} |")]
    assert computed == printed
