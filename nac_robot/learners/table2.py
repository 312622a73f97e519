r"""Episodic Natural Actor-Critic as Table 2 writes it: the critic converges, then the actor steps.

Table 2 (Peters & Schaal 2008) runs rollouts, evaluates the critic (the regression of Eq. 12 on
``[psi, 1]``) and updates the policy only "when the natural gradient is converged,
``angle(w_{t+1}, w_t) <= epsilon``". With ``n`` parameters the regression has ``n + 1`` unknowns,
so fresh rollouts alone allow one update per ``n + 1`` or more episodes. This learner makes the
critic affordable by **reusing the rollouts of earlier policies** (option ``reuse="importance"``):

* every rollout is kept with the sufficient statistics of its exploration
  (:class:`nac_robot.policies.learned_exploration.RolloutStats`); under the current ``theta`` its
  log-likelihood and its ``psi`` are re-evaluated exactly in closed form, and it is weighted with
  the balance-heuristic importance weight of the memory's policy mixture
  (:func:`nac_robot.estimators.importance.mixture_log_weights`);
* the critic is the weighted regression of Eq. 12 with a ridge in the Fisher metric
  (:func:`nac_robot.estimators.fisher_ridge.enac_fisher_ridge`, lambda = ``ridge * n / ESS``):
  covariant;
* the estimate counts as **determined** when the weights' effective sample size (ESS) reaches
  ``min_ess`` (default ``n + 1``) and as **converged** when its angle in the Fisher metric to the
  previous estimate at the same ``theta`` is below ``angle_deg``; right after a step the previous
  estimate is the memory's re-weighted one at the new ``theta``;
* then the actor steps ``theta += sqrt(2 kl / w^T F w) w`` with the exact Fisher ``F``
  (``step_size`` = kl [nats]; or Table 2's ``theta += alpha w`` with ``step_rule="fixed"``),
  shortened (halved, at most 20 times) while the memory's ESS under
  the new ``theta`` would fall below ``ess_floor``: the step is as long as the data that will
  estimate the next gradient allows.

``reuse="none"`` is Table 2 with fresh rollouts only: the memory is emptied after each step
(Table 1's forgetting with beta = 0). ``forget`` < 1 discounts the weight of a batch by
``forget^age`` (age: actor steps since it was drawn), Table 1's forgetting of old statistics.
``max_critic_batches`` caps how many batches the critic may gather for one step (the budget is
finite): then it steps with what it has.

The exploration (:class:`~nac_robot.policies.learned_exploration.LearnedGaussianExploration`) may
hold its log standard deviations in theta; they are then moved by the same natural gradient.
The task only sees the first ``n_task`` entries of theta (:meth:`mean`).

Returns can be used as they are (``returns="raw"``, the paper's estimator), standardised (which
leaves every KL-bounded step unchanged: ``w`` is linear in ``R`` and the step normalises its
length), or replaced by centred ranks (``returns="rank"``: fitness shaping as in natural
evolution strategies; *not* the paper's estimator, a clearly separate option).

Plain numpy; never imports a simulator.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal, NamedTuple

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.estimators.fisher_ridge import enac_fisher_ridge, fisher_angle_deg
from nac_robot.estimators.importance import (
    effective_sample_size,
    mixture_log_weights,
    normalised_weights,
)
from nac_robot.learners.interface import SEED_HIGH, Proposal, checked_returns, update_rng
from nac_robot.policies.learned_exploration import LearnedGaussianExploration, RolloutStats

MAX_HALVINGS = 20
"""The actor step is halved at most this often to keep the memory's ESS above ``ess_floor``."""


