"""The cut-off of a user controller's step (``user.UserController`` calls it through
``Watchdog.call``): the step's CPU budget, its waiting and wall-time limits, the signal timers.

The budget (default ``DEFAULT_BUDGET`` = 1 ms a step) is the step's CPU time in its thread:
time the OS gives other processes, or another thread holding the GIL, does not count. A step
that waits — sleeps, I/O, a lock: its wall time less the time its thread waited for a CPU
(``/proc/thread-self/schedstat``) less its CPU time — is cut off after ``BLOCK_LIMIT`` (50 ms)
of waiting, and any step after ``WALL_LIMIT`` (0.5 s) of wall time. All three are enforced
while the step runs (``signal.setitimer``: ITIMER_PROF for the CPU budget, ITIMER_REAL for the
others; the handler raises ``StepOverrun`` inside the user's code) in the main thread — Python
runs signal handlers there; called from another thread a step is judged once it returns.
Garbage collection is off during the call. What a cut-off step means for the command (held,
faded, an event) is the host's (``user``).
"""

from __future__ import annotations

import gc
import importlib
import math
import os
import signal
import threading
import time
from collections.abc import Callable
from types import FrameType
from typing import Any

DEFAULT_BUDGET = 1e-3  # s of a step's CPU time (module docstring)
MAX_BUDGET = 0.05  # s
# s a step may wait (sleep, I/O, a lock, the GIL: its own time less its CPU time), and s of
# wall time after which it is cut off whatever the OS did meanwhile: half the rear corners'
# command_timeout (1 s), so they never give up on a hung controller first.
BLOCK_LIMIT = 0.05
WALL_LIMIT = 0.5
# s between further StepOverrun raises, should the user's code swallow the first.
RERAISE_PERIOD = 0.01


class StepOverrun(BaseException):
    """Raised inside a user step that overran its budget. A BaseException, so that the
    user's ``except Exception`` does not swallow it."""


def check_budget(budget: float) -> float:
    if not (math.isfinite(budget) and 0.0 < budget <= MAX_BUDGET):
        raise ValueError(f"step_budget: must be in (0, {MAX_BUDGET:g}] s, got {budget!r}")
    return budget


# signal.getsignal without its conversion to an enum (3 µs a call, a tenth of a step).
_getsignal: Callable[[int], Any] = getattr(
    importlib.import_module("_signal"), "getsignal", signal.getsignal)
_current: Watchdog | None = None  # the watchdog of the step in progress (main thread)
_previous: dict[int, Any] = {}  # the handlers ours replaced: they get every signal not ours


def _on_signal(signum: int, frame: FrameType | None) -> None:
    w = _current
    if w is not None and w.armed:
        w.alarm(signum)
    elif callable(previous := _previous.get(signum)):  # pytest-timeout's, say: its timer
        previous(signum, frame)  # we suspended during the call and resumed


def _schedstat() -> int | None:
    """A descriptor of this thread's /proc schedstat (None where there is none)."""
    try:
        fd = os.open("/proc/thread-self/schedstat", os.O_RDONLY)
    except OSError:
        return None
    try:
        int(os.pread(fd, 64, 0).split()[1])
    except (OSError, ValueError, IndexError):
        os.close(fd)
        return None
    return fd


_main_schedstat: int | None = -1  # the main thread's schedstat fd; -1: not opened yet


# Our two timers: process CPU time (ITIMER_PROF: fires only once the CPU budget can be
# used up, so a step that waits costs no alarms) and wall time (ITIMER_REAL: the waiting and
# wall limits, and a raise again after a swallowed cut-off).
_TIMERS = ((signal.ITIMER_PROF, signal.SIGPROF), (signal.ITIMER_REAL, signal.SIGALRM))


