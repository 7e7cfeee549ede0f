"""The graph's topics as the bag tools know them (pure: from
``acm_vehicle_model.protocol.contract``)."""

from __future__ import annotations

from dataclasses import dataclass

from acm_vehicle_model.corners import CORNERS
from acm_vehicle_model.protocol import contract

# graph.node_specs.controller_node_name(...) of yaw_controller.controllers.CONTROLLERS
CONTROLLER_NODES = ("yaw_p", "yaw_lqg", "yaw_ff", "yaw_4ws", "yaw_hinf")


@dataclass(frozen=True)
class KnownTopic:
    name: str
    msgtype: str
    qos: contract.QosSpec


def contract_topics() -> list[KnownTopic]:
    """Every topic of the contract with its type and QoS, incl. both controllers' topics."""
    lockstep = contract.LOCKSTEP_QOS
    out = [KnownTopic(contract.CLOCK.name, contract.CLOCK.type, contract.CLOCK_QOS),
           KnownTopic(contract.ACTIVE_CONTROLLER.name, contract.ACTIVE_CONTROLLER.type,
                      contract.LATCHED_QOS)]
    topics = [contract.ODOM, contract.IMU, contract.WHEELS, contract.FRONT_STEER_CMD,
              contract.REAR_STEER_CMD, contract.FRONT_CORRECTION]
    topics += [contract.corner_state(c.label) for c in CORNERS]
    topics += [contract.controller_signals(node) for node in CONTROLLER_NODES]
    out += [KnownTopic(t.name, t.type, lockstep) for t in topics]
    return out


def startup_topics() -> list[str]:
    """What chassis, corners and driver publish from the first exchange step on (on the
    simple plant; the launcher passes a multibody run's, ``per_step_topics("multibody")``):
    a recorder that has matched their publishers on all of these misses nothing of a run."""
    return contract.per_step_topics()


def codec_topics() -> frozenset[str]:
    """The per-step topics the nodes publish through their raw codecs: canonical CDR with a
    4-byte-aligned length, so they reach the recorder exactly as rosbags would serialise
    them (every other topic loses the transport's padding, ``typestore.canonical_cdr``)."""
    names = [*contract.per_step_topics("multibody"), contract.REAR_STEER_CMD.name,
             contract.FRONT_CORRECTION.name]
    names += [contract.controller_signals(node).name for node in CONTROLLER_NODES]
    return frozenset(names)
