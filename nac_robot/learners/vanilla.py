"""The 'vanilla' policy gradient (REINFORCE, GPOMDP) behind the ask/tell :class:`Learner` interface.

The learner asks for a batch exactly like :class:`~nac_robot.learners.enac.EpisodicNAC` (same
exploration, same noise seeds from :func:`~nac_robot.learners.interface.update_rng`), estimates
the *ordinary* gradient ``g = dJ/dtheta`` (:func:`~nac_robot.estimators.vanilla.reinforce_gradient`,
:func:`~nac_robot.estimators.vanilla.gpomdp_gradient`, both with variance-optimal baselines) and
steps along it: the baseline the paper compares episodic NAC against (Peters & Schaal 2008, Sec.
4.2, Fig. 5: "vanilla policy gradients with optimal baselines").

REINFORCE vs GPOMDP on the swing: GPOMDP credits the reward ``r_t`` only to the actions up to
``t`` (its baseline ``b_{t,k}``: :mod:`nac_robot.estimators.vanilla`). If the reward is
*terminal* (``r_t = 0`` for ``t < T-1``, ``r_{T-1} = R``), every ``b_{t,k}`` with
``t < T-1`` is exactly 0 and the only remaining term is ``(sum_tau d_k log pi_tau)(R - b_{T-1,k})``
with ``b_{T-1,k} = E[psi_k^2 R] / E[psi_k^2]``: REINFORCE with its optimal baseline, bit for bit
in exact arithmetic. The swing's return is terminal except for the effort
``-w_e sum_t sum_j qdd_planned[t, j]^2 dt`` (:func:`nac_robot.swing.reward.acceleration_effort`).
With ``step_rewards`` (:func:`effort_step_rewards`) the effort is paid at the step it is planned
and the rest (distance, miss, penalties) at the last step, so GPOMDP differs from REINFORCE only
in the effort's credit (effort at step t is not blamed on the noise of later steps). With
parameter exploration (the whole ``grad log pi`` sits at step 0) GPOMDP equals REINFORCE.

Step rules:
* ``"kl"`` (default): ``dtheta = sqrt(2 kl / (g^T F g)) g``, a step of fixed length in the exact
  Fisher metric of the exploration *along the vanilla gradient*
  (:func:`~nac_robot.estimators.steps.fisher_normalised_step`); eNAC takes the same step along
  ``F^-1 g``, so the two learners differ only in the step's direction.
* ``"fixed"``: ``dtheta = step_size * g`` (the classic learning rate; scale-dependent: the return is
  in metres, so a learning rate that works at the start is too large or too small later).
* ``"natural"``: the same KL-bounded step along ``F^-1 g``: a natural gradient without eNAC's
  regression. With fewer rollouts than parameters, eNAC's regression (Eq. 12) is under-determined
  and its minimum-norm solution lies in the span of the batch's ``psi``, the vanilla gradient's
  subspace; this rule shows what preconditioning by the known ``F^-1`` adds at such batch sizes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.estimators.steps import fisher_normalised_step, fixed_step
from nac_robot.estimators.vanilla import gpomdp_gradient, reinforce_gradient
from nac_robot.learners.interface import (
    MeanLearner,
    Proposal,
    UpdateInfo,
    check_positive,
    update_info,
)
from nac_robot.policies.exploration import ExplorationSettings, GaussianExploration
from nac_robot.primitives.dmp import DMP

StepRewards = Callable[[Proposal, np.ndarray], np.ndarray]
"""``(proposal, returns (M,)) -> rewards (M, T)``: the per-step rewards whose sum is each return."""


@dataclass(frozen=True)
class VanillaSettings(ExplorationSettings):
    """Settings of :class:`VanillaPolicyGradient` on a primitive: its exploration and its step
    (values are checked where the learner is built)."""

    estimator: Literal["reinforce", "gpomdp"] = "reinforce"
    """``reinforce`` or ``gpomdp`` (module docstring)."""
    batch_size: int = 10
    """Rollouts per update (>= 2: the baseline is estimated from the batch)."""
    step_size: float = 2.0
    """KL bound [nats] for ``step_rule="kl"`` / ``"natural"``, learning rate for ``"fixed"``."""
    step_rule: Literal["kl", "fixed", "natural"] = "kl"
    """How the step is taken (module docstring)."""


def terminal_step_rewards(proposal: Proposal, returns: np.ndarray, n_steps: int) -> np.ndarray:
    """Per-step rewards ``(M, n_steps)`` of a terminal return: 0, and ``R`` at the last step."""
    r = np.zeros((len(returns), n_steps))
    r[:, -1] = returns
    return r


def effort_step_rewards(dmp: DMP, effort_per_unit: float) -> StepRewards:
    """The swing's return split into ``(M, N)`` per-step rewards (N the primitive's steps):
    ``r_t = -effort_per_unit * sum_j qdd_planned[t, j]^2 * dt`` for the planned (noise-free) mean
    acceleration of step ``t`` [rad/s^2] of the primitive ``dmp`` rolled out with the proposal's
    parameters and noise (what :class:`nac_robot.swing.task.TBallSwingTask` charges as effort),
    and ``R - sum_t r_t`` (distance, miss, penalties) at the last step: each row sums to R."""
    dt = float(dmp.dt_s)

    def rewards(proposal: Proposal, returns: np.ndarray) -> np.ndarray:
        r = dmp.rollout(proposal.params, proposal.accel_noise)
        planned = r.qdd[:, :-1]  # (M, N, D)
        if proposal.accel_noise is not None:
            planned = planned - proposal.accel_noise
        step = -effort_per_unit * np.sum(planned**2, axis=-1) * dt  # (M, N)
        step[:, -1] += np.asarray(returns, dtype=float) - step.sum(axis=1)
        return step

    return rewards


class VanillaPolicyGradient(MeanLearner):
    """REINFORCE or GPOMDP with variance-optimal baselines, as an ask/tell learner.

    ``task_theta0``, ``exploration``, ``batch_size`` and ``seed`` are :class:`MeanLearner`'s
    (the same as :class:`EpisodicNAC` takes); ``estimator``, ``step_size`` (> 0) and
    ``step_rule`` are :class:`VanillaSettings`'. ``step_rewards`` splits the returns into
    per-step rewards for GPOMDP (default: terminal), whose per-step scores are the exploration's
    (:meth:`~nac_robot.policies.exploration.GaussianExploration.step_scores`).
    """

    NAME = "VanillaPolicyGradient"

    def __init__(
        self,
        task_theta0: np.ndarray,
        exploration: GaussianExploration,
        *,
        estimator: Literal["reinforce", "gpomdp"],
        batch_size: int,
        step_size: float,
        step_rule: Literal["kl", "fixed", "natural"] = "kl",
        seed: int = 0,
        step_rewards: StepRewards | None = None,
    ) -> None:
        super().__init__(task_theta0, exploration, batch_size=batch_size, seed=seed)
        if estimator not in ("reinforce", "gpomdp"):
            raise InvalidInputError(f"estimator must be 'reinforce' or 'gpomdp', got {estimator!r}")
        check_positive("step_size", step_size)
        if step_rule not in ("kl", "fixed", "natural"):
            raise InvalidInputError(
                f"step_rule must be 'kl', 'fixed' or 'natural', got {step_rule!r}"
            )
        self.estimator = estimator
        self.step_size = float(step_size)
        self.step_rule = step_rule
        self.step_rewards = step_rewards

    def gradient(self, proposal: Proposal, returns: np.ndarray) -> np.ndarray:
        """The vanilla gradient estimate ``(n,)`` of ``proposal``'s batch (no step taken).
        REINFORCE needs only the episode sums: :func:`reinforce_gradient` of ``psi`` as a one-step
        episode with reward ``R``. GPOMDP gets the per-step scores and rewards."""
        assert proposal.psi is not None
        if self.estimator == "reinforce":
            return reinforce_gradient(proposal.psi[:, None, :], returns[:, None]).w
        scores = self.exploration.step_scores(self._theta, self._perturbation(proposal))
        if self.step_rewards is None:
            rewards = terminal_step_rewards(proposal, returns, scores.shape[1])
        else:
            rewards = np.asarray(self.step_rewards(proposal, returns), dtype=float)
        if rewards.shape != scores.shape[:2]:
            raise InvalidInputError(
                f"per-step rewards have shape {rewards.shape}, the per-step scores "
                f"{scores.shape[:2]}: they must cover the same steps"
            )
        return gpomdp_gradient(scores, rewards).w

    def tell(self, proposal: Proposal, returns: np.ndarray) -> UpdateInfo:
        returns = self._checked_returns(proposal, returns)
        g = self.gradient(proposal, returns)
        fisher = self.step_metric(self._theta)
        if self.step_rule == "kl":
            dtheta = fisher_normalised_step(g, fisher, self.step_size)
        elif self.step_rule == "natural":
            dtheta = fisher_normalised_step(np.linalg.solve(fisher, g), fisher, self.step_size)
        else:
            dtheta = fixed_step(g, self.step_size)
        self._theta = self._theta + dtheta
        info = update_info(
            self._update, returns, dtheta, gradient=g, fisher=fisher, condition_number=1.0
        )
        self._update += 1
        return info

    def _settings(self) -> dict[str, Any]:
        return {
            **super()._settings(),
            "estimator": self.estimator,
            "step_size": self.step_size,
            "step_rule": self.step_rule,
        }
