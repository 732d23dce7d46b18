"""Bounds on what one library call may ask for, so a request cannot exhaust memory."""

MAX_DURATION = 100_000.0  # s
MIN_SAMPLE_DT = 1e-6  # s
MAX_SAMPLES = 20_000_000  # samples per trajectory
MIN_TOLERANCE = 1e-14
MAX_TOLERANCE = 1e-3