@dataclass(frozen=True)
class Table2Settings:
    """Settings of :class:`Table2NAC` (each field's docstring says what it does)."""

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
    """``importance``: keep rollouts across steps, importance-weighted; ``none``: fresh only."""
    memory: int = 300
    """Most rollouts kept (whole batches, oldest dropped first)."""
    min_ess: float = 0.0
    """ESS at which the regression counts as determined; 0: ``n + 1``."""
    ess_floor: float = 0.0
    """The step is shortened until the memory's ESS under the new theta is at least this; 0: no
    shortening."""
    max_critic_batches: int = 8
    """Step anyway after this many batches without convergence (>= 1)."""
    ridge: float = 0.0
    """lambda0 of the Fisher ridge: lambda = ridge * n / ESS (>= 0)."""
    forget: float = 1.0
    """Weight factor per actor step of age of a reused batch, in (0, 1]."""
    returns: Literal["raw", "standardised", "rank"] = "raw"
    """How returns enter the regression (``rank`` is not the paper's estimator)."""

    def __post_init__(self) -> None:
        def need(ok: bool, msg: str) -> None:
            if not ok:
                raise InvalidInputError(msg)

        need(
            int(self.batch_size) == self.batch_size and self.batch_size >= 2,
            f"batch_size must be an integer >= 2, got {self.batch_size}",
        )
        need(
            math.isfinite(self.step_size) and self.step_size > 0,
            f"step_size must be > 0, got {self.step_size}",
        )
        need(
            math.isfinite(self.angle_deg) and 0 < self.angle_deg <= 180,
            f"angle_deg must be in (0, 180], got {self.angle_deg}",
        )
        need(
            self.step_rule in ("kl", "fixed"),
            f"step_rule must be 'kl' or 'fixed', got {self.step_rule!r}",
        )
        need(
            self.reuse in ("importance", "none"),
            f"reuse must be 'importance' or 'none', got {self.reuse!r}",
        )
        need(
            int(self.memory) == self.memory and self.memory >= self.batch_size,
            f"memory must be an integer >= batch_size, got {self.memory}",
        )
        need(
            math.isfinite(self.min_ess) and self.min_ess >= 0,
            f"min_ess must be >= 0, got {self.min_ess}",
        )
        need(
            math.isfinite(self.ess_floor) and self.ess_floor >= 0,
            f"ess_floor must be >= 0, got {self.ess_floor}",
        )
        need(
            int(self.max_critic_batches) == self.max_critic_batches
            and self.max_critic_batches >= 1,
            f"max_critic_batches must be an integer >= 1, got {self.max_critic_batches}",
        )
        need(math.isfinite(self.ridge) and self.ridge >= 0, f"ridge must be >= 0, got {self.ridge}")
        need(
            math.isfinite(self.forget) and 0 < self.forget <= 1,
            f"forget must be in (0, 1], got {self.forget}",
        )
        need(
            self.returns in ("raw", "standardised", "rank"),
            f"returns must be 'raw', 'standardised' or 'rank', got {self.returns!r}",
        )


class Table2UpdateInfo(NamedTuple):
    """What one :meth:`Table2NAC.tell` did: the fields of
    :class:`~nac_robot.learners.interface.UpdateInfo` first (the learning loop's history), then
    the critic's and actor's diagnostics."""

    update: int
    mean_return: float
    max_return: float
    J: float
    gradient_norm: float
    step_norm: float
    kl_step: float
    condition_number: float
    regularised: bool
    stepped: bool  # the actor stepped after this batch
    actor_steps: int  # actor steps so far (after this one)
    critic_batches: int  # batches the critic gathered for this estimate (since the last step)
    ess: float  # effective sample size of the memory under the current theta
    memory_size: int  # rollouts in the memory
    critic_angle_deg: float  # Fisher angle to the previous estimate at the same theta
    step_angle_deg: float  # Fisher angle between this actor step and the previous one (nan: none)
    ess_after_step: float  # ESS of the memory under the new theta (nan: no step)
    effective_dof: float  # directions the weighted data determine (<= n)
    ridge: float  # the lambda used
    sigma: list[float]  # exploration standard deviations after the update
    duration_sigma: float  # the log time scale's (nan if not timed)


def _centred_ranks(r: np.ndarray) -> np.ndarray:
    order = np.argsort(np.argsort(r, kind="stable"), kind="stable")
    return order / max(r.size - 1, 1) - 0.5


