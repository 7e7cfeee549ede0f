"""The ROS 2 Jazzy type store (pure: no rclpy) and the canonical CDR of a message by it."""

from __future__ import annotations

from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

_TYPESTORE: Typestore | None = None


def typestore() -> Typestore:
    """The ROS 2 Jazzy type store (message definitions, RIHS01 hashes, CDR codecs)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def canonical_cdr(msgtype: str, data: bytes, *, rewrite: bool = False) -> bytes:
    """``data`` without the transport's padding: Fast DDS pads a delivered message with up to
    3 zero bytes to a multiple of 4, which change no value but make the bytes differ from the
    message's CDR (rosbags' ``serialize_cdr`` of it). ``rewrite``: the whole message as rosbags
    serialises it — for messages rcl serialises itself (lifecycle ``transition_event``), which
    carry stale bytes in their alignment padding. Anything else is kept as received, so a
    publisher that sends non-canonical bytes shows in the bag."""
    store = typestore()
    if msgtype not in store.fielddefs:
        return data
    try:
        canonical = bytes(store.serialize_cdr(store.deserialize_cdr(data, msgtype), msgtype))
    except Exception:  # rosbags raises several kinds on a malformed message: keep it as is
        return data
    if rewrite:
        return canonical
    tail = data[len(canonical):]
    if data[:len(canonical)] == canonical and len(tail) <= 3 and not any(tail):
        return canonical
    return data
