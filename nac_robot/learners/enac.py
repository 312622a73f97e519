r"""Episodic Natural Actor-Critic as Table 2 writes it: the critic converges, then the actor steps.

Table 2 (Peters & Schaal 2008) runs rollouts, evaluates the critic (the regression of Eq. 12 on
``[psi, 1]``) and updates the policy only "when the natural gradient is converged,
``angle(w_{t+1}, w_t) <= epsilon``". With ``n`` parameters the regression has ``n + 1`` unknowns,
so fresh rollouts alone allow one update per ``n + 1`` or more episodes. This learner makes the
critic affordable by **reusing the rollouts of earlier policies** (``reuse="importance"``):

* every rollout is kept with the sufficient statistics of its exploration
  (:class:`nac_robot.policies.exploration.RolloutStats`); under the current ``theta`` its
  log-likelihood and its ``psi`` are re-evaluated exactly in closed form, and it is weighted with
  the balance-heuristic importance weight of the memory's policy mixture
  (:func:`nac_robot.estimators.importance.mixture_log_weights`), times ``forget^age`` (age: actor
  steps since it was drawn; Table 1's forgetting);
* the critic is the weighted regression of Eq. 12 with a ridge in the Fisher metric
  (:func:`nac_robot.estimators.fisher_ridge.enac_fisher_ridge`, lambda = ``ridge * n / ESS``;
  with ``ridge = 0`` and fewer rollouts than unknowns, the minimum-Fisher-norm solution): both
  covariant (Theorem 1);
* the estimate counts as **determined** when the weights' effective sample size (ESS) reaches
  ``min_ess`` and as **converged** when its angle in the Fisher metric to the previous estimate at
  the same ``theta`` is below ``angle_deg``; right after a step the previous estimate is the
  memory's re-weighted one at the new ``theta``; after ``max_critic_batches`` batches the actor
  steps with what the critic has (the budget is finite);
* the actor steps ``theta += sqrt(2 kl / w^T F w) w`` with the exact Fisher ``F`` (or Table 2's
  ``theta += alpha w``), halved (at most :data:`MAX_HALVINGS` times) while the memory's ESS under
  the new ``theta`` would fall below ``ess_floor``: the step is as long as the data that will
  estimate the next gradient allows.

**The batch critic** is the no-memory setting: ``reuse="none"`` (the memory is emptied after each
step: Table 1's forgetting with beta = 0) with ``max_critic_batches=1`` regresses each fresh batch
alone and steps after it.

The exploration (:class:`~nac_robot.policies.exploration.GaussianExploration`) may hold its log
standard deviations in theta; the same natural gradient moves them. The task only sees the first
``n_task`` entries of theta (:meth:`mean`). Standardised returns leave every KL-bounded step
unchanged (``w`` is linear in ``R`` and the step normalises its length); centred ranks
(``returns="rank"``) are fitness shaping as in natural evolution strategies, not the paper's
estimator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Literal

import numpy as np

from nac_robot.errors import ConfigError, InvalidInputError
from nac_robot.estimators.fisher_ridge import (
    RegressionEstimate,
    enac_fisher_ridge,
    fisher_angle_deg,
)
from nac_robot.estimators.importance import (
    effective_sample_size,
    mixture_log_weights,
    normalised_weights,
)
from nac_robot.learners.interface import CriticInfo, MeanLearner, Proposal, UpdateInfo, update_info
from nac_robot.policies.exploration import ExplorationSettings, GaussianExploration, RolloutStats

MAX_HALVINGS = 20
"""The actor step is halved at most this often to keep the memory's ESS above ``ess_floor``."""


