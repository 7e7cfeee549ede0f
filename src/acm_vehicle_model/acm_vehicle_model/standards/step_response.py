"""ISO 7401:2011 (lateral transient response test methods, open loop): the step-steer
response times and overshoot, and the frequency response from a sweep, from a recorded run.

Step steer (ISO 7401 §8.2, §9.2): t = 0 at the instant the steer reaches 50 % of its final
value; the steady state is the mean over the last ``steady_window`` seconds of the run. For
an output y (yaw rate ψ̇, lateral acceleration a_y) with steady state y_ss:

- response time T_y: from 50 % steer to the first time y reaches 90 % of y_ss;
- peak response time T_y,max: from 50 % steer to the first peak of y (the first local
  maximum after T_y more than 0.1 % above y_ss; NaN if y does not overshoot);
- overshoot U_y = (y_max − y_ss) / y_ss, y_max the first peak (0 without one);
- steady-state gain y_ss / δ_ss (road-wheel; per hand-wheel angle: / ratio).

Frequency response (ISO 7401 §8.3, §9.3, sinusoidal / random input): the H1 estimate
H(f) = Σ Y·X* / Σ |X|² over the FFT bins of each band (X, Y the spectra of the steer and of
the output, means removed), bands logarithmically spaced between ``f_low`` and ``f_high``;
gain |H|, phase ∠H [deg] (negative: the output lags). From it: the gain at the lowest band
(≈ steady state), the resonance frequency (the band of the largest yaw-rate gain, if it is
more than 1 % above the lowest band's; NaN otherwise), the peak-to-steady ratio, and the
phase lag at 1 Hz (interpolated in log f). No control-systems package: numpy's FFT only.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..results import RunResult
from .signals import Array, first_crossing, front_steer, lateral_acceleration

RESPONSE_LEVEL = 0.9  # 90 % of the steady state
STEER_LEVEL = 0.5  # time reference: 50 % of the steer step
PEAK_MARGIN = 1e-3  # a peak less than 0.1 % above the steady state is no overshoot
RESONANCE_MARGIN = 0.01  # a resonance: the gain peaks > 1 % above the lowest band's


@dataclass(frozen=True)
class StepResponse:
    reference_time_s: float  # t of 50 % steer
    steer_ss: float  # road-wheel [rad]
    steady_state: float  # y_ss
    gain: float  # y_ss / δ_ss
    response_time_s: float  # T_y (90 %)
    peak_response_time_s: float  # T_y,max
    peak: float  # y_max
    overshoot: float  # (y_max − y_ss) / y_ss

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def step_response(t: Array, steer: Array, y: Array, *, steady_window: float = 1.0
                  ) -> StepResponse:
    """ISO 7401's step-response figures of output ``y`` to the road-wheel ``steer`` (a step
    in the positive direction or the negative: signs are taken from the steer)."""
    tail = t >= t[-1] - steady_window
    steer_ss = float(np.mean(steer[tail]))
    s = 1.0 if steer_ss >= 0.0 else -1.0
    t50 = first_crossing(t, s * steer, STEER_LEVEL * abs(steer_ss))
    y_ss = float(np.mean(y[tail]))
    sy = 1.0 if y_ss >= 0.0 else -1.0
    start = int(np.searchsorted(t, t50))
    t90 = first_crossing(t, sy * y, RESPONSE_LEVEL * abs(y_ss), start)
    k = first_peak(sy * y, sy * y_ss, int(np.searchsorted(t, t90)) if math.isfinite(t90)
                   else len(t))
    peak = float(y[k]) if k >= 0 else y_ss
    return StepResponse(
        reference_time_s=t50, steer_ss=steer_ss, steady_state=y_ss,
        gain=y_ss / steer_ss if steer_ss else math.nan,
        response_time_s=t90 - t50,
        peak_response_time_s=float(t[k]) - t50 if k >= 0 else math.nan,
        peak=peak, overshoot=(peak - y_ss) / y_ss if y_ss else math.nan)


def first_peak(y: Array, steady: float, start: int) -> int:
    """The first local maximum of ``y`` at or after ``start`` that exceeds ``steady`` by more
    than ``PEAK_MARGIN`` of it (−1: none, the response does not overshoot)."""
    for i in range(max(start, 1), len(y) - 1):
        if y[i] >= y[i - 1] and y[i] > y[i + 1] and y[i] > steady * (1.0 + PEAK_MARGIN):
            return i
    return -1


@dataclass(frozen=True)
class FrequencyResponse:
    frequency_hz: list[float]
    gain: list[float]  # |H| (road-wheel: 1/s for ψ̇, m/s²/rad for a_y)
    phase_deg: list[float]

    def at(self, f: float) -> tuple[float, float]:
        """Gain and phase at ``f`` [Hz], interpolated in log f."""
        lf = np.log(self.frequency_hz)
        return (float(np.interp(math.log(f), lf, self.gain)),
                float(np.interp(math.log(f), lf, self.phase_deg)))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def frequency_response(t: Array, steer: Array, y: Array, *, f_low: float = 0.1,
                       f_high: float = 3.0, bands: int = 30) -> FrequencyResponse:
    """H1 estimate of y / steer in ``bands`` log-spaced bands from ``f_low`` to ``f_high``
    (bands without an FFT bin are left out); the phase unwrapped from the lowest band."""
    dt = float(t[1] - t[0])
    x_f = np.fft.rfft(steer - np.mean(steer))
    y_f = np.fft.rfft(y - np.mean(y))
    f = np.fft.rfftfreq(len(t), dt)
    edges = np.geomspace(f_low, f_high, bands + 1)
    freq, h = [], []
    for lo, hi in itertools.pairwise(edges.tolist()):
        sel = (f >= lo) & (f < hi)
        power = float(np.sum(np.abs(x_f[sel]) ** 2))
        if not sel.any() or power == 0.0:
            continue
        freq.append(math.sqrt(lo * hi))
        h.append(complex(np.sum(y_f[sel] * np.conj(x_f[sel]))) / power)
    values = np.array(h, dtype=np.complex128)
    phase = np.degrees(np.unwrap(np.angle(values)))
    return FrequencyResponse(freq, np.abs(values).tolist(), phase.tolist())


@dataclass(frozen=True)
class FrequencySummary:
    steady_gain: float  # yaw-rate gain of the lowest band [1/s]
    resonance_hz: float  # NaN: the gain does not rise above the lowest band's
    peak_gain_ratio: float  # peak gain / steady gain
    phase_1hz_deg: float  # yaw rate (negative: lag)
    lateral_acceleration_phase_1hz_deg: float
    yaw_rate: FrequencyResponse
    lateral_acceleration: FrequencyResponse

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def summarize_frequency(yaw: FrequencyResponse, lateral: FrequencyResponse
                        ) -> FrequencySummary:
    gains = np.array(yaw.gain)
    k = int(np.argmax(gains))
    steady = float(gains[0])
    return FrequencySummary(
        steady_gain=steady,
        resonance_hz=(yaw.frequency_hz[k] if k > 0 and gains[k] > steady * (1.0 + RESONANCE_MARGIN)
                      else math.nan),
        peak_gain_ratio=float(gains[k]) / steady,
        phase_1hz_deg=yaw.at(1.0)[1], lateral_acceleration_phase_1hz_deg=lateral.at(1.0)[1],
        yaw_rate=yaw, lateral_acceleration=lateral)


def _ay(result: RunResult) -> Array:
    col = result.column
    return lateral_acceleration(col("t"), col("vx"), col("vy"), col("r"))


def step_result(result: RunResult, steady_window: float = 1.0) -> dict[str, StepResponse]:
    """ISO 7401 step figures of a step-steer run, yaw rate and lateral acceleration."""
    t, steer = result.column("t"), front_steer(result)
    return {"yaw_rate": step_response(t, steer, result.column("r"), steady_window=steady_window),
            "lateral_acceleration": step_response(t, steer, _ay(result),
                                                  steady_window=steady_window)}


def frequency_result(result: RunResult, *, f_low: float = 0.1, f_high: float = 3.0,
                     bands: int = 30) -> FrequencySummary:
    """ISO 7401 frequency figures of a sweep (``chirp``) or random-steer run."""
    t, steer = result.column("t"), front_steer(result)
    yaw, lateral = (frequency_response(t, steer, y, f_low=f_low, f_high=f_high, bands=bands)
                    for y in (result.column("r"), _ay(result)))
    return summarize_frequency(yaw, lateral)
