"""The episodic Gymnasium environment's vector form against looping the single environment.

``TBallPrimitiveVectorEnv`` simulates a batch of swings in one call of the batch simulator (its
lanes on every core); the single ``TBallPrimitiveEnv`` simulates one swing per ``step`` on one
core, as a user looping over a population would. Both are timed on the same actions (random,
0.05 of the action box around the imitation), alternately, best of ``repeats``; the returns must
be equal bit for bit.

    python benchmarks/gym_vector.py --batch 64
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from nac_robot.gym.primitive import TBallPrimitiveEnv, TBallPrimitiveVectorEnv


def gym_vector_speedup(batch: int = 64, repeats: int = 2, seed: int = 0) -> dict:
    """Wall seconds of ``batch`` swings: looped single environment, vector environment."""
    single = TBallPrimitiveEnv(n_threads=1)
    vector = TBallPrimitiveVectorEnv(batch)
    try:
        n = single.action_space.shape[0]
        actions = 0.05 * np.random.default_rng(seed).standard_normal((batch, n))
        single.reset(seed=seed)
        vector.reset(seed=seed)
        single.step(actions[0])  # warm both (first calls build caches)
        vector.step(actions)
        loop_s, vec_s = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            looped = np.array([single.step(a)[1] for a in actions])
            loop_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            batched = vector.step(actions)[1]
            vec_s.append(time.perf_counter() - t0)
        return {
            "batch": batch,
            "cores": os.cpu_count(),
            "single_loop_s": min(loop_s),
            "vector_s": min(vec_s),
            "speedup": min(loop_s) / min(vec_s),
            "returns_identical": bool(np.array_equal(looped, batched)),
            "load_average": os.getloadavg()[0],
        }
    finally:
        single.close()
        vector.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    r = gym_vector_speedup(args.batch, args.repeats)
    print(json.dumps(r, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
