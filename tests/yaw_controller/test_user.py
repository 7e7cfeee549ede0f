"""The slot for the user's own controller (yaw_controller/user.py), in-process: the host's
bookkeeping (Ψ̇des, saturation, bumpless handover), its isolation of a step that raises,
returns NaN or garbage, or overruns its budget, and the command line's refusals."""

from __future__ import annotations

import math
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from acm_vehicle_model.params import load
from acm_vehicle_sim.engine.inprocess import RunConfig, Swap, simulate
from driver_scenarios.manoeuvres import get
from tests import user_toys
from tests.helpers import acm_sim
from yaw_controller.controllers import ControllerInput, PController
from yaw_controller.design import design
from yaw_controller.gains import Design
from yaw_controller.step_watchdog import BLOCK_LIMIT, RERAISE_PERIOD, Watchdog
from yaw_controller.user import HOLD_TIME, UserController, UserControllerError, host, node_name

PI = "examples.pi_yaw:PiYawRate"
TOYS = "tests.user_toys"
ICE = load(None).with_overrides(mu=0.07)


@pytest.fixture(scope="module")
def gains() -> Design:
    return design(ICE)


def make(name: str, gains: Design, **kw: float) -> UserController:
    return host(name, gains, ICE, max_angle=ICE.actuator_rear.max_angle, **kw)


def inputs(steps: int, seed: int = 1) -> list[ControllerInput]:
    rng = np.random.default_rng(seed)
    return [ControllerInput(k, float(r), float(f), float(a)) for k, (r, f, a) in
            enumerate(rng.normal(0.0, [0.02, 0.003, 0.001], size=(steps, 3)))]


def config(controller: str | None, gains: Design, **kw: object) -> RunConfig:
    return RunConfig(ICE, get("lane_change"), 10.0, controller=controller, design=gains,
                     **kw)  # type: ignore[arg-type]


def test_the_host_computes_the_reference_and_error_as_the_built_in_laws(gains: Design) -> None:
    p, hosted = PController(gains, max_angle=0.0873), make(f"{TOYS}:Misbehaving", gains)
    for inp in inputs(350):
        a, b = p.step(inp), hosted.step(inp)
        assert (a.yaw_rate_desired, a.yaw_rate_error) == (b.yaw_rate_desired, b.yaw_rate_error)
        assert b.rear_command == pytest.approx(a.rear_command, abs=1e-15)  # the same P law
        assert b.front_correction == 0.0  # returned from step 300 on, but not declared
    assert hosted.take_events() == []


def test_a_declared_front_correction_is_bounded_and_steers_the_front(gains: Design) -> None:
    """``steers_front = True``: the correction is applied (δf + Δδf at the front corners),
    bounded to the design's 0.5°; undeclared, the same numbers would be ignored."""
    hosted = make(f"{TOYS}:FrontSteering", gains)
    out = hosted.step(inputs(1)[0])
    assert hosted.steers_front and out.front_correction == pytest.approx(math.radians(0.5))
    run = simulate(config(f"{TOYS}:FrontSteering", gains))
    assert np.all(run.control[5:, 6] == out.front_correction)
    front = 0.5 * (run.column("fl_steer_angle") + run.column("fr_steer_angle"))
    assert front[-1] == pytest.approx(run.front[-1] + math.radians(0.5), abs=1e-4)


def test_saturation_rejected_inputs_and_commands_of_any_shape(gains: Design) -> None:
    class Loud:
        steers_front = True

        def __init__(self, _context: object) -> None:
            self.out: object = 1.0

        def step(self, _inp: object) -> object:
            return self.out

    import sys
    import types

    module = types.ModuleType("loud_toy")
    module.Loud = Loud  # type: ignore[attr-defined]
    sys.modules["loud_toy"] = module
    try:
        core = make("loud_toy:Loud", gains)
    finally:
        del sys.modules["loud_toy"]
    limit = ICE.actuator_rear.max_angle
    assert core.step(ControllerInput(0, 0.0, 0.0, 0.0)).rear_command == limit  # saturated
    core.user.out = (-1.0, 0.002)
    out = core.step(ControllerInput(1, 0.0, 0.0, 0.0))
    assert (out.rear_command, out.front_correction) == (-limit, 0.002)
    core.user.out = np.float32(0.01)
    assert core.step(ControllerInput(2, 0.0, 0.0, 0.0)).rear_command == pytest.approx(0.01)
    held = core.step(ControllerInput(3, math.nan, 0.0, 0.0))  # not the user's fault
    assert core.rejected_inputs == 1 and held.rear_command == pytest.approx(0.01)
    for bad, kind in ((None, "bad_output"), (True, "bad_output"), ((1.0, 2.0, 3.0), "bad_output"),
                      ((0.0, math.inf), "non_finite"), (-math.nan, "non_finite")):
        core.user.out = bad
        assert core.step(ControllerInput(4, 0.0, 0.0, 0.0)).rear_command == pytest.approx(0.01)
        assert [e.kind for e in core.take_events()] == [kind]


