"""Fig. 4 of Peters & Schaal (2008): episodic NAC vs GPOMDP on the 1-DOF motor-primitive task.

A 1-DOF DMP (10 weights + goal, zero at the start: expected cost 1000) learns to reach g = 1 rad
cheaply, cost sum_i qd_i^2 + 1000 (q_N - g)^2, with per-step Gaussian exploration on its
acceleration (:mod:`nac_robot.testbeds.motor_toy`). Both learners use a fixed learning rate and the
same rollouts per update; after every update the *exact* expected cost J(theta) is computed from the
task's closed form (no Monte-Carlo noise in the curves). The script reports, per learner and seed,
the episodes needed to come within 10%, 5%, 2% and 1% of the best cost the primitive can reach
(the least-squares optimum), and plots

* ``expected_cost.png``: J vs episodes (Fig. 4(a)), the paper's linear 0..1000 axis and a log axis
  over the whole budget;
* ``trajectory.png``: positions and accelerations (Fig. 4(b, c)) of the initial primitive (zero
  parameters), the unconstrained optimum, the primitive's optimum and what each learner found.

The paper: "for GPOMDP, this requires approximately 10^6 learning steps while the NAC takes less
than 10^3 to converge to the optimal solution".

Default budget (CI, a few seconds): 2 seeds, eNAC 1,000 and GPOMDP 20,000 episodes. ``--full``:
3 seeds, eNAC 2,000 and GPOMDP 1,000,000 episodes per seed (about 6 minutes on one core). Seeds
run side by side in one batched DMP integration; each seed has its own random stream, so a seed's
result does not depend on how many seeds run with it.

Step sizes (fixed; each learner's best from a sweep on this task, 3-5 seeds, see the report in
``summary.json['config']``): eNAC alpha = 3 with 22 = 2(n+1) rollouts per update (alpha 1..5,
batch 22/33/44 swept; batch n+1 = 12 makes the regression exactly determined and diverges);
GPOMDP alpha = 5e-4 with 11 rollouts per update (alpha 2e-4/5e-4/8e-4, batch 11/22 swept). GPOMDP
is limited by the number of updates: alpha must stay below 2/lambda_max of the Hessian (~9e-4),
while the Hessian's smallest eigenvalues are 1e-4..1e-2 of the largest, so a smaller batch is
better per episode; alpha = 8e-4 first reaches low costs sooner but then hovers ~5% above J*.

Usage::

    python experiments/motor_primitive_toy.py [--seed N] [--out DIR] [--full]
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from _common import make_parser, write_summary  # experiments/_common.py, beside this script

from nac_robot.estimators import enac_gradient, gpomdp_gradient
from nac_robot.testbeds.motor_toy import MotorToyTask

#: Relative excess of J over the primitive's optimum J* at which "episodes to reach" is reported.
THRESHOLDS = (0.10, 0.05, 0.02, 0.01)


@dataclass(frozen=True)
class LearnerConfig:
    """One learner's settings."""

    name: str
    """``"enac"`` (Table 2, Eq. 12) or ``"gpomdp"`` (with the variance-optimal baseline)."""
    alpha: float
    """Fixed learning rate: theta <- theta + alpha * w."""
    batch: int
    """Rollouts per update."""
    episodes: int
    """Episode budget per seed."""


@dataclass(frozen=True)
class ToyConfig:
    """The experiment's settings (the task itself is :class:`MotorToyTask`'s defaults)."""

    seed: int = 0
    """First seed; seeds seed, seed+1, ... are run."""
    n_seeds: int = 2
    """Number of independent learning runs per learner."""
    sigma: float = 10.0
    """Exploration std on the acceleration [rad/s^2] (noise adds 2.35 to the expected cost)."""
    enac: LearnerConfig = LearnerConfig("enac", alpha=3.0, batch=22, episodes=1000)
    gpomdp: LearnerConfig = LearnerConfig("gpomdp", alpha=5e-4, batch=11, episodes=20_000)


