"""The node runtime every node process shares: QoS objects, parameters, scheduling, the
executor loop (``runtime``) and what keeps a node's results trustworthy in the graph: run
membership, readiness and the record of wall-clock fallbacks (``guard``)."""
