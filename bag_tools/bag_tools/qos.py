"""QoS for the recorder (pure: no rclpy): the publishers' offered QoS as rosbags ``Qos``
(metadata.yaml), and the subscription QoS that matches every offering publisher."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)


def make_qos(history: int, depth: int, reliability: int, durability: int, deadline_ns: int,
             lifespan_ns: int, liveliness: int, lease_ns: int, avoid_ros_namespace: bool) -> Qos:
    """A rosbags ``Qos`` from rmw enum values (rclpy's policies have the same numbers)."""
    def enum_or_unknown(cls: type[QosHistory] | type[QosReliability] | type[QosDurability]
                        | type[QosLiveliness], value: int) -> object:
        try:
            return cls(value)
        except ValueError:
            return cls.UNKNOWN
    return Qos(
        history=cast("QosHistory", enum_or_unknown(QosHistory, history)),
        depth=depth,
        reliability=cast("QosReliability", enum_or_unknown(QosReliability, reliability)),
        durability=cast("QosDurability", enum_or_unknown(QosDurability, durability)),
        deadline=_qos_time(deadline_ns),
        lifespan=_qos_time(lifespan_ns),
        liveliness=cast("QosLiveliness", enum_or_unknown(QosLiveliness, liveliness)),
        liveliness_lease_duration=_qos_time(lease_ns),
        avoid_ros_namespace_conventions=avoid_ros_namespace,
    )


def _qos_time(ns: int) -> QosTime:
    return QosTime(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


@dataclass(frozen=True)
class SubscriptionQos:
    reliable: bool
    transient_local: bool
    depth: int


def subscription_qos(offered: Sequence[Qos], min_depth: int = 1000) -> SubscriptionQos:
    """The QoS that matches every offering publisher and loses as little as possible.

    Reliable only if every publisher is reliable (a reliable reader does not match a
    best-effort writer); transient-local only if every publisher is (same rule), so that the
    history a transient-local publisher sent before the recorder matched is still received.
    The reader's keep-last depth is generous: it only buffers while the recorder catches up.
    """
    reliable = bool(offered) and all(q.reliability == QosReliability.RELIABLE for q in offered)
    latched = bool(offered) and all(q.durability == QosDurability.TRANSIENT_LOCAL
                                    for q in offered)
    depth = max([min_depth, *(q.depth for q in offered)])
    return SubscriptionQos(reliable, latched, depth)
