"""The ``acm-sim`` command: ``main`` (entry point and dispatch), ``parser`` (the options, each
checked as it is parsed), ``run`` (`run` and `simulate`), ``sweep`` (`sweep`), ``demo``."""
