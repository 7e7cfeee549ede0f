"""Frequency domain on the multibody plant (issue 13; docs/frequency.md): what the thesis could
not do with ADAMS (its section 8.2). Here the two responses and how well they agree:

- The multibody plant linearised with the tire forces inside the derivative
  (``yaw_controller.linearize.linearize_multibody``): its transfers (``response``).
- The frequency response identified from the nonlinear lockstep run (``simulate_cores`` on
  the multibody plant, μ 0.7): a periodic multisine of at most 0.05° road-wheel angle,
  0.1–3 Hz, on the front axle (δf → Ψ̇, δf → β) and on the rear (δr → Ψ̇, open loop). The
  inputs are the road-wheel angles the corners *report* (axle means of the series), so the
  actuator lag and the exchange step between command and wheel are outside the compared
  transfer; they are identified separately (command → reported angle).
- The identified against the linearised, per transfer at the multisine's lines (``agreement``).

The loops' robustness against the multibody plant is ``robustness``; the figures and the
report of `acm-sim design --plant multibody`, ``frequency_report``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import control
import numpy as np
import numpy.typing as npt

from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.series import COL
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate_cores
from driver_scenarios.manoeuvres import Straight
from yaw_controller.linearize import LinearModel

Array = npt.NDArray[np.float64]
CArray = npt.NDArray[np.complex128]

IDENTIFICATION_MU = 0.7
PERIOD = 10.0  # [s] of the multisine: lines on a 0.1 Hz grid
SETTLE = 2.0  # [s] before the analysed period (slowest pole ≈ −7/s: e^−14 left)
LINES = (1, 2, 3, 5, 7, 10, 15, 20, 25, 30)  # harmonics of 1/PERIOD: 0.1 … 3 Hz
# A second run pair above the brief's band, around the robustness test's worst frequencies.
HIGH_LINES = (50, 70, 100, 120, 150, 200)  # 5 … 20 Hz
PEAK = math.radians(0.05)  # largest commanded road-wheel angle [rad]
TEST_FREQUENCIES = (0.2, 0.5, 1.0, 2.0)  # [Hz] where identified and linear must agree
AGREEMENT_DB, AGREEMENT_DEG = 1.0, 5.0

# (key, label, output row of the linear models, input column, excited axle)
TRANSFERS = (("df_yaw_rate", "δf → Ψ̇", 1, 0, "front"),
             ("df_beta", "δf → β", 0, 0, "front"),
             ("dr_yaw_rate", "δr → Ψ̇", 1, 1, "rear"))
OUTPUT_COLUMNS = ("beta", "r")  # series columns of the outputs β, Ψ̇ (rows of the models)


class Multisine:
    """A periodic multisine δ(t) = a Σ sin(2π f_k t + φ_k), Schroeder phases, scaled so that
    its largest value over a period is ``peak``; a ``Manoeuvre`` (front steer) and the rear
    open-loop command alike."""

    name = "multisine"

    def __init__(self, *, period: float = PERIOD, lines: tuple[int, ...] = LINES,
                 peak: float = PEAK, duration: float = SETTLE + PERIOD) -> None:
        self.period = period
        self.lines = lines
        self.duration = duration
        n = len(lines)
        self.phases = -math.pi * np.arange(n) * (np.arange(n) + 1) / n
        self.omegas = 2.0 * math.pi * np.array(lines) / period
        grid = np.linspace(0.0, period, 20001)
        self.amplitude = 1.0
        self.amplitude = peak / float(np.max(np.abs(self.values(grid))))

    @property
    def frequencies(self) -> Array:
        return np.array(self.lines, dtype=float) / self.period

    def values(self, t: Array) -> Array:
        phase = np.outer(t, self.omegas) + self.phases
        return np.asarray(self.amplitude * np.sin(phase).sum(axis=1), dtype=float)

    def front_steer(self, t: float) -> float:
        return float(self.values(np.array([t]))[0])


@dataclass(frozen=True)
class Identification:
    """Frequency responses identified from the nonlinear lockstep runs."""

    frequencies: Array  # [Hz], the multisine's lines
    responses: dict[str, control.FrequencyResponseData]  # TRANSFERS keys: reported δ → y
    actuators: dict[str, control.FrequencyResponseData]  # "front"/"rear": command → reported
    peak_angle: float  # largest reported road-wheel angle of both runs [rad]
    amplitude: float  # per line [rad]
    wall_time_s: float
    mu: float
    plant: str

    def complex(self, key: str) -> CArray:
        return np.asarray(self.responses[key].complex, dtype=complex).ravel()


def _lines_dft(x: Array, lines: tuple[int, ...]) -> CArray:
    return np.asarray(np.fft.rfft(x)[list(lines)], dtype=complex)


def identify(params: VehicleParams, *, signal: Multisine | None = None,
             settle: float = SETTLE, plant: str = "multibody") -> Identification:
    """Two open-loop runs of the nodes' cores (``simulate_cores``) on ``plant`` at μ 0.7:
    the multisine on the front command (rear at zero), then on the rear command (front at
    zero). Over one period after ``settle``: Y/U at the lines, U the DFT of the reported
    axle angle; and the reported angle over the command (actuator and exchange)."""
    signal = signal or Multisine()
    params = params.with_overrides(mu=IDENTIFICATION_MU)
    dt = params.simulation.dt
    duration = settle + signal.period
    k0 = round(settle / dt)
    k1 = k0 + round(signal.period / dt)
    if not math.isclose((k1 - k0) * dt, signal.period, rel_tol=1e-9):
        raise ValueError(f"multisine period {signal.period} s is not a whole number of steps")
    start = time.perf_counter()
    responses: dict[str, control.FrequencyResponseData] = {}
    actuators: dict[str, control.FrequencyResponseData] = {}
    peak = 0.0
    omega = 2.0 * math.pi * signal.frequencies
    for axle in ("front", "rear"):
        front = axle == "front"
        config = RunConfig(params, signal if front else Straight(duration=duration), duration,
                           plant=plant)
        steps = config.steps
        times = np.asarray(np.arange(steps + 1) * (params.simulation.dt_ns * 1e-9),
                           dtype=np.float64)  # t_k as the driver evaluates it
        command = signal.values(times)
        result = simulate_cores(config, rear=None if front else command)
        s = result.series[k0:k1]
        left, right = ("fl", "fr") if front else ("rl", "rr")
        reported = 0.5 * (s[:, COL[f"{left}_steer_angle"]] + s[:, COL[f"{right}_steer_angle"]])
        peak = max(peak, float(np.max(np.abs(result.series[:, COL[f"{left}_steer_angle"]]))),
                   float(np.max(np.abs(result.series[:, COL[f"{right}_steer_angle"]]))))
        u = _lines_dft(reported, signal.lines)
        actuators[axle] = control.frd(u / _lines_dft(command[k0:k1], signal.lines), omega)
        for key, _, row, _, excited in TRANSFERS:
            if excited == axle:
                y = _lines_dft(s[:, COL[OUTPUT_COLUMNS[row]]], signal.lines)
                responses[key] = control.frd(y / u, omega)
    return Identification(signal.frequencies, responses, actuators, peak, signal.amplitude,
                          time.perf_counter() - start, IDENTIFICATION_MU, plant)


def response(lin: LinearModel, key: str, omega: Array) -> CArray:
    """The linear model's transfer ``key`` (TRANSFERS) at ``omega`` [rad/s]."""
    _, _, row, col, _ = next(t for t in TRANSFERS if t[0] == key)
    fr = control.frequency_response(lin.minimal[row, col], omega)
    return np.asarray(fr.complex, dtype=complex).ravel()


