"""The settings of a learn-swing run: one frozen dataclass, one field per CLI option."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from nac_robot.errors import ConfigError
from nac_robot.learners import (
    SETTINGS,
    ENACSettings,
    LearnerSettings,
    settings_from_json,
    settings_to_json,
)
from nac_robot.swing.reward import SwingRewardWeights


@dataclass(frozen=True)
class LearnSwingConfig:
    """Settings of one learn-swing run (every field is a ``nac-robot learn-swing`` option); the
    defaults are those of the README's learn-swing figures."""

    episodes: int = 500
    """Budget of exploration episodes (rollouts the learner learns from): ``episodes //
    batch_size`` updates. The mean policy's evaluations without exploration, once per update and
    once at the end, are not counted here (``summary.json``: ``evaluation_episodes``)."""
    learner: LearnerSettings = field(default_factory=ENACSettings)
    """The learner and its settings: by default episodic NAC's exploration, critic and actor
    (:class:`nac_robot.learners.ENACSettings`); any learner of :mod:`nac_robot.learners.registry`
    runs the same way."""
    n_basis: int = 0
    """Basis functions per joint of the learned primitive; 0 keeps the imitation's, another number
    refits the imitated joint paths (fewer parameters, fewer rollouts per good gradient)."""
    learn_goal: bool = False
    """Learn the primitive's goal (end posture, 7 values) as well as its weights."""
    learn_duration: bool = True
    """Learn the swing's duration as well: one more parameter, the log time scale s of the
    primitive (duration tau_0 exp(s), paths unchanged in shape), explored with Gaussian noise of
    standard deviation duration_sigma; a faster swing is one direction here, ~70 in the weights."""
    duration_sigma: float = 0.1
    """Standard deviation of the log time scale's exploration: 0.1 varies the duration by ~10 %."""
    seed: int = 0
    """Seed of the run: update u draws its noise from (seed, u) alone."""
    out_dir: Path = Path("runs/learn-swing")
    """Output folder (created; an existing run there with the same settings is resumed)."""
    imitation_dir: Path = Path("runs/imitation")
    """Folder of the imitation (``primitive.npz``, ``summary.json``); the imitation is run first if
    ``primitive.npz`` is missing."""
    n_threads: int = 0
    """Simulation threads; 0 uses every core. Results do not depend on it."""
    record: bool = True
    """Write ``episodes.rrd`` (every exploration episode, decimated, and per-episode scalars)."""
    record_max_frames: int = 40
    """Frames per episode kept in the recording (evenly spaced in time)."""
    progress: bool = True
    """Show a progress bar (update, episodes so far, current and best distance)."""
    reward: SwingRewardWeights = field(default_factory=SwingRewardWeights)
    """Weights of the reward terms (:class:`nac_robot.swing.reward.SwingRewardWeights`)."""

    def __post_init__(self) -> None:
        def need(cond: bool, msg: str) -> None:
            if not cond:
                raise ConfigError(msg)

        def is_int(v: object) -> bool:
            return isinstance(v, int | np.integer) and not isinstance(v, bool)

        def need_int(name: str, low: int, note: str = "") -> None:
            v = getattr(self, name)
            need(is_int(v) and v >= low, f"{name} must be an integer >= {low}{note}, got {v!r}")

        need_int("episodes", 0)
        need(
            isinstance(self.learner, tuple(SETTINGS.values())),
            f"learner must be the settings of a learner ({', '.join(SETTINGS)})",
        )
        batch = self.learner.batch_size
        need(
            self.episodes == 0 or self.episodes >= batch,
            f"episodes ({self.episodes}) must be 0 or at least batch_size ({batch})",
        )
        v = self.duration_sigma
        need(
            isinstance(v, int | float) and math.isfinite(v) and v > 0,
            f"duration_sigma must be a finite number > 0, got {v!r}",
        )
        need_int("n_basis", 0, " (0: keep the imitation's)")
        need(
            is_int(self.seed) and 0 <= self.seed < 2**63,
            f"seed must be an integer in [0, 2^63), got {self.seed!r}",
        )
        need_int("n_threads", 0, " (0: all cores)")
        need_int("record_max_frames", 2)
        need(isinstance(self.reward, SwingRewardWeights), "reward must be a SwingRewardWeights")
        object.__setattr__(self, "out_dir", Path(self.out_dir))
        object.__setattr__(self, "imitation_dir", Path(self.imitation_dir))

    @property
    def n_updates(self) -> int:
        """Number of updates the budget allows: ``episodes // batch_size``."""
        return self.episodes // self.learner.batch_size

    @property
    def duration_sigma0(self) -> float | None:
        """The initial exploration of the log time scale (None: the duration is not learned)."""
        return self.duration_sigma if self.learn_duration else None

    def to_json(self) -> dict[str, Any]:
        """The configuration as JSON-able values (paths as strings)."""
        d = asdict(self)
        d["learner"] = settings_to_json(self.learner)
        d["out_dir"] = str(self.out_dir)
        d["imitation_dir"] = str(self.imitation_dir)
        return d

    @classmethod
    def from_json(cls, values: Mapping[str, Any]) -> LearnSwingConfig:
        """Inverse of :meth:`to_json` (unknown keys are a ConfigError)."""
        known = {f.name for f in fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ConfigError(f"unknown config keys {sorted(unknown)}; allowed: {sorted(known)}")
        kwargs = dict(values)
        if isinstance(kwargs.get("reward"), Mapping):
            kwargs["reward"] = SwingRewardWeights(**kwargs["reward"])
        if isinstance(kwargs.get("learner"), Mapping):
            kwargs["learner"] = settings_from_json(kwargs["learner"])
        return cls(**kwargs)

    def fingerprint_values(self, initial_policy_digest: str) -> dict[str, Any]:
        """What must be equal for a run to resume another: everything that changes the numbers;
        not the episode budget (a run stopped by its budget may be extended), the folders, the
        thread count, recording and progress settings."""
        d = self.to_json()
        for k in ("episodes", "out_dir", "imitation_dir", "n_threads", "progress"):
            d.pop(k)
        for k in ("record", "record_max_frames"):
            d.pop(k)
        d["initial_policy_sha256"] = initial_policy_digest
        return d
