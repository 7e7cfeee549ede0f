"""`acm-sim sweep`: ``scenarios`` (grids and seeded samples), ``rows`` (a chunk through the
engine), ``tasks`` (the plan, a task embedded or on a worker), ``execute`` (embedded or Dask,
chunk files, resume), ``figures`` (heat maps, summary). docs/sweeps.md."""
