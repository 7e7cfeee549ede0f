"""Suspension normal force per corner (thesis section 5.5).

The thesis writes F_N = −k·z − d·ż with z measured from the unloaded spring. We measure the
corner height H from its static equilibrium instead and add the static load explicitly, which
is the same force: F_N = F_N0 − k·H − d·Ḣ. A corner that lifts off (F_N < 0) carries no load.
"""

from __future__ import annotations

from .jit import kernel


@kernel
def spring_damper_force(static_load: float, stiffness: float, damping: float, height: float,
                        height_rate: float) -> float:
    """F_N = F_N0 − k·H − d·Ḣ, floored at 0 (a lifted wheel carries no load) [N]."""
    force = static_load - stiffness * height - damping * height_rate
    return force if force > 0.0 else 0.0
