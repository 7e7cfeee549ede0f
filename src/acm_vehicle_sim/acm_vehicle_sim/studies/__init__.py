"""What is run many times or judged: evaluation, standard tests, report card, courses,
frequency response, calibration, sweeps, bench, soak, and how results are shown."""
