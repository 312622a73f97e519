"""The learn-swing job: the imitated primitive, the swing task, episodic NAC, the recording.

:func:`learn_swing` builds everything a run needs from its :class:`LearnSwingConfig` (the
imitation first if it is missing) and hands it to the loop (:func:`~nac_robot.swing.loop.
run_learning`), which runs or resumes the updates.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
from rerun.blueprint import Corner2D

from nac_robot.errors import CheckpointError
from nac_robot.learners import Learner
from nac_robot.learners import build_learner as registry_build_learner
from nac_robot.primitives import DMP, FitSettings
from nac_robot.recording import (
    TIMELINE_UPDATE,
    EpisodeRecorder,
    Flight,
    Layout,
    Plot,
    RecorderOptions,
    RecordingParts,
    Series,
    Slot,
    Tab,
)
from nac_robot.storage import RunLock, config_fingerprint
from nac_robot.swing.config import LearnSwingConfig
from nac_robot.swing.loop import Frames, Interrupted, run_learning
from nac_robot.swing.records import Rollout, RunSummary, distance_or_zero
from nac_robot.swing.task import TaskOutcome, TBallSwingTask
from nac_robot.tball import SwingOutcome, constants

VIEW_CAMERA = "watch"
"""The scene camera (``assets/scene.xml``) the T-ball recordings' 3D view opens from: above and
behind the tee, the arm, bat, tee and the landing area in one picture."""

EPISODE_DISTANCE = "curves/episode/distance_m"
EPISODE_RETURN = "curves/episode/return"
EPISODE_TERMS = "curves/episode/terms"
MEAN_POLICY_DISTANCE = "curves/update/mean_policy_distance_m"
IMITATION_DISTANCE = "curves/update/imitation_distance_m"
LEARNER = "curves/learner"

_BLUE, _GREEN, _GREY, _RED = (70, 100, 200), (30, 130, 60), (120, 120, 120), (200, 60, 50)
_TITLES = {
    "kl_step": "step length [nats]",
    "step_norm": "step length |dtheta|",
    "gradient_norm": "gradient norm |w|",
    "log10_condition_number": "regression condition [log10]",
    "hit_fraction": "hits in the batch",
    "exploration_sigma": "exploration sigma",
    "duration_sigma": "exploration sigma of the duration",
}
_RETURN_SERIES = {"J": ("J (estimate)", _RED), "mean_policy_return": ("mean policy", _GREEN)}


def learn_swing_layout(diagnostics: Sequence[str], reference: bool) -> Layout:
    """What a learn-swing recording opens with: beside the 3D view the distance per episode, the
    mean policy's distance per update (with the imitation's as a reference line) and the return
    (per episode, the learner's estimate J and the mean policy's); under them a tab with one
    plot per other learner figure and one with the return's costs and penalties. The time panel
    opens on the ``update`` timeline, where the 3D view shows each update's mean policy."""
    mean = [Series(MEAN_POLICY_DISTANCE, "mean policy", _GREEN)]
    if reference:
        mean.append(Series(IMITATION_DISTANCE, "imitation", _GREY))
    returns = [Series(EPISODE_RETURN, "episodes", _BLUE, True)]
    returns += [
        Series(f"{LEARNER}/{d}", *_RETURN_SERIES[d]) for d in diagnostics if d in _RETURN_SERIES
    ]
    per_episode = (Series(EPISODE_DISTANCE, "episode", _BLUE, True),)
    plots = (
        Plot("distance per episode [m]", per_episode, legend=None),
        Plot("mean policy's distance per update [m]", tuple(mean)),
        Plot("return [m]", tuple(returns)),
    )
    learner = tuple(
        Plot(_TITLES.get(d, d.replace("_", " ")), (Series(f"{LEARNER}/{d}", d),), legend=None)
        for d in diagnostics
        if d not in _RETURN_SERIES
    )
    costs = Plot(
        "costs and penalties per episode [m]", subtree=EPISODE_TERMS, legend=Corner2D.LeftBottom
    )
    tabs = [Tab("costs and penalties", (costs,))]
    if learner:
        tabs.insert(0, Tab("learner", learner, columns=2))
    return Layout(plots=plots, tabs=tuple(tabs), timeline=TIMELINE_UPDATE, view_camera=VIEW_CAMERA)


def ball_flight(outcome: object) -> Flight:
    """The ball as the recording draws it: up to where it landed, labelled with the distance it
    scores (a foul ball: "foul" and its carry)."""
    o = outcome.outcome if isinstance(outcome, TaskOutcome) else outcome
    if isinstance(o, SwingOutcome) and o.landed and np.all(np.isfinite(o.landing_point_m)):
        label = f"{o.distance_m:.2f} m" if o.fair else f"foul, {o.carry_m:.2f} m"
        return Flight(constants.BALL_BODY, o.landing_point_m, label)
    return Flight(constants.BALL_BODY)


def rollout_values(rollout: Rollout) -> dict[str, float]:
    """A rollout's values per episode: its distance, return and the return's terms but the
    distance (the same number as the distance for a hit) and the total (the return)."""
    values = {
        EPISODE_DISTANCE: distance_or_zero(rollout.outcome.distance_m),
        EPISODE_RETURN: float(rollout.return_),
    }
    for name, v in rollout.terms.as_dict().items():
        if name not in ("distance", "total"):
            values[f"{EPISODE_TERMS}/{name}"] = float(v)
    return values


