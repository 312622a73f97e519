"""Step rules: how a gradient estimate becomes a parameter update.

The actor update is a fixed learning rate, ``theta <- theta + alpha * w`` (Table 1 line 5.1;
Table 2), a step of fixed length in the Fisher metric (a bound on the second-order KL divergence
between the old and new policy, :func:`fisher_normalised_step`), or the fixed rate capped by that
bound (:func:`trust_region_step`). Every step is an *ascent* step: the paper maximises the return.
"""

from __future__ import annotations

import numpy as np

from nac_robot.errors import InvalidInputError


def fixed_step(w: np.ndarray, alpha: float) -> np.ndarray:
    """Fixed learning rate ``alpha > 0``: ``dtheta = alpha * w`` (n,) (Table 1, line 5.1)."""
    if not np.isfinite(alpha) or alpha <= 0:
        raise InvalidInputError(f"learning rate alpha must be a finite number > 0, got {alpha}")
    return alpha * np.asarray(w, dtype=float)


def fisher_normalised_step(w: np.ndarray, fisher: np.ndarray, kl_bound: float) -> np.ndarray:
    """Step of fixed length in the Fisher metric: ``dtheta = sqrt(2*kl / (w^T F w)) * w``.

    To second order the KL divergence between the policies before and after the step is
    ``KL ~= 0.5 * dtheta^T F dtheta``, so this step has ``KL ~= kl_bound`` exactly.  For ``w`` the
    natural gradient ``F^-1 g`` this is the steepest-ascent direction under that KL constraint, and
    ``w^T F w = g^T F^-1 g``.  A zero (or, in the metric, degenerate) ``w`` gives a zero step.

    ``w`` (n,): the gradient estimate (the natural gradient for NAC); ``fisher`` (n, n): a
    symmetric positive semi-definite Fisher information estimate; ``kl_bound`` > 0 [nats].
    """
    if not np.isfinite(kl_bound) or kl_bound <= 0:
        raise InvalidInputError(f"kl_bound must be a finite number > 0, got {kl_bound}")
    w = np.asarray(w, dtype=float)
    if fisher is None:
        raise InvalidInputError(
            "fisher_normalised_step needs a Fisher matrix; this estimator returned fisher=None, "
            "use fixed_step instead"
        )
    fisher = np.asarray(fisher, dtype=float)
    if w.ndim != 1 or fisher.shape != (w.size, w.size):
        raise InvalidInputError(
            f"w must have shape (n,) and fisher (n, n); got {w.shape} and {fisher.shape}"
        )
    metric = float(w @ fisher @ w)
    if not np.isfinite(metric):
        raise InvalidInputError("w^T F w is not finite (NaN or inf in w or fisher)")
    if metric <= 1e-300:
        return np.zeros_like(w)
    return np.sqrt(2.0 * kl_bound / metric) * w


def trust_region_step(
    w: np.ndarray, fisher: np.ndarray, alpha: float, kl_bound: float
) -> np.ndarray:
    """Fixed learning rate capped by a KL trust region: ``dtheta = min(alpha, a_kl) * w``.

    ``a_kl = sqrt(2*kl / (w^T F w))`` is the rate of :func:`fisher_normalised_step`.  Far from the
    optimum (large ``w``) the step has KL ~= ``kl_bound``; near it the fixed rate ``alpha`` takes
    over, so the step shrinks with ``w`` and the iteration converges instead of dithering at a fixed
    distance.  For the LQ natural gradient ``w_K = -2 s^2 h (K - K_greedy)`` (see
    :mod:`nac_robot.testbeds.linear_quadratic`), ``alpha = 1 / (2 s^2 h)`` is Bradtke's
    policy-iteration step (Section 3.2).
    """
    w = np.asarray(w, dtype=float)
    capped = fisher_normalised_step(w, fisher, kl_bound)
    free = fixed_step(w, alpha)
    return capped if np.linalg.norm(capped) < np.linalg.norm(free) else free
