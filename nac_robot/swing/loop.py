"""The learning loop: any :class:`~nac_robot.learners.Learner` on any :class:`SwingTask`.

Update ``u`` draws its noise seeds from ``(seed, u)`` only (:func:`nac_robot.learners.update_rng`)
and everything an update depends on is in the checkpoint written after it, so a run killed at any
point and started again with the same command ends bit for bit where an uninterrupted run ends.
Ctrl-C (SIGINT) stops the loop once the update under way is checkpointed (:class:`Interrupted`).
The recording (:class:`RecordingSink`) gets, per update, every exploration episode, the mean
policy (simulated in the same batch, without exploration) and the learner's figures
(:func:`update_diagnostics`); after the last update, the final policy.

Layout of the output folder (default ``runs/learn-swing/``)::

    config.json, checkpoint.npz   the configuration and its fingerprint; learner state + history
    policies/initial.npz          the primitive learning started from (a DMP file)
    policies/update_0007.npz      the policy (mean parameters) after update 7
    updates/update_0007.json      per episode of update 7: noise seed, return, reward terms,
                                  outcome; the update's theta and its mean policy's rollout
    policy_final.npz, updates/final.json   the final policy, its theta and rollout
    recording/part_*.rrd          rerun parts, one per update and one for the final policy
                                  (readable after a kill), each with part_*.json
    episodes.rrd                  all parts merged: every episode and mean policy, the curves
    summary.json, learning_curve.png
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol

import numpy as np
from tqdm import tqdm

from nac_robot.errors import CheckpointError, InvalidInputError
from nac_robot.estimators.fisher_ridge import fisher_angle_deg
from nac_robot.learners.interface import Learner
from nac_robot.storage import jsonable, load_checkpoint, read_json, save_checkpoint, write_json
from nac_robot.swing.config import LearnSwingConfig
from nac_robot.swing.plots import plot_learning_curve
from nac_robot.swing.records import (
    BestEpisode,
    EpisodeRecord,
    Rollout,
    RunState,
    RunSummary,
    StepStatistics,
    Stopped,
    UpdateRecord,
    distance_or_zero,
    update_name,
)
from nac_robot.swing.task import BatchResult, SwingTask

Frames = tuple[np.ndarray, np.ndarray]
"""A rollout's recorded frames: times ``(N,)`` [s] since its start and the model's ``qpos``
``(N, nq)`` (:class:`~nac_robot.swing.task.BatchResult`)."""


class UpdatePart(Protocol):
    """One update's part of the recording (:class:`~nac_robot.swing.recording.RecordingPartsSink`).

    ``frames`` is None where a rollout has no frames to draw (an unstable one, or a task that
    records none); its values are recorded all the same."""

    def episode(self, episode: int, update: int, rollout: Rollout, frames: Frames | None) -> None:
        """An exploration episode: its swing and its values per episode."""

    def mean_policy(
        self, update: int, episodes_before: int, rollout: Rollout, frames: Frames | None
    ) -> None:
        """The mean policy ``update`` explored around (the final one at ``update`` = the number
        of updates), without exploration: its swing and its distance."""

    def diagnostics(self, update: int, episodes_after: int, values: Mapping[str, float]) -> None:
        """The learner's figures of ``update`` (:func:`update_diagnostics`)."""

    def close(self) -> None: ...


class RecordingSink(Protocol):
    """Where the loop records: one part per update (and one for the final policy), merged into
    one file at the end. ``discard_from(update)`` drops parts of updates not yet completed;
    ``merge()`` writes the merged recording and returns its path."""

    def open(self, update: int, diagnostics: Sequence[str]) -> UpdatePart:
        """The part of ``update``, truncating one left by a killed run; ``diagnostics`` names the
        figures it will record (a layout made by the first part has a plot for each)."""

    def discard_from(self, update: int) -> None: ...
    def merge(self) -> Path: ...


