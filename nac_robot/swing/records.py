"""The records a learn-swing run produces: episodes, updates, the best swing, the run's summary.

Each is a frozen dataclass the loop builds and reads by attribute; each becomes JSON only where
it is written (``to_json``), and the ones a checkpoint holds come back with ``from_json``. The
field names are the JSON keys (``return_`` is written ``return``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Protocol

import numpy as np

from nac_robot.learners.interface import CriticInfo, UpdateInfo
from nac_robot.policies.exploration import Sigmas
from nac_robot.storage.json_io import JSON
from nac_robot.swing.reward import OutcomeLike, RewardTerms


class Outcome(OutcomeLike, Protocol):
    """What the loop reads of one simulated episode (the swing task's outcome, or a stand-in):
    what the reward reads (:class:`~nac_robot.swing.reward.OutcomeLike`), and its JSON form."""

    def to_dict(self) -> dict[str, JSON]: ...


def update_name(update: int) -> str:
    """The file stem of an update's records: ``update_0007``."""
    return f"update_{update:04d}"


def distance_or_zero(distance_m: float | None) -> float:
    """A distance [m] to plot, sum or compare: 0 where it is missing (None) or not finite."""
    if distance_m is None or not math.isfinite(distance_m):
        return 0.0
    return float(distance_m) or 0.0


@dataclass(frozen=True)
class Rollout:
    """One simulated rollout as the learner saw it: its return, the return's terms, the outcome."""

    return_: float
    terms: RewardTerms
    outcome: Outcome

    def to_json(self) -> dict[str, JSON]:
        return {
            "return": float(self.return_),
            "terms": self.terms.as_dict(),
            "outcome": self.outcome.to_dict(),
        }


@dataclass(frozen=True)
class EpisodeRecord:
    """One exploration episode: its number in the run, the seed of its noise, and its rollout."""

    episode: int
    noise_seed: int
    rollout: Rollout

    def to_json(self) -> dict[str, JSON]:
        return {"episode": self.episode, "noise_seed": self.noise_seed, **self.rollout.to_json()}


@dataclass(frozen=True)
class BestEpisode:
    """The farthest hit of the run so far (an exploration episode or a mean policy); ``outcome``
    is the JSON form, as the record travels through checkpoints."""

    distance_m: float
    episode: int | None  # None: the mean policy (no exploration) of ``update``
    update: int
    mean_policy: bool
    return_: float
    outcome: Mapping[str, JSON]

    def to_json(self) -> dict[str, JSON]:
        return {
            "distance_m": self.distance_m,
            "episode": self.episode,
            "update": self.update,
            "mean_policy": self.mean_policy,
            "return": self.return_,
            "outcome": dict(self.outcome),
        }

    @classmethod
    def from_json(cls, values: Mapping[str, JSON]) -> BestEpisode:
        return cls(
            distance_m=float(values["distance_m"]),
            episode=None if values["episode"] is None else int(values["episode"]),
            update=int(values["update"]),
            mean_policy=bool(values["mean_policy"]),
            return_=float(values["return"]),
            outcome=dict(values["outcome"]),
        )


def _finite_or_none(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


@dataclass(frozen=True)
class CriticRecord:
    """What the critic of episodic NAC and its actor did in one update
    (:class:`~nac_robot.learners.interface.CriticInfo`; None for learners without a critic)."""

    stepped: bool  # the actor stepped after this batch
    actor_steps: int  # actor steps so far, this one included
    critic_batches: int  # batches gathered since the last step (0 after a step)
    ess: float  # effective sample size of the critic's memory under the policy it estimated at
    ess_after_step: float | None  # the memory's ESS under the new policy (None: no step)
    memory_size: int  # rollouts in the memory
    critic_angle_deg: float | None  # Fisher angle to the previous estimate (None: none yet)
    effective_dof: float  # directions the weighted data determine
    ridge: float  # the Fisher ridge's lambda

    @classmethod
    def of(cls, info: CriticInfo) -> CriticRecord:
        return cls(
            stepped=bool(info.stepped),
            actor_steps=int(info.actor_steps),
            critic_batches=int(info.critic_batches),
            ess=float(info.ess),
            ess_after_step=_finite_or_none(info.ess_after_step),
            memory_size=int(info.memory_size),
            critic_angle_deg=_finite_or_none(info.critic_angle_deg),
            effective_dof=float(info.effective_dof),
            ridge=float(info.ridge),
        )

    @classmethod
    def from_json(cls, values: Mapping[str, JSON]) -> CriticRecord:
        return cls(**{f.name: values[f.name] for f in fields(cls)})


@dataclass(frozen=True)
class UpdateRecord:
    """One update of the run (an entry of the summary's history)."""

    update: int
    episodes: int  # exploration episodes after this update
    mean_return: float
    max_return: float
    mean_distance_m: float  # of the batch's exploration episodes
    max_distance_m: float
    hit_fraction: float
    mean_policy_return: float  # the policy before the update's step, without exploration
    mean_policy_distance_m: float
    J: float
    gradient_norm: float
    step_norm: float
    kl_step: float
    condition_number: float | None  # None where it is not finite
    regularised: bool
    step_angle_deg: float | None  # Fisher angle between this step and the previous one
    critic: CriticRecord | None  # the critic's figures (None: the learner has no critic)
    sigma: tuple[float, ...] | None  # exploration sigma per joint after the update (None: none)
    duration_sigma: float | None  # the log time scale's (None: the duration is not learned)

    @classmethod
    def of(
        cls,
        info: UpdateInfo,
        episodes: Sequence[EpisodeRecord],
        mean_policy: Rollout,
        total_episodes: int,
        *,
        step_angle_deg: float | None = None,
        sigmas: Sigmas | None = None,
    ) -> UpdateRecord:
        """The record of an update from the learner's report, the batch and the mean policy;
        ``sigmas``: the exploration's standard deviations after the update (None for a black-box
        learner)."""
        distances = [distance_or_zero(e.rollout.outcome.distance_m) for e in episodes]
        hits = [bool(e.rollout.outcome.hit) for e in episodes]
        return cls(
            update=info.update,
            episodes=total_episodes,
            mean_return=info.mean_return,
            max_return=info.max_return,
            mean_distance_m=float(np.mean(distances)),
            max_distance_m=float(np.max(distances)),
            hit_fraction=float(np.mean(hits)),
            mean_policy_return=mean_policy.return_,
            mean_policy_distance_m=distance_or_zero(mean_policy.outcome.distance_m),
            J=info.J,
            gradient_norm=info.gradient_norm,
            step_norm=info.step_norm,
            kl_step=info.kl_step,
            condition_number=_finite_or_none(info.condition_number),
            regularised=info.regularised,
            step_angle_deg=step_angle_deg,
            critic=None if info.critic is None else CriticRecord.of(info.critic),
            sigma=None if sigmas is None else sigmas.sigma,
            duration_sigma=None if sigmas is None else sigmas.duration_sigma,
        )

    def to_json(self) -> dict[str, JSON]:
        return asdict(self)

    @classmethod
    def from_json(cls, values: Mapping[str, JSON]) -> UpdateRecord:
        """Inverse of :meth:`to_json` (a non-finite float was written as None: NaN again)."""
        kwargs = {f.name: values[f.name] for f in fields(cls)}
        for name in ("mean_return", "max_return", "J", "gradient_norm", "step_norm", "kl_step"):
            if kwargs[name] is None:
                kwargs[name] = math.nan
        if kwargs["critic"] is not None:
            kwargs["critic"] = CriticRecord.from_json(kwargs["critic"])
        if kwargs["sigma"] is not None:
            kwargs["sigma"] = tuple(float(v) for v in kwargs["sigma"])
        return cls(**kwargs)


@dataclass(frozen=True)
class StepStatistics:
    """A run's actor steps in figures (``summary.json``). The median angle between successive
    steps in the Fisher metric tells a gradient from noise: independent random directions in n
    dimensions are about 90 deg apart."""

    median_step_angle_deg: float | None  # None: no angle measured (black-box learners)
    step_angles_measured: int
    actor_steps: int | None  # learners with a critic: steps made (others step on every update)
    median_ess: float | None  # learners with a critic: median effective sample size
    sigma_first: tuple[float, ...] | None  # exploration sigma per joint after the first update
    sigma_last: tuple[float, ...] | None  # ... and after the last one

    @classmethod
    def of(cls, history: Sequence[UpdateRecord]) -> StepStatistics:
        angles = [h.step_angle_deg for h in history if h.step_angle_deg is not None]
        critics = [h.critic for h in history if h.critic is not None]
        sigmas = [h.sigma for h in history if h.sigma is not None]
        return cls(
            median_step_angle_deg=float(np.median(angles)) if angles else None,
            step_angles_measured=len(angles),
            actor_steps=critics[-1].actor_steps if critics else None,
            median_ess=float(np.median([c.ess for c in critics])) if critics else None,
            sigma_first=sigmas[0] if sigmas else None,
            sigma_last=sigmas[-1] if sigmas else None,
        )


@dataclass(frozen=True)
class RunState:
    """What a checkpoint holds of a run besides the learner: its history and its best."""

    history: tuple[UpdateRecord, ...] = ()
    episodes: int = 0
    evaluation_episodes: int = 0
    wall_seconds: float = 0.0
    best: BestEpisode | None = None
    last_step: tuple[float, ...] | None = None  # the last non-zero step, for the next's angle

    def to_json(self) -> dict[str, JSON]:
        return {
            "last_step": None if self.last_step is None else list(self.last_step),
            "history": [h.to_json() for h in self.history],
            "episodes": self.episodes,
            "evaluation_episodes": self.evaluation_episodes,
            "wall_seconds": self.wall_seconds,
            "best": None if self.best is None else self.best.to_json(),
        }

    @classmethod
    def from_json(cls, values: Mapping[str, JSON]) -> RunState:
        best = values["best"]
        last = values["last_step"]
        return cls(
            last_step=None if last is None else tuple(float(v) for v in last),
            history=tuple(UpdateRecord.from_json(h) for h in values["history"]),
            episodes=int(values["episodes"]),
            evaluation_episodes=int(values["evaluation_episodes"]),
            wall_seconds=float(values["wall_seconds"]),
            best=None if best is None else BestEpisode.from_json(best),
        )


@dataclass(frozen=True)
class Stopped:
    """A run stopped on request after ``update`` completed updates (no summary was written)."""

    update: int


@dataclass(frozen=True)
class RunSummary:
    """What a finished run reports (``summary.json``); the outcomes are JSON forms, the initial
    policy's read back from the first update's file."""

    initial_distance_m: float
    imitation_distance_m: float | None
    best_distance_m: float
    final_distance_m: float
    improvement_factor: float | None
    episodes: int
    evaluation_episodes: int
    updates: int
    wall_seconds: float
    initial_return: float
    final_return: float
    final_reward_terms: Mapping[str, float]
    final_outcome: Mapping[str, JSON]
    initial_outcome: Mapping[str, JSON]
    best: BestEpisode
    config: Mapping[str, JSON]
    history: tuple[UpdateRecord, ...]
    steps: StepStatistics
    recording: str | None = None  # the merged recording, if the run was recorded

    def to_json(self) -> dict[str, JSON]:
        out: dict[str, JSON] = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in ("final_reward_terms", "final_outcome", "initial_outcome", "config"):
            out[name] = dict(getattr(self, name))
        out["best"] = self.best.to_json()
        out["history"] = [h.to_json() for h in self.history]
        out["steps"] = asdict(self.steps)
        if self.recording is None:
            del out["recording"]
        return out
