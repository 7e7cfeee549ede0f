"""Recorder node: every topic of the graph into a rosbag2 bag (MCAP or sqlite3), raw CDR.

    ros2 run bag_tools recorder --ros-args -p bag_path:=out/bags/run1 [-p storage:=sqlite3]

At start-up it subscribes to the graph's contract topics
(``acm_vehicle_model.protocol.contract``, with their contract QoS; ``contract_topics:=false``
to skip), so its readers exist before the chassis starts stepping. It also polls the graph
(``discovery_period``) and subscribes to each other topic that has a publisher. Subscriptions
are ``raw=True`` (the CDR bytes go to the bag untouched), with a QoS that matches every
offering publisher: reliable and transient-local when they all offer it (so the history a
lockstep publisher sent before the recorder matched still arrives), keep-last 1000; a
publisher that offers less makes it re-subscribe.
/rosout and /parameter_events are skipped unless ``include_ros_internal`` is set.

Bag timestamps are the receive time (wall clock, ns, taken in the callback: the EventsExecutor
gives no message info), as rosbag2 does; the analysis tools use the header stamps (sim time).
The callback only queues ``(topic, receive time, bytes)`` (``write_queue.ReceiveQueue``); the
queue goes to the bag in one batch every 0.1 s and at each flush.
metadata.yaml keeps each topic's RIHS01 type hash (from the publisher) and the publishers'
offered QoS. ``flush_period`` (s): the bag is flushed (MCAP chunk closed / sqlite3 committed)
at least that often, so a SIGKILL loses at most about that much.

Stop: SIGINT or SIGTERM. The node then drains and closes the bag (summary, metadata.yaml); a
second signal closes at once. Draining: with ``expected_steps`` > 0 until each of
``expected_topics`` (default: ``topics.startup_topics()``) holds ``expected_steps`` messages
(exchange steps + 1), at most ``drain_timeout`` s; without, until nothing has arrived for
``drain_idle`` s. Message counts per topic are printed at close. The expectation goes into the
custom data at open (``acm.expected_steps``, ``acm.expected_topics``), the verdict at close
(``acm.complete``, ``acm.missing``); an incomplete bag prints one line per short topic and
exits 5.
Storage errors (disk full, ...): one line naming the file, the bag is abandoned as it was at
the last flush (``bag-tools salvage`` recovers it), exit 2. At start, less than
``recorder.MIN_FREE_BYTES`` free or a bag_path that cannot be created: one line, exit 2.
``ready_node`` (default empty): once the subscriptions of ``ready_topics`` (default: what chassis,
corners and driver publish from step 0) have all matched a publisher, a node of that name is
created — put it in the chassis's ``expected_nodes`` and the run starts only then.
Custom data (``scenario``, ``mu``, ``speed``, ``exchange_rate``, ``controller``,
``vehicle_file``, ``duration``, ``plant``, and ``custom_data`` = ["key=value", ...]) are
stored as strings.
"""

from __future__ import annotations

import importlib
import json
import math
import signal
import sys
import time
from operator import itemgetter
from pathlib import Path
from types import FrameType
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription

from acm_ros import runtime

from . import completeness
from .qos import SubscriptionQos, make_qos, subscription_qos
from .recorder import BYTES_PER_STEP, MIN_FREE_BYTES, BagRecorder, BagWriteError
from .storage import STORAGES
from .topics import codec_topics, contract_topics, startup_topics
from .typestore import canonical_cdr, typestore
from .write_queue import ReceiveQueue

# Topics of every ROS graph that say nothing about the run (recorded only on request).
ROS_INTERNAL_TOPICS = frozenset({"/rosout", "/parameter_events"})
# Topics whose messages rcl serialises itself (not our code): the recorder rewrites them.
RCL_SERIALISED = "/transition_event"
CUSTOM_DATA_PARAMS = ("scenario", "mu", "speed", "exchange_rate", "controller", "vehicle_file",
                      "duration", "plant")


def _to_str(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)  # round-trips exactly
    if isinstance(value, list | tuple):
        return json.dumps(list(value))
    return str(value)


