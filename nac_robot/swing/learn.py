"""The learn-swing job: the imitated primitive, the swing task, the learner and the recording
built from a :class:`LearnSwingConfig` and handed to :func:`~nac_robot.swing.loop.run_learning`."""

from __future__ import annotations

import sys

from nac_robot.learners import Learner
from nac_robot.learners import build_learner as registry_build_learner
from nac_robot.primitives import DMP, FitSettings, fit_dmp
from nac_robot.storage import RunLock, config_fingerprint
from nac_robot.swing.config import LearnSwingConfig
from nac_robot.swing.imitation import ensure_imitation, imitation_distance
from nac_robot.swing.loop import Interrupted, run_learning
from nac_robot.swing.recording import RecordingPartsSink
from nac_robot.swing.records import RunSummary
from nac_robot.swing.task import TBallSwingTask


def prepare_primitive(imitated: DMP, n_basis: int, learn_goal: bool) -> DMP:
    """The primitive learning starts from: the imitation's, or its own noise-free joint paths
    refitted with ``n_basis`` basis functions per joint (same duration, step, gains, start, goal).
    """
    dmp = imitated
    if n_basis and n_basis != imitated.n_basis:
        r = imitated.rollout()
        d = imitated
        settings = FitSettings(dt_s=d.dt_s, alpha_z=d.alpha_z, beta_z=d.beta_z, alpha_x=d.alpha_x)
        dmp = fit_dmp(r.t_s, r.q[0], n_basis, qd=r.qd[0], qdd=r.qdd[0], settings=settings)
    if bool(dmp.learn_goal) != bool(learn_goal):
        dmp = dmp.replace(learn_goal=learn_goal)
    return dmp


def build_learner(config: LearnSwingConfig, dmp: DMP) -> Learner:
    """The learner of ``config`` on the primitive ``dmp`` (:func:`nac_robot.learners.build_learner`;
    the duration learned if ``config.learn_duration``)."""
    return registry_build_learner(
        config.learner,
        dmp,
        seed=config.seed,
        duration_sigma0=config.duration_sigma0,
        effort_per_unit=config.reward.effort_per_unit,
    )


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
    """The learn-swing job: runs (the imitation first if it is missing), or resumes from
    ``config.out_dir/checkpoint.npz``, ``config.n_updates`` updates and returns the summary
    written to ``summary.json``, or :class:`Interrupted` by Ctrl-C after the last checkpointed
    update. The run folder is locked while the job runs.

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
            fingerprint=config_fingerprint(config.fingerprint_values(dmp.digest())),
            recording=recording,
            reference_distance_m=reference,
        )
    assert isinstance(summary, RunSummary | Interrupted)  # no stop_after_updates here
    return summary