def update_diagnostics(record: UpdateRecord) -> dict[str, float]:
    """The figures of an update worth a plot each: every finite number its record carries (one
    level of mappings flattened as ``name/key``) but its counters, the mean policy's distance
    (plotted on its own) and the batch's means and maxima (the episodes' own values show them);
    the exploration's standard deviations as ``exploration_sigma`` (mean over the joints) and
    ``duration_sigma``; a condition number as its log10 (``log10_condition_number``)."""
    values: dict[str, float] = {}

    def add(name: str, v: object) -> None:
        if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
            if "condition" in name and v > 0:
                name, v = f"log10_{name}", math.log10(v)
            values[name] = float(v)

    for name, v in record.to_json().items():
        if name in _NOT_DIAGNOSTICS:
            continue
        if name == "sigma":
            if v:
                add("exploration_sigma", float(np.mean(v)))
        elif isinstance(v, Mapping):
            for key, inner in v.items():
                add(f"{name}/{key}", inner)
        else:
            add(name, v)
    return values


_NOT_DIAGNOSTICS = frozenset(
    {"update", "episodes", "mean_policy_distance_m"}  # counters; the mean policy's own plot
    | {"mean_return", "max_return", "mean_distance_m", "max_distance_m"}  # the episodes show them
)


@dataclass(frozen=True)
class Interrupted(Stopped):
    """A run stopped by Ctrl-C after ``update`` checkpointed updates; the same command resumes."""