def _message_class(msgtype: str) -> Any:
    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def _offered(profile: QoSProfile) -> Any:
    return make_qos(int(profile.history), int(profile.depth), int(profile.reliability),
                    int(profile.durability), profile.deadline.nanoseconds,
                    profile.lifespan.nanoseconds, int(profile.liveliness),
                    profile.liveliness_lease_duration.nanoseconds,
                    bool(profile.avoid_ros_namespace_conventions))


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        self.subs: dict[str, tuple[Subscription, SubscriptionQos, str]] = {}
        # Written as received (canonical and 4-byte aligned on the wire); every other topic
        # loses the transport's padding (typestore.canonical_cdr).
        self.raw_topics = codec_topics()
        self.ignored: set[str] = set()
        self.bag: BagRecorder | None = None
        self.queue = ReceiveQueue(self.flush_now)
        self.finished = False
        # First thing after the node exists (a chassis may wait for the node's name): the
        # readers buffer from now on; callbacks run only once the bag is open and spinning.
        if bool(self.declare_parameter("contract_topics", True).value):
            self.subscribe_contract_topics()
        bag_path = str(self.declare_parameter("bag_path", "").value)
        storage = str(self.declare_parameter("storage", "mcap").value)
        self.flush_period = runtime.float_parameter(self, "flush_period", 0.5)
        discovery = runtime.float_parameter(self, "discovery_period", 0.1)
        self.include_internal = bool(self.declare_parameter("include_ros_internal", False).value)
        self.drain_idle = runtime.float_parameter(self, "drain_idle", 0.3)
        self.drain_timeout = runtime.float_parameter(self, "drain_timeout", 3.0)
        # No message for this long after the first: the graph is gone; close the bag, exit 4.
        self.idle_timeout = runtime.float_parameter(self, "idle_timeout", 30.0)
        if not (math.isfinite(self.idle_timeout) and self.idle_timeout > 0.0):
            raise ValueError(
                f"idle_timeout: must be a finite number > 0, got {self.idle_timeout!r}")
        self.ready_name = str(self.declare_parameter("ready_node", "").value)
        self.ready_topics = [t for t in self.declare_parameter(
            "ready_topics", startup_topics()).value if t]
        self.ready_node: Node | None = None
        # Messages each per-step topic must hold (exchange steps + 1; 0 = unknown, no check).
        self.expected = completeness.expected(
            int(self.declare_parameter("expected_steps", 0).value),
            [str(t) for t in self.declare_parameter("expected_topics", [""]).value])
        if not bag_path:
            raise ValueError("bag_path: required (a directory that does not exist yet)")
        if storage not in STORAGES:
            raise ValueError(f"storage: {storage!r} is not one of {', '.join(STORAGES)}")
        for name, value in (("flush_period", self.flush_period),
                            ("discovery_period", discovery)):
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name}: must be > 0 s, got {value!r}")
        custom: dict[str, str] = {}
        dynamic = ParameterDescriptor(dynamic_typing=True)
        for key in CUSTOM_DATA_PARAMS:
            value = self.declare_parameter(key, None, dynamic).value
            if value is not None and value != "":
                custom[key] = _to_str(value)
        for item in self.declare_parameter("custom_data", [""]).value:
            if item:
                key, sep, value = str(item).partition("=")
                if not sep or not key:
                    raise ValueError(f"custom_data: expected 'key=value', got {item!r}")
                custom[key] = value

        self.publisher_count: dict[str, int] = {}
        self.polls = 0
        self.refresh_every = max(1, round(1.0 / discovery))
        self.last_message = time.monotonic()
        self.received = False
        self.seen = 0  # messages received as of the last check_drain
        self.stop_requested: float | None = None
        self.close_requested = False  # a second signal: close without draining
        self.exit_code = 0
        typestore()  # loaded now (~1 s), not at the first add_topic with the graph running
        # Last: nothing below can fail, so an opened bag is always closed in destroy_node.
        self.bag = BagRecorder(Path(bag_path).absolute(), storage, custom, self.flush_period,
                               self.expected, MIN_FREE_BYTES)
        self.queue.due[0] = time.time_ns() + self.bag.flush_period_ns
        self.get_logger().info(f"recording to {self.bag.path} ({storage}), custom data {custom}"
                               + (f", expecting {self.expected.steps} messages on each of "
                                  f"{len(self.expected.topics)} topics"
                                  if self.expected.steps else ""))
        estimate = self.expected.steps * BYTES_PER_STEP
        if 0 <= self.bag.free_bytes < estimate:  # may still fit: warn, the run decides
            self.get_logger().warning(
                f"{self.bag.free_bytes / 1e6:.1f} MB free for a bag of about "
                f"{estimate / 1e6:.1f} MB: the recording stops if the disk fills up")
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(discovery, self.discover, clock=steady)
        self.create_timer(min(0.1, self.flush_period), self.flush, clock=steady)
        self.create_timer(0.05, self.check_drain, clock=steady)
        if self.ready_name:
            self.ready_timer = self.create_timer(0.02, self.check_ready, clock=steady)
        self.discover()
        # Drain before closing: replaces run_node's handlers (which would stop the loop at once);
        # ``finished`` then ends the loop, and run_node's destroy_node closes the bag.
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self.on_signal)

    # --- subscriptions ------------------------------------------------------------------------
    def subscribe_contract_topics(self) -> None:
        """Subscribe at once to the contract's topics with their contract QoS: the readers then
        exist before the chassis starts stepping (discovery alone may be late under load, and
        a transient-local publisher keeps only its last 100 messages)."""
        for known in contract_topics():
            spec = known.qos
            self.subscribe(known.name, known.msgtype,
                           SubscriptionQos(spec.reliable, spec.transient_local,
                                           max(1000, spec.depth)))

    def subscribe(self, topic: str, msgtype: str, sq: SubscriptionQos) -> None:
        try:
            cls = _message_class(msgtype)
        except (ImportError, AttributeError, ValueError):
            self.get_logger().warning(f"{topic}: type {msgtype} not importable; not recorded")
            self.ignored.add(topic)
            return
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=sq.depth,
            reliability=ReliabilityPolicy.RELIABLE if sq.reliable
            else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if sq.transient_local
            else DurabilityPolicy.VOLATILE)
        old = self.subs.pop(topic, None)
        if old is not None:
            self.destroy_subscription(old[0])
        self.subs[topic] = (self.create_subscription(
            cls, topic, self.queue.callback(topic), qos, raw=True), sq, msgtype)

    def discover(self) -> None:
        """New topics with a publisher: subscribe; known ones: keep the offered QoS up to date
        and re-subscribe if a publisher offers less than the reader asks (no match else)."""
        if self.bag is None or self.stop_requested is not None:
            return
        self.polls += 1
        refresh = self.polls % self.refresh_every == 0
        for topic, types in self.get_topic_names_and_types():
            if topic in self.ignored:
                continue
            if not refresh and topic in self.subs and topic in self.bag.connections:
                continue  # settled: its publishers are re-checked about once a second
            if topic in ROS_INTERNAL_TOPICS and not self.include_internal:
                self.ignored.add(topic)
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue  # only subscribers so far: the offered QoS is not known yet
            if len(types) != 1 or (topic in self.subs and types[0] != self.subs[topic][2]):
                self.get_logger().warning(f"{topic}: type(s) {types}; not recorded")
                self.ignored.add(topic)
                self.write_pending()  # what it delivered so far is recorded, as it was before
                old = self.subs.pop(topic, None)
                if old is not None:
                    self.destroy_subscription(old[0])
                continue
            offered = [_offered(i.qos_profile) for i in infos]
            if topic in self.bag.connections:
                if len(infos) != self.publisher_count.get(topic):
                    self.publisher_count[topic] = len(infos)
                    self.bag.add_offered_qos(topic, offered)
            else:
                self.publisher_count[topic] = len(infos)
                try:
                    self.add_to_bag(topic, types[0], offered, str(infos[0].topic_type_hash))
                except BagWriteError as exc:
                    self.storage_failed(exc)
                    return
            wanted = subscription_qos(offered)
            have = self.subs[topic][1] if topic in self.subs else None
            if have is None or (have.reliable and not wanted.reliable) or (
                    have.transient_local and not wanted.transient_local):
                if have is not None:
                    self.get_logger().warning(f"{topic}: publisher offers less than the "
                                              f"recorder asked for; re-subscribing")
                self.subscribe(topic, types[0], wanted)

    def add_to_bag(self, topic: str, msgtype: str, offered: list[Any], type_hash: str) -> None:
        """Register the topic in the bag (``BagWriteError`` if the storage fails)."""
        # What arrived before goes in first: the channel record lands where it did when every
        # message was written in its callback (just before the topic's first message).
        self.write_pending()
        bag = self.bag
        if bag is None or topic in bag.ids:
            return  # the bag failed, or a queued message of the topic has just added it
        bag.add_topic(topic, msgtype, offered, type_hash)
        if topic in bag.hash_mismatches:
            self.get_logger().warning(f"{topic}: publisher type hash {type_hash} differs from "
                                      f"the Jazzy type store's; decoding may fail")

    def add_subscribed_topic(self, topic: str) -> None:
        """A message arrived before discovery saw the publisher: add the topic now."""
        infos = self.get_publishers_info_by_topic(topic)
        self.publisher_count[topic] = len(infos)
        self.add_to_bag(topic, self.subs[topic][2], [_offered(i.qos_profile) for i in infos],
                        str(infos[0].topic_type_hash) if infos else "")

    # --- writing and flushing ---------------------------------------------------------------
    def write_pending(self) -> None:
        """Write what the callbacks queued, in arrival order (no flush)."""
        batch = self.queue.take()
        bag = self.bag
        if bag is None or not batch:
            return  # bag None: closed, nothing can be written any more
        raw, subs = self.raw_topics, self.subs
        batch = [m if m[0] in raw or m[0] not in subs
                 else (m[0], m[1], canonical_cdr(subs[m[0]][2], m[2],
                                                 rewrite=m[0].endswith(RCL_SERIALISED)))
                 for m in batch]
        try:
            self.write_batch(bag, batch)
        except BagWriteError as exc:
            self.storage_failed(exc)

    def write_batch(self, bag: BagRecorder, batch: list[tuple[str, int, bytes]]) -> None:
        """``batch`` into ``bag``, each topic added right before its first message."""
        unknown = set(map(itemgetter(0), batch)).difference(bag.ids)
        if not unknown:
            bag.write_batch(batch)
            return
        dropped = {t for t in unknown if t not in self.subs}  # since ignored, never added
        if dropped:
            batch = [m for m in batch if m[0] not in dropped]
            unknown -= dropped
        start = 0
        for i, (topic, _, _) in enumerate(batch):
            if topic in unknown:  # its first message: the topic goes in right before it
                unknown.discard(topic)
                bag.write_batch(batch[start:i])
                start = i
                self.add_subscribed_topic(topic)
                if not unknown:
                    break
        bag.write_batch(batch[start:])

    def flush_now(self) -> None:
        """Write what the callbacks queued and flush the bag (MCAP chunk / sqlite3 commit)."""
        self.write_pending()
        bag = self.bag
        if bag is not None:
            try:
                bag.flush()
            except BagWriteError as exc:
                self.storage_failed(exc)
                return
            self.queue.due[0] = time.time_ns() + bag.flush_period_ns

    def storage_failed(self, exc: BagWriteError) -> None:
        """The bag's storage failed (it is abandoned as of the last flush): one line, stop
        recording, exit 2."""
        bag, self.bag = self.bag, None
        if bag is None:
            return
        print(f"recorder: error: {exc}; recording stopped, the {bag.flushed} messages of the "
              f"last flush are recoverable with `bag-tools salvage {bag.path}`",
              file=sys.stderr, flush=True)
        self.finish(2)

    def close_bag(self, exit_code: int = 0) -> None:
        """Write what is queued, close the bag, print the counts and what is missing, then
        end the node: ``exit_code`` if given, else 5 for an incomplete bag, 2 if the storage
        failed, else 0."""
        self.flush_now()
        bag, self.bag = self.bag, None
        if bag is None:
            return  # the storage failed (storage_failed said so) or closed already
        verdict = bag.completeness()
        try:
            counts = bag.close()
        except BagWriteError as exc:
            self.bag = bag
            self.storage_failed(exc)
            return
        total = sum(counts.values())
        print(f"recorder: closed {bag.path}: {total} messages on {len(counts)} topics",
              flush=True)
        for topic, count in counts.items():
            print(f"recorder:   {topic}: {count}", flush=True)
        for topic, held, want in verdict.shortfalls():
            print(f"recorder: incomplete: {topic} has {held} of {want} messages",
                  file=sys.stderr, flush=True)
        self.finish(exit_code or (5 if verdict.complete is False else 0))

    def flush(self) -> None:
        """Timer (0.1 s): flush when the period has passed without a message doing it; else
        write the queue into the bag anyway, so that it holds ~0.1 s, whatever the period."""
        if self.bag is not None and self.bag.flush_due():
            self.flush_now()
        else:
            self.write_pending()

    def finish(self, exit_code: int | None = None) -> None:
        if exit_code is not None:
            self.exit_code = exit_code
        self.finished = True

    def on_signal(self, signum: int, _frame: FrameType | None) -> None:
        # Only flags: the handler may run in the middle of a write. check_drain closes (and
        # sets the exit code, which run_node reads before destroy_node).
        if self.close_requested:
            self.finish()  # third signal: end now, destroy_node closes the bag
        elif self.stop_requested is not None:
            self.close_requested = True  # second signal: close without draining
        else:
            self.stop_requested = time.monotonic()

    def check_ready(self) -> None:
        """Once every ``ready_topics`` subscription has matched a publisher, create the node
        ``ready_node``: a launcher that lists it in the chassis's ``expected_nodes`` makes the
        run start only when the recorder will get all of it (from step 0, /clock included)."""
        if self.ready_node is not None:
            return
        for topic in self.ready_topics:
            sub = self.subs.get(topic)
            if sub is None or sub[0].get_publisher_count() < 1:
                return
        # Not remapped: `-r __node:=recorder` would otherwise rename it like this node.
        self.ready_node = Node(self.ready_name, context=self.context, use_global_arguments=False)
        self.destroy_timer(self.ready_timer)
        self.get_logger().info(f"matched the publishers of {len(self.ready_topics)} topics; "
                               f"node {self.ready_name!r} signals ready")

    def check_drain(self) -> None:
        if self.bag is None:
            return  # closed, or the storage failed
        now = time.monotonic()
        received = self.queue.received()
        if received != self.seen:  # new messages since the last check (every 50 ms)
            self.seen = received
            self.last_message = now
            self.received = True
        if self.close_requested:
            self.close_bag()
        elif self.stop_requested is None:
            if self.received and now - self.last_message > self.idle_timeout:
                self.get_logger().error(f"no message for {self.idle_timeout:g} s: the graph "
                                        "is gone; closing the bag and exiting")
                self.close_bag(4)
        elif self.drained(now, self.stop_requested):
            self.close_bag()

    def drained(self, now: float, stopped: float) -> bool:
        """Done draining: every expected topic holds its count (known expectation), or
        nothing arrived for ``drain_idle`` (unknown); at the latest after ``drain_timeout``."""
        if now - stopped >= self.drain_timeout:
            return True
        if self.expected.steps <= 0:
            return now - self.last_message >= self.drain_idle
        self.write_pending()  # the counts are the bag's: what is queued goes in first
        return self.bag is None or not self.expected.missing(self.bag.counts())

    def destroy_node(self) -> None:
        if self.ready_node is not None:
            self.ready_node.destroy_node()
            self.ready_node = None
        self.close_bag()  # not closed yet (third signal, ROS shutdown): what was received
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    raise SystemExit(runtime.run_node(RecorderNode, args))
