"""`acm-sim swap-controller`: activate a standby controller in a running graph."""

from __future__ import annotations

import contextlib
import os
import time

from acm_vehicle_model.params import load

from .launcher import SAFE_DDS_ENV, LaunchError, ros_environment, shm_cleaned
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


def _controller_nodes(supervisor: Supervisor, nodes: set[str], wait: float = 1.0) -> set[str]:
    """The controller nodes of the run seen within ``wait`` s, by their node names or their
    lifecycle services (user controllers' names are not known in advance)."""
    deadline = time.monotonic() + wait
    found: set[str] = set()
    while True:
        found |= {n for n in nodes if n.startswith("yaw_")}
        found |= {name.split("/")[1] for name, _ in supervisor.node.get_service_names_and_types()
                  if name.startswith("/yaw_") and name.endswith("/get_state")}
        if time.monotonic() > deadline:
            return found
        time.sleep(0.1)
        nodes = {n for n, _ in supervisor.node.get_node_names_and_namespaces()}


def _swap(name: str, domain: int, supervisor: Supervisor) -> int:
    try:
        new = controller_node_name(name)
        nodes = supervisor.wait_for_nodes({"chassis"}, timeout=5.0)
        if "chassis" not in nodes:
            raise LaunchError(f"no acm-sim run on ROS_DOMAIN_ID {domain} (no chassis "
                              f"node found)")
        # Each controller of the run, asked through its lifecycle service: services are
        # discovered with their endpoints, node names may come later (a user controller's
        # node is asked for if it is the one named, or if it is seen).
        states = {}
        # Only the nodes seen (and the one named): asking each absent built-in for its state
        # costs a 3 s timeout, five of them outlast a short run.
        seen = _controller_nodes(supervisor, nodes)
        for node in sorted({new} | seen):
            with contextlib.suppress(LaunchError):  # a node seen gets the long timeout
                states[node] = supervisor.state(node, timeout=10.0 if node in seen else 3.0)
        if new not in states:
            controllers = sorted(states) or ["none"]
            raise LaunchError(
                f"no standby {new} in the run on ROS_DOMAIN_ID {domain} (controllers: "
                f"{', '.join(controllers)}); a hot swap needs one started with the run: "
                f"`acm-sim run ... --standby {name}` (then swap-controller) or "
                f"`--swap-at T:{name}` (scheduled)")
        current = next((n for n, state in states.items() if state == "active"), "none")
        if current == new:
            print(f"{new} is already active")
            return 0
        supervisor.swap(None if current == "none" else current, new)
        print(f"swapped {current} -> {new} at sim t = {supervisor.sim_time:.3f} s")
        return 0
    finally:
        supervisor.close()
