"""Fig. 4's 1-DOF motor-primitive task with learned exploration (the Table-2 learner).

The 1-DOF DMP of :mod:`nac_robot.testbeds.motor_toy` (10 weights + goal, zero at the start) learns
with per-step exploration on its acceleration, sigma0 = 10 rad/s^2, through
:class:`nac_robot.learners.EpisodicNAC`. Three learners:

* ``fixed sigma``: fresh batches of 22, Table 2's fixed rate alpha = 3, one step per batch --
  the configuration of ``experiments/motor_primitive_toy.py`` (same estimator, same numbers up to
  the random stream);
* ``learned sigma``: the same, with log sigma a policy parameter moved by the same natural
  gradient (its psi ``sum_k (eps_k^2 / sigma^2 - 1)``, Fisher ``2N``);
* ``learned sigma, reuse``: batches of 12, the critic of Table 2 (converged: 30 deg) with
  importance-weighted reuse of earlier rollouts, at most 4 batches per step.

Reported per learner (mean over seeds): episodes until the exact expected cost ``J(theta,
sigma)`` first comes within 10/5/2/1 % of ``J*`` (the primitive's optimum at sigma0: what the
fixed-sigma learner can reach), the final cost and sigma; ``learned_sigma.png`` plots J and sigma
against episodes.

Usage::

    python experiments/motor_toy_learned_sigma.py [--seeds 3] [--episodes 1000] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from nac_robot.learners import ENACSettings, build_learner  # noqa: E402
from nac_robot.testbeds.motor_toy import MotorToyTask  # noqa: E402

SIGMA0 = 10.0
THRESHOLDS = (0.10, 0.05, 0.02, 0.01)
_FIXED_STEP = {"accel_sigma_radps2": SIGMA0, "step_size": 3.0, "step_rule": "fixed", "ess_floor": 0}
_BATCH = {**_FIXED_STEP, "batch_size": 22, "reuse": "none", "max_critic_batches": 1}
LEARNERS = {
    "fixed sigma": ENACSettings(**_BATCH, learn_sigma=False),
    "learned sigma": ENACSettings(**_BATCH, learn_sigma=True),
    "learned sigma, reuse": ENACSettings(**_FIXED_STEP, batch_size=12, max_critic_batches=4),
}


def run(task: MotorToyTask, settings: ENACSettings, seed: int, episodes: int):
    dmp = task.dmp()
    learner = build_learner(settings, dmp, seed=seed)
    ex = learner.exploration
    assert ex is not None
    x, cost, sigma = [], [], []
    while learner.update * learner.batch_size < episodes:
        p = learner.ask()
        r = dmp.rollout(p.params, p.accel_noise)
        learner.tell(p, -task.cost(r.q, r.qd))
        s = float(ex.split(learner.theta)[2][0])
        x.append(learner.update * learner.batch_size)
        sigma.append(s)
        cost.append(float(task.expected_cost(learner.mean(), s)))
    return np.array(x), np.array(cost), np.array(sigma)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--out", type=Path, default=Path("runs/motor_toy_learned_sigma"))
    args = ap.parse_args()
    task = MotorToyTask()
    j_star = float(task.expected_cost(task.primitive_optimum().theta, SIGMA0))
    summary: dict[str, dict] = {"J_star_at_sigma0": j_star, "sigma0": SIGMA0, "learners": {}}
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for i, (name, settings) in enumerate(LEARNERS.items()):
        reach = {t: [] for t in THRESHOLDS}
        finals, sigmas = [], []
        for seed in range(args.seeds):
            x, cost, sigma = run(task, settings, seed, args.episodes)
            for t in THRESHOLDS:
                idx = np.nonzero(cost <= (1 + t) * j_star)[0]
                reach[t].append(float(x[idx[0]]) if idx.size else float("nan"))
            finals.append(float(cost[-1]))
            sigmas.append(float(sigma[-1]))
            axes[0].plot(x, cost, color=f"C{i}", lw=1, label=name if seed == 0 else None)
            axes[1].plot(x, sigma, color=f"C{i}", lw=1)
        summary["learners"][name] = {
            "episodes_to": {f"{int(100 * t)}%": float(np.mean(v)) for t, v in reach.items()},
            "final_cost_mean": float(np.mean(finals)),
            "final_sigma_mean": float(np.mean(sigmas)),
        }
        print(name, json.dumps(summary["learners"][name]))
    axes[0].axhline(j_star, color="k", ls="-.", lw=1, label="J* at sigma0")
    axes[0].set_yscale("log")
    axes[0].set_ylabel("expected cost J")
    axes[0].legend(fontsize=8)
    axes[1].set_ylabel("exploration sigma [rad/s^2]")
    axes[1].set_xlabel("episodes")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out / "learned_sigma.png", dpi=110)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")


if __name__ == "__main__":
    main()
