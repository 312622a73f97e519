"""The T-ball swing's recording view: the layout a learn-swing recording opens with, the ball as
it draws it, the values it plots per episode, and the loop's recording sink (a part per update)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
from rerun.blueprint import Corner2D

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
from nac_robot.swing.loop import Frames
from nac_robot.swing.records import Rollout, distance_or_zero
from nac_robot.swing.task import TaskOutcome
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
_ORANGE = (220, 130, 30)
_RETURN_SERIES = {"J": ("J (estimate)", _RED), "mean_policy_return": ("mean policy", _GREEN)}
_MAX_PLOTS_PER_TAB = 4


def _plot(title: str, *series: tuple[str, str, tuple[int, int, int] | None]) -> Plot:
    """A plot of learner figures (``(name, label, rgb)`` each); a legend only for several."""
    legend = Corner2D.LeftTop if len(series) > 1 else None
    return Plot(title, tuple(Series(f"{LEARNER}/{n}", lb, c) for n, lb, c in series), legend=legend)


LEARNER_TABS: tuple[Tab, ...] = (
    Tab(
        "step",
        (
            _plot("step length [nats]", ("kl_step", "KL", None)),
            _plot("step length |dtheta|", ("step_norm", "|dtheta|", None)),
            _plot("gradient norm |w|", ("gradient_norm", "|w|", None)),
            _plot(
                "Fisher angle [deg]",
                ("step_angle_deg", "actor's step", _BLUE),
                ("critic/critic_angle_deg", "critic's estimate", _ORANGE),
            ),
        ),
        columns=2,
    ),
    Tab(
        "critic",
        (
            _plot(
                "critic's memory [rollouts]",
                ("critic/memory_size", "memory", _GREY),
                ("critic/ess", "ESS", _BLUE),
                ("critic/ess_after_step", "ESS after the step", _ORANGE),
            ),
            _plot("effective dof of the data", ("critic/effective_dof", "effective dof", None)),
            _plot(
                "critic batches, actor steps",
                ("critic/critic_batches", "batches since the step", _BLUE),
                ("critic/actor_steps", "actor steps", _GREEN),
            ),
            _plot("Fisher ridge lambda", ("critic/ridge", "lambda", None)),
        ),
        columns=2,
    ),
    Tab(
        "regression",
        (_plot("regression condition [log10]", ("log10_condition_number", "log10 cond", None)),),
    ),
    Tab(
        "exploration",
        (
            _plot("sigma (mean of the joints)", ("exploration_sigma", "sigma", None)),
            _plot("sigma of the duration", ("duration_sigma", "sigma", None)),
            _plot("hits in the batch", ("hit_fraction", "hit fraction", None)),
        ),
        columns=2,
    ),
)
"""The learner's figures (:func:`~nac_robot.swing.loop.update_diagnostics`) by kind, a tab of at
most four plots each, the figures of one unit in one plot; a learn-swing recording shows those of
its learner (:func:`learner_tabs`)."""

_FOLLOWS = {
    "step_angle_deg": "kl_step",
    "critic/critic_angle_deg": "critic/ess",
    "critic/ess_after_step": "critic/ess",
}
"""Figures the first update may lack (an angle needs a previous estimate, the ESS after the step a
step), each shown wherever the figure it follows is: the layout is the first update's."""


def learner_tabs(diagnostics: Sequence[str]) -> tuple[Tab, ...]:
    """The tabs of :data:`LEARNER_TABS` with the series of ``diagnostics`` (the names of
    :func:`~nac_robot.swing.loop.update_diagnostics`; with those :data:`_FOLLOWS` says they bring),
    plots and tabs without one left out; a figure none of them names (e.g. a learner's new one)
    in a plot of its own, in tabs ``more``, ``more 2``, ... of at most four plots."""
    names = set(diagnostics)
    names |= {later for later, first in _FOLLOWS.items() if first in names}
    tabs, known = [], set(_RETURN_SERIES)
    for tab in LEARNER_TABS:
        plots = []
        for plot in tab.plots:
            known |= {s.entity.removeprefix(f"{LEARNER}/") for s in plot.series}
            series = tuple(s for s in plot.series if s.entity.removeprefix(f"{LEARNER}/") in names)
            if series:
                plots.append(replace(plot, series=series))
        if plots:
            tabs.append(replace(tab, plots=tuple(plots)))
    other = [_plot(d.replace("_", " "), (d, d, None)) for d in diagnostics if d not in known]
    for i in range(0, len(other), _MAX_PLOTS_PER_TAB):
        name = "more" if i == 0 else f"more {i // _MAX_PLOTS_PER_TAB + 1}"
        tabs.append(Tab(name, tuple(other[i : i + _MAX_PLOTS_PER_TAB]), columns=2))
    return tuple(tabs)


def learn_swing_layout(diagnostics: Sequence[str], reference: bool) -> Layout:
    """What a learn-swing recording opens with: beside the 3D view the distance per episode, the
    mean policy's distance per update (the imitation's as a reference line) and the return (per
    episode, the learner's estimate J, the mean policy's); under them a tab ``learner`` with the
    learner's other figures in tabs by kind (:func:`learner_tabs`) and one with the return's costs
    and penalties; the ``update`` timeline, where the 3D view shows each update's mean policy."""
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
    costs = Plot(
        "costs and penalties per episode [m]", subtree=EPISODE_TERMS, legend=Corner2D.LeftBottom
    )
    tabs = [Tab("costs and penalties", (costs,))]
    learner = learner_tabs(diagnostics)
    if learner:
        tabs.insert(0, Tab("learner", tabs=learner))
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
    """One update's part of a learn-swing recording (the loop's ``UpdatePart``). It is written
    when it closes, one chunk per entity and timeline for all its rollouts (a recorder without
    :attr:`~nac_robot.recording.RecorderOptions.flush_each`): the loop closes a part before it
    checkpoints the update, and on resume rewrites the part of an update it had not checkpointed,
    so a kill never leaves a checkpointed update with a part cut short."""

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
    update in ``out_dir/recording`` (the run folder), merged into ``out_dir/episodes.rrd``;
    about ``max_frames`` frames per rollout (and its contact frames), the imitation's distance
    ``reference_m`` [m] as the mean policy's reference line."""

    def __init__(
        self,
        out_dir: Path,
        model: mujoco.MjModel,
        *,
        max_frames: int | None,
        reference_m: float | None = None,
    ) -> None:
        self.out_dir, self.model = out_dir, model
        self.max_frames, self.reference_m = max_frames, reference_m
        self.parts = RecordingParts(out_dir / "recording", application_id="nac_robot_learn_swing")

    def open(self, update: int, diagnostics: Sequence[str]) -> _SwingPart:
        layout = learn_swing_layout(diagnostics, self.reference_m is not None)
        options = RecorderOptions(
            layout=layout, joint_names=tuple(constants.ARM_JOINTS), flush_each=False
        )
        rec = self.parts.open(update, self.model, options=options)
        return _SwingPart(rec, self.max_frames, self.reference_m)

    def discard_from(self, update: int) -> None:
        self.parts.discard_from(update)

    def merge(self) -> Path:
        return self.parts.merge(self.out_dir / "episodes.rrd")
