"""'Vanilla' likelihood-ratio policy gradients: REINFORCE and GPOMDP, variance-optimal baselines.

The baselines the paper compares episodic NAC against (Sections 4.1-4.2); both estimate the
ordinary gradient of ``J(theta) = E[ sum_t gamma^t r_t ]`` over rollouts of T steps.

* REINFORCE (Williams 1992): ``g_k = E[ (sum_t d_k log pi_t) (R - b_k) ]`` with the
  per-component variance-optimal constant baseline
  ``b_k = E[(sum_t d_k log pi_t)^2 R] / E[(sum_t d_k log pi_t)^2]``.
* GPOMDP (Baxter & Bartlett 2001), in the form with a time- and component-dependent
  variance-optimal baseline of Peters & Schaal (IROS 2006; Neural Networks 21, 2008)::

      g_k = E[ sum_t (sum_{tau<=t} d_k log pi_tau) (gamma^t r_t - b_{t,k}) ],
      b_{t,k} = E[(sum_{tau<=t} d_k log pi_tau)^2 gamma^t r_t] / E[(sum_{tau<=t} d_k log pi_tau)^2].

Baselines are estimated from the same batch (the usual practice; the resulting bias is O(1/M)).

Episodes of different lengths: pass ``mask`` (M, T); invalid steps are zero-padded. The GPOMDP
baseline is applied at *every* time index, padded or not, because whether step t exists depends on
the earlier actions: subtracting it only on valid steps would bias the estimate, whereas
``E[sum_{tau<=t} grad log pi_tau] = 0`` with zero-padding holds for every t.
"""

from __future__ import annotations

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.estimators.estimate import GradientEstimate, masked_steps


def _prepare(
    grad_log_pi: np.ndarray, rewards: np.ndarray, gamma: float, mask: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Validate and zero-pad; returns ``g (M, T, n)`` and discounted rewards ``(M, T)``."""
    g, r = masked_steps(grad_log_pi, rewards, mask)
    if g.shape[0] < 1 or g.shape[1] < 1 or g.shape[2] < 1:
        raise InvalidInputError(f"need M >= 1 rollouts, T >= 1 steps, n >= 1; got {g.shape}")
    if not np.isfinite(gamma) or not 0.0 < gamma <= 1.0:
        raise InvalidInputError(f"discount gamma must be in (0, 1], got {gamma}")
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(r))):
        raise InvalidInputError("grad_log_pi or rewards contain NaN or inf")
    return g, r * gamma ** np.arange(r.shape[1])


def _optimal_baseline(score_sq: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``E[s^2 R] / E[s^2]`` over axis 0, 0 where ``E[s^2] = 0``."""
    num = np.einsum("m...,m...->...", score_sq, target)
    den = score_sq.sum(axis=0)
    return np.divide(num, den, out=np.zeros_like(num), where=den > 0)


def reinforce_gradient(
    grad_log_pi: np.ndarray,
    rewards: np.ndarray,
    gamma: float = 1.0,
    mask: np.ndarray | None = None,
) -> GradientEstimate:
    """REINFORCE with the per-component variance-optimal baseline.

    ``grad_log_pi``: (M, T, n) per-step ``grad_theta log pi(u_t | x_t)``; ``rewards``: (M, T);
    ``mask``: (M, T) valid steps (default all). ``w`` is the vanilla gradient (n,), ``J`` the mean
    discounted return, ``fisher=None``.
    """
    g, dr = _prepare(grad_log_pi, rewards, gamma, mask)
    score = g.sum(axis=1)  # (M, n) grad log p(trajectory)
    R = dr.sum(axis=1)  # (M,)
    b = _optimal_baseline(score**2, np.broadcast_to(R[:, None], score.shape))  # (n,)
    w = np.mean(score * (R[:, None] - b[None, :]), axis=0)
    return GradientEstimate(w, float(R.mean()), None, 1.0, False)


def gpomdp_gradient(
    grad_log_pi: np.ndarray,
    rewards: np.ndarray,
    gamma: float = 1.0,
    mask: np.ndarray | None = None,
) -> GradientEstimate:
    """GPOMDP with the time-dependent, per-component variance-optimal baseline.

    Same arguments and return value as :func:`reinforce_gradient`.  Only actions up to t are
    credited with the reward at t, which is what lowers its variance compared to REINFORCE.
    """
    g, dr = _prepare(grad_log_pi, rewards, gamma, mask)
    cum = np.cumsum(g, axis=1)  # (M, T, n)
    b = _optimal_baseline(cum**2, np.broadcast_to(dr[:, :, None], cum.shape))  # (T, n)
    w = np.einsum("mtn,mtn->n", cum, dr[:, :, None] - b[None]) / g.shape[0]
    return GradientEstimate(w, float(dr.sum(axis=1).mean()), None, 1.0, False)
