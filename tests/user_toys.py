"""User controllers for the tests of the user-controller slot (yaw_controller/user.py): a P law
that misbehaves at chosen steps, and classes that cannot be built."""

from __future__ import annotations

import time

from yaw_controller.user import UserContext, UserInput

RAISE_AT, NAN_AT, HANG_AT, GARBAGE_AT, SLEEP_AT = 400, 500, 600, 700, 800


class Misbehaving:
    """δr = P·ΔΨ̇, but at RAISE_AT it raises, at NAN_AT it returns NaN, at HANG_AT it never
    returns (a busy loop: only the host's cut-off ends it), at GARBAGE_AT it returns a
    string; the front correction is 0.01 rad from step 300 on (carried by the host)."""

    def __init__(self, context: UserContext) -> None:
        self.gain = context.design.p_gain

    def step(self, inp: UserInput) -> tuple[float, float] | float | str:
        if inp.step == RAISE_AT:
            raise ZeroDivisionError("scripted")
        if inp.step == NAN_AT:
            return float("nan")
        if inp.step == HANG_AT:
            while True:
                pass
        if inp.step == GARBAGE_AT:
            return "left"
        return self.gain * inp.yaw_rate_error, 0.01 if inp.step >= 300 else 0.0


class Sleeps(Misbehaving):
    """Blocks for 10 s at SLEEP_AT (blocked time is the step's own: cut off at the budget),
    and swallows the first cut-off (``except BaseException``): the host raises again."""

    def step(self, inp: UserInput) -> tuple[float, float] | float | str:
        if inp.step == SLEEP_AT:
            try:
                time.sleep(10.0)
            except BaseException:
                time.sleep(10.0)
        return self.gain * inp.yaw_rate_error


class Computes(Misbehaving):
    """Computes for 0.3 ms of its thread's CPU time at every step, then answers P."""

    def step(self, inp: UserInput) -> tuple[float, float] | float | str:
        end = time.thread_time_ns() + 300_000
        while time.thread_time_ns() < end:
            pass
        return self.gain * inp.yaw_rate_error


class Fails(Misbehaving):
    """Raises at every step from RAISE_AT on (a controller that stays broken)."""

    def step(self, inp: UserInput) -> tuple[float, float] | float | str:
        if inp.step >= RAISE_AT:
            raise RuntimeError("broken for good")
        return self.gain * inp.yaw_rate_error


class BrokenInit:
    def __init__(self, context: UserContext) -> None:
        raise KeyError("no such gain")

    def step(self, inp: UserInput) -> float:
        return 0.0


class NoStep:
    def __init__(self, context: UserContext) -> None:
        pass


class FrontSteering:
    """Rear P law plus a constant 0.01 rad front correction, declared (``steers_front``): the
    host bounds it to the design's 0.5° and the graph carries it."""

    steers_front = True

    def __init__(self, context: UserContext) -> None:
        self.gain = context.design.p_gain

    def step(self, inp: UserInput) -> tuple[float, float]:
        return self.gain * inp.yaw_rate_error, 0.01


class EasesTheYawingSide:
    """A user's stability law on the wheel torques: a yaw rate above the reference takes
    braking off the left wheels, below it off the right (100 N·m per °/s of ΔΨ̇, at most
    the driver's braking: the host moves the changes at the actuators' rate); at RAISE_AT
    it raises (the host holds, then fades the torques out)."""

    acts_on_torques = True

    def __init__(self, context: UserContext) -> None:
        self.gain = 100.0 * 180.0 / 3.141592653589793  # N·m per rad/s

    def step(self, inp: UserInput) -> tuple[float, float, tuple[float, ...]]:
        if inp.step == RAISE_AT:
            raise ZeroDivisionError("scripted")
        assert len(inp.corners) == 4 and len(inp.requests) == 4
        ease = [min(self.gain * abs(inp.yaw_rate_error), max(-r, 0.0)) for r in inp.requests]
        left = inp.yaw_rate_error > 0.0
        return 0.0, 0.0, (ease[0] if left else 0.0, 0.0 if left else ease[1],
                          ease[2] if left else 0.0, 0.0 if left else ease[3])
