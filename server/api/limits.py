"""Limits of the REST API, tighter than the library's (`walker_core.limits`), so that no single
request can hold the server's CPU or memory for long. Every one is enforced with a 4xx that names
the field and the limit, and listed in the README (`## REST API`).
"""

from __future__ import annotations

import os

# ----- one simulation -----
MAX_DURATION = 600.0  # s
MIN_SAMPLE_DT = 1e-6  # s (the library's floor)
MAX_SAMPLES = 200_000  # samples per response: floor(duration / sample_dt) + 1
#: duration / (2 pi sqrt(mass / stiffness)) <= this: bounds the number of stance phases, hence
#: the integrator's work and the event buffers (the assignment's walker at 600 s: ~1,070).
MAX_SPRING_PERIODS = 5_000.0

# ----- accepted parameter ranges (valid physics, capped so that every run stays bounded) -----
MIN_STIFFNESS = 1e-3  # N/m  (the minima keep every quantity far from float underflow)
MAX_STIFFNESS = 1e7  # N/m
MAX_ABS_ENERGY = 1e9  # J
MIN_MASS = 1e-3  # kg
MAX_MASS = 10_000.0  # kg
MIN_REST_LENGTH = 1e-3  # m
MAX_REST_LENGTH = 100.0  # m
MIN_GRAVITY = 1e-3  # m/s^2
MAX_GRAVITY = 100.0  # m/s^2
MAX_ABS_POSITION = 1e6  # m (start x, foot positions)
MAX_START_HEIGHT = 1_000.0  # m
MAX_ABS_SPEED = 1_000.0  # m/s (start dy)

# ----- gaits -----
MAX_CONVERGENCE_DURATION = 300.0  # s of the default-start run checked for convergence

# ----- stability maps -----
MAX_BRANCH_SPAN_ANGLE = 30.0  # deg: the widest touchdown-angle range of POST /api/branches
MAX_BRANCH_FACTOR_STIFFNESS = 4.0  # high / low of a stiffness range
MAX_BRANCH_SPAN_ENERGY = 200.0  # J
MAX_MAP_AXIS = 200  # cells along each axis: at most 200 x 200 = 40,000 cells
MAX_MAP_JOBS = 2  # map jobs queued or running at once; more get 429
MAX_FINISHED_MAPS = 32  # finished maps kept for reuse (least recently used dropped)
MAP_WORKERS = max(1, os.cpu_count() or 1)  # processes computing map cells

# ----- requests and caching -----
MAX_BODY_BYTES = 64 * 1024  # request body
SIMULATION_THREADS = max(1, os.cpu_count() or 1)
CACHE_MAX_ENTRIES = 256  # recent simulations kept, keyed by their exact parameters
CACHE_MAX_SAMPLES = 1_000_000  # total samples held by the cache (~200 MB)
