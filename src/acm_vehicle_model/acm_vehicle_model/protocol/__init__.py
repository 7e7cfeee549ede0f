"""The graph protocol as plain values: ``contract`` (topics, message types, frames, QoS, run
membership (enclave), exit codes). No rclpy: the launcher and the bag tools use it without
ROS; ``acm_ros`` turns it into rclpy profiles and messages."""
