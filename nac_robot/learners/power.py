"""PoWER (Kober & Peters) behind the ask/tell :class:`~nac_robot.learners.interface.Learner`.

Policy learning by Weighting Exploration with the Returns (J. Kober, J. Peters, "Policy search for
motor primitives in robotics", NIPS 2008; Machine Learning 84, 2011, Eq. 9 / Algorithm 4) is the
EM-based method most used with DMPs. With parameter exploration of constant covariance
(``theta_j = theta + eps_j``, held for the episode) its update is the return-weighted average of
the explorations::

    theta_{k+1} = theta_k + sum_j q_j (theta_j - theta_k) / sum_j q_j,

over an *importance set*: the ``n_best`` best rollouts seen so far, from this and earlier updates
(Kober & Peters' importance sampling; the simulation is deterministic given theta_j, so an old
rollout's return is still exact). There is no step size: the step is as long as the weighted
exploration, i.e. the exploration ``sigma`` plays the role of the learning rate.

**Positive rewards.** EM needs each ``q_j >= 0`` to act as an improper probability; the swing's
return [m] can be negative (a miss, penalties). The returns of the importance set are mapped to

    q_j = exp(beta * (R_j - R_max) / (R_max - R_min)),

``R_max``/``R_min`` the best/worst return in the set: ``q`` is 1 for the best rollout and
``exp(-beta)`` for the worst (all equal when ``R_max = R_min``), invariant to shifting and scaling
the return. ``beta`` sets how greedy the update is (``beta -> 0``: plain average of the set,
``beta -> inf``: jump to the best rollout).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.learners.interface import (
    MeanLearner,
    Proposal,
    UpdateInfo,
    checked_theta0,
    update_info,
)
from nac_robot.policies.exploration import ExplorationKind, ExplorationSettings, GaussianExploration


def power_weights(returns: np.ndarray, beta: float) -> np.ndarray:
    """``q_j = exp(beta (R_j - R_max) / (R_max - R_min))`` in ``[exp(-beta), 1]``, ``(K,)``."""
    r = np.asarray(returns, dtype=float)
    span = float(r.max() - r.min())
    if span <= 0:
        return np.ones_like(r)
    return np.exp(beta * (r - r.max()) / span)


@dataclass(frozen=True)
class PoWERSettings(ExplorationSettings):
    """Settings of :class:`PoWER` on a primitive (values are checked where it is built)."""

    exploration: ExplorationKind = "parameter"
    """PoWER explores in parameter space (``parameter``)."""
    param_sigma: float = 1.0
    """Standard deviation of the parameter noise [units of theta]."""
    batch_size: int = 5
    """New rollouts per update."""
    n_best: int = 10
    """Size of the importance set (best rollouts kept from all updates so far)."""
    beta: float = 10.0
    """Greediness of the return transformation (module docstring)."""


class PoWER(MeanLearner):
    """PoWER with constant Gaussian parameter exploration and importance sampling of the best.

    Args:
        task_theta0: ``(n,)`` initial parameters.
        sigma: Exploration standard deviation [units of theta] (scalar or ``(n,)``); ignored
            when ``exploration`` is given.
        batch_size: New rollouts per update, >= 1 (learn-swing's loop needs >= 2).
        n_best, beta: as in :class:`PoWERSettings`; ``n_best >= 1``, ``beta > 0``.
        exploration: A parameter exploration with fixed sigmas; default one group per parameter
            with standard deviation ``sigma``.
    """

    NAME = "PoWER"

    def __init__(
        self,
        task_theta0: np.ndarray,
        sigma: float | np.ndarray = 1.0,
        *,
        batch_size: int,
        n_best: int = 10,
        beta: float = 5.0,
        seed: int = 0,
        exploration: GaussianExploration | None = None,
    ) -> None:
        theta = checked_theta0(task_theta0)
        if exploration is None:
            n = theta.size
            exploration = GaussianExploration(
                kind="parameter",
                groups=tuple((i,) for i in range(n)),
                sigma0=np.broadcast_to(np.asarray(sigma, dtype=float), (n,)),
                learn_sigma=False,
            )
        if exploration.kind != "parameter" or exploration.learn_sigma or exploration.timed:
            learned = " with learned sigmas" if exploration.learn_sigma else ""
            timed = " and a time scale" if exploration.timed else ""
            raise InvalidInputError(
                "PoWER here explores in parameter space with fixed sigmas and no time scale; got "
                f"a {exploration.kind!r} exploration{learned}{timed}"
            )
        super().__init__(theta, exploration, batch_size=batch_size, seed=seed, min_batch_size=1)
        if int(n_best) != n_best or n_best < 1:
            raise InvalidInputError(f"n_best must be an integer >= 1, got {n_best}")
        if not (np.isfinite(beta) and beta > 0):
            raise InvalidInputError(f"beta must be a finite number > 0, got {beta}")
        self.n_best = int(n_best)
        self.beta = float(beta)
        self._memory_params = np.empty((0, self.n_params))  # (K, n) every rollout so far
        self._memory_returns = np.empty(0)  # (K,)

    def importance_set(self) -> tuple[np.ndarray, np.ndarray]:
        """The ``n_best`` best rollouts so far: params ``(K, n)`` and returns ``(K,)``, best first,
        ties broken by age (the earlier rollout first), so the set is deterministic."""
        order = np.argsort(-self._memory_returns, kind="stable")[: self.n_best]
        return self._memory_params[order], self._memory_returns[order]

    def tell(self, proposal: Proposal, returns: np.ndarray) -> UpdateInfo:
        """Add the batch to the memory and move theta to the q-weighted mean of the best set."""
        returns = self._checked_returns(proposal, returns)
        self._memory_params = np.vstack([self._memory_params, proposal.params])
        self._memory_returns = np.concatenate([self._memory_returns, returns])
        params, best_returns = self.importance_set()
        q = power_weights(best_returns, self.beta)  # (K,)
        dtheta = q @ (params - self._theta[None, :]) / q.sum()
        self._theta = self._theta + dtheta
        info = update_info(self._update, returns, dtheta)
        self._update += 1
        return info

    def _settings(self) -> dict[str, Any]:
        return {**super()._settings(), "n_best": self.n_best, "beta": self.beta}

    def _extra_state(self) -> dict[str, Any]:
        """The memory of every rollout so far (the importance set is chosen from it)."""
        return {
            "memory_params": self._memory_params.copy(),
            "memory_returns": self._memory_returns.copy(),
        }

    def _load_extra_state(self, state: dict[str, Any]) -> None:
        mp = np.asarray(state["memory_params"], dtype=float).reshape(-1, self.n_params)
        mr = np.asarray(state["memory_returns"], dtype=float).reshape(-1)
        if mp.shape[0] != mr.shape[0]:
            raise InvalidInputError(
                f"state memory {mp.shape}, {mr.shape} do not fit {self.n_params} parameters"
            )
        self._memory_params = mp.copy()
        self._memory_returns = mr.copy()
