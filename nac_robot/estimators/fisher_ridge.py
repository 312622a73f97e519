r"""The eNAC regression of Eq. 12 with importance weights and a ridge in the Fisher metric.

Episodic NAC (Table 2) regresses each rollout's return on ``[psi, 1]`` (Eq. 12). Added here, both
keeping Theorem 1's covariance: **weights** ``v_m`` per rollout (self-normalised importance weights
of rollouts reused from earlier policies, :mod:`nac_robot.estimators.importance`), so the problem
is ``min sum_m v_m (psi_m^T w + J - R_m)^2``, and a **ridge in the Fisher metric**,
``+ lambda w^T F w`` with the exact Fisher information ``F``. With the weighted means
:math:`\bar\psi, \bar R` the normal equations are

.. math::

    (A + \lambda F)\,w = b,\qquad A = \textstyle\sum_m v_m(\psi_m-\bar\psi)(\psi_m-\bar\psi)^\top,
    \quad b = \textstyle\sum_m v_m(\psi_m-\bar\psi)(R_m - \bar R),\\
    J = \bar R - \bar\psi^\top w.

Under a linear reparameterisation :math:`\theta = C\phi` (C invertible), :math:`\psi_\phi =
C^\top\psi_\theta` and :math:`F_\phi = C^\top F_\theta C`, so :math:`w_\phi = C^{-1}w_\theta`: the
same step in theta, for every lambda. A plain ridge :math:`\lambda I` (or the row/column
equilibration of :func:`nac_robot.estimators.estimate.solve_regression`) has no such property.
The system is solved in whitened coordinates :math:`y = L^\top w` (:math:`F = LL^\top`), where
it reads :math:`(\tilde A + \lambda I)y = \tilde b`; with ``lambda = 0`` and a singular
:math:`\tilde A` the minimum-:math:`F`-norm solution is taken (also covariant).

Meaning of lambda: on-policy :math:`\mathbb E[\psi\psi^\top] = F`, so :math:`\tilde A \to I` and
lambda is dimensionless. It is the posterior mean of a Bayesian regression with the noise
variance :math:`s^2` of the returns and the prior :math:`w \sim \mathcal N(0, \tau^2F^{-1})` (a
prior that is isotropic in the KL geometry) when :math:`\lambda = s^2/(\tau^2 M_{\rm eff})`. As
:math:`\lambda\to\infty`, :math:`w \to F^{-1}b/\lambda`: the exact inverse Fisher times the
vanilla (likelihood-ratio) gradient estimate, i.e. the natural-evolution-strategies estimate;
as :math:`\lambda\to 0`, the eNAC regression.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nac_robot.errors import InvalidInputError

#: Eigenvalue of the whitened data matrix, relative to its largest, below which a direction counts
#: as unidentified (lambda = 0).
PINV_RCOND = 1e-12


class RegressionEstimate(NamedTuple):
    """The natural-gradient estimate of one (weighted, Fisher-ridge) eNAC regression."""

    w: np.ndarray  # (n,) natural gradient estimate
    J: float  # value of the start state (the regression's constant) under the weights
    fisher: np.ndarray  # (n, n) the metric used (the exact Fisher information)
    condition_number: float  # of the whitened data matrix A~ (inf if singular)
    effective_dof: float  # tr(A~ (A~ + lambda)^-1): how many directions the data determine
    ridge: float  # the lambda used


def fisher_angle_deg(a: np.ndarray, b: np.ndarray, fisher: np.ndarray) -> float:
    """Angle [deg] between ``a`` and ``b`` in the metric ``fisher``: ``acos(a^T F b / |a| |b|)``.

    Invariant under reparameterisation (vectors as natural gradients or steps). ``nan`` if either
    vector has zero length in the metric.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    f = np.asarray(fisher, dtype=float)
    if a.shape != b.shape or a.ndim != 1 or f.shape != (a.size, a.size):
        raise InvalidInputError(
            f"need a, b (n,) and fisher (n, n); got {a.shape}, {b.shape}, {f.shape}"
        )
    na, nb = float(a @ f @ a), float(b @ f @ b)
    if not (na > 0 and nb > 0):
        return float("nan")
    c = float(a @ f @ b) / np.sqrt(na * nb)
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def enac_fisher_ridge(
    psi: np.ndarray,
    returns: np.ndarray,
    fisher: np.ndarray,
    *,
    ridge: float = 0.0,
    weights: np.ndarray | None = None,
) -> RegressionEstimate:
    """Natural gradient ``w`` and value ``J``: the weighted eNAC regression, ridge ``ridge * F``.

    Args:
        psi: ``(M, n)`` per-rollout ``sum_t grad_theta log pi`` at the current theta (Eq. 12).
        returns: ``(M,)`` per-rollout returns.
        fisher: ``(n, n)`` the exact Fisher information at the current theta (positive definite).
        ridge: lambda >= 0 (dimensionless; see the module docstring).
        weights: ``(M,)`` non-negative weights (normalised here); default all equal.
    """
    psi = np.asarray(psi, dtype=float)
    R = np.asarray(returns, dtype=float)
    F = np.asarray(fisher, dtype=float)
    if psi.ndim != 2 or R.shape != (psi.shape[0],) or psi.shape[0] < 1:
        raise InvalidInputError(
            f"psi must be (M, n) and returns (M,), got {psi.shape} and {R.shape}"
        )
    m, n = psi.shape
    if F.shape != (n, n) or not np.all(np.isfinite(F)):
        raise InvalidInputError(f"fisher must be a finite ({n}, {n}) matrix, got {F.shape}")
    if not (np.all(np.isfinite(psi)) and np.all(np.isfinite(R))):
        raise InvalidInputError("psi or returns contain NaN or inf")
    if not (np.isfinite(ridge) and ridge >= 0):
        raise InvalidInputError(f"ridge must be a finite number >= 0, got {ridge}")
    if weights is None:
        v = np.full(m, 1.0 / m)
    else:
        v = np.asarray(weights, dtype=float)
        if v.shape != (m,) or not np.all(np.isfinite(v)) or np.any(v < 0) or v.sum() <= 0:
            raise InvalidInputError(f"weights must be (M,) = ({m},), finite, >= 0, not all 0")
        v = v / v.sum()
    psi_bar = v @ psi
    r_bar = float(v @ R)
    dpsi = psi - psi_bar
    try:
        L = np.linalg.cholesky(0.5 * (F + F.T))  # F = L L^T
    except np.linalg.LinAlgError as exc:
        raise InvalidInputError("the Fisher matrix must be symmetric positive definite") from exc
    # whitened regressors y-space: psi~ = L^-1 psi, so that psi^T w = psi~^T (L^T w)
    pt = np.linalg.solve(L, dpsi.T).T  # (M, n)
    sv = np.sqrt(v)[:, None]
    X = sv * pt  # (M, n) weighted whitened design
    y = np.sqrt(v) * (R - r_bar)
    # A~ = X^T X (n, n), b~ = X^T y; solved through the eigendecomposition of A~ (exact for
    # M < n as well: the zero eigenvalues are those of the unidentified directions)
    a_t = X.T @ X
    b_t = X.T @ y
    eig, vec = np.linalg.eigh(0.5 * (a_t + a_t.T))
    top = float(eig.max()) if eig.size else 0.0
    tol = PINV_RCOND * max(top, 1e-300)
    if ridge > 0:
        coef = 1.0 / (np.maximum(eig, 0.0) + ridge)
        dof = float(np.sum(np.maximum(eig, 0.0) / (np.maximum(eig, 0.0) + ridge)))
    else:
        keep = eig > tol
        coef = np.where(keep, 1.0 / np.where(keep, eig, 1.0), 0.0)
        dof = float(np.sum(keep))
    y_w = vec @ (coef * (vec.T @ b_t))  # (n,) whitened solution
    w = np.linalg.solve(L.T, y_w)
    cond = float(top / eig.min()) if np.all(eig > tol) else float("inf")
    J = r_bar - float(psi_bar @ w)
    return RegressionEstimate(w, J, F, cond, dof, float(ridge))
