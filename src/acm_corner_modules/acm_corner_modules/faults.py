"""The corner's faults (injected at a sim time, for fault-tolerance studies) and the health
bits the corner reports for them (docs/faults.md).

Steering: ``stuck`` freezes the wheel at its angle; ``free`` leaves it unpowered and it
returns to neutral with the actuator's dynamics; ``offset`` adds a constant angle error
[rad] to every command; ``reduced_rate`` scales the rate limit by a factor in (0, 1].
The wheel (the full corner only): ``motor_failed`` (no drive, no regeneration: the brake
takes every braking request), ``brake_failed`` (no friction brake: the motor regenerates
what it can), ``brake_stuck`` (the brake clamps to its maximum torque with its own lag and
stays, whatever ABS asks: the wheel locks), and ``dead`` — the thesis's "one wheel failing
completely": no drive, no brake, the steering free as with ``free``, the tire rolling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum


class FaultKind(Enum):
    NONE = "none"
    STUCK = "stuck"
    FREE = "free"
    OFFSET = "offset"
    REDUCED_RATE = "reduced_rate"
    DEAD = "dead"
    MOTOR_FAILED = "motor_failed"
    BRAKE_FAILED = "brake_failed"
    BRAKE_STUCK = "brake_stuck"

    @property
    def code(self) -> int:
        """The kind as the compiled steps take it (F_*)."""
        return _FAULT_CODES[self]

    @property
    def wheel(self) -> bool:
        """A fault of the wheel's motor or brake (a dead corner's too): it needs the full
        corner."""
        return self in WHEEL_FAULTS


_FAULT_CODES = {kind: i for i, kind in enumerate(FaultKind)}
(F_NONE, F_STUCK, F_FREE, F_OFFSET, F_REDUCED_RATE, F_DEAD, F_MOTOR_FAILED, F_BRAKE_FAILED,
 F_BRAKE_STUCK) = range(len(FaultKind))
WHEEL_FAULTS = frozenset({FaultKind.DEAD, FaultKind.MOTOR_FAILED, FaultKind.BRAKE_FAILED,
                          FaultKind.BRAKE_STUCK})

# The health bits of the corner state (0: healthy). An offset is not among them: it is a
# calibration error the corner cannot see from inside.
H_STEER_LOST, H_STEER_SLOW, H_DRIVE_LOST, H_BRAKE_LOST, H_BRAKE_STUCK = 1, 2, 4, 8, 16
HEALTH_BITS = {"steer_lost": H_STEER_LOST, "steer_slow": H_STEER_SLOW,
               "drive_lost": H_DRIVE_LOST, "brake_lost": H_BRAKE_LOST,
               "brake_stuck": H_BRAKE_STUCK}
_HEALTH = {FaultKind.NONE: 0, FaultKind.OFFSET: 0, FaultKind.STUCK: H_STEER_LOST,
           FaultKind.FREE: H_STEER_LOST, FaultKind.REDUCED_RATE: H_STEER_SLOW,
           FaultKind.DEAD: H_STEER_LOST | H_DRIVE_LOST | H_BRAKE_LOST,
           FaultKind.MOTOR_FAILED: H_DRIVE_LOST, FaultKind.BRAKE_FAILED: H_BRAKE_LOST,
           FaultKind.BRAKE_STUCK: H_BRAKE_STUCK}


def health_names(bits: int) -> list[str]:
    """The names of the health ``bits`` that are set."""
    return [name for name, bit in HEALTH_BITS.items() if bits & bit]


@dataclass(frozen=True)
class Fault:
    kind: FaultKind
    value: float = 0.0  # offset [rad] or rate factor (0, 1]
    start: float = 0.0  # sim time [s] from which the fault acts

    @property
    def health(self) -> int:
        """The health bits the corner reports once the fault acts."""
        return _HEALTH[self.kind]

    @classmethod
    def parse(cls, text: str) -> Fault:
        """``KIND[:VALUE][@T]``, e.g. ``stuck@2.5``, ``offset:0.002``, ``reduced_rate:0.3@4``."""
        spec, _, at = text.strip().partition("@")
        name, _, value = spec.partition(":")
        try:
            kind = FaultKind(name)
        except ValueError:
            raise ValueError(f"fault: unknown kind {name!r}; choose one of "
                             f"{', '.join(k.value for k in FaultKind)}") from None
        try:
            number = float(value) if value else 0.0
            start = float(at) if at else 0.0
        except ValueError:
            raise ValueError(f"fault: {text!r} is not KIND[:VALUE][@T]") from None
        if not (math.isfinite(number) and math.isfinite(start) and start >= 0.0):
            raise ValueError(f"fault: value and time must be finite, time >= 0 s, got {text!r}")
        if kind is FaultKind.OFFSET and not value:
            raise ValueError("fault: offset needs a value in rad, e.g. offset:0.002")
        if kind is FaultKind.REDUCED_RATE and not 0.0 < number <= 1.0:
            raise ValueError(f"fault: reduced_rate needs a factor in (0, 1], got {value!r}")
        if value and kind not in (FaultKind.OFFSET, FaultKind.REDUCED_RATE):
            raise ValueError(f"fault: {kind.value} takes no value, got {text!r}")
        return cls(kind, number, start)


NO_FAULT = Fault(FaultKind.NONE)
