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

# ----- ground profiles -----
MAX_GROUND_STEPS = 1_000  # steps in one profile
MAX_GROUND_BLOCKS = 100_000  # blocks of one rough ground
MAX_GROUND_HEIGHT = 100.0  # m, |height| of any part of the ground
MAX_ROUGHNESS = 1.0  # m, standard deviation of rough ground
MAX_PUSHES = 20  # pushes in one simulate request (walker_core.push.MAX_PUSHES)
MAX_PUSH_SPEED = 10.0  # m/s, |dx| and |dy| of one push (walker_core.push.MAX_PUSH_SPEED)

# ----- robustness -----
MAX_ROUGH_GROUNDS = 200  # rough grounds per POST /api/robustness
MAX_ROUGHNESS_EXPERIMENT = 0.05  # m, roughness of its rough-ground experiment
ROBUSTNESS_CACHE_ENTRIES = 64  # answers of POST /api/robustness kept

# ----- gaits -----
MAX_CONVERGENCE_DURATION = 300.0  # s of the default-start run checked for convergence

# ----- stability maps -----
MAX_BRANCH_SPAN_ANGLE = 30.0  # deg: the widest touchdown-angle range of POST /api/branches
MAX_BRANCH_FACTOR_STIFFNESS = 4.0  # high / low of a stiffness range
MAX_BRANCH_SPAN_ENERGY = 200.0  # J
MAX_MAP_AXIS = 200  # cells along each axis: at most 200 x 200 = 40,000 cells
MAX_ROBUSTNESS_MAP_AXIS = 100  # cells along each axis of a robustness map (kind 'robustness')
MAX_MAP_JOBS = 2  # map jobs queued or running at once; more get 429
MAX_FINISHED_MAPS = 32  # finished maps kept for reuse (least recently used dropped)
#: live tickets of one map job: each POST gets its own (its `id`), live until DELETEd or the job
#: is dropped; one more POST of a queued or running job gets 429, while a finished job retires
#: its oldest ticket instead (so a flood of POSTs cannot lock the others out of a cached map).
#: Tickets live and die with their job, so a server worker holds at most
#: (MAX_MAP_JOBS + MAX_FINISHED_MAPS) x 256 of them: ~90 B each in memory (under 1 MB), or one
#: empty file each in the shared directory of `walker serve --workers N`.
MAX_MAP_TICKETS = 256
MAP_WORKERS = max(1, os.cpu_count() or 1)  # processes computing map cells

# ----- requests and caching -----
MAX_BODY_BYTES = 64 * 1024  # request body
MAX_JSON_DEPTH = 32  # nesting of a request body (the deepest valid request needs 3)
SIMULATION_THREADS = max(1, os.cpu_count() or 1)
#: threads for the analyses (gait searches, branches, robustness: 0.1-4 s each): one fewer than the
#: cores, so that however many a client asks for, simulations keep threads of their own
ANALYSIS_THREADS = max(1, (os.cpu_count() or 1) - 1)
#: analyses of one client (one address) queued or running at once (429 beyond); the threads take
#: turns between clients (`fair`), so one client's backlog does not delay another's analyses
MAX_ANALYSES_PER_CLIENT = 64
#: s between checks, while an analysis waits, that its client is still connected
DISCONNECT_POLL_SECONDS = 0.2
CACHE_MAX_ENTRIES = 256  # recent simulations kept, keyed by their exact parameters
CACHE_MAX_BYTES = 64 * 1024**2  # bytes the simulation cache holds (every array's buffer counted)
GAIT_CACHE_MAX_BYTES = 8 * 1024**2  # encoded /api/gaits answers kept
ROBUSTNESS_CACHE_MAX_BYTES = 8 * 1024**2  # encoded /api/robustness answers kept
MAP_RESULTS_MAX_BYTES = 48 * 1024**2  # finished stability maps kept (their encoded JSON)
MAX_SEQ = 2**53  # a dashboard load's sequence number: 0 <= seq <= 2^53 (exact in JavaScript)

# ----- responses in flight (slow readers) -----
#: bytes of large response bodies being built or sent at once, over all clients; a request that
#: would exceed it waits up to RESPONSE_BUDGET_WAIT s, then gets 503 with Retry-After
RESPONSE_BUDGET_BYTES = 160 * 1024**2
RESPONSE_BUDGET_WAIT = 10.0  # s
LARGE_RESPONSE_BYTES = 1024**2  # bodies at least this large are counted and sent in chunks
RESPONSE_CHUNK_BYTES = 256 * 1024
#: a client that accepts no part of a chunk for this long is disconnected (its body released)
SEND_TIMEOUT = 15.0  # s
JSON_BYTES_PER_SAMPLE = 420  # upper estimate of one sample in /api/simulate JSON (for the budget)

# ----- dashboard sessions (one per connected tab) -----
MAX_SESSIONS = 64  # tabs connected at once; more get 429 (HTTP) / close code 4429 (websocket)
#: a tab's session lives while its control websocket is open, and this long after it closes
#: (so a reconnect after a network blip keeps the run); then it is deleted
SESSION_GRACE_SECONDS = 5.0
SESSION_MAX_BYTES = 4 * 1024**2  # a session's 3D scene copy of its run (longer runs are thinned)
WS_MAX_MESSAGE_BYTES = 64 * 1024  # a message a browser may send on either websocket

# ----- 3D animation export -----
MAX_EXPORT_SECONDS = 60.0  # s of animation exported (the run's first minute)
EXPORT_FRAME_RATE = 30.0  # frames/s of the exported animation
MAX_EXPORTS = 2  # exports running or queued at once (one per session); more get 429
EXPORT_THREADS = 1  # its own pool: never the simulations' threads
