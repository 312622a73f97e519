"""The learn-swing job: the imitated primitive, the swing task, episodic NAC, the recording.

:func:`learn_swing` builds everything a run needs from its :class:`LearnSwingConfig` (the
imitation first if it is missing) and hands it to the loop (:func:`~nac_robot.swing.loop.
run_learning`), which runs or resumes the updates.
"""

from __future__ import annotations

import sys

import numpy as np

from nac_robot.learners import EpisodicNAC, Table2NAC, Table2Settings
from nac_robot.policies import (
    ParameterExplorationPolicy,
    PrimitiveExploration,
    StepExplorationPolicy,
)
from nac_robot.policies.learned_exploration import primitive_exploration
from nac_robot.primitives import DMP, FitSettings, fit_dmp
from nac_robot.storage import RunLock, config_fingerprint
from nac_robot.swing.config import LearnSwingConfig
from nac_robot.swing.imitation import ensure_imitation, imitation_distance
from nac_robot.swing.loop import Interrupted, run_learning
from nac_robot.swing.recording import RecordingPartsSink
from nac_robot.swing.records import RunSummary
from nac_robot.swing.task import TBallSwingTask


def prepare_primitive(imitated: DMP, n_basis: int, learn_goal: bool) -> DMP:
    """The primitive learning starts from: the imitation's, refitted to ``n_basis`` if asked.

    A refit fits the imitated primitive's own noise-free joint paths (the DMP's rollout) with
    ``n_basis`` basis functions per joint (:func:`~nac_robot.primitives.fit_dmp`), same duration,
    step, gains, start and goal.
    """
    dmp = imitated
    if n_basis and n_basis != imitated.n_basis:
        r = imitated.rollout()
        dmp = fit_dmp(
            r.t_s,
            r.q[0],
            n_basis,
            qd=r.qd[0],
            qdd=r.qdd[0],
            settings=FitSettings(
                dt_s=imitated.dt_s,
                alpha_z=imitated.alpha_z,
                beta_z=imitated.beta_z,
                alpha_x=imitated.alpha_x,
            ),
        )
    if bool(dmp.learn_goal) != bool(learn_goal):
        dmp = dmp.replace(learn_goal=learn_goal)
    return dmp


def build_learner(config: LearnSwingConfig, dmp: DMP) -> EpisodicNAC | Table2NAC:
    """The episodic NAC of ``config`` on the primitive ``dmp``: :class:`Table2NAC` for
    ``critic="table2"`` (:func:`build_table2_learner`), :class:`EpisodicNAC` for ``"batch"``."""
    if config.critic == "table2":
        return build_table2_learner(config, dmp)
    policy: StepExplorationPolicy | ParameterExplorationPolicy
    if config.exploration == "per_step":
        policy = StepExplorationPolicy(dmp, config.accel_sigma_radps2)
    else:
        policy = ParameterExplorationPolicy(dmp, config.param_sigma)
    timed = config.learn_duration
    exploration = PrimitiveExploration(policy, config.duration_sigma if timed else None)
    theta0 = dmp.get_params()
    if timed:
        theta0 = np.append(theta0, 0.0)  # log time scale: start at the imitation's duration
    return EpisodicNAC(
        theta0,
        exploration,
        batch_size=config.batch_size,
        step_size=config.step_size,
        step_rule=config.step_rule,
        ridge=config.ridge,
        seed=config.seed,
        fisher=exploration.fisher if timed else exploration.fisher(),
    )


def build_table2_learner(config: LearnSwingConfig, dmp: DMP) -> Table2NAC:
    """The Table-2 episodic NAC of ``config`` on ``dmp``: exploration of ``config.exploration``
    with one sigma per joint (learned with ``learn_sigma``), and the duration's if it is
    learned."""
    sigma0 = config.accel_sigma_radps2 if config.exploration == "per_step" else config.param_sigma
    exploration = primitive_exploration(
        dmp,
        config.exploration,
        sigma0,
        duration_sigma0=config.duration_sigma if config.learn_duration else None,
        learn_sigma=config.learn_sigma,
        mirrored=config.mirrored,
    )
    settings = Table2Settings(
        batch_size=config.batch_size,
        step_size=config.step_size,
        step_rule=config.step_rule,
        angle_deg=config.critic_angle_deg,
        reuse=config.reuse,
        memory=config.memory,
        min_ess=config.min_ess,
        ess_floor=config.ess_floor,
        max_critic_batches=config.max_critic_batches,
        ridge=config.fisher_ridge,
        forget=config.forget,
        returns=config.returns,
    )
    theta0 = dmp.get_params()
    if config.learn_duration:
        theta0 = np.append(theta0, 0.0)  # log time scale: start at the imitation's duration
    return Table2NAC(theta0, exploration, settings, seed=config.seed)


def build_task(
    config: LearnSwingConfig, dmp: DMP, *, n_threads: int | None = None
) -> TBallSwingTask:
    """The T-ball task of ``config`` on the primitive ``dmp``."""
    return TBallSwingTask(
        dmp,
        weights=config.reward,
        n_threads=n_threads if n_threads is not None else (config.n_threads or None),
        record_max_frames=None,  # every frame: the recorder keeps the contact and decimates
        learn_duration=config.learn_duration,
    )


def learn_swing(config: LearnSwingConfig) -> RunSummary | Interrupted:
    """The learn-swing job: imitation if needed, episodic NAC, every output.

    Runs, or resumes from ``config.out_dir/checkpoint.npz``, ``config.n_updates`` updates and
    returns the summary written to ``summary.json``; or, stopped by Ctrl-C, :class:`Interrupted`
    after the last checkpointed update. The run folder is locked while the job runs.

    Raises:
        RunFolderLockedError: another process is writing the run folder.
    """
    out = config.out_dir
    with RunLock(out) as lock:
        if lock.taken_over is not None:
            print(
                f"learn-swing: took over the lock of process {lock.taken_over.get('pid')}, which "
                "is no longer running",
                file=sys.stderr,
            )
        initial_file = out / "policies" / "initial.npz"
        if (out / "checkpoint.npz").exists() and initial_file.is_file():
            dmp = DMP.load(initial_file)  # resume from the run's own copy of its start
        else:
            primitive = ensure_imitation(config.imitation_dir, progress=config.progress)
            dmp = prepare_primitive(DMP.load(primitive), config.n_basis, config.learn_goal)
        task = build_task(config, dmp)
        learner = build_learner(config, dmp)
        fingerprint = config_fingerprint(config.fingerprint_values(dmp.digest()))
        reference = imitation_distance(config.imitation_dir)
        recording = None
        if config.record:
            recording = RecordingPartsSink(
                out, task.model, max_frames=config.record_max_frames, reference_m=reference
            )
        summary = run_learning(
            config,
            task,
            learner,
            fingerprint=fingerprint,
            recording=recording,
            reference_distance_m=reference,
        )
    assert isinstance(summary, RunSummary | Interrupted)  # no stop_after_updates here
    return summary


__all__ = [
    "build_learner",
    "build_task",
    "learn_swing",
    "prepare_primitive",
]