FULL = ToyConfig(
    n_seeds=3,
    enac=LearnerConfig("enac", alpha=3.0, batch=22, episodes=2000),
    gpomdp=LearnerConfig("gpomdp", alpha=5e-4, batch=11, episodes=1_000_000),
)


def run_learner(
    task: MotorToyTask, learner: LearnerConfig, sigma: float, seeds: list[int]
) -> dict[str, np.ndarray]:
    """Learn from theta = 0 for every seed at once; J after every update, (S, U), and final theta.

    All seeds are integrated in one DMP batch of S * batch rollouts; seed s draws its noise from
    ``np.random.default_rng([seed_s, 1 if gpomdp else 0])``.
    """
    exploration = task.exploration(sigma)
    dmp = task.dmp()
    n, m = task.n_params, learner.batch
    n_updates = learner.episodes // m
    rngs = [np.random.default_rng([s, int(learner.name == "gpomdp")]) for s in seeds]
    theta = np.zeros((len(seeds), n))
    costs = np.empty((len(seeds), n_updates))
    per_step = learner.name == "gpomdp"
    for u in range(n_updates):
        noise = np.concatenate(
            [rng.standard_normal((m, dmp.n_steps(), 1)) * sigma for rng in rngs]
        )  # (S*m, N, 1) [rad/s^2]
        pert = exploration.from_noise(np.zeros(n), noise)
        r = dmp.rollout(np.repeat(theta, m, axis=0), noise)
        rewards = -task.step_costs(r.q, r.qd).reshape(len(seeds), m, -1)  # (S, m, N)
        if per_step:
            glp = exploration.step_scores(np.zeros(n), pert).reshape(len(seeds), m, -1, n)
        else:
            psi = pert.psi.reshape(len(seeds), m, n)
        for s in range(len(seeds)):
            if per_step:
                w = gpomdp_gradient(glp[s], rewards[s]).w
            else:
                w = enac_gradient(psi[s], rewards[s].sum(axis=1)).w
            theta[s] = theta[s] + learner.alpha * w
        costs[:, u] = task.expected_cost(theta, sigma)
        if not np.all(np.isfinite(costs[:, u])):
            raise FloatingPointError(f"{learner.name} diverged at update {u}: alpha too large")
    return {"costs": costs, "theta": theta}


def episodes_to_reach(costs: np.ndarray, batch: int, level: float) -> list[int | None]:
    """Per seed, the episodes after which J first is <= level (None if never)."""
    out: list[int | None] = []
    for row in costs:
        hit = np.nonzero(row <= level)[0]
        out.append(int((hit[0] + 1) * batch) if hit.size else None)
    return out


def episodes_to_stay(costs: np.ndarray, batch: int, level: float) -> list[int | None]:
    """Per seed, the episodes after which J stays <= level until the end of the budget."""
    out: list[int | None] = []
    for row in costs:
        above = np.nonzero(row > level)[0]
        if above.size == 0:
            out.append(batch)
        elif above[-1] == row.size - 1:
            out.append(None)
        else:
            out.append(int((above[-1] + 2) * batch))
    return out


def _curve(costs: np.ndarray, batch: int, n_points: int = 200) -> dict[str, list]:
    """Median and range of J over seeds at up to n_points log-spaced update counts."""
    idx = np.unique(np.geomspace(1, costs.shape[1], n_points).astype(int)) - 1
    return {
        "episodes": ((idx + 1) * batch).tolist(),
        "median": np.median(costs[:, idx], axis=0).tolist(),
        "min": costs[:, idx].min(axis=0).tolist(),
        "max": costs[:, idx].max(axis=0).tolist(),
    }


def _mean_or_none(values: list[int | None]) -> float | None:
    return float(np.mean(values)) if values and all(v is not None for v in values) else None