class Table2NAC:
    """Episodic NAC (Table 2) with critic convergence, rollout reuse and learned exploration.

    Args:
        task_theta0: ``(n_task,)`` initial parameters of the task (the primitive's, and its log
            time scale if the exploration is timed).
        exploration: the exploration; its log sigmas are appended to theta if it learns them.
        settings: :class:`Table2Settings`.
        seed: seed of the run; update ``u`` draws its noise seeds from ``update_rng(seed, u)``.
    """

    def __init__(
        self,
        task_theta0: np.ndarray,
        exploration: LearnedGaussianExploration,
        settings: Table2Settings,
        *,
        seed: int = 0,
    ) -> None:
        if not isinstance(exploration, LearnedGaussianExploration):
            raise InvalidInputError("Table2NAC needs a LearnedGaussianExploration")
        if not isinstance(settings, Table2Settings):
            raise InvalidInputError("settings must be a Table2Settings")
        if exploration.mirrored and settings.batch_size % 2:
            raise InvalidInputError(
                f"mirrored exploration needs an even batch_size, got {settings.batch_size}"
            )
        self.exploration = exploration
        self.settings = settings
        self.seed = int(seed)
        self._theta = exploration.initial_theta(task_theta0)
        self.n_params = int(self._theta.size)
        self.n_task = exploration.n_task
        self.batch_size = int(settings.batch_size)
        self._update = 0
        self._steps = 0
        self._critic_batches = 0
        self._w_prev: np.ndarray | None = None
        self._last_step: np.ndarray | None = None
        self._pending: tuple[int, Any] | None = None
        # memory: per rollout its stats and return, the batch it came from; per batch its theta
        self._stats: RolloutStats | None = None
        self._returns = np.empty(0)
        self._batch_of = np.empty(0, dtype=np.int64)
        self._batch_theta = np.empty((0, self.n_params))
        self._batch_step = np.empty(0, dtype=np.int64)  # actor steps made before it was drawn

    # ------------------------------------------------------------------ Learner interface
    @property
    def update(self) -> int:
        """Number of critic batches told so far (= index of the next one)."""
        return self._update

    @property
    def theta(self) -> np.ndarray:
        """``(n,)`` the full policy parameters (task parameters and log sigmas)."""
        return self._theta.copy()

    def mean(self) -> np.ndarray:
        """``(n_task,)`` the policy without exploration, as the task runs it."""
        return self.exploration.task_params(self._theta)

    def ask(self, rng: np.random.Generator | None = None) -> Proposal:
        """The next batch: ``batch_size`` noise seeds drawn from ``update_rng(seed, update)``."""
        rng = update_rng(self.seed, self._update) if rng is None else rng
        if self.exploration.mirrored:  # pairs (2k, 2k + 1): the same noise, opposite signs
            base = rng.integers(0, SEED_HIGH // 2, size=self.batch_size // 2, dtype=np.int64)
            seeds = np.repeat(2 * base, 2) + np.tile(np.array([0, 1], dtype=np.int64), base.size)
        else:
            seeds = rng.integers(0, SEED_HIGH, size=self.batch_size, dtype=np.int64)
        pert = self.exploration.perturb(self._theta, seeds)
        self._pending = (self._update, (seeds.copy(), pert))
        return Proposal(
            update=self._update,
            theta=self.mean(),
            noise_seeds=seeds,
            params=pert.params,
            psi=pert.psi,
            accel_noise=pert.accel_noise,
        )

    def tell(self, proposal: Proposal, returns: np.ndarray) -> Table2UpdateInfo:
        """Add the batch to the critic; step the actor once the estimate is determined and has
        converged (or the critic has gathered ``max_critic_batches`` batches)."""
        returns = checked_returns(
            proposal, returns, update=self._update, batch_size=self.batch_size
        )
        stats = self._stats_of(proposal)
        self._append(stats, returns)
        st = self.settings
        est, ess, lam = self._critic(self._theta)
        fisher = est.fisher
        self._critic_batches += 1
        angle = math.nan if self._w_prev is None else fisher_angle_deg(est.w, self._w_prev, fisher)
        determined = ess >= (st.min_ess or self.n_params + 1)
        converged = math.isfinite(angle) and angle <= st.angle_deg
        stepped = (determined and converged) or self._critic_batches >= st.max_critic_batches
        dtheta = np.zeros(self.n_params)
        ess_after = math.nan
        step_angle = math.nan
        if stepped:
            dtheta, ess_after = self._actor_step(est.w, fisher)
            if self._last_step is not None and np.any(dtheta) and np.any(self._last_step):
                step_angle = fisher_angle_deg(dtheta, self._last_step, fisher)
            self._theta = self._theta + dtheta
            self._steps += 1
            self._critic_batches = 0
            if np.any(dtheta):
                self._last_step = dtheta
            if st.reuse == "none":
                self._clear()
                self._w_prev = None
            else:
                self._w_prev = self._critic(self._theta)[0].w
        else:
            self._w_prev = est.w
        sig = self.exploration.sigmas(self._theta)
        info = Table2UpdateInfo(
            update=self._update,
            mean_return=float(np.mean(returns)),
            max_return=float(np.max(returns)),
            J=float(est.J),
            gradient_norm=float(np.linalg.norm(est.w)),
            step_norm=float(np.linalg.norm(dtheta)),
            kl_step=float(0.5 * dtheta @ fisher @ dtheta),
            condition_number=float(est.condition_number),
            regularised=bool(lam > 0 or not math.isfinite(est.condition_number)),
            stepped=bool(stepped),
            actor_steps=self._steps,
            critic_batches=int(self._critic_batches if not stepped else 0),
            ess=float(ess),
            memory_size=int(self._returns.size),
            critic_angle_deg=float(angle),
            step_angle_deg=float(step_angle),
            ess_after_step=float(ess_after),
            effective_dof=float(est.effective_dof),
            ridge=float(lam),
            sigma=sig["sigma"],
            duration_sigma=float(sig.get("duration_sigma", [math.nan])[0]),
        )
        self._update += 1
        return info

    # ------------------------------------------------------------------ critic and actor
    def _stats_of(self, proposal: Proposal) -> RolloutStats:
        if self._pending is not None and self._pending[0] == proposal.update:
            seeds, pert = self._pending[1]
            if np.array_equal(seeds, proposal.noise_seeds):
                return pert.stats
        return self.exploration.perturb(self._theta, proposal.noise_seeds).stats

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
            self._drop_oldest_batch()

    def _drop_oldest_batch(self) -> None:
        oldest = int(self._batch_of.min())
        keep = self._batch_of != oldest
        assert self._stats is not None
        self._stats = self._stats.take(keep)
        self._returns = self._returns[keep]
        self._batch_of = self._batch_of[keep]

    def _clear(self) -> None:
        self._stats = None
        self._returns = np.empty(0)
        self._batch_of = np.empty(0, dtype=np.int64)

    def _log_weights(self, theta: np.ndarray) -> np.ndarray:
        """Log mixture importance weights of the memory for the policy ``theta`` (and the
        forgetting factor)."""
        assert self._stats is not None
        batches, counts = np.unique(self._batch_of, return_counts=True)
        log_target = self.exploration.log_prob(theta, self._stats)
        if batches.size == 1 and np.array_equal(self._batch_theta[batches[0]], theta):
            lw = np.zeros_like(log_target)
        else:
            log_src = np.stack(
                [self.exploration.log_prob(self._batch_theta[b], self._stats) for b in batches],
                axis=1,
            )
            lw = mixture_log_weights(log_target, log_src, counts)
        if self.settings.forget < 1.0:
            age = self._steps - self._batch_step[self._batch_of]
            lw = lw + age * math.log(self.settings.forget)
        return lw

    def _critic(self, theta: np.ndarray) -> tuple[Any, float, float]:
        """The weighted Fisher-ridge regression of Eq. 12 at ``theta``; its ESS and lambda."""
        assert self._stats is not None
        lw = self._log_weights(theta)
        ess = effective_sample_size(lw)
        v = normalised_weights(lw)
        psi = self.exploration.score(theta, self._stats)
        r = self._returns
        if self.settings.returns == "rank":
            r = _centred_ranks(r)
        elif self.settings.returns == "standardised":
            mu = float(v @ r)
            sd = math.sqrt(float(v @ (r - mu) ** 2))
            r = (r - mu) / sd if sd > 0 else r - mu
        lam = self.settings.ridge * self.n_params / ess
        est = enac_fisher_ridge(psi, r, self.exploration.fisher(theta), ridge=lam, weights=v)
        return est, ess, lam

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
    def _settings_dict(self) -> dict[str, Any]:
        return {"seed": self.seed, "n_params": self.n_params, **asdict(self.settings)}

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly (memory included)."""
        stats = self._stats
        d: dict[str, Any] = {
            "learner": "Table2NAC",
            "theta": self._theta.copy(),
            "update": self._update,
            "steps": self._steps,
            "critic_batches_since_step": self._critic_batches,
            "w_prev": np.array([]) if self._w_prev is None else self._w_prev.copy(),
            "last_step": np.array([]) if self._last_step is None else self._last_step.copy(),
            "mem_returns": self._returns.copy(),
            "mem_batch_of": self._batch_of.copy(),
            "mem_batch_theta": self._batch_theta.copy(),
            "mem_batch_step": self._batch_step.copy(),
            **self._settings_dict(),
        }
        for f in RolloutStats._fields:
            d[f"mem_{f}"] = (
                np.empty((0,)) if stats is None else np.asarray(getattr(stats, f)).copy()
            )
        return d

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`; the settings must match (else InvalidInputError)."""
        if state.get("learner") != "Table2NAC":
            raise InvalidInputError(f"state is for learner {state.get('learner')!r}, not Table2NAC")
        for key, mine in self._settings_dict().items():
            if state.get(key) != mine:
                raise InvalidInputError(
                    f"state has {key}={state.get(key)!r} but this learner has {key}={mine!r}"
                )
        theta = np.asarray(state["theta"], dtype=float)
        if theta.shape != (self.n_params,) or not np.all(np.isfinite(theta)):
            raise InvalidInputError(f"state theta must be a finite ({self.n_params},) vector")
        self._theta = theta.copy()
        self._update = int(state["update"])
        self._steps = int(state["steps"])
        self._critic_batches = int(state["critic_batches_since_step"])
        wp = np.asarray(state["w_prev"], dtype=float)
        self._w_prev = wp.copy() if wp.size else None
        ls = np.asarray(state["last_step"], dtype=float)
        self._last_step = ls.copy() if ls.size else None
        self._returns = np.asarray(state["mem_returns"], dtype=float).reshape(-1)
        self._batch_of = np.asarray(state["mem_batch_of"], dtype=np.int64).reshape(-1)
        self._batch_theta = np.asarray(state["mem_batch_theta"], dtype=float).reshape(
            -1, self.n_params
        )
        self._batch_step = np.asarray(state["mem_batch_step"], dtype=np.int64).reshape(-1)
        m = self._returns.size
        if m == 0:
            self._stats = None
        else:
            n_w = self.exploration.n_w
            assert n_w is not None
            shapes = {
                "mean_w": (m, n_w),
                "a": (m, n_w),
                "sq": (m, self.exploration.n_groups),
                "c": (m,),
                "s": (m,),
            }
            self._stats = RolloutStats(
                *(
                    np.asarray(state[f"mem_{f}"], dtype=float).reshape(shapes[f])
                    for f in RolloutStats._fields
                )
            )
        self._pending = None


__all__ = ["MAX_HALVINGS", "Table2NAC", "Table2Settings", "Table2UpdateInfo"]