@dataclass(frozen=True)
class ENACSettings(ExplorationSettings):
    """Settings of episodic NAC on a primitive: its exploration (:class:`ExplorationSettings`),
    its critic and its actor. The defaults are learn-swing's; the README says why."""

    learn_sigma: bool = True
    """The exploration's log standard deviations (one per joint, and the duration's) are policy
    parameters moved by the same natural gradient."""
    batch_size: int = 10
    """New rollouts per critic evaluation (>= 2)."""
    step_size: float = 1.0
    """``step_rule="kl"``: KL of an actor step [nats] in the exact Fisher metric; ``"fixed"``:
    the learning rate alpha of Table 2's ``theta += alpha w`` (> 0)."""
    step_rule: Literal["kl", "fixed"] = "kl"
    """How the actor step's length is set (``kl``: fixed length in the Fisher metric)."""
    angle_deg: float = 30.0
    """Critic convergence (Table 2): Fisher-metric angle between successive estimates [deg]."""
    reuse: Literal["importance", "none"] = "importance"
    """``importance``: keep rollouts across steps, importance-weighted; ``none``: fresh only (with
    ``max_critic_batches=1``: the batch critic)."""
    memory: int = 300
    """Most rollouts kept (whole batches, oldest dropped first)."""
    min_ess: float = 0.0
    """ESS at which the regression counts as determined; 0: ``n + 1``."""
    ess_floor: float = 50.0
    """Halve the step until the memory's ESS under the new theta is at least this (0: never)."""
    max_critic_batches: int = 1
    """Step anyway after this many batches without convergence (>= 1; a large value gives Table
    2 as written: it waits until the estimate is determined and converged)."""
    ridge: float = 0.0
    """lambda0 of the Fisher ridge: lambda = ridge * n / ESS (>= 0)."""
    forget: float = 1.0
    """Weight factor per actor step of age of a reused batch, in (0, 1]."""
    returns: Literal["raw", "standardised", "rank"] = "raw"
    """How returns enter the regression (``rank``: centred ranks, fitness shaping, not Eq. 12's)."""

    def __post_init__(self) -> None:
        super().__post_init__()

        def need(ok: bool, msg: str) -> None:
            if not ok:
                raise ConfigError(msg)

        def number(name: str) -> float:
            v = getattr(self, name)
            ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            need(ok, f"{name} must be a finite number, got {v!r}")
            return float(v)

        def integer(name: str) -> int:
            v = getattr(self, name)
            ok = isinstance(v, int | np.integer) and not isinstance(v, bool)
            need(ok, f"{name} must be an integer, got {v!r}")
            return int(v)

        need(integer("batch_size") >= 2, f"batch_size must be >= 2, got {self.batch_size}")
        need(number("step_size") > 0, f"step_size must be > 0, got {self.step_size}")
        need(0 < number("angle_deg") <= 180, f"angle_deg must be in (0, 180], got {self.angle_deg}")
        for name, allowed in (
            ("step_rule", ("kl", "fixed")),
            ("reuse", ("importance", "none")),
            ("returns", ("raw", "standardised", "rank")),
        ):
            v = getattr(self, name)
            need(v in allowed, f"{name} must be one of {', '.join(allowed)}; got {v!r}")
        need(
            integer("memory") >= self.batch_size,
            f"memory must be >= batch_size ({self.batch_size}), got {self.memory}",
        )
        for name in ("min_ess", "ess_floor", "ridge"):
            need(number(name) >= 0, f"{name} must be >= 0, got {getattr(self, name)}")
        need(
            integer("max_critic_batches") >= 1,
            f"max_critic_batches must be >= 1, got {self.max_critic_batches}",
        )
        need(0 < number("forget") <= 1, f"forget must be in (0, 1], got {self.forget}")
        need(
            not self.mirrored or self.batch_size % 2 == 0,
            f"mirrored exploration needs an even batch_size, got {self.batch_size}",
        )