def run_learning(
    config: LearnSwingConfig,
    task: SwingTask,
    learner: Learner,
    *,
    fingerprint: str,
    recording: RecordingSink | None = None,
    reference_distance_m: float | None = None,
    stop_after_updates: int | None = None,
) -> RunSummary | Stopped:
    """Run (or resume) the updates of ``config`` on ``task`` with ``learner``; write every output
    and return the summary (also ``summary.json``), or :class:`Stopped`.

    Args:
        learner: The ask/tell learner, freshly constructed from the initial parameters.
        fingerprint: :func:`nac_robot.storage.config_fingerprint` of the run; a checkpoint in
            ``config.out_dir`` written with another fingerprint is a CheckpointError.
        recording: Where to record the episodes (None: no recording).
        reference_distance_m: The imitation's own distance [m], drawn as the reference line.
        stop_after_updates: Stop (as if killed, after a completed update) once this many updates
            exist, without writing the summary; for tests of resumption.
    """
    out = config.out_dir
    for sub in ("policies", "updates", "recording"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    state = _start_or_resume(out, task, learner, fingerprint)
    write_json(out / "config.json", {"config": config.to_json(), "fingerprint": fingerprint})
    if recording is not None:
        recording.discard_from(learner.update)  # parts of an update cut off by a kill
    n_updates = config.n_updates
    t0 = time.perf_counter()
    wall_before = state.wall_seconds
    with (
        _stop_on_interrupt() as interrupted,
        tqdm(
            total=n_updates,
            initial=min(learner.update, n_updates),
            desc="learn-swing",
            unit="update",
            disable=not config.progress,
            dynamic_ncols=True,
        ) as bar,
    ):
        bar.set_postfix(_postfix(state))
        while learner.update < n_updates:
            if stop_after_updates is not None and learner.update >= stop_after_updates:
                return Stopped(learner.update)
            state = _update(config, task, learner, state, recording)
            state = replace(state, wall_seconds=wall_before + (time.perf_counter() - t0))
            _checkpoint(out / "checkpoint.npz", fingerprint, learner, state)
            bar.update(1)
            bar.set_postfix(_postfix(state))
            if interrupted.is_set() and learner.update < n_updates:
                if recording is not None:
                    recording.merge()  # what is done so far, viewable
                return Interrupted(learner.update)
    return _finish(
        config,
        task,
        learner,
        state,
        reference_distance_m=reference_distance_m,
        recording=recording,
        wall_s=wall_before + (time.perf_counter() - t0),
    )


@contextmanager
def _stop_on_interrupt() -> Iterator[threading.Event]:
    """While the block runs, a first Ctrl-C (SIGINT) only sets the event and a second one raises
    KeyboardInterrupt; outside the main thread (no handler can be installed there) as usual."""
    event = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield event
        return

    def handler(signum: int, frame: object) -> None:
        if event.is_set():
            raise KeyboardInterrupt
        event.set()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield event
    finally:
        signal.signal(signal.SIGINT, previous)


def _start_or_resume(out: Path, task: SwingTask, learner: Learner, fingerprint: str) -> RunState:
    """The state of a fresh run (saving its initial policy), or of the checkpointed one."""
    ck_path = out / "checkpoint.npz"
    if not ck_path.exists():
        task.save_policy(out / "policies" / "initial.npz", learner.mean())
        return RunState()
    ck = load_checkpoint(ck_path, fingerprint=fingerprint)  # before anything is written
    try:
        learner_state = dict(ck.meta["learner"])
        learner_state.update(
            {k[len("learner.") :]: v for k, v in ck.arrays.items() if k.startswith("learner.")}
        )
        learner.load_state_dict(learner_state)
    except (InvalidInputError, KeyError, ValueError) as exc:
        raise CheckpointError(f"checkpoint {ck_path} does not fit this learner: {exc}") from exc
    return RunState.from_json(ck.meta["run"])


def _postfix(state: RunState) -> dict[str, str]:
    """The progress bar's figures: episodes so far, current and best distance."""
    cur = state.history[-1].mean_policy_distance_m if state.history else float("nan")
    return {
        "episodes": str(state.episodes),
        "distance_m": f"{cur:.2f}",
        "best_m": "nan" if state.best is None else f"{state.best.distance_m:.2f}",
    }


def _rollout(result: BatchResult, i: int) -> Rollout:
    return Rollout(float(result.returns[i]), result.terms[i], result.outcomes[i])


def _update(
    config: LearnSwingConfig,
    task: SwingTask,
    learner: Learner,
    state: RunState,
    recording: RecordingSink | None,
) -> RunState:
    """One update: ask, simulate, tell, and write its records; returns the state after it."""
    out = config.out_dir
    theta_before = learner.theta  # the full policy (the task's parameters, any learned sigmas)
    proposal = learner.ask()
    u = proposal.update
    m = len(proposal.noise_seeds)
    # The M explorative rollouts, then the mean policy without exploration.
    params = np.vstack([proposal.params, proposal.theta[None, :]])
    noise = proposal.accel_noise
    if noise is not None:
        noise = np.concatenate([noise, np.zeros_like(noise[:1])], axis=0)
    result = task.run(params, noise, record=recording is not None)
    info = learner.tell(proposal, result.returns[:m])
    step_angle, last_step = _step_angle(learner, theta_before, state.last_step)

    first = state.episodes
    episodes = [
        EpisodeRecord(first + i, int(proposal.noise_seeds[i]), _rollout(result, i))
        for i in range(m)
    ]
    mean_policy = _rollout(result, m)
    exploration = learner.exploration
    write_json(
        out / "updates" / f"{update_name(u)}.json",
        {
            "update": u,
            "exploration": None if exploration is None else exploration.kind,
            "theta": proposal.theta,
            "policy_theta": theta_before,
            "episodes": [e.to_json() for e in episodes],
            "mean_policy": mean_policy.to_json(),
            "info": info._asdict(),
        },
    )
    task.save_policy(out / "policies" / f"{update_name(u)}.npz", learner.mean())
    sigmas = None if exploration is None else exploration.sigmas(learner.theta)
    record = UpdateRecord.of(
        info, episodes, mean_policy, first + m, step_angle_deg=step_angle, sigmas=sigmas
    )
    if recording is not None:
        diagnostics = update_diagnostics(record)
        part = recording.open(u, list(diagnostics))
        try:
            for i, e in enumerate(episodes):
                part.episode(e.episode, u, e.rollout, _frames(result, i))
            part.mean_policy(u, first, mean_policy, _frames(result, m))
            part.diagnostics(u, first + m, diagnostics)
        finally:
            part.close()
    best = state.best
    for episode, rollout in [*((e.episode, e.rollout) for e in episodes), (None, mean_policy)]:
        best = _better(best, rollout, episode, u)
    return replace(
        state,
        history=(*state.history, record),
        episodes=first + m,
        evaluation_episodes=state.evaluation_episodes + 1,
        best=best,
        last_step=last_step,
    )


def _step_angle(
    learner: Learner, theta_before: np.ndarray, last_step: tuple[float, ...] | None
) -> tuple[float | None, tuple[float, ...] | None]:
    """The angle [deg] between the step just made and the previous non-zero one in the
    exploration's exact Fisher metric at ``theta_before`` (:meth:`Learner.step_metric`; None where
    there is no such metric, step or previous step), and the step to remember for the next one."""
    fisher = learner.step_metric(theta_before)
    step = learner.theta - theta_before
    if fisher is None or not np.any(step):
        return None, last_step
    angle = None
    if last_step is not None and len(last_step) == step.size:
        a = fisher_angle_deg(step, np.asarray(last_step, dtype=float), fisher)
        angle = a if math.isfinite(a) else None
    return angle, tuple(float(v) for v in step)


def _frames(result: BatchResult, i: int) -> Frames | None:
    """Rollout ``i``'s frames, if it has finite ones to draw."""
    if result.frames is None:
        return None
    time_s, qpos = result.frames[i]
    return (time_s, qpos) if np.all(np.isfinite(qpos)) else None


def _better(
    best: BestEpisode | None, rollout: Rollout, episode: int | None, update: int
) -> BestEpisode | None:
    """``best``, or ``rollout`` if it is a valid hit that flew farther."""
    o = rollout.outcome
    d = o.distance_m
    if not (o.hit and o.valid and np.isfinite(d)) or (best is not None and d <= best.distance_m):
        return best
    return BestEpisode(
        distance_m=float(d),
        episode=episode,
        update=update,
        mean_policy=episode is None,
        return_=rollout.return_,
        outcome=jsonable(o.to_dict()),
    )


def _checkpoint(path: Path, fingerprint: str, learner: Learner, state: RunState) -> None:
    """Save the learner's state and the run's state, atomically."""
    learner_state = learner.state_dict()
    arrays = {f"learner.{k}": v for k, v in learner_state.items() if isinstance(v, np.ndarray)}
    meta_learner = {k: v for k, v in learner_state.items() if not isinstance(v, np.ndarray)}
    save_checkpoint(
        path,
        fingerprint=fingerprint,
        arrays=arrays,
        meta={"learner": jsonable(meta_learner), "run": jsonable(state.to_json())},
    )


def _finish(
    config: LearnSwingConfig,
    task: SwingTask,
    learner: Learner,
    state: RunState,
    *,
    reference_distance_m: float | None,
    recording: RecordingSink | None,
    wall_s: float,
) -> RunSummary:
    """Evaluate the final policy and write the summary, the merged recording and the plot."""
    out = config.out_dir
    theta = learner.mean()
    result = task.run(theta[None, :], None, record=recording is not None)
    final_rollout = _rollout(result, 0)
    final = final_rollout.to_json()
    task.save_policy(out / "policy_final.npz", theta)
    write_json(out / "updates" / "final.json", {"update": learner.update, "theta": theta, **final})
    if recording is not None:
        part = recording.open(learner.update, [])
        try:
            part.mean_policy(learner.update, state.episodes, final_rollout, _frames(result, 0))
        finally:
            part.close()
    history = state.history
    initial = final  # no update yet: the initial policy is the final one
    if history:
        initial = read_json(out / "updates" / f"{update_name(0)}.json")["mean_policy"]
    fd = distance_or_zero(final["outcome"]["distance_m"])
    final_hit = final["outcome"].get("hit", True) and final["outcome"].get("valid", True)
    best = state.best
    if best is None or (final_hit and fd > best.distance_m):
        best = BestEpisode(fd, None, learner.update, True, final["return"], final["outcome"])
    init_d = distance_or_zero(initial["outcome"]["distance_m"])
    summary = RunSummary(
        initial_distance_m=init_d,
        imitation_distance_m=reference_distance_m,
        best_distance_m=float(best.distance_m),
        final_distance_m=fd,
        improvement_factor=(fd / init_d) if init_d > 0 else None,
        episodes=state.episodes,
        evaluation_episodes=state.evaluation_episodes + 1,
        updates=len(history),
        wall_seconds=wall_s,
        initial_return=initial["return"],
        final_return=final["return"],
        final_reward_terms=final["terms"],
        final_outcome=jsonable(final["outcome"]),
        initial_outcome=initial["outcome"],
        best=best,
        config=config.to_json(),
        history=history,
        steps=StepStatistics.of(history),
        recording=None if recording is None else str(recording.merge()),
    )
    write_json(out / "summary.json", summary.to_json())
    reference = reference_distance_m if reference_distance_m is not None else init_d
    plot_learning_curve(
        out / "learning_curve.png", out, history, reference, final=(fd, final["return"])
    )
    return summary
