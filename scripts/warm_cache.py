"""Compile every numba kernel of walker_core once, so later processes load them from the cache.

Run at image build time as the runtime user (the Dockerfile does), with NUMBA_CACHE_DIR pointing at
a directory that user can write. Exits non-zero if the simulator does not produce a walking gait.
"""

from __future__ import annotations

import sys
import time

import walker_core
from walker_core import WalkerParams, simulate


def main() -> int:
    t0 = time.perf_counter()
    params = WalkerParams()
    traj = simulate(params, duration=3.0)
    if traj.status != "completed" or traj.gait != "walking":
        print(f"warm-up simulation gave {traj.status}/{traj.gait}", file=sys.stderr)
        return 1
    done = ["simulate"]
    # The gait analysis compiles its own kernels (return map, Jacobian); warm them when present.
    find_gaits = getattr(walker_core, "find_gaits", None)
    if find_gaits is not None:
        find_gaits(params)
        done.append("find_gaits")
    print(f"numba cache warmed ({', '.join(done)}) in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
