"""In-process execution of the lockstep exchange: one vehicle (``lockstep``), many (``batch``),
a configured run (``inprocess``); no ROS."""
