"""The base package. Its top-level modules are the pure core (no rclpy: vehicle parameters,
the model's compiled kernels, the plant interface, the recorded series, results and metrics);
``protocol`` is the graph protocol and ``shell`` the node runtime (docs/architecture.md)."""
