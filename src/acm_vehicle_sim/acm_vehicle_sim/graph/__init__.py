"""The node graph: its options, its processes, the launcher, a run through it, scripted events,
the supervisor node, hot swaps."""
