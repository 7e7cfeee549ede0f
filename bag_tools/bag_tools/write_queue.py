"""The recorder's receive queue (pure: no rclpy): what the subscription callbacks do."""

from __future__ import annotations

import time
from collections.abc import Callable

from .storage import Pending


class ReceiveQueue:
    """The recorder's per-message hot path, kept to one clock read, one append and one
    comparison: each subscription's callback (``callback(topic)``) queues ``(topic, receive
    time, raw CDR)`` — the receive time is the wall clock (ns) in the callback, as before —
    and calls ``on_due`` once that time reaches ``due[0]`` (the next flush, wall clock ns),
    which writes the queue to the bag (``take``) and flushes it. The flush check in the
    message path keeps the flush period when the recorder is busy (a timer event waits in
    the executor's queue behind the messages); a timer covers the idle case."""

    def __init__(self, on_due: Callable[[], None]) -> None:
        self.pending: list[Pending] = []
        self.due = [0]  # wall clock ns; a list so that the callbacks see updates
        self.on_due = on_due
        self.taken = 0

    def callback(self, topic: str) -> Callable[[bytes], None]:
        # Closure variables, not default arguments: rclpy reads a callback that binds two
        # positional arguments as one that wants the message info.
        append = self.pending.append
        due = self.due
        on_due = self.on_due
        now = time.time_ns

        def on_message(data: bytes) -> None:
            t = now()
            append((topic, t, data))
            if t >= due[0]:
                on_due()
        return on_message

    def take(self) -> list[Pending]:
        """Everything queued, oldest first; the queue is then empty."""
        pending = self.pending
        batch = pending[:]
        pending.clear()  # the same list: the callbacks hold its ``append``
        self.taken += len(batch)
        return batch

    def received(self) -> int:
        """Messages received so far (queued or taken)."""
        return self.taken + len(self.pending)