def summarise(
    task: MotorToyTask, config: ToyConfig, results: dict[str, dict[str, np.ndarray]], wall: dict
) -> dict:
    """Numbers for summary.json (and the README benchmark)."""
    opt = task.primitive_optimum()
    j_star = float(task.expected_cost(opt.theta, config.sigma))
    j0 = float(task.expected_cost(np.zeros(task.n_params), config.sigma))
    summary: dict = {
        "paper": {"enac_episodes": "< 1e3", "gpomdp_episodes": "~ 1e6"},
        "task": asdict(task),
        "config": asdict(config),
        "seeds": list(range(config.seed, config.seed + config.n_seeds)),
        "initial_expected_cost": j0,
        "optimal_expected_cost": j_star,
        "optimal_cost_noise_free": opt.cost,
        "optimal_theta": opt.theta.tolist(),
        "unconstrained_optimal_cost": task.unconstrained_optimum().cost,
        "noise_cost": task.noise_cost(config.sigma),
        "thresholds_relative_excess": list(THRESHOLDS),
        "learners": {},
    }
    for learner in (config.enac, config.gpomdp):
        res = results[learner.name]
        costs = res["costs"]
        reach = {
            f"{int(round(100 * f))}%": episodes_to_reach(costs, learner.batch, (1 + f) * j_star)
            for f in THRESHOLDS
        }
        stay = {
            f"{int(round(100 * f))}%": episodes_to_stay(costs, learner.batch, (1 + f) * j_star)
            for f in THRESHOLDS
        }
        summary["learners"][learner.name] = {
            "episodes_budget": learner.episodes,
            "batch": learner.batch,
            "alpha": learner.alpha,
            "episodes_to_reach": reach,
            "mean_episodes_to_reach": {k: _mean_or_none(v) for k, v in reach.items()},
            "episodes_to_stay": stay,
            "mean_episodes_to_stay": {k: _mean_or_none(v) for k, v in stay.items()},
            "final_expected_cost": costs[:, -1].tolist(),
            "final_relative_excess": (costs[:, -1] / j_star - 1).tolist(),
            "final_theta": res["theta"].tolist(),
            "curve": _curve(costs, learner.batch),
            "wall_s": wall[learner.name],
        }
    return summary


def plot(task: MotorToyTask, config: ToyConfig, results: dict, out: Path) -> list[str]:
    """Write expected_cost.png and trajectory.png; returns their file names."""
    import matplotlib  # noqa: PLC0415  (plotting only: keeps --help and the learners light)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    opt = task.primitive_optimum()
    j_star = float(task.expected_cost(opt.theta, config.sigma))
    j0 = float(task.expected_cost(np.zeros(task.n_params), config.sigma))
    colours = {"enac": "tab:blue", "gpomdp": "tab:red"}
    labels = {"enac": "episodic NAC", "gpomdp": "GPOMDP"}

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, log in zip(axes, (False, True), strict=True):
        for learner in (config.enac, config.gpomdp):
            costs = results[learner.name]["costs"]
            ep = np.arange(1, costs.shape[1] + 1) * learner.batch
            ep = np.r_[0, ep]
            c = np.hstack([np.full((costs.shape[0], 1), j0), costs])
            if log:  # every update would be ~1e5 points: show the values at log-spaced updates
                keep = np.unique(np.r_[0, np.geomspace(1, ep.size - 1, 400).astype(int)])
                ep, c = ep[keep], c[:, keep]
            ax.plot(ep, np.median(c, 0), color=colours[learner.name], label=labels[learner.name])
            ax.fill_between(ep, c.min(0), c.max(0), color=colours[learner.name], alpha=0.2)
        ax.axhline(j_star, color="k", ls="-.", lw=1, label="primitive optimum J*")
        ax.set_xlabel("number of episodes")
        ax.set_ylabel("expected cost J(theta)")
        if log:
            ax.set_xscale("symlog", linthresh=config.enac.batch)
            ax.set_xlim(0, max(config.enac.episodes, config.gpomdp.episodes))
            ax.set_yscale("log")
            ax.set_title("all episodes (median and range over seeds)")
        else:
            ax.set_xlim(0, 1000)
            ax.set_ylim(0, 1050)
            ax.set_title("Fig. 4(a): first 1000 episodes")
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / "expected_cost.png", dpi=120)
    plt.close(fig)

    dmp = task.dmp()
    free = task.unconstrained_optimum()
    fig, (axq, axa) = plt.subplots(1, 2, figsize=(11, 4))
    zero = dmp.rollout(np.zeros(task.n_params))
    curves = [
        ("initial (zero parameters)", zero.t_s, zero.q[0, :, 0], zero.qdd[0, :, 0], "k", "--"),
        ("unconstrained optimum", free.t_s, free.q, free.qdd, "0.4", "-"),
        ("primitive optimum", opt.t_s, opt.q, opt.qdd, "k", "-."),
    ]
    for learner in (config.enac, config.gpomdp):
        r = dmp.rollout(results[learner.name]["theta"][0])
        curves.append(
            (f"{labels[learner.name]} (seed {config.seed})", r.t_s, r.q[0, :, 0],
             r.qdd[0, :, 0], colours[learner.name], ":")
        )  # fmt: skip
    for name, t, q, a, colour, ls in curves:
        axq.plot(t, q, color=colour, ls=ls, label=name)
        if name != "unconstrained optimum":  # its acceleration is an impulse at t = 0
            axa.plot(t[:-1], a[:-1], color=colour, ls=ls, label=name)
    axq.set(xlabel="time [s]", ylabel="position [rad]", title="Fig. 4(b): positions")
    axa.set(xlabel="time [s]", ylabel="acceleration [rad/s^2]", title="Fig. 4(c): accelerations")
    axq.legend(fontsize=8)
    axa.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "trajectory.png", dpi=120)
    plt.close(fig)
    return ["expected_cost.png", "trajectory.png"]