@dataclass(frozen=True)
class Agreement:
    """Identified against linearised, per transfer, at the lines: 20 log10 |G_id/G_lin| [dB]
    and ∠(G_id/G_lin) [deg]."""

    frequencies: Array
    db: dict[str, Array]
    deg: dict[str, Array]

    def worst(self, up_to: float = TEST_FREQUENCIES[-1]) -> tuple[float, float]:
        """(max |dB|, max |deg|) over the transfers at the lines up to ``up_to`` Hz."""
        sel = self.frequencies <= up_to + 1e-9
        return (max(float(np.max(np.abs(v[sel]))) for v in self.db.values()),
                max(float(np.max(np.abs(v[sel]))) for v in self.deg.values()))

    def at(self, key: str, hz: float) -> tuple[float, float]:
        i = int(np.argmin(np.abs(self.frequencies - hz)))
        return float(self.db[key][i]), float(self.deg[key][i])

    def table(self) -> dict[str, list[dict[str, float]]]:
        return {key: [{"hz": float(f), "db": float(d), "deg": float(a)}
                      for f, d, a in zip(self.frequencies, self.db[key], self.deg[key],
                                         strict=True)]
                for key in self.db}


def agreement(ident: Identification, lin: LinearModel) -> Agreement:
    omega = 2.0 * math.pi * ident.frequencies
    db, deg = {}, {}
    for key, *_ in TRANSFERS:
        ratio = ident.complex(key) / response(lin, key, omega)
        db[key] = 20.0 * np.log10(np.abs(ratio))
        deg[key] = np.degrees(np.angle(ratio))
    return Agreement(ident.frequencies, db, deg)
