"""The chassis: ``core`` (the chassis node's step: plant, gyro, series, digest) and ``node``."""
