"""The error of a graph run: what could not start or go on, and what `acm-sim` exits with.

Its own module because every step of a run raises it — the domain reservation (``dds``), the
processes (``launcher``), the script, the supervisor and hot swaps — and ``cli.main`` turns it
into the exit code.
"""

from __future__ import annotations

from acm_vehicle_model.protocol import contract


class LaunchError(RuntimeError):
    """A node could not be resolved, started, or it died; the message names it.
    ``exit_code``: what `acm-sim` exits with (contract.EXIT_*)."""

    def __init__(self, message: str, exit_code: int = contract.EXIT_BAD_INPUT) -> None:
        super().__init__(message)
        self.exit_code = exit_code
