"""`acm-sim swap-controller`: activate a standby controller in a running graph."""

from __future__ import annotations

import contextlib
import os

from acm_vehicle_model.params import load

from .dds import SAFE_DDS_ENV, ros_environment, shm_cleaned
from .errors import LaunchError
from .node_specs import controller_node_name
from .supervisor import Supervisor


def swap_controller(name: str, domain: int) -> int:
    """Hot swap in a running graph (`acm-sim run` prints its domain id at start): activate
    the standby ``name`` (a controller node of the run, inactive). Without one it fails at
    once: a new process would start cold, which is what `--start-at` does."""
    os.environ.update({k: v for k, v in ros_environment(domain).items()
                       if k in (*SAFE_DDS_ENV, "ROS_DOMAIN_ID")})
    with shm_cleaned():  # its own participant's files, like a run's
        return _swap(name, domain, Supervisor(load().simulation.dt_ns))


def _controller_nodes(supervisor: Supervisor) -> set[str]:
    """The controller nodes of the run: those it started with (the chassis's
    ``expected_nodes``, which lists every node of the lockstep) and any seen since (a
    ``--start-at`` controller). Their names all start with ``yaw_``."""
    names = set(supervisor.string_array_parameter("chassis", "expected_nodes"))
    names |= {n for n, _ in supervisor.node.get_node_names_and_namespaces()}
    return {n for n in names if n.startswith("yaw_")}


def _swap(name: str, domain: int, supervisor: Supervisor) -> int:
    try:
        new = controller_node_name(name)
        nodes = supervisor.wait_for_nodes({"chassis"}, timeout=5.0)
        if "chassis" not in nodes:
            raise LaunchError(f"no acm-sim run on ROS_DOMAIN_ID {domain} (no chassis "
                              f"node found)")
        controllers = _controller_nodes(supervisor)
        if new not in controllers:
            raise LaunchError(
                f"no standby {new} in the run on ROS_DOMAIN_ID {domain} (controllers: "
                f"{', '.join(sorted(controllers)) or 'none'}); a hot swap needs one started "
                f"with the run: `acm-sim run ... --standby {name}` (then swap-controller) or "
                f"`--swap-at T:{name}` (scheduled)")
        # Each asked through its lifecycle service; one killed (--kill-at) does not answer.
        states = {}
        for node in sorted(controllers):
            with contextlib.suppress(LaunchError):
                states[node] = supervisor.state(node, timeout=10.0)
        if new not in states:
            raise LaunchError(f"{new} of the run on ROS_DOMAIN_ID {domain} does not answer "
                              "its lifecycle service")
        current = next((n for n, state in states.items() if state == "active"), "none")
        if current == new:
            print(f"{new} is already active")
            return 0
        supervisor.swap(None if current == "none" else current, new)
        print(f"swapped {current} -> {new} at sim t = {supervisor.sim_time:.3f} s")
        return 0
    finally:
        supervisor.close()
