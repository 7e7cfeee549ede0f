"""Straight driving: no steer."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Straight:
    name: str = "straight"
    duration: float = 10.0

    def front_steer(self, t: float) -> float:
        return 0.0
