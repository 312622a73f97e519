"""CMA-ES through Gymnasium: ``TBallPrimitive-v0`` driven by an off-the-shelf optimiser.

A black-box user's view of the swing. pycma (``cma``) asks for a population of actions, the
vector environment (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``)
simulates them in one batch, and each swing's reward (its return) is told back as a fitness to
minimise (``-reward``). The budget and the settings are the comparison's CMA-ES row
(``nac_robot.comparison.hyperparameters``: population 15, initial step 0.3 rad in the DMP
weights, 300 exploration episodes, the duration fixed): in action units the step is
``0.3 / action_scale_rad``. After the last generation, the distribution's mean is evaluated once
(the comparison scores the mean policy the same way). If the environment is the same task, the
distances fall within the comparison's CMA-ES spread (59.07 +- 2.39 m over seeds 0-4). pycma's
own random numbers are not the comparison learner's (that learner draws each generation from a
generator of its seed and update), so its seeds are other runs of the same method; the default
runs ten, because a run's distance varies by 2-4 m from seed to seed and the mean of five by
1-2 m.

    python experiments/gym_cma_es.py                            # seeds 0-9, ~3 min on 2 cores
    python experiments/gym_cma_es.py --episodes 8 --popsize 4   # a smoke run

Writes ``OUT/summary.json``: per seed the mean's distance, return and launch, the best episode,
and the seeds' mean and standard deviation.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cma
import gymnasium as gym
import numpy as np
from _common import write_summary  # experiments/_common.py, beside this script

from nac_robot.gym import PRIMITIVE_ID
from nac_robot.gym.primitive import ACTION_SCALE_RAD

COMPARISON_CMA_ES_M = (59.07, 2.39)
"""The comparison's CMA-ES row (``make compare``, seeds 0-4): the mean policy's final distance,
mean and standard deviation over seeds [m]."""


def run_seed(seed: int, *, episodes: int, popsize: int, sigma0_rad: float) -> dict:
    """One CMA-ES run of ``episodes`` exploration swings, then the mean's evaluation."""
    envs = gym.make_vec(PRIMITIVE_ID, num_envs=popsize, vectorization_mode="vector_entry_point")
    mean_env = gym.make(PRIMITIVE_ID)
    try:
        envs.reset(seed=seed)
        n = envs.single_action_space.shape[0]
        es = cma.CMAEvolutionStrategy(
            np.zeros(n),
            sigma0_rad / ACTION_SCALE_RAD,
            {"popsize": popsize, "seed": seed + 1, "verbose": -9},
        )
        best, used, curve = -np.inf, 0, []
        while used + popsize <= episodes:
            actions = np.asarray(es.ask())
            _, rewards, _, _, infos = envs.step(actions)
            es.tell(list(actions), list(-rewards))
            used += popsize
            best = max(best, float(np.nanmax(infos["distance_m"])))
            curve.append([used, float(np.mean(rewards)), float(np.max(rewards))])
        mean_env.reset(seed=seed)
        _, reward, _, _, info = mean_env.step(np.asarray(es.mean))
        return {
            "seed": seed,
            "episodes": used,
            "generations": len(curve),
            "mean_distance_m": info["distance_m"],
            "mean_return_m": float(reward),
            "mean_launch": [info["launch_speed_mps"], info["launch_angle_deg"]],
            "mean_fair": info["fair"],
            "best_episode_distance_m": best,
            "sigma_final": float(es.sigma),
            "curve_episodes_mean_max_return": curve,
        }
    finally:
        envs.close()
        mean_env.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    parser.add_argument("--episodes", type=int, default=300, help="exploration episodes per seed")
    parser.add_argument("--popsize", type=int, default=15, help="CMA-ES population")
    parser.add_argument(
        "--sigma0-rad", type=float, default=0.3, help="initial step in the DMP weights [rad]"
    )
    parser.add_argument("--out", type=Path, default=Path("runs/gym_cma_es"))
    args = parser.parse_args(argv)
    if args.popsize < 2 or args.episodes < args.popsize or args.sigma0_rad <= 0:
        parser.error("need --popsize >= 2, --episodes >= --popsize and --sigma0-rad > 0")
    start = time.perf_counter()
    runs = []
    for seed in args.seeds:
        r = run_seed(seed, episodes=args.episodes, popsize=args.popsize, sigma0_rad=args.sigma0_rad)
        runs.append(r)
        print(
            f"seed {seed}: mean policy {r['mean_distance_m']:.2f} m after {r['episodes']} "
            f"episodes (best episode {r['best_episode_distance_m']:.2f} m)",
            flush=True,
        )
    d = np.array([r["mean_distance_m"] for r in runs], dtype=float)
    ref_mean, ref_std = COMPARISON_CMA_ES_M
    summary = {
        "env": PRIMITIVE_ID,
        "episodes": args.episodes,
        "popsize": args.popsize,
        "sigma0_rad": args.sigma0_rad,
        "seeds": args.seeds,
        "mean_distance_m": float(d.mean()),
        "std_distance_m": float(d.std()),
        "comparison_cma_es_m": {"mean": ref_mean, "std": ref_std},
        "within_comparison_spread": bool(abs(d.mean() - ref_mean) <= ref_std),
        "wall_seconds": time.perf_counter() - start,
        "runs": runs,
    }
    path = write_summary(args.out, summary)
    print(
        f"{PRIMITIVE_ID} + pycma: {d.mean():.2f} +- {d.std():.2f} m over seeds {args.seeds} "
        f"(comparison's CMA-ES row {ref_mean} +- {ref_std} m) in "
        f"{summary['wall_seconds']:.0f} s; {path}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