class Watchdog:
    """Runs one call under the budget: cut off (StepOverrun raised inside it) once it has
    used ``budget`` of CPU time, waited BLOCK_LIMIT or lasted WALL_LIMIT (module docstring).
    One handler per signal serves every watchdog and hands other signals to the handler it
    replaced; timers armed before (pytest-timeout's) are suspended during the call and
    resumed, less the call's time, after it."""

    def __init__(self, budget: float) -> None:
        self.budget_ns = int(check_budget(budget) * 1e9)
        self.block_ns = int(BLOCK_LIMIT * 1e9)
        self.wall_ns = int(WALL_LIMIT * 1e9)
        self.fd: int | None = None  # schedstat of the calling thread (main thread only)
        self.wall0 = 0
        self.cpu0 = 0
        self.wait0 = 0
        self.overhead = 0  # CPU time [ns] of our own signal handling inside the call
        self.running = False  # inside the call: a signal raises there
        self.armed = False  # our timers may fire: a signal is ours
        self.cut = False
        self.used = (0, 0, 0)  # CPU, own and wall time [ns] of the last call (or at its cut)

    def measure(self) -> tuple[int, int, int]:
        """CPU, own (wall less the wait for a CPU; CPU time without schedstat) and wall time
        [ns] since the call began."""
        wall = time.perf_counter_ns() - self.wall0
        # A thread's CPU time cannot exceed its wall time: a larger reading is the clocks'
        # artefact (seen on a loaded VM: 1.263 ms CPU within 0.009 ms wall), not the user's.
        cpu = min(time.thread_time_ns() - self.cpu0 - self.overhead, wall)
        if self.fd is None:
            return cpu, cpu, wall
        waited_for_cpu = int(os.pread(self.fd, 64, 0).split()[1]) - self.wait0
        return cpu, wall - waited_for_cpu - self.overhead, wall

    def over(self, used: tuple[int, int, int]) -> bool:
        cpu, own, wall = used
        return cpu > self.budget_ns or own - cpu > self.block_ns or wall > self.wall_ns

    def alarm(self, signum: int) -> None:
        if not self.running:
            return  # fired as the call returned: it is judged on its own
        entered = time.thread_time_ns()
        used = self.measure()
        if self.cut or self.over(used):
            if not self.cut:
                self.used = used
            self.cut = True
            signal.setitimer(signal.ITIMER_REAL, RERAISE_PERIOD)
            raise StepOverrun
        cpu, own, wall = used
        if signum == signal.SIGPROF:  # other threads' CPU counted too: the rest of ours
            signal.setitimer(signal.ITIMER_PROF, max(self.budget_ns - cpu, 100_000) * 1e-9)
        else:  # kept waiting for a CPU so far: when the rest of either limit could be used
            left = min(self.block_ns - (own - cpu), self.wall_ns - wall)
            signal.setitimer(signal.ITIMER_REAL, max(left, 1_000_000) * 1e-9)
        self.overhead += time.thread_time_ns() - entered

    def call(self, fn: Callable[[Any], object], arg: object) -> object:
        """``fn(arg)``; raises what it raises (StepOverrun when cut off). ``used``: what it
        took."""
        global _current, _main_schedstat
        timed = threading.current_thread() is threading.main_thread()
        self.cut = False
        self.overhead = 0
        outer = [(0.0, 0.0), (0.0, 0.0)]
        # No garbage collection inside the call: a full collection of a node's heap (rclpy,
        # numpy, numba loaded) takes milliseconds that are not the user's; it runs after.
        collecting = gc.isenabled()
        gc.disable()
        if timed:
            for _, signum in _TIMERS:
                if _getsignal(signum) is not _on_signal:
                    _previous[signum] = signal.signal(signum, _on_signal)
            _current = self
            if _main_schedstat == -1:
                _main_schedstat = _schedstat()
            self.fd = _main_schedstat
            if self.fd is not None:
                self.wait0 = int(os.pread(self.fd, 64, 0).split()[1])
        else:
            self.fd = None
        self.wall0 = time.perf_counter_ns()
        self.cpu0 = time.thread_time_ns()
        try:
            self.running = True
            if timed:
                self.armed = True
                outer[0] = signal.setitimer(signal.ITIMER_PROF, self.budget_ns * 1e-9)
                outer[1] = signal.setitimer(signal.ITIMER_REAL, self.block_ns * 1e-9)
            result = fn(arg)
            self.running = False
        finally:
            self.running = False
            if not self.cut:
                self.used = self.measure()
            if timed:
                signal.setitimer(signal.ITIMER_PROF, 0.0)
                signal.setitimer(signal.ITIMER_REAL, 0.0)
                self.armed = False
            if collecting:
                gc.enable()
            if timed:
                for (which, _), (left, interval) in zip(_TIMERS, outer, strict=True):
                    if left > 0.0:  # an outer timer, less the time the call took
                        spent = self.used[0 if which == signal.ITIMER_PROF else 2] * 1e-9
                        signal.setitimer(which, max(left - spent, 1e-6), interval)
        return result
