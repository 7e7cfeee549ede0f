"""Every message the graph publishes is canonical CDR: a recorded bag, read with stock rosbags
only, decodes, and re-serialising each message gives back the recorded bytes.

On the wire, Fast DDS pads a delivered message with up to 3 zero bytes to a multiple of 4
(the per-step messages already are one), and rcl's own lifecycle events carry stale padding
bytes: the recorder drops the transport's padding and rewrites rcl's events
(``bag_writer.canonical_cdr``), and keeps everything else as received — so the check here is
exact and still sees a publisher of ours that sends stale padding (``/diagnostics`` did).
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from acm_vehicle_model import contract
from acm_vehicle_sim.graph_run import run_graph

from .conftest import run_options

TYPESTORE: Typestore = get_typestore(Stores.ROS2_JAZZY)


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """0.5 s with LQG, a swap to P (both announce on /yaw_controller/active: "yaw_lqg",
    "none", "yaw_p") and a fault (diagnostics of two layouts), recorded."""
    out = tmp_path_factory.mktemp("canonical")
    options = run_options("lane_change", "--duration", "0.5", "--controller", "lqg",
                          "--swap-at", "0.2:p", "--fault", "0.1:rl:offset:0.01", out=out)
    result = run_graph(options)
    assert result.bag is not None
    return result.bag


def test_every_recorded_message_is_rosbags_serialisation_of_itself(bag: Path) -> None:
    counts: Counter[str] = Counter()
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        for conn, _, raw in reader.messages():
            msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)  # raises on a size mismatch
            canonical = bytes(TYPESTORE.serialize_cdr(msg, conn.msgtype))
            assert bytes(raw) == canonical, (conn.topic, bytes(raw).hex())
            counts[conn.topic] += 1
    published = {t.name for t in (
        contract.CLOCK, contract.ODOM, contract.IMU, contract.FRONT_STEER_CMD,
        contract.REAR_STEER_CMD, contract.DIAGNOSTICS, contract.ACTIVE_CONTROLLER,
        *(contract.corner_state(c) for c in ("fl", "fr", "rl", "rr")),
        *(contract.controller_signals(n) for n in ("yaw_lqg", "yaw_p")))}
    assert published <= set(counts), sorted(counts)  # every kind of message was checked
    assert counts[contract.DIAGNOSTICS.name] >= 4  # one per corner at least
    assert counts[contract.ACTIVE_CONTROLLER.name] >= 3


@pytest.mark.parametrize("extra", [0, 1, 3, 4, 8])
def test_the_reader_allows_after_a_message_what_rosbags_allows(extra: int) -> None:
    """At most the 3 bytes of end padding; rclpy's 68-byte buffer of a 60-byte JointState
    (8 more), as the codecs once sent it, is refused by both."""
    from bag_tools.bag_reader import BagError, decode

    msgtype = contract.FRONT_STEER_CMD.type
    msg = TYPESTORE.types[msgtype](
        header=TYPESTORE.types["std_msgs/msg/Header"](
            stamp=TYPESTORE.types["builtin_interfaces/msg/Time"](sec=1, nanosec=5), frame_id=""),
        name=[contract.FRONT_STEER_JOINT], position=np.array([0.01]), velocity=np.array([]),
        effort=np.array([]))
    raw = bytes(TYPESTORE.serialize_cdr(msg, msgtype)) + bytes(extra)
    assert len(raw) == 60 + extra
    if extra <= 3:
        assert decode(raw, msgtype).position[0] == 0.01
        assert TYPESTORE.deserialize_cdr(raw, msgtype).position[0] == 0.01
    else:
        with pytest.raises(BagError, match=f"{extra} bytes after the end"):
            decode(raw, msgtype)
        with pytest.raises(SerdeError, match="size mismatch"):
            TYPESTORE.deserialize_cdr(raw, msgtype)
