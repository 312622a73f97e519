"""The complete Natural Actor-Critic of Table 1: LSTD-Q(lambda) critic, angle-triggered actor.

The critic (:class:`~nac_robot.estimators.lstdq.LSTDQCritic`) solves the Bellman equation with
the compatible advantage (Eqs. 9-10); :class:`NaturalActorCritic` says when the actor steps (line
5; ``beta = 0`` in line 5.2 resets the statistics completely). It learns online, one transition
per call, so it is not an ask/tell :class:`Learner`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.estimators.lstdq import LSTDQCritic, angle_between
from nac_robot.estimators.steps import trust_region_step


@dataclass(frozen=True, eq=False)
class ActorCriticSettings:
    """Settings of :class:`NaturalActorCritic` (Table 1)."""

    gamma: float
    """Discount in (0, 1]."""
    lam: float = 0.0
    """Eligibility-trace decay lambda in [0, 1]."""
    beta: float = 0.0
    """Forgetting factor applied to the critic's statistics after an actor update (line 5.2)."""
    epsilon: float = np.pi / 180
    """Angle [rad] between successive ``w`` that triggers an update (the paper's pi/180)."""
    alpha: float = 0.1
    """Fixed learning rate (the whole step when ``kl_bound`` is None)."""
    kl_bound: float | None = 0.05
    """Per-step KL cap [nats] of the step (:func:`~nac_robot.estimators.steps.trust_region_step`),
    or None for the plain ``alpha * w``."""
    min_samples: int = 0
    """Transitions required before the first angle check after an update."""
    check_every: int = 1
    """Solve the critic every this many transitions (1 = every step, as in Table 1)."""
    ridge: float = 0.0
    """Tikhonov ridge for singular critic systems
    (:func:`~nac_robot.estimators.estimate.solve_regression`)."""
    theta_max: np.ndarray | None = None
    """Upper bounds (``inf`` for none) the parameters are clipped to after each update, (n,). For
    the Section 4.1 policy ``eta -> inf`` is the optimum (``s -> 0.1``); capping ``eta`` at ~20
    (``s - 0.1 < 3e-9``) keeps its ``grad log pi`` column from underflowing."""

    def __post_init__(self) -> None:
        if not 0.0 < self.epsilon < np.pi:
            raise InvalidInputError(f"epsilon must be an angle in (0, pi) rad, got {self.epsilon}")
        if self.kl_bound is None and not self.alpha > 0:
            raise InvalidInputError(f"alpha must be > 0, got {self.alpha}")
        if self.kl_bound is not None and not self.kl_bound > 0:
            raise InvalidInputError(f"kl_bound must be > 0 or None, got {self.kl_bound}")
        if self.check_every < 1 or self.min_samples < 0:
            raise InvalidInputError("check_every must be >= 1 and min_samples >= 0")


class NaturalActorCritic:
    """The complete NAC of Table 1 for ``P`` independent learners, each fed one transition per call.

    The caller runs the environment loop (draw ``u`` from the policy at ``theta``, step the system,
    call :meth:`observe`), so the same learner runs the cart-pole, the LQR or anything else. Every
    ``check_every`` transitions the critic is solved; a learner whose new ``w`` makes an angle below
    ``epsilon`` with its previous one (after at least ``min_samples`` transitions) steps by
    ``dtheta`` (line 5.1) and forgets with ``beta`` (line 5.2). ``dtheta`` is ``alpha * w``
    (``kl_bound=None``), or that step capped to a KL of ``kl_bound``
    (:func:`~nac_robot.estimators.steps.trust_region_step`) with the Fisher estimated as the mean of
    ``grad log pi grad log pi^T`` over the transitions since the last update.

    Args:
        theta0: ``(P, n)`` initial parameters of the ``P`` learners.
        n_value: Number of value basis functions.
    """

    def __init__(self, theta0: np.ndarray, n_value: int, settings: ActorCriticSettings) -> None:
        theta0 = np.atleast_2d(np.asarray(theta0, dtype=float))
        s = settings
        P, n = theta0.shape
        self.settings = s
        self.theta_max = (
            None if s.theta_max is None else np.broadcast_to(s.theta_max, (n,)).astype(float)
        )
        self.theta = theta0.copy()
        self.critic = LSTDQCritic(n_value, n, s.gamma, s.lam, batch=P)
        self.beta, self.epsilon, self.alpha, self.kl_bound = s.beta, s.epsilon, s.alpha, s.kl_bound
        self.min_samples, self.check_every = max(s.min_samples, 1), s.check_every
        self.ridge = s.ridge
        self.w_prev = np.zeros((P, n))
        self.w = np.zeros((P, n))
        self.gg = np.zeros((P, n, n))  # running sum of g g^T since the last update
        self.since_update = np.zeros(P, dtype=int)
        self.n_updates = np.zeros(P, dtype=int)
        self._t = 0

    def observe(
        self,
        phi: np.ndarray,
        grad_log_pi: np.ndarray,
        reward: np.ndarray,
        phi_next: np.ndarray,
        episode_end: np.ndarray | None = None,
    ) -> np.ndarray:
        """Feed one transition per learner (see :meth:`LSTDQCritic.observe`); returns the ``(P,)``
        mask of learners whose actor was updated in this call. ``episode_end`` ``(P,)`` marks
        learners whose next transition starts from a fresh state (a reset): their eligibility
        traces are cleared after this one; ``phi_next`` is still the state the dynamics reached."""
        self.critic.observe(phi, grad_log_pi, reward, phi_next)
        if episode_end is not None:
            self.critic.reset_traces(episode_end)
        self.gg += grad_log_pi[:, :, None] * grad_log_pi[:, None, :]
        self.since_update += 1
        self._t += 1
        P = self.theta.shape[0]
        if self._t % self.check_every:
            return np.zeros(P, dtype=bool)
        _, w, _, _ = self.critic.solve(self.ridge)
        ready = self.since_update >= self.min_samples
        update = ready & (angle_between(w, self.w_prev) < self.epsilon)
        self.w_prev = np.where(ready[:, None], w, self.w_prev)
        for p in np.flatnonzero(update):
            if self.kl_bound is None:
                step = self.alpha * w[p]
            else:
                fisher = self.gg[p] / self.since_update[p]
                step = trust_region_step(w[p], fisher, self.alpha, self.kl_bound)
            self.theta[p] += step
            if self.theta_max is not None:
                self.theta[p] = np.minimum(self.theta[p], self.theta_max)
        if np.any(update):
            self.w[update] = w[update]
            self.critic.forget(self.beta, update)
            self.gg[update] = 0.0
            self.since_update[update] = 0
            self.w_prev[update] = 0.0
            self.n_updates[update] += 1
        return update
