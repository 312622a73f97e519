"""What a policy-gradient estimator returns, and the least squares every estimator solves.

Every estimator (:mod:`~nac_robot.estimators.enac`, :mod:`~nac_robot.estimators.lstdq`,
:mod:`~nac_robot.estimators.vanilla`) returns a :class:`GradientEstimate`; the step rules of
:mod:`~nac_robot.estimators.steps` turn it into an update. :func:`solve_regression` regularises
and reports an ill-conditioned or singular regression instead of returning NaN.

Reference: J. Peters, S. Schaal, "Natural Actor-Critic", Neurocomputing 71 (2008) 1180-1190.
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

    ``w`` (n,) is the natural gradient ``F^-1 dJ/dtheta`` for the NAC estimators (Eq. 6), the
    vanilla gradient ``dJ/dtheta`` for REINFORCE / GPOMDP. ``J`` is the regression constant of
    Eq. 12 (eNAC), the value of the start states (LSTD-Q), or the mean return of the batch
    (vanilla).
    """

    w: np.ndarray
    J: float
    fisher: np.ndarray | None  # (n, n) the Fisher information the data imply; None: not formed
    condition_number: float  # 2-norm, of the normal equations before any ridge (inf: singular)
    regularised: bool  # a ridge was added: singular, or condition above MAX_CONDITION


class RegressionSolution(NamedTuple):
    """Result of :func:`solve_regression`."""

    x: np.ndarray  # (d,) solution
    condition_number: float  # of the equilibrated A before regularisation (inf if singular)
    regularised: bool  # True if a ridge was added


def masked_steps(
    grad_log_pi: np.ndarray, rewards: np.ndarray, mask: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Per-step ``grad_log_pi`` (M, T, n) and ``rewards`` (M, T), zero outside ``mask`` (M, T).

    Zero-padding is how episodes of different lengths share one array: a step that did not
    happen (``mask`` False; None: all happened) contributes nothing to any sum over steps.
    """
    g = np.asarray(grad_log_pi, dtype=float)
    r = np.asarray(rewards, dtype=float)
    if g.ndim != 3 or r.shape != g.shape[:2]:
        raise InvalidInputError(
            f"grad_log_pi must be (M, T, n) and rewards (M, T); got {g.shape} and {r.shape}"
        )
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != r.shape:
            raise InvalidInputError(f"mask must have shape {r.shape} like rewards, got {m.shape}")
        g = np.where(m[:, :, None], g, 0.0)
        r = np.where(m, r, 0.0)
    return g, r


def solve_regression(
    A: np.ndarray,
    b: np.ndarray,
    ridge: float = 1e-9,
    penalised: np.ndarray | None = None,
    max_condition: float = MAX_CONDITION,
) -> RegressionSolution:
    """Solve ``A x = b`` for a (near) positive semi-definite regression matrix, never giving NaN.

    The system is first equilibrated (columns, then rows, scaled to unit norm). If the scaled
    matrix is singular or its condition number exceeds ``max_condition``, the ridge
    ``ridge * sigma_max`` (``ridge >= 0``) is added to the (scaled) diagonal entries selected by
    ``penalised`` and the system is solved by truncated SVD (singular values below
    ``sigma_max / max_condition`` dropped): an exactly unidentifiable unknown (an all-zero column)
    comes out 0 and the others are not biased by it; ``regularised=True`` is reported.

    Args:
        A: (d, d) regression matrix (``Phi^T Phi``, or the LSTD matrix, which is not symmetric).
        b: (d,) right-hand side.
        penalised: (d,) mask of the unknowns the ridge acts on (default: all). The estimators
            leave the constant / value-function unknowns unpenalised: only the gradient shrinks.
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
    # Equilibrated, unknowns of very different magnitude (value-function weights of x_i x_j ~ 1e-4
    # beside a constant) do not make a well-posed system look singular: x = Dc y, Dr A Dc y = Dr b.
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
    A_reg = As + ridge * float(sv[0]) * np.diag(mask.astype(float))
    y, *_ = np.linalg.lstsq(A_reg, bs, rcond=max(1.0 / max_condition, 1e-15))
    return RegressionSolution(y / col, cond, True)
