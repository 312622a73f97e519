"""What a policy-gradient learner returns, and the step-size rules that turn it into an update.

Every learner in nac_robot (:mod:`nac_robot.enac`, :mod:`nac_robot.lstdq`, :mod:`nac_robot.vanilla`)
returns a :class:`GradientEstimate`.  The actor update is then either

* a fixed learning rate, ``theta <- theta + alpha * w`` (Table 1 line 5.1; Table 2), or
* a step of fixed length in the Fisher metric, i.e. a bound on the (second-order) KL divergence
  between the old and new policy, :func:`fisher_normalised_step`.

The paper maximises the expected return, so every step here is an *ascent* step.

The shared least-squares solver :func:`solve_regression` is also here: every estimator in the
package regularises and reports an ill-conditioned or singular regression instead of returning NaN.

References
----------
J. Peters, S. Schaal, "Natural Actor-Critic", Neurocomputing 71 (2008) 1180-1190.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nac_robot.errors import InvalidInputError

#: Condition number of a normal-equation matrix above which it is treated as ill-conditioned and a
#: ridge is added (relative to double precision this still leaves ~4 significant digits).
MAX_CONDITION = 1e12


class GradientEstimate(NamedTuple):
    """One gradient estimate of the expected return J(theta).

    Attributes
    ----------
    w:
        ``(n,)`` the estimate: the natural gradient ``F^-1 dJ/dtheta`` for the NAC learners (Eq. 6),
        the vanilla gradient ``dJ/dtheta`` for REINFORCE / GPOMDP.
    J:
        Estimated expected return: the regression constant of Eq. 12 (eNAC), the value of the start
        states (LSTD-Q), or the mean return of the batch (vanilla).
    fisher:
        ``(n, n)`` the Fisher-information estimate implied by the data, or ``None`` if the estimator
        does not form one.
    condition_number:
        2-norm condition number of the regression (normal-equation) matrix before regularisation;
        ``inf`` if it is singular.  ``1.0`` for estimators without a regression.
    regularised:
        ``True`` if a ridge had to be added because the regression was singular or its condition
        number exceeded :data:`MAX_CONDITION`.
    """

    w: np.ndarray
    J: float
    fisher: np.ndarray | None
    condition_number: float
    regularised: bool


class RegressionSolution(NamedTuple):
    """Result of :func:`solve_regression`."""

    x: np.ndarray  # (d,) solution
    condition_number: float  # of the equilibrated A before regularisation (inf if singular)
    regularised: bool  # True if a ridge was added


def solve_regression(
    A: np.ndarray,
    b: np.ndarray,
    ridge: float = 1e-9,
    penalised: np.ndarray | None = None,
    max_condition: float = MAX_CONDITION,
) -> RegressionSolution:
    """Solve ``A x = b`` for a (near) positive semi-definite regression matrix, never giving NaN.

    The system is first equilibrated (columns, then rows, scaled to unit norm).  If the scaled
    matrix is singular or its condition number exceeds ``max_condition``, the ridge
    ``ridge * sigma_max`` is added to the (scaled) diagonal entries selected by ``penalised`` and
    the system is solved by truncated SVD (singular values below ``sigma_max / max_condition``
    dropped): an exactly unidentifiable unknown (an all-zero column) comes out 0 and the others
    are not biased by it.  ``regularised=True`` is reported.

    Parameters
    ----------
    A:
        ``(d, d)`` regression matrix (``Phi^T Phi``, or the LSTD matrix, which is not symmetric).
    b:
        ``(d,)`` right-hand side.
    ridge:
        Relative ridge strength, ``>= 0``.
    penalised:
        ``(d,)`` boolean mask of the unknowns the ridge acts on (default: all).  The learners
        leave the constant / value-function unknowns unpenalised: only the gradient is shrunk.
    max_condition:
        Condition number above which the ridge is applied.
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or b.shape != (A.shape[0],):
        raise InvalidInputError(
            f"solve_regression needs A (d, d) and b (d,); got {A.shape}, {b.shape}"
        )
    if ridge < 0 or not np.isfinite(ridge):
        raise InvalidInputError(f"ridge must be a finite number >= 0, got {ridge}")
    d = A.shape[0]
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
        raise InvalidInputError("regression data contain NaN or inf (check rewards, grad log pi)")
    mask = np.ones(d, dtype=bool) if penalised is None else np.asarray(penalised, dtype=bool)
    # Equilibrate: scale columns, then rows, to unit 2-norm, so that unknowns of very different
    # magnitude (value-function weights of x_i x_j ~ 1e-4 beside a constant) do not make a
    # well-posed
    # system look singular.  We solve (Dr A Dc) y = Dr b and return x = Dc y.
    col = np.linalg.norm(A, axis=0)
    col = np.where(col > 0, col, 1.0)
    As = A / col
    row = np.linalg.norm(As, axis=1)
    row = np.where(row > 0, row, 1.0)
    As = As / row[:, None]
    bs = b / row
    sv = np.linalg.svd(As, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    if cond <= max_condition:
        return RegressionSolution(np.linalg.solve(As, bs) / col, cond, False)
    if sv[0] == 0:
        return RegressionSolution(np.zeros(d), cond, True)
    # Truncated-SVD (pseudo-inverse) solution of the equilibrated system: directions with singular
    # value below rcond * sigma_max are left at zero, the well-determined ones stay unbiased.
    # A ridge lam * I on the penalised unknowns is added first (lam = ridge * sigma_max).
    A_reg = As + ridge * float(sv[0]) * np.diag(mask.astype(float))
    y, *_ = np.linalg.lstsq(A_reg, bs, rcond=max(1.0 / max_condition, 1e-15))
    return RegressionSolution(y / col, cond, True)


def fixed_step(w: np.ndarray, alpha: float) -> np.ndarray:
    """Parameter change of a fixed learning rate: ``dtheta = alpha * w`` (Table 1 line 5.1).

    Parameters
    ----------
    w: ``(n,)`` gradient estimate.  alpha: learning rate ``> 0``.
    """
    if not np.isfinite(alpha) or alpha <= 0:
        raise InvalidInputError(f"learning rate alpha must be a finite number > 0, got {alpha}")
    w = np.asarray(w, dtype=float)
    return alpha * w


def fisher_normalised_step(w: np.ndarray, fisher: np.ndarray, kl_bound: float) -> np.ndarray:
    """Step of fixed length in the Fisher metric: ``dtheta = sqrt(2*kl / (w^T F w)) * w``.

    To second order the KL divergence between the policies before and after the step is
    ``KL ~= 0.5 * dtheta^T F dtheta``, so this step has ``KL ~= kl_bound`` exactly.  For ``w`` the
    natural gradient ``F^-1 g`` this is the steepest-ascent direction under that KL constraint, and
    ``w^T F w = g^T F^-1 g``.  A zero (or, in the metric, degenerate) ``w`` gives a zero step.

    Parameters
    ----------
    w:
        ``(n,)`` gradient estimate (natural gradient for NAC).
    fisher:
        ``(n, n)`` symmetric positive semi-definite Fisher information estimate.
    kl_bound:
        Desired KL divergence per update, ``> 0`` [nats].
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
    over,
    so the step shrinks with ``w`` and the iteration converges instead of dithering at a fixed
    distance.  For the LQ natural gradient ``w_K = -2 s^2 h (K - K_greedy)`` (see
    :mod:`nac_robot.tasks.linear_quadratic`), ``alpha = 1 / (2 s^2 h)`` is Bradtke's
    policy-iteration
    step (Section 3.2).
    """
    w = np.asarray(w, dtype=float)
    capped = fisher_normalised_step(w, fisher, kl_bound)
    free = fixed_step(w, alpha)
    return capped if np.linalg.norm(capped) < np.linalg.norm(free) else free


__all__ = [
    "MAX_CONDITION",
    "GradientEstimate",
    "RegressionSolution",
    "fisher_normalised_step",
    "fixed_step",
    "solve_regression",
    "trust_region_step",
]
