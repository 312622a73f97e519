"""The settings of a learn-swing run: one frozen dataclass, one field per CLI option."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

import numpy as np

from nac_robot.errors import ConfigError
from nac_robot.swing.reward import SwingRewardWeights

MIN_BATCH_SIZE = 2
"""eNAC regresses each return on ``[psi, 1]``: two rollouts are the least that separate the
gradient from the constant ``J``."""


TABLE2_KEYS: tuple[str, ...] = (
    "learn_sigma",
    "mirrored",
    "critic_angle_deg",
    "reuse",
    "memory",
    "min_ess",
    "ess_floor",
    "max_critic_batches",
    "fisher_ridge",
    "forget",
    "returns",
)
"""The fields that only the Table-2 critic reads (``critic="table2"``)."""


@dataclass(frozen=True)
class LearnSwingConfig:
    """Settings of one learn-swing run (every field is a ``nac-robot learn-swing`` option).

    The defaults are the configuration of the README's learn-swing figures; the README says how
    they were chosen.
    """

    episodes: int = 500
    """Budget of exploration episodes (rollouts the learner learns from). The run makes
    ``episodes // batch_size`` updates. The mean policy is also simulated once per update and
    once at the end, without exploration, to report its distance; those evaluation episodes are
    not counted here (``summary.json`` reports them as ``evaluation_episodes``)."""

    batch_size: int = 10
    """Rollouts per update (M >= 2). The batch critic regresses on these alone (with fewer
    rollouts than parameters + 1 under-determined and ridge-regularised, see
    :class:`nac_robot.learners.EpisodicNAC`); the Table-2 critic adds them to its memory of
    reweighted earlier rollouts."""

    exploration: Literal["per_step", "parameter"] = "per_step"
    """``per_step``: Gaussian noise on the primitive's acceleration at every integration step (the
    paper's setting); ``parameter``: Gaussian noise on theta, held for the episode."""

    accel_sigma_radps2: float = 50.0
    """Standard deviation of the per-step acceleration noise [rad/s^2] (``per_step``), drawn
    independently at every 2 ms step of the primitive and every joint."""

    param_sigma: float = 0.1
    """Standard deviation of the parameter noise [units of theta, i.e. rad for DMP weights]
    (``parameter``). A DMP weight shifts its joint's path by about its own size [rad] where its
    basis function is active."""

    step_size: float = 1.0
    """Per-update step: the KL bound [nats] between old and new rollout distributions for
    ``step_rule=kl``, the learning rate for ``step_rule=fixed``."""

    step_rule: Literal["kl", "fixed"] = "kl"
    """``kl``: step of fixed length in the Fisher metric; ``fixed``: theta += step_size * w."""

    ridge: float = 1e-6
    """Relative ridge of the batch critic's eNAC regression when it is singular or
    ill-conditioned (the Table-2 critic's ridge, in the Fisher metric, is fisher_ridge)."""

    n_basis: int = 0
    """Basis functions per joint of the learned primitive; 0 keeps the imitation's. A smaller
    number refits the imitated joint paths (fewer parameters, fewer rollouts per good gradient)."""

    learn_goal: bool = False
    """Learn the primitive's goal (end posture, 7 values) as well as its weights."""

    learn_duration: bool = True
    """Learn the swing's duration as well: one more parameter, the log time scale s of the
    primitive (duration tau_0 exp(s), the joint paths unchanged in shape), explored with
    Gaussian parameter noise of standard deviation duration_sigma. Speeding up the whole swing
    is one direction in this parameter and about 70 directions in the weights."""

    duration_sigma: float = 0.1
    """Standard deviation of the log time scale's exploration (learn_duration): 0.1 varies the
    duration by about 10 %."""

    critic: Literal["batch", "table2"] = "table2"
    """``batch``: one eNAC regression per batch of fresh rollouts, then a step
    (:class:`nac_robot.learners.EpisodicNAC`); ``table2``: the critic of Table 2 as written, which
    gathers (and with ``reuse=importance`` re-weights earlier) rollouts until its estimate is
    determined and has converged, then steps (:class:`nac_robot.learners.Table2NAC`). The options
    below, up to ``returns``, apply to ``table2`` only."""

    learn_sigma: bool = True
    """``table2``: the exploration's log standard deviations (one per joint, and the duration's)
    are policy parameters moved by the same natural gradient."""

    mirrored: bool = False
    """``table2``: mirrored (antithetic) exploration: rollouts come in pairs with opposite noise;
    batch_size must be even."""

    critic_angle_deg: float = 30.0
    """``table2``: the critic has converged when the Fisher-metric angle between successive
    estimates is below this [deg]."""

    reuse: Literal["importance", "none"] = "importance"
    """``table2``: reuse rollouts of earlier policies with exact importance weights (``none``:
    fresh rollouts only, the memory emptied after each step)."""

    memory: int = 300
    """``table2``: most rollouts the critic keeps (whole batches, oldest dropped first)."""

    min_ess: float = 0.0
    """``table2``: effective sample size at which the regression counts as determined (0: the
    number of unknowns)."""

    ess_floor: float = 50.0
    """``table2``: a step is halved until the memory's effective sample size under the new policy
    is at least this (0: never shortened)."""

    max_critic_batches: int = 1
    """``table2``: the actor steps after at most this many batches, converged or not (a large
    value gives Table 2 as written: it waits until the estimate is determined and converged)."""

    fisher_ridge: float = 0.0
    """``table2``: ridge lambda0 in the Fisher metric (covariant); lambda = lambda0 n / ESS."""

    forget: float = 1.0
    """``table2``: weight factor per actor step of age of a reused batch (1: no forgetting)."""

    returns: Literal["raw", "standardised", "rank"] = "raw"
    """``table2``: the returns the critic regresses on; ``rank`` (centred ranks) is fitness
    shaping, not the paper's estimator."""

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

        need(
            is_int(self.episodes) and self.episodes >= 0,
            f"episodes must be an integer >= 0, got {self.episodes!r}",
        )
        need(
            is_int(self.batch_size) and self.batch_size >= MIN_BATCH_SIZE,
            f"batch_size must be an integer >= {MIN_BATCH_SIZE} (eNAC needs at least two "
            f"rollouts per update), got {self.batch_size!r}",
        )
        need(
            self.episodes == 0 or self.episodes >= self.batch_size,
            f"episodes ({self.episodes}) must be 0 or at least batch_size ({self.batch_size})",
        )
        need(
            self.exploration in ("per_step", "parameter"),
            f"exploration must be 'per_step' or 'parameter', got {self.exploration!r}",
        )
        need(
            self.step_rule in ("kl", "fixed"),
            f"step_rule must be 'kl' or 'fixed', got {self.step_rule!r}",
        )
        for name in ("accel_sigma_radps2", "param_sigma", "step_size", "duration_sigma"):
            v = getattr(self, name)
            need(
                isinstance(v, int | float) and math.isfinite(v) and v > 0,
                f"{name} must be a finite number > 0, got {v!r}",
            )
        need(
            isinstance(self.ridge, int | float) and math.isfinite(self.ridge) and self.ridge >= 0,
            f"ridge must be a finite number >= 0, got {self.ridge!r}",
        )
        self._check_table2(need, is_int)
        need(
            is_int(self.n_basis) and self.n_basis >= 0,
            f"n_basis must be an integer >= 0 (0: keep the imitation's), got {self.n_basis!r}",
        )
        need(
            is_int(self.seed) and 0 <= self.seed < 2**63,
            f"seed must be an integer in [0, 2^63), got {self.seed!r}",
        )
        need(
            is_int(self.n_threads) and self.n_threads >= 0,
            f"n_threads must be an integer >= 0 (0: all cores), got {self.n_threads!r}",
        )
        need(
            is_int(self.record_max_frames) and self.record_max_frames >= 2,
            f"record_max_frames must be an integer >= 2, got {self.record_max_frames!r}",
        )
        need(isinstance(self.reward, SwingRewardWeights), "reward must be a SwingRewardWeights")
        object.__setattr__(self, "out_dir", Path(self.out_dir))
        object.__setattr__(self, "imitation_dir", Path(self.imitation_dir))

    def _check_table2(self, need: Any, is_int: Any) -> None:
        """The checks of the Table-2 critic's fields."""
        need(
            self.critic in ("batch", "table2"),
            f"critic must be 'batch' or 'table2', got {self.critic!r}",
        )
        need(
            not self.mirrored or (self.critic == "table2" and self.batch_size % 2 == 0),
            "mirrored needs critic='table2' and an even batch_size",
        )
        need(
            self.reuse in ("importance", "none"),
            f"reuse must be 'importance' or 'none', got {self.reuse!r}",
        )
        need(
            self.returns in ("raw", "standardised", "rank"),
            f"returns must be 'raw', 'standardised' or 'rank', got {self.returns!r}",
        )
        need(
            is_int(self.memory) and self.memory >= self.batch_size,
            f"memory must be an integer >= batch_size, got {self.memory!r}",
        )
        need(
            is_int(self.max_critic_batches) and self.max_critic_batches >= 1,
            f"max_critic_batches must be an integer >= 1, got {self.max_critic_batches!r}",
        )
        for name in ("min_ess", "ess_floor", "fisher_ridge"):
            v = getattr(self, name)
            need(
                isinstance(v, int | float) and math.isfinite(v) and v >= 0,
                f"{name} must be a finite number >= 0, got {v!r}",
            )
        need(
            isinstance(self.critic_angle_deg, int | float) and 0 < self.critic_angle_deg <= 180,
            f"critic_angle_deg must be in (0, 180], got {self.critic_angle_deg!r}",
        )
        need(
            isinstance(self.forget, int | float) and 0 < self.forget <= 1,
            f"forget must be in (0, 1], got {self.forget!r}",
        )

    @property
    def n_updates(self) -> int:
        """Number of updates the budget allows: ``episodes // batch_size``."""
        return self.episodes // self.batch_size

    def to_json(self) -> dict[str, Any]:
        """The configuration as JSON-able values (paths as strings)."""
        d = asdict(self)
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
        if "reward" in kwargs and isinstance(kwargs["reward"], Mapping):
            kwargs["reward"] = SwingRewardWeights(**kwargs["reward"])
        return cls(**kwargs)

    def fingerprint_values(self, initial_policy_digest: str) -> dict[str, Any]:
        """What must be equal for a run to resume another: everything that changes the numbers.

        Not included: the episode budget (a run stopped by its budget may be extended), the
        folders, the thread count, recording and progress settings. The Table-2 critic's fields
        (:data:`TABLE2_KEYS`) enter only for ``critic="table2"``; a batch-critic run has the
        fingerprint it had before those fields existed, so such a run resumes.
        """
        d = self.to_json()
        for k in (
            "episodes",
            "out_dir",
            "imitation_dir",
            "n_threads",
            "record",
            "record_max_frames",
            "progress",
        ):
            d.pop(k)
        if self.critic == "batch":
            for k in ("critic", *TABLE2_KEYS):
                d.pop(k)
        d["initial_policy_sha256"] = initial_policy_digest
        return d


__all__ = ["MIN_BATCH_SIZE", "TABLE2_KEYS", "LearnSwingConfig"]
