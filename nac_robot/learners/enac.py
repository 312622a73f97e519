"""Episodic Natural Actor-Critic (Table 2) as an ask/tell learner: eNAC gradient, then a step.

Plain numpy; never imports a simulator.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.estimators.enac import enac_gradient
from nac_robot.estimators.steps import fisher_normalised_step, fixed_step
from nac_robot.learners.interface import (
    MeanLearner,
    Proposal,
    UpdateInfo,
    check_positive,
    update_info,
)
from nac_robot.policies.exploration import Exploration


class EpisodicNAC(MeanLearner):
    """Episodic Natural Actor-Critic (Table 2): eNAC gradient, then a KL-bounded step.

    Each update runs ``batch_size`` rollouts with the current mean ``theta``, regresses their
    returns on ``[psi_m, 1]`` (Eq. 12, :func:`~nac_robot.estimators.enac.enac_gradient`) to get
    the natural gradient ``w`` and the value ``J`` of the start state, and moves ``theta`` along
    ``w``:

    * ``step_rule="kl"`` (default): ``dtheta = sqrt(2 kl / (w^T F w)) w``
      (:func:`~nac_robot.estimators.steps.fisher_normalised_step`): to second order the step has
      a KL divergence of ``step_size`` nats between the old and the new rollout distributions.
      ``F`` is the Fisher matrix the regression implies (the sample covariance of ``psi``).
      Bounding the step in the policy's own metric makes it independent of the scale of the
      return and of the parameterisation (Theorem 1's covariance), which is what lets one
      ``step_size`` work from the first update (large return differences) to the last.
    * ``step_rule="fixed"``: ``dtheta = step_size * w`` (the paper's Table 2 actor update).

    With ``n`` parameters, the regression of Eq. 12 has ``n + 1`` unknowns and is determined only
    for ``batch_size >= n + 1`` rollouts. Smaller batches are allowed (``ridge`` regularises the
    regression, :func:`~nac_robot.estimators.estimate.solve_regression`): the estimate is then
    the minimum-norm natural gradient within the span of the batch's ``psi``, a random-subspace
    ascent direction, which with a KL-bounded step still improves the return on average (tested
    on a 30-parameter quadratic with 8 rollouts per update). Older rollouts are not reused here:
    :class:`~nac_robot.learners.table2.Table2NAC` reuses them with importance weights and waits
    for the critic to converge, as Table 2 writes it.

    Args:
        theta0: Initial parameters (the imitated primitive's). # (n,)
        exploration: How rollouts explore.
        batch_size: Rollouts per update, ``M >= 2``.
        step_size: KL bound [nats] for ``step_rule="kl"``, learning rate for ``"fixed"``; > 0.
        step_rule: ``"kl"`` or ``"fixed"``.
        ridge: Relative ridge of the eNAC regression, >= 0.
        seed: Seed of the run; update ``u`` draws its noise seeds from ``update_rng(seed, u)``.
        fisher: The exact Fisher information of the exploration distribution, ``(n, n)``, or a
            function ``theta -> (n, n)``, if known (it is for Gaussian exploration of a DMP:
            :mod:`nac_robot.policies.primitive`). The KL-bounded step then measures its length
            with it; without it, with the sample covariance of ``psi`` that eNAC returns.
    """

    NAME = "EpisodicNAC"

    def __init__(
        self,
        theta0: np.ndarray,
        exploration: Exploration,
        *,
        batch_size: int,
        step_size: float,
        step_rule: Literal["kl", "fixed"] = "kl",
        ridge: float = 1e-6,
        seed: int = 0,
        fisher: np.ndarray | Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        super().__init__(theta0, exploration, batch_size=batch_size, seed=seed)
        check_positive("step_size", step_size)
        if step_rule not in ("kl", "fixed"):
            raise InvalidInputError(f"step_rule must be 'kl' or 'fixed', got {step_rule!r}")
        if not (np.isfinite(ridge) and ridge >= 0):
            raise InvalidInputError(f"ridge must be a finite number >= 0, got {ridge}")
        self.fisher = fisher
        if fisher is not None:
            self._fisher_at(self._theta)  # check it once
        self.step_size = float(step_size)
        self.step_rule = step_rule
        self.ridge = float(ridge)

    def tell(self, proposal: Proposal, returns: np.ndarray) -> UpdateInfo:
        """One eNAC update from the returns of ``proposal``'s rollouts (Table 2, Eq. 12)."""
        returns = self._checked_returns(proposal, returns)
        assert proposal.psi is not None
        est = enac_gradient(proposal.psi, returns, ridge=self.ridge)
        if self.fisher is not None:
            fisher = self._fisher_at(proposal.theta)
        elif est.fisher is not None:
            fisher = est.fisher
        else:
            fisher = proposal.psi.T @ proposal.psi / len(returns)
        if self.step_rule == "kl":
            dtheta = fisher_normalised_step(est.w, fisher, self.step_size)
        else:
            dtheta = fixed_step(est.w, self.step_size)
        self._theta = self._theta + dtheta
        info = update_info(
            self._update,
            returns,
            dtheta,
            J=est.J,
            gradient=est.w,
            fisher=fisher,
            condition_number=est.condition_number,
            regularised=est.regularised,
        )
        self._update += 1
        return info

    def step_metric(self, theta: np.ndarray) -> np.ndarray | None:
        """``(n, n)`` the exact Fisher matrix at ``theta``, the metric in which the angle between
        successive steps is measured; None if this learner was given none."""
        if self.fisher is None:
            return None
        return self._fisher_at(np.asarray(theta, dtype=float))

    def _fisher_at(self, theta: np.ndarray) -> np.ndarray:
        assert self.fisher is not None
        f = self.fisher(theta) if callable(self.fisher) else self.fisher
        f = np.asarray(f, dtype=float)
        n = theta.size
        if f.shape != (n, n) or not np.all(np.isfinite(f)):
            raise InvalidInputError(f"fisher must be a finite ({n}, {n}) matrix, got {f.shape}")
        return f

    def _settings(self) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "batch_size": self.batch_size,
            "step_size": self.step_size,
            "step_rule": self.step_rule,
            "ridge": self.ridge,
            "exploration": self.exploration.kind,
            "exact_fisher": self.fisher is not None,
        }


__all__ = ["EpisodicNAC"]