class EpisodicNAC(MeanLearner):
    """Episodic NAC (Table 2) with critic convergence, rollout reuse and learned exploration.

    ``task_theta0`` ``(n_task,)`` and ``seed`` are :class:`MeanLearner`'s; the log sigmas of
    ``exploration`` are appended to theta if it learns them (the exploration fields of
    ``settings`` are the ones it was built from, or unused).
    """

    NAME = "EpisodicNAC"

    def __init__(
        self,
        task_theta0: np.ndarray,
        exploration: GaussianExploration,
        settings: ENACSettings,
        *,
        seed: int = 0,
    ) -> None:
        if not isinstance(settings, ENACSettings):
            raise InvalidInputError("settings must be an ENACSettings")
        super().__init__(task_theta0, exploration, batch_size=settings.batch_size, seed=seed)
        self.settings = settings
        self._steps = 0
        self._critic_batches = 0
        self._w_prev: np.ndarray | None = None
        # memory: per rollout its stats and return, the batch it came from; per batch its theta
        self._stats: RolloutStats | None = None
        self._returns = np.empty(0)
        self._batch_of = np.empty(0, dtype=np.int64)
        self._batch_theta = np.empty((0, self.n_params))
        self._batch_step = np.empty(0, dtype=np.int64)  # actor steps made before it was drawn
        # log pi(batch k's rollouts; theta of batch b), by (b, k): fixed once both exist
        self._log_src: dict[tuple[int, int], np.ndarray] = {}
        self._log_src_matrix: tuple[tuple[int, ...], np.ndarray] | None = None  # (batches, M x B)

    def tell(self, proposal: Proposal, returns: np.ndarray) -> UpdateInfo:
        """Add the batch to the critic; step the actor once the estimate is determined and has
        converged (or the critic has gathered ``max_critic_batches`` batches)."""
        returns = self._checked_returns(proposal, returns)
        self._append(self._perturbation(proposal).stats, returns)
        st = self.settings
        est, ess = self._critic(self._theta)
        fisher = est.fisher
        self._critic_batches += 1
        angle = math.nan if self._w_prev is None else fisher_angle_deg(est.w, self._w_prev, fisher)
        determined = ess >= (st.min_ess or self.n_params + 1)
        converged = math.isfinite(angle) and angle <= st.angle_deg
        stepped = (determined and converged) or self._critic_batches >= st.max_critic_batches
        dtheta = np.zeros(self.n_params)
        ess_after = math.nan
        if stepped:
            dtheta, ess_after = self._actor_step(est.w, fisher)
            self._theta = self._theta + dtheta
            self._steps += 1
            self._critic_batches = 0
            if st.reuse == "none":  # forget the memory (Table 1's beta = 0)
                self._stats = None
                self._returns = np.empty(0)
                self._batch_of = np.empty(0, dtype=np.int64)
                self._w_prev = None
            else:
                self._w_prev = self._critic(self._theta)[0].w
        else:
            self._w_prev = est.w
        critic = CriticInfo(
            stepped=bool(stepped),
            actor_steps=self._steps,
            critic_batches=int(self._critic_batches),
            ess=float(ess),
            memory_size=int(self._returns.size),
            critic_angle_deg=float(angle),
            ess_after_step=float(ess_after),
            effective_dof=float(est.effective_dof),
            ridge=float(est.ridge),
        )
        info = update_info(
            self._update,
            returns,
            dtheta,
            J=est.J,
            gradient=est.w,
            fisher=fisher,
            condition_number=est.condition_number,
            regularised=est.ridge > 0 or not math.isfinite(est.condition_number),
        )._replace(critic=critic)
        self._update += 1
        return info

    # ------------------------------------------------------------------ critic and actor
    def _append(self, stats: RolloutStats, returns: np.ndarray) -> None:
        k = self._batch_theta.shape[0]
        self._stats = (
            stats if self._stats is None else RolloutStats.concatenate([self._stats, stats])
        )
        self._returns = np.concatenate([self._returns, returns])
        self._batch_of = np.concatenate([self._batch_of, np.full(returns.size, k, dtype=np.int64)])
        self._batch_theta = np.vstack([self._batch_theta, self._theta[None]])
        self._batch_step = np.append(self._batch_step, self._steps)
        # keep at most `memory` rollouts: drop whole batches, oldest first
        while self._returns.size > self.settings.memory:
            keep = self._batch_of != int(self._batch_of.min())
            self._stats = self._stats.take(keep)
            self._returns = self._returns[keep]
            self._batch_of = self._batch_of[keep]

    def _log_weights(self, theta: np.ndarray) -> np.ndarray:
        """Log mixture importance weights (times forgetting) of the memory for ``theta``."""
        assert self._stats is not None
        ex = self.exploration
        batches, counts = np.unique(self._batch_of, return_counts=True)
        log_target = ex.log_prob(theta, self._stats)
        if batches.size == 1 and np.array_equal(self._batch_theta[batches[0]], theta):
            lw = np.zeros_like(log_target)
        else:
            lw = mixture_log_weights(log_target, self._source_log_probs(batches, counts), counts)
        if self.settings.forget < 1.0:
            age = self._steps - self._batch_step[self._batch_of]
            lw = lw + age * math.log(self.settings.forget)
        return lw

    def _source_log_probs(self, batches: np.ndarray, counts: np.ndarray) -> np.ndarray:
        """``(M, B)`` the memory's log-likelihoods under the theta of each batch it holds
        (``batches``, ascending, with ``counts`` rollouts each; the memory keeps them in that
        order). A pair (theta of batch b, rollouts of batch k) never changes, so each is computed
        once, on batch k's rows alone, whatever else the memory held then: a resumed learner
        rebuilds the same numbers, and an update costs the pairs of its new batch, not a pass of
        every batch's theta over the whole memory per evaluated step (the actor's halvings)."""
        assert self._stats is not None
        key = tuple(batches.tolist())  # the memory holds whole batches: they fix its rows
        if self._log_src_matrix is not None and self._log_src_matrix[0] == key:
            return self._log_src_matrix[1]
        ex = self.exploration
        assert np.all(np.diff(self._batch_of) >= 0)  # appended in order, dropped oldest first
        edges = np.concatenate([[0], np.cumsum(counts)])
        out = np.empty((int(edges[-1]), batches.size))
        kept: dict[tuple[int, int], np.ndarray] = {}
        for j, b in enumerate(batches.tolist()):
            for i, k in enumerate(batches.tolist()):
                block = self._log_src.get((b, k))
                if block is None:
                    rows = self._stats.take(slice(int(edges[i]), int(edges[i + 1])))
                    block = ex.log_prob(self._batch_theta[b], rows)
                kept[b, k] = block
                out[edges[i] : edges[i + 1], j] = block
        self._log_src = kept  # pairs of batches no longer in the memory are dropped
        out.flags.writeable = False
        self._log_src_matrix = (key, out)
        return out

    def _critic(self, theta: np.ndarray) -> tuple[RegressionEstimate, float]:
        """The weighted Fisher-ridge regression of Eq. 12 at ``theta``, and its ESS."""
        assert self._stats is not None
        ex = self.exploration
        lw = self._log_weights(theta)
        ess = effective_sample_size(lw)
        v = normalised_weights(lw)
        psi = ex.score(theta, self._stats)
        r = self._returns
        if self.settings.returns == "rank":  # centred ranks in [-0.5, 0.5]
            r = np.argsort(np.argsort(r, kind="stable"), kind="stable") / max(r.size - 1, 1) - 0.5
        elif self.settings.returns == "standardised":
            mu = float(v @ r)
            sd = math.sqrt(float(v @ (r - mu) ** 2))
            r = (r - mu) / sd if sd > 0 else r - mu
        lam = self.settings.ridge * self.n_params / ess
        est = enac_fisher_ridge(psi, r, ex.fisher(theta), ridge=lam, weights=v)
        return est, ess

    def _actor_step(self, w: np.ndarray, fisher: np.ndarray) -> tuple[np.ndarray, float]:
        metric = float(w @ fisher @ w)
        if not metric > 0:
            return np.zeros_like(w), math.nan
        if self.settings.step_rule == "fixed":
            step = self.settings.step_size * w
        else:
            step = math.sqrt(2.0 * self.settings.step_size / metric) * w
        ess_after = effective_sample_size(self._log_weights(self._theta + step))
        floor = self.settings.ess_floor
        halvings = 0
        while floor > 0 and ess_after < floor and halvings < MAX_HALVINGS:
            step = 0.5 * step
            halvings += 1
            ess_after = effective_sample_size(self._log_weights(self._theta + step))
        return step, ess_after

    # ------------------------------------------------------------------ state
    def _settings(self) -> dict[str, Any]:
        algorithm = {
            f.name: getattr(self.settings, f.name)
            for f in fields(ENACSettings)
            if f.name not in {g.name for g in fields(ExplorationSettings)}
        }
        return {**super()._settings(), **algorithm}

    def _extra_state(self) -> dict[str, Any]:
        """The critic's memory and its progress towards the next step."""
        d: dict[str, Any] = {
            "steps": self._steps,
            "critic_batches_since_step": self._critic_batches,
            "w_prev": np.array([]) if self._w_prev is None else self._w_prev.copy(),
            "mem_returns": self._returns.copy(),
            "mem_batch_of": self._batch_of.copy(),
            "mem_batch_theta": self._batch_theta.copy(),
            "mem_batch_step": self._batch_step.copy(),
        }
        for f in RolloutStats._fields:
            d[f"mem_{f}"] = (
                np.empty((0,)) if self._stats is None else np.asarray(getattr(self._stats, f))
            ).copy()
        return d

    def _load_extra_state(self, state: dict[str, Any]) -> None:
        self._steps = int(state["steps"])
        self._critic_batches = int(state["critic_batches_since_step"])
        wp = np.asarray(state["w_prev"], dtype=float)
        self._w_prev = wp.copy() if wp.size else None
        self._returns = np.asarray(state["mem_returns"], dtype=float).reshape(-1)
        self._batch_of = np.asarray(state["mem_batch_of"], dtype=np.int64).reshape(-1)
        self._batch_theta = np.asarray(state["mem_batch_theta"], dtype=float).reshape(
            -1, self.n_params
        )
        self._batch_step = np.asarray(state["mem_batch_step"], dtype=np.int64).reshape(-1)
        m = self._returns.size
        n_w, n_g = self.exploration.n_w, self.exploration.n_groups
        assert n_w is not None
        shapes = {"mean_w": (m, n_w), "a": (m, n_w), "sq": (m, n_g), "c": (m,), "s": (m,)}
        columns = (np.asarray(state[f"mem_{f}"], dtype=float).reshape(shapes[f]) for f in shapes)
        self._stats = RolloutStats(*columns) if m else None
        self._log_src, self._log_src_matrix = {}, None  # computed again as they are needed
