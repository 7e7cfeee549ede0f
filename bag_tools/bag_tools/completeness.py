"""Is a run's bag complete? (pure): every per-step topic holds one message per exchange step.

The recorder knows the number of messages each per-step topic must hold (``expected_steps`` =
exchange steps + 1, from the launcher) and writes it into the bag's custom data at open, so a
salvaged bag keeps it; at close it adds the verdict. Custom-data keys (all strings):

- ``acm.expected_steps``: messages per expected topic (written at open)
- ``acm.expected_topics``: JSON list of the topics that carry one message per step (at open)
- ``acm.complete``: ``"true"`` / ``"false"`` (at close; salvage recomputes it)
- ``acm.missing``: JSON object {topic: missing messages}, only when incomplete

A bag without ``acm.expected_steps`` (older bags, or no expectation given) is "unknown".
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from .topics import startup_topics

EXPECTED_STEPS = "acm.expected_steps"
EXPECTED_TOPICS = "acm.expected_topics"
COMPLETE = "acm.complete"
MISSING = "acm.missing"
VERDICT_KEYS = (COMPLETE, MISSING)  # written at close only: stale in a bag being rewritten


@dataclass(frozen=True)
class Expected:
    """How many messages (``steps``; 0 = unknown) each of ``topics`` must hold."""

    steps: int = 0
    topics: tuple[str, ...] = ()

    def custom_data(self) -> dict[str, str]:
        """The keys written at open (none when nothing is expected)."""
        if self.steps <= 0:
            return {}
        return {EXPECTED_STEPS: str(self.steps), EXPECTED_TOPICS: json.dumps(list(self.topics))}

    def missing(self, counts: Mapping[str, int]) -> dict[str, int]:
        """Expected topic -> messages it lacks (only those that lack any)."""
        if self.steps <= 0:
            return {}
        gaps = {t: self.steps - counts.get(t, 0) for t in self.topics}
        return {t: n for t, n in gaps.items() if n > 0}


def expected(steps: int, topics: Sequence[str] = ()) -> Expected:
    """An expectation; no topics given: what chassis, corners and driver publish per step."""
    if steps < 0:
        raise ValueError(f"expected_steps: must be >= 0, got {steps}")
    names = tuple(dict.fromkeys(t for t in topics if t)) or tuple(startup_topics())
    return Expected(steps, names if steps > 0 else ())


def expected_from_custom_data(custom: Mapping[str, str]) -> Expected:
    """The expectation a bag's custom data records (``Expected()`` if none or unreadable)."""
    try:
        steps = int(custom.get(EXPECTED_STEPS, "0"))
        topics = json.loads(custom.get(EXPECTED_TOPICS, "[]"))
    except ValueError:  # hand-edited or foreign custom data: no check rather than a crash
        return Expected()
    if steps <= 0 or not isinstance(topics, list):
        return Expected()
    return expected(steps, [str(t) for t in topics])


@dataclass(frozen=True)
class Completeness:
    """The verdict on one bag: ``complete`` None = unknown (no expectation recorded)."""

    complete: bool | None
    expected_steps: int = 0
    missing: dict[str, int] = field(default_factory=dict)

    def custom_data(self) -> dict[str, str]:
        """The keys written at close."""
        if self.complete is None:
            return {}
        out = {COMPLETE: "true" if self.complete else "false"}
        if not self.complete:
            out[MISSING] = json.dumps(self.missing, sort_keys=True)
        return out

    def shortfalls(self) -> list[tuple[str, int, int]]:
        """(topic, messages held, expected) per incomplete topic, by topic name."""
        n = self.expected_steps
        return [(t, n - m, n) for t, m in sorted(self.missing.items())]

    def describe(self) -> str:
        """``/clock 1910 of 2001, /vehicle/odom 1910 of 2001`` (missing counts unknown: the
        topics alone)."""
        if self.expected_steps <= 0:
            return ", ".join(sorted(self.missing)) or "unknown topics"
        return ", ".join(f"{t} {held} of {n}" for t, held, n in self.shortfalls())

    def as_dict(self) -> dict[str, object]:
        return {"complete": self.complete, "expected_steps": self.expected_steps or None,
                "missing": dict(sorted(self.missing.items()))}


def check(want: Expected, counts: Mapping[str, int]) -> Completeness:
    """Completeness of a bag holding ``counts`` messages per topic."""
    if want.steps <= 0:
        return Completeness(None)
    missing = want.missing(counts)
    return Completeness(not missing, want.steps, missing)


def from_bag(custom: Mapping[str, str], counts: Mapping[str, int]) -> Completeness:
    """The verdict on a closed bag: recomputed from its counts when it records an expectation,
    else what ``acm.complete`` / ``acm.missing`` say, else unknown."""
    want = expected_from_custom_data(custom)
    if want.steps > 0:
        return check(want, counts)
    stated = custom.get(COMPLETE)
    if stated not in ("true", "false"):
        return Completeness(None)
    try:
        raw = json.loads(custom.get(MISSING, "{}"))
    except ValueError:
        raw = {}
    missing = ({str(k): int(v) for k, v in raw.items() if isinstance(v, int)}
               if isinstance(raw, dict) else {})
    return Completeness(stated == "true", 0, missing)
