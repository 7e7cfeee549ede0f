"""The graph protocol: what the nodes exchange and how it is put on the wire.

- ``contract``: topics, message types, frames, QoS, run membership (enclave), exit codes.
  Plain values, no rclpy: the launcher and the bag tools use it without ROS.
- ``messages``: the core's wire values (``acm_vehicle_model.exchange``) copied into and out of
  the standard ROS messages, field by field.
- ``codecs``: the same copies as raw CDR for the hot paths (a serialised template with named
  numeric slots), the canonical CDR of any message and the CDR padding model.

This package file imports nothing: ``contract`` must stay importable without rclpy and the
message packages, which ``messages`` and ``codecs`` need.
"""