def test_a_failed_step_holds_then_fades_to_neutral_and_recovery_is_bumpless(
        gains: Design) -> None:
    core = make(f"{TOYS}:Fails", gains)
    steps = inputs(user_toys.RAISE_AT + 100)
    # A steady input so that the user's command stays put: 0.01 rad/s of yaw-rate error.
    cmds = [core.step(ControllerInput(i.step, 0.01 + core.desired, 0.0, 0.0)).rear_command
            for i in steps]
    before = cmds[user_toys.RAISE_AT - 1]
    assert before == pytest.approx(gains.p_gain * 0.01)
    hold = round(HOLD_TIME / gains.dt)
    failed = cmds[user_toys.RAISE_AT:]
    assert failed[:hold] == [before] * hold  # held for HOLD_TIME
    assert abs(failed[hold]) < abs(before) and abs(failed[-1]) < 0.05 * abs(before)  # fades
    assert core.counts["raised"] == 100 and len(core.take_events()) == 100
    assert "raised 100 (first at step 400)" in core.summary()
    # Recovery: the next good step continues from the command in force, then fades in.
    core.user.__class__ = user_toys.Misbehaving
    in_force = cmds[-1]
    recovered = [core.step(ControllerInput(1000 + k, 0.01 + core.desired, 0.0, 0.0)).rear_command
                 for k in range(200)]
    assert recovered[0] == pytest.approx(in_force, abs=1e-12)
    assert max(abs(b - a) for a, b in zip([in_force, *recovered], recovered, strict=False)) \
        < 0.06 * abs(before)
    assert recovered[-1] == pytest.approx(before, rel=1e-3)


def test_a_step_that_never_returns_is_cut_off_within_its_budget(gains: Design) -> None:
    core = make(f"{TOYS}:Misbehaving", gains, budget=2e-3)
    outer = signal.getitimer(signal.ITIMER_REAL)  # pytest-timeout's, if armed
    for inp in inputs(user_toys.HANG_AT)[:-1]:
        core.step(inp)
    assert [e.kind for e in core.take_events()] == ["raised", "non_finite"]
    last = core.last
    assert last is not None
    start = time.perf_counter()
    out = core.step(ControllerInput(user_toys.HANG_AT, 0.0, 0.0, 0.0))
    took = time.perf_counter() - start
    # 2 ms of CPU, then cut; on a loaded machine the 50 ms of waiting may come first (the
    # full suite once took 50.06 ms): either bound, and a timer tick
    assert took < 2e-3 + BLOCK_LIMIT + 0.02, took
    assert (out.rear_command, out.front_correction) == (last.rear_command,
                                                        last.front_correction)
    (event,) = core.take_events()
    assert event.kind == "overrun" and event.step == user_toys.HANG_AT
    assert "cut off" in event.detail
    # Any outer timer runs on, less the time the step took; no SIGALRM is left behind.
    now = signal.getitimer(signal.ITIMER_REAL)
    assert (now[0] > 0.0) == (outer[0] > 0.0) and now[0] <= outer[0]


