"""The comparison's jobs: one (learner, seed) a learn-swing run of that learner on the swing.

Every learner starts from the imitated primitive and learns its DMP weights (7 joints x its
basis functions, 105 for the imitation's 15; goal and duration fixed) on the same swing with the
same reward (:class:`nac_robot.swing.task.TBallSwingTask`) for the same number of exploration
episodes.
learn-swing's default also learns the swing's duration; the comparison leaves it out so that every
learner faces the same problem, and every job states ``learn_duration: false``.
The rows and their settings: :data:`~nac_robot.comparison.hyperparameters.ROWS`.

Each job is a learn-swing run (:func:`nac_robot.swing.loop.run_learning`, without recording) in
the job's cache folder, so a killed job resumes from its last update and a finished one is never
recomputed. The job carries the primitive itself (its arrays as JSON numbers, exact), the reward
weights and every hyperparameter, so its key changes whenever anything that changes its numbers
does, and a Ray worker on another machine needs nothing but nac_robot installed.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path

from nac_robot.comparison.hyperparameters import hyperparameters
from nac_robot.comparison.sweep import Job
from nac_robot.errors import ConfigError
from nac_robot.learners import Learner, settings_from_json, settings_to_json
from nac_robot.primitives import DMP
from nac_robot.storage import config_fingerprint
from nac_robot.storage.json_io import JSON
from nac_robot.swing.config import LearnSwingConfig
from nac_robot.swing.learn import build_learner, build_task
from nac_robot.swing.loop import run_learning
from nac_robot.swing.records import RunSummary
from nac_robot.swing.reward import SwingRewardWeights
from nac_robot.tball import world

WORKER = "nac_robot.comparison.jobs:run_job"
"""The sweep worker that runs one job (named so a fresh process or a Ray worker imports it)."""

SIM_THREADS_ENV = "NAC_ROBOT_SIM_THREADS"
"""Simulation threads per job (default 1: the sweep runs one job per core). Results do not
depend on it, so it is not part of a job's key."""


def compare_jobs(
    dmp: DMP,
    *,
    learners: Sequence[str],
    seeds: Sequence[int],
    episodes: int,
    overrides: Mapping[str, Mapping[str, JSON]] | None = None,
    reward: Mapping[str, float] | None = None,
) -> list[Job]:
    """The grid learners x seeds as sweep :class:`~nac_robot.comparison.sweep.Job` s."""
    if not learners:
        raise ConfigError("no learners to compare")
    if int(episodes) != episodes or episodes < 2:
        raise ConfigError(f"episodes must be an integer >= 2, got {episodes!r}")
    weights = SwingRewardWeights(**(reward or {}))
    digest = world.world_digest()  # a changed world never reads old results back
    jobs = []
    for row in learners:
        settings = hyperparameters(row, (overrides or {}).get(row))
        if episodes < settings.batch_size:
            raise ConfigError(
                f"episodes ({episodes}) must be at least {row}'s batch size ({settings.batch_size})"
            )
        config: dict[str, JSON] = {
            "episodes": int(episodes),
            "learn_duration": False,
            "hyperparameters": settings_to_json(settings),
            "reward": asdict(weights),
            "primitive": dmp.to_json(),
            "world": digest,
        }
        jobs += [Job(learner=row, seed=int(seed), config=config) for seed in seeds]
    return jobs


def job_config(job: Mapping[str, JSON], work_dir: Path | None = None) -> LearnSwingConfig:
    """The learn-swing run of a job: its learner on the DMP weights alone, without recording."""
    cfg = job["config"]
    if cfg.get("learn_duration", False):
        raise ConfigError("the comparison learns the DMP weights only (learn_duration=False)")
    return LearnSwingConfig(
        episodes=int(cfg["episodes"]),
        learner=settings_from_json(cfg["hyperparameters"]),
        learn_duration=False,
        seed=int(job["seed"]),
        out_dir=Path(work_dir or ".") / "run",
        n_threads=int(os.environ.get(SIM_THREADS_ENV, "1") or 1),
        record=False,
        progress=False,
        reward=SwingRewardWeights(**cfg["reward"]),
    )


def build_compare_learner(job: Mapping[str, JSON]) -> Learner:
    """The learner object of a job, as :func:`run_job` runs it."""
    return build_learner(job_config(job), DMP.from_json(job["config"]["primitive"]))


def run_job(job: dict[str, JSON], work_dir: str) -> dict[str, JSON]:
    """Sweep worker: one learner, one seed on the swing; returns its learning curve and figures.

    The run lives in ``work_dir/run`` and resumes from a checkpoint a killed run left there.
    """
    config = job_config(job, Path(work_dir))
    dmp = DMP.from_json(job["config"]["primitive"])
    task = build_task(config, dmp)
    summary = run_learning(
        config,
        task,
        build_learner(config, dmp),
        fingerprint=config_fingerprint({"job": job}),
        recording=None,
    )
    assert isinstance(summary, RunSummary)
    bs = config.learner.batch_size
    history = summary.history
    # history[u] holds the mean policy *before* update u's step, i.e. after u * bs episodes.
    curve_x = [h.episodes - bs for h in history] + [summary.episodes]
    curve_y = [float(h.mean_policy_distance_m) for h in history]
    curve_y.append(float(summary.final_distance_m))
    fo = summary.final_outcome
    return {
        "learner": str(job["learner"]),
        "seed": config.seed,
        "episodes": summary.episodes,
        "updates": summary.updates,
        "evaluation_episodes": summary.evaluation_episodes,
        "curve_episodes": curve_x,
        "curve_distance_m": curve_y,
        "batch_mean_distance_m": [float(h.mean_distance_m) for h in history],
        "initial_distance_m": float(summary.initial_distance_m),
        "final_distance_m": float(summary.final_distance_m),
        "final_return": float(summary.final_return),
        "best_episode_distance_m": float(summary.best_distance_m),
        "final_hit": bool(fo.get("hit", False)),
        "final_launch_speed_mps": fo.get("launch_speed_mps"),
        "final_launch_angle_deg": fo.get("launch_angle_deg"),
        "final_bat_speed_mps": fo.get("peak_sweet_spot_speed_mps"),
        "final_reward_terms": dict(summary.final_reward_terms),
        "wall_seconds": float(summary.wall_seconds),
        "sim_threads": config.n_threads,
        "median_step_angle_deg": summary.steps.median_step_angle_deg,
        "median_ess": summary.steps.median_ess,
        "actor_steps": summary.steps.actor_steps,
        "sigma_last": None if summary.steps.sigma_last is None else list(summary.steps.sigma_last),
    }
