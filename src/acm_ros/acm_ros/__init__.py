"""The ROS 2 side every node of the graph shares (the model package imports no ROS).

- ``messages``: the core's wire values (``acm_vehicle_model.exchange``) copied into and out of
  the standard ROS messages, field by field.
- ``codecs``: the same copies as raw CDR for the hot paths (a serialised template with named
  numeric slots), the canonical CDR of any message and the CDR padding model.
- ``runtime``: ``run_node`` (rclpy init, executor, exit codes), typed parameters, the QoS of
  ``acm_vehicle_model.protocol.contract`` as rclpy profiles, the idle watch.
- ``guard``: the run guard (enclave membership of publishers, input counters).
"""
