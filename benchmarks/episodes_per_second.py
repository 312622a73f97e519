"""Episodes per second of the benchmark's batch (``bench_tball.make_batch``: 64 fast scripted
swings) on 1 and 2 threads, best of 3, wall-clock and process CPU time, with the batch's mean
distance: one line, to compare two checkouts of the code in the same command on the same machine,
e.g. this one against an older commit::

    git worktree add /tmp/old <commit> && ln -s /tmp/old/assets /tmp/old/nac_robot/assets
    .venv/bin/python benchmarks/episodes_per_second.py
    PYTHONPATH=/tmp/old .venv/bin/python benchmarks/episodes_per_second.py

(the symbolic link lets the old checkout's package find its own MJCF assets).
"""

from __future__ import annotations

import time

import numpy as np
from bench_tball import make_batch  # beside this script

import nac_robot
from nac_robot.tball import TBallSimulator, scripted


def main() -> int:
    t, q, qd = make_batch(64)
    rates = {}
    for n in (1, 2):
        # the PD law the scripted batch is aimed for; a checkout from before the tracking choice
        # has only that law
        tracking = getattr(scripted, "SCRIPTED_TRACKING", None)
        sim = TBallSimulator(n_threads=n, **({"tracking": tracking} if tracking else {}))
        sim.simulate(t, q[:4], qd[:4])  # warm-up
        wall, cpu = np.inf, np.inf
        for _ in range(3):
            w0, c0 = time.perf_counter(), time.process_time()
            batch = sim.simulate(t, q, qd)
            wall = min(wall, time.perf_counter() - w0)
            cpu = min(cpu, time.process_time() - c0)
        sim.close()
        rates[n] = (len(q) / wall, len(q) / cpu)
    print(
        f"{nac_robot.__file__}: episodes/s 1 thread {rates[1][0]:.2f} wall / {rates[1][1]:.2f} CPU,"
        f" 2 threads {rates[2][0]:.2f} wall; mean distance "
        f"{float(np.nanmean(batch.distances_m())):.2f} m"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