class _SwingPart:
    """One update's part of a learn-swing recording (the loop's ``UpdatePart``)."""

    def __init__(
        self, rec: EpisodeRecorder, max_frames: int | None, reference_m: float | None
    ) -> None:
        self.rec, self.max_frames, self.reference_m = rec, max_frames, reference_m

    def _draw(
        self, frames: Frames | None, rollout: Rollout, episode: int | None, update: int | None
    ) -> Slot:
        if frames is None:
            return self.rec.slot(episode, update)
        flight = ball_flight(rollout.outcome)
        return self.rec.log_episode(
            episode, *frames, update=update, max_frames=self.max_frames, flight=flight
        )

    def episode(self, episode: int, update: int, rollout: Rollout, frames: Frames | None) -> None:
        slot = self._draw(frames, rollout, episode, None)  # its swing on the episode timeline
        self.rec.log_scalars(slot._replace(update=update), rollout_values(rollout))

    def mean_policy(
        self, update: int, episodes_before: int, rollout: Rollout, frames: Frames | None
    ) -> None:
        slot = self._draw(frames, rollout, None, update)  # its swing on the update timeline
        values = {MEAN_POLICY_DISTANCE: distance_or_zero(rollout.outcome.distance_m)}
        if self.reference_m is not None:
            values[IMITATION_DISTANCE] = float(self.reference_m)
        self.rec.log_scalars(slot._replace(episode=episodes_before), values)

    def diagnostics(self, update: int, episodes_after: int, values: Mapping[str, float]) -> None:
        slot = self.rec.slot(episodes_after, update)
        self.rec.log_scalars(slot, {f"{LEARNER}/{k}": v for k, v in values.items()})

    def close(self) -> None:
        self.rec.close()


class RecordingPartsSink:
    """The loop's recording sink on :class:`~nac_robot.recording.RecordingParts`: a part per
    update in ``out_dir/recording``, merged into ``out_dir/episodes.rrd``.

    Args:
        out_dir: The run folder.
        model: The model the swings run in.
        max_frames: Frames kept per rollout (about; the contact frames are kept too).
        reference_m: The imitation's distance [m], drawn as the mean policy's reference line.
    """

    def __init__(
        self,
        out_dir: Path,
        model: mujoco.MjModel,
        *,
        max_frames: int | None,
        reference_m: float | None = None,
    ) -> None:
        self.out_dir = out_dir
        self.model = model
        self.max_frames = max_frames
        self.reference_m = reference_m
        self.parts = RecordingParts(out_dir / "recording", application_id="nac_robot_learn_swing")

    def open(self, update: int, diagnostics: Sequence[str]) -> _SwingPart:
        layout = learn_swing_layout(diagnostics, self.reference_m is not None)
        options = RecorderOptions(layout=layout, joint_names=tuple(constants.ARM_JOINTS))
        rec = self.parts.open(update, self.model, options=options)
        return _SwingPart(rec, self.max_frames, self.reference_m)

    def discard_from(self, update: int) -> None:
        self.parts.discard_from(update)

    def merge(self) -> Path:
        return self.parts.merge(self.out_dir / "episodes.rrd")


def ensure_imitation(imitation_dir: Path, *, progress: bool = True) -> Path:
    """Path of the imitated primitive; runs the imitation first if it is missing."""
    primitive = Path(imitation_dir) / "primitive.npz"
    if not primitive.is_file():
        from nac_robot.swing.imitation import run_imitation  # noqa: PLC0415 (mink: only here)

        run_imitation(out_dir=Path(imitation_dir), progress=progress)
        if not primitive.is_file():
            raise CheckpointError(f"the imitation ran but wrote no {primitive}")
    return primitive


def imitation_distance(imitation_dir: Path) -> float | None:
    """The imitated swing's distance [m] from its ``summary.json`` (None if there is none)."""
    try:
        d = json.loads((Path(imitation_dir) / "summary.json").read_text()).get("distance_m")
    except (OSError, json.JSONDecodeError):
        return None
    return float(d) if isinstance(d, int | float) else None


def prepare_primitive(imitated: DMP, n_basis: int, learn_goal: bool) -> DMP:
    """The primitive learning starts from: the imitation's, refitted to ``n_basis`` if asked.

    A refit fits the imitated primitive's own noise-free joint paths (the DMP's rollout) with
    ``n_basis`` basis functions per joint (:meth:`nac_robot.primitives.DMP.fit`), same duration,
    step, gains, start and goal.
    """
    dmp = imitated
    if n_basis and n_basis != imitated.n_basis:
        r = imitated.rollout()
        dmp = DMP.fit(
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


def build_learner(config: LearnSwingConfig, dmp: DMP) -> Learner:
    """The learner of ``config`` on the primitive ``dmp``
    (:func:`nac_robot.learners.build_learner`), the swing's duration learned if
    ``config.learn_duration``."""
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
    "VIEW_CAMERA",
    "RecordingPartsSink",
    "ball_flight",
    "build_learner",
    "build_task",
    "ensure_imitation",
    "imitation_distance",
    "learn_swing",
    "learn_swing_layout",
    "prepare_primitive",
    "rollout_values",
]