def test_a_cpu_clock_that_runs_ahead_of_the_wall_clock_is_no_overrun(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A thread's CPU clock read 1.263 ms over 0.009 ms of wall on a loaded VM: the CPU time
    taken is at most the wall time, so a quick step is not judged over its 1 ms budget."""
    watchdog = Watchdog(1e-3)
    real = time.thread_time_ns
    reads = iter([0, 5_000_000])  # the call's start, then 5 ms later by this clock alone
    monkeypatch.setattr(time, "thread_time_ns", lambda: real() + next(reads, 5_000_000))
    assert watchdog.call(abs, -1.0) == 1.0
    cpu, _own, wall = watchdog.used
    assert cpu <= wall < 1_000_000 and not watchdog.over(watchdog.used)


def test_a_blocked_step_is_cut_off_at_the_block_limit_even_if_it_swallows_it(
        gains: Design) -> None:
    core = make(f"{TOYS}:Sleeps", gains)
    for inp in inputs(user_toys.SLEEP_AT)[:-1]:
        core.step(inp)
    start = time.perf_counter()
    core.step(ControllerInput(user_toys.SLEEP_AT, 0.0, 0.0, 0.0))
    took = time.perf_counter() - start
    assert BLOCK_LIMIT <= took < BLOCK_LIMIT + RERAISE_PERIOD + 0.1, took  # cut, swallowed, cut
    (event,) = core.take_events()
    assert event.kind == "overrun" and "cut off after" in event.detail, event.detail
    assert "ms waiting" in event.detail


def test_time_the_os_gives_other_processes_is_not_the_step_s(gains: Design) -> None:
    """Three busy loops on our CPU: steps that compute 0.3 ms take several ms of wall time,
    none overruns the 1 ms CPU budget nor counts as waiting (schedstat's wait for a CPU is
    not the step's)."""
    cpu = min(os.sched_getaffinity(0))
    saved = os.sched_getaffinity(0)
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(3)]
    core = make(f"{TOYS}:Computes", gains)
    walls = []
    try:
        for p in busy:
            os.sched_setaffinity(p.pid, {cpu})
        os.sched_setaffinity(0, {cpu})
        time.sleep(0.05)
        for inp in inputs(300):
            t0 = time.perf_counter()
            core.step(inp)
            walls.append(time.perf_counter() - t0)
    finally:
        os.sched_setaffinity(0, saved)
        for p in busy:
            p.kill()
            p.wait()
    late = sum(w > 1e-3 for w in walls)
    print(f"steps over 1 ms of wall time: {late} of {len(walls)}, longest "
          f"{max(walls) * 1e3:.1f} ms")
    assert late >= 10  # the OS did take the CPU away, often
    assert core.take_events() == []


def test_the_host_costs_little_per_step(gains: Design) -> None:
    """Median step of the hosted example PI against the PI called bare, in CPU time (a loaded
    machine's preemptions do not count; figures in docs/user_controllers.md); the built-in
    laws' budget, 50 µs, is the bound here."""
    core = make(PI, gains)
    bare = type(core.user)(core.context)
    from yaw_controller.user import UserInput

    samples = inputs(3000)
    hosted, direct = [], []
    for inp in samples:
        t0 = time.thread_time_ns()
        core.step(inp)
        t1 = time.thread_time_ns()
        bare.step(UserInput(inp.step, 0.0, inp.yaw_rate, inp.front_command, inp.rear_angle,
                            0.0, inp.yaw_rate))
        t2 = time.thread_time_ns()
        hosted.append(t1 - t0)
        direct.append(t2 - t1)
    median = statistics.median(hosted[500:]) / 1e3
    print(f"hosted PI step median {median:.1f} us CPU, bare "
          f"{statistics.median(direct) / 1e3:.1f} us (each including a clock read)")
    assert median < 50.0


def test_every_kind_of_failure_in_a_run_is_a_fallback_and_the_run_completes(
        gains: Design) -> None:
    result = simulate(config(f"{TOYS}:Misbehaving", gains))
    assert result.summarize()["steps"] == 2000
    kinds = [(e["step"], e["kind"]) for e in result.fallbacks]
    assert kinds == [(user_toys.RAISE_AT, "raised"), (user_toys.NAN_AT, "non_finite"),
                     (user_toys.HANG_AT, "overrun"), (user_toys.GARBAGE_AT, "bad_output")]
    assert {e["node"] for e in result.fallbacks} == {node_name(f"{TOYS}:Misbehaving")}
    cmd = result.control[:, 2]
    for step, _ in kinds:
        assert cmd[step] == cmd[step - 1]  # held
    # A cut-off is deterministic when the step never returns: the same bits again.
    assert simulate(config(f"{TOYS}:Misbehaving", gains)).digest == result.digest


def test_the_example_pi_and_swaps_to_and_from_it_in_process(gains: Design) -> None:
    none = simulate(config(None, gains)).summarize()["yaw_rate_error_rms_deg_s"]
    p = simulate(config("p", gains)).summarize()["yaw_rate_error_rms_deg_s"]
    pi = simulate(config(PI, gains))
    s = pi.summarize()
    assert s["yaw_rate_error_rms_deg_s"] <= min(p, 0.5 * none), (s, p, none)
    assert pi.fallbacks == []
    swapped = simulate(config("p", gains, swaps=(Swap(3.0, PI), Swap(6.0, "p"))))
    cmd = swapped.control
    assert list(np.unique(cmd[:, 1])) == [0.0, 1.0]  # P then the PI then P again
    for k in (600, 1200):
        window = np.abs(np.diff(cmd[k - 1:k + 11, 2]))
        assert math.degrees(float(np.max(window))) <= 0.05
    assert int(cmd[599, 1]) != int(cmd[600, 1]) and int(cmd[1199, 1]) != int(cmd[1200, 1])


@pytest.mark.slow
def test_a_controller_that_cannot_be_loaded_is_refused_in_one_line() -> None:
    for spec, words in ((f"{TOYS}:BrokenInit", "raised KeyError"),
                        (f"{TOYS}:NoStep", "no method step"),
                        (f"{TOYS}:Nope", "has no class 'Nope'"),
                        ("no_such_module_xyz:C", "cannot import 'no_such_module_xyz'")):
        proc = acm_sim("simulate", "lane_change", "--controller", spec, timeout=120)
        assert proc.returncode == 2, (spec, proc.stderr)
        lines = proc.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("acm-sim: error: controller "), lines
        assert words in lines[0] and "Traceback" not in proc.stderr
    with pytest.raises(UserControllerError, match=r"expected 'package\.module:Class'"):
        host("not a spec:", design(ICE), ICE, max_angle=0.1)


@pytest.mark.slow
def test_simulate_with_a_failing_controller_exits_5_and_counts_per_kind() -> None:
    proc = acm_sim("simulate", "lane_change", "--duration", "3", "--controller",
                   f"{TOYS}:Fails", "--json", timeout=120)
    assert proc.returncode == 5, proc.stderr
    assert "x raised (first at step 400" in proc.stderr and "degraded" in proc.stderr


def test_an_external_controller_is_alone_and_named_like_a_node(tmp_path: Path) -> None:
    from acm_vehicle_model.params import ParameterError
    from tests.helpers import run_options

    options = run_options("lane_change", "--external-controller", "ext_p", out=tmp_path)
    assert options.external_controller == "ext_p"
    for extra, words in ((("--controller", "p"), "not with --controller"),
                         (("--standby", "lqg"), "not with --standby"),
                         (("--start-at", "1:lqg"), "not with --start-at")):
        with pytest.raises(ParameterError, match=words):
            run_options("lane_change", "--external-controller", "ext_p", *extra, out=tmp_path)
    with pytest.raises(ParameterError, match="is not a ROS node name"):
        run_options("lane_change", "--external-controller", "ext-p", out=tmp_path)


def test_a_user_class_commands_the_wheel_torques_through_the_host() -> None:
    """A class with ``acts_on_torques = True`` gets every corner's state and the driver's
    requests; its torque changes reach the corners at the actuators' rate (200 N·m a step),
    they bring the μ-split's yaw down against the car without, a failed step holds them; a
    run at held speed refuses it in one line; the compiled engine leaves it to the cores."""
    from driver_scenarios.manoeuvres.mu_split_braking import MuSplitBraking
    from yaw_controller.stability import V_TORQUE_STEP, stability_vector

    params = load().with_overrides(speed=100.0 / 3.6, mu=0.9)
    m = MuSplitBraking(duration=3.0)
    spec = "tests.user_toys:EasesTheYawingSide"
    run = simulate(RunConfig(params, m, m.duration, controller=spec))
    none = simulate(RunConfig(params, m, m.duration))
    torques = run.control[:, 7:11]
    assert np.max(torques[:, 0]) > 1000.0  # the left front braked less (μ 0.9 there)
    assert np.max(np.abs(np.diff(torques, axis=0))) <= stability_vector(params)[
        V_TORQUE_STEP] + 1e-9
    k = user_toys.RAISE_AT
    assert np.array_equal(torques[k], torques[k - 1])  # the failed step holds them
    assert np.max(np.abs(run.column("yaw"))) < 0.5 * np.max(np.abs(none.column("yaw")))
    assert [f["kind"] for f in run.fallbacks] == ["raised"]
    with pytest.raises(ValueError, match="needs the full corner"):
        simulate(RunConfig(params, get("lane_change"), 1.0, controller=spec))
