"""The bag reader's decode allows after a message exactly what stock rosbags allows."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from acm_vehicle_model.protocol import contract

TYPESTORE: Typestore = get_typestore(Stores.ROS2_JAZZY)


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
