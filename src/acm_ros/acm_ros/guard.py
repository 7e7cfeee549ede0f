"""What keeps a lockstep node's results trustworthy, in the ROS layer: run membership (a
publisher from outside the run on a lockstep topic stops the node), readiness (announced
once the node can answer step 0) and the record of every wall-clock fallback it takes.

The protocol is defined in ``protocol.contract`` (RUN_ENV and the enclave, READY, EVENTS_ENV,
exit codes).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.subscription import Subscription
from std_msgs.msg import String

from acm_vehicle_model.protocol import contract

from .runtime import qos

# A publisher whose node the graph does not list yet (its discovery info comes separately
# from its endpoints) is given this long to appear before it counts as foreign.
UNKNOWN_NODE_GRACE_S = 2.0


def _steady(node: Node, period: float, callback: Callable[[], None]) -> object:
    return node.create_timer(period, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


class RunGuard:
    """Refuses to go on (``node.exit_code`` = EXIT_ISOLATION, ``node.finished``) once a
    publisher that is not part of this node's run appears on one of ``topics``. Subscribers
    from outside (viewers, recorders, ``ros2 topic echo``) are welcome."""

    def __init__(self, node: Node, topics: Sequence[str] | None = None,
                 period: float = 0.1, nameless: bool = True) -> None:
        """``nameless=False``: a publisher without a node name never counts as foreign (for a
        node started into a running graph; see ``foreign``)."""
        self.node = node
        self.nameless = nameless
        self.topics = list(contract.lockstep_topics() if topics is None else topics)
        self.enclave = contract.own_enclave()
        self.refused: str | None = None
        self._unknown_since: dict[tuple[str, str], float] = {}
        self._seen: frozenset[tuple[str, bytes]] = frozenset()
        _steady(node, period, self.check)

    def foreign(self, force: bool = False) -> list[str]:
        """Each foreign publisher as 'node NAME (enclave E) on TOPIC'. The nodes' enclaves
        are looked up only when the set of publishers (by endpoint GID) changed."""
        node = self.node
        publishers = {t: node.get_publishers_info_by_topic(t) for t in self.topics}
        seen = frozenset((t, bytes(i.endpoint_gid)) for t, infos in publishers.items()
                         for i in infos)
        if seen == self._seen and not self._unknown_since and not force:
            return []  # the same publishers as at the last full check
        self._seen = seen
        enclaves: dict[tuple[str, str], set[str]] = {}
        for name, namespace, enclave in node.get_node_names_and_namespaces_with_enclaves():
            enclaves.setdefault((name, namespace), set()).add(enclave)
        now = time.monotonic()
        unknown: dict[tuple[str, str], float] = {}
        out = []
        for topic, infos in publishers.items():
            for info in infos:
                key = (info.node_name, info.node_namespace)
                found = enclaves.get(key)
                full = f"{key[1].rstrip('/')}/{key[0]}"
                if not found:
                    # A node started into a running graph (after a kill, on a loaded machine)
                    # was seen never to learn the run's own nodes' names within 10 s: a joiner
                    # leaves nameless publishers to the nodes there from step 0, whose guards
                    # refuse them, and refuses only named foreign ones.
                    if not self.nameless:
                        continue
                    since = self._unknown_since.get(key, now)
                    unknown[key] = since
                    if now - since > UNKNOWN_NODE_GRACE_S:
                        out.append(f"node {full!r} (not in the ROS graph) on {topic}")
                    continue
                # Two runs may both have a node of this name: any foreign one is foreign.
                others = sorted(found - {self.enclave})
                if others:
                    out.append(f"node {full!r} (enclave {others[0]!r}) on {topic}")
        self._unknown_since = unknown
        return out

    def check(self, force: bool = False) -> bool:
        """True if the node may go on; on the first foreign publisher: log, stop, exit 6.
        ``force``: look every publisher up again (the chassis does before it reports)."""
        if self.refused is not None:
            return False
        found = self.foreign(force)
        if not found:
            return True
        self.refused = "; ".join(found)
        message = (f"foreign publisher(s) on lockstep topics: {self.refused}; this run "
                   f"({self.enclave}) does not share its topics: stopping")
        self.node.get_logger().error(message)
        print(f"error: {message}", flush=True)
        self.node.exit_code = contract.EXIT_ISOLATION  # type: ignore[attr-defined]
        self.node.finished = True  # type: ignore[attr-defined]
        return False


class ReadyAnnouncer:
    """Publishes the node's name on READY once every subscription in ``subscriptions`` has
    matched a publisher and ``extra()`` (if given) holds; the chassis waits for it."""

    def __init__(self, node: Node, subscriptions: Sequence[Subscription],
                 extra: Callable[[], bool] | None = None,
                 on_ready: Callable[[], None] | None = None) -> None:
        self.node = node
        self.subscriptions = list(subscriptions)
        self.extra = extra
        self.on_ready = on_ready
        self.ready = False
        self.pub = node.create_publisher(String, contract.READY.name,
                                         qos(contract.READY_QOS))
        self._timer = _steady(node, 0.01, self.check)

    def check(self) -> None:
        if self.ready:
            return
        if any(s.get_publisher_count() < 1 for s in self.subscriptions):
            return
        if self.extra is not None and not self.extra():
            return
        self.ready = True
        self.pub.publish(String(data=self.node.get_name()))
        if self.on_ready is not None:
            self.on_ready()
        self.node.destroy_timer(self._timer)  # type: ignore[arg-type]


class FallbackLog:
    """Every wall-clock fallback a node takes (a command given up on after a wall timeout, a
    step passed over): logged, and appended to ``<EVENTS_ENV>/<node>.events.jsonl`` for the
    launcher, which reports them in the run's result (``wall_clock_fallbacks``)."""

    def __init__(self, node: Node) -> None:
        self.node = node
        directory = os.environ.get(contract.EVENTS_ENV, "")
        self.path = Path(directory) / f"{node.get_name()}.events.jsonl" if directory else None
        self.count = 0

    def record(self, step: int, kind: str, detail: str, *, log: bool = True) -> None:
        """``log`` False: recorded, not logged (a node that sums a repeated kind up)."""
        self.count += 1
        if log:
            self.node.get_logger().warning(
                f"wall-clock fallback at step {step}: {kind}: {detail}")
        if self.path is None:
            return
        line = json.dumps({"step": step, "node": self.node.get_name(), "kind": kind,
                           "detail": detail, "wall": time.time()})
        try:
            with open(self.path, "a", encoding="utf-8") as f:
                f.write(line + "\n")
        except OSError as exc:  # the log line above still says it
            self.node.get_logger().error(f"cannot record the fallback in {self.path}: {exc}")