def main(argv: list[str] | None = None) -> int:
    parser = make_parser(
        "Fig. 4: episodic NAC vs GPOMDP on the 1-DOF motor-primitive task (expected cost vs "
        "episodes, learned trajectory vs the optimum). --full: 3 seeds, eNAC 2000 and GPOMDP "
        "1e6 episodes per seed (~6 min on one core).",
        "runs/motor_primitive_toy",
    )
    parser.add_argument("--seeds", type=int, default=None, help="number of seeds (override)")
    parser.add_argument(
        "--gpomdp-episodes", type=int, default=None, help="GPOMDP budget per seed (override)"
    )
    args = parser.parse_args(argv)
    base = FULL if args.full else ToyConfig()
    n_seeds = base.n_seeds if args.seeds is None else args.seeds
    gp = base.gpomdp
    if args.gpomdp_episodes is not None:
        gp = LearnerConfig(gp.name, gp.alpha, gp.batch, args.gpomdp_episodes)
    if n_seeds < 1 or gp.episodes < gp.batch:
        parser.error(f"need --seeds >= 1 and --gpomdp-episodes >= {gp.batch}")
    config = ToyConfig(seed=args.seed, n_seeds=n_seeds, sigma=base.sigma, enac=base.enac, gpomdp=gp)
    task = MotorToyTask()
    seeds = list(range(config.seed, config.seed + config.n_seeds))
    results, wall = {}, {}
    for learner in (config.enac, config.gpomdp):
        t0 = time.perf_counter()
        results[learner.name] = run_learner(task, learner, config.sigma, seeds)
        wall[learner.name] = time.perf_counter() - t0
        print(f"{learner.name}: {learner.episodes} episodes x {len(seeds)} seeds "
              f"in {wall[learner.name]:.1f} s", file=sys.stderr)  # fmt: skip
    summary = summarise(task, config, results, wall)
    args.out.mkdir(parents=True, exist_ok=True)
    summary["figures"] = plot(task, config, results, args.out)
    path = write_summary(args.out, summary)
    for name, s in summary["learners"].items():
        print(f"{name}: mean episodes to reach J* +10/5/2/1%: {s['mean_episodes_to_reach']}")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
