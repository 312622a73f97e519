"""Episodic Natural Actor-Critic (Peters & Schaal 2008, Table 2, Eqs. 11-12).

Summing the Bellman equation (Eq. 9) with the compatible advantage ``A(x, u) = grad log pi^T w``
along a rollout of length N makes the value function telescope (Eq. 11).  For episodic tasks, or
``gamma^N V(x_N) -> 0``, each rollout gives one linear equation (Eq. 12)::

    [ sum_t gamma^t grad_theta log pi(u_t | x_t) ]^T w  +  J  =  sum_t gamma^t r_t
      \\_____________ psi (n,) ________________/                \\___ R ___/

and ``M >= n + 1`` rollouts determine the natural gradient ``w`` and the constant ``J`` (the
value of the start state, or its mean over a start-state distribution) by least squares. Episodes
of different lengths: steps outside the ``mask`` of :func:`episode_sums` contribute nothing.
"""

from __future__ import annotations

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.estimators.estimate import GradientEstimate, masked_steps, solve_regression


def episode_sums(
    grad_log_pi: np.ndarray,
    rewards: np.ndarray,
    gamma: float = 1.0,
    mask: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-rollout basis and target of Eq. 12 from per-step data.

    ``grad_log_pi``: (M, T, n) per-step ``grad_theta log pi(u_t | x_t)``; ``rewards``: (M, T)
    per-step rewards (the paper maximises return); ``gamma`` in (0, 1]; ``mask``: (M, T) ``True``
    for steps that happened (default all). Returns ``psi = sum_t gamma^t grad log pi_t`` (M, n) and
    the returns ``sum_t gamma^t r_t`` (M,), both over the valid steps.
    """
    if not np.isfinite(gamma) or not 0.0 < gamma <= 1.0:
        raise InvalidInputError(f"discount gamma must be in (0, 1], got {gamma}")
    g, r = masked_steps(grad_log_pi, rewards, mask)
    disc = gamma ** np.arange(g.shape[1])  # (T,)
    return np.einsum("t,mtn->mn", disc, g), r @ disc


def enac_gradient(
    psi: np.ndarray,
    returns: np.ndarray,
    ridge: float = 1e-9,
    start_features: np.ndarray | None = None,
) -> GradientEstimate:
    """Natural gradient ``w`` and return ``J`` by the episodic regression of Eq. 12 (Table 2).

    Solves ``min_{w,J} sum_e (psi_e^T w + J - R_e)^2`` through its normal equations
    ``Phi^T Phi [w; J] = Phi^T R`` with ``Phi = [psi, 1]``, ``psi`` (M, n) and ``returns`` R (M,)
    from :func:`episode_sums`. If ``Phi^T Phi`` is singular (e.g. ``M < n + 1``) or
    ill-conditioned, it is regularised (relative ridge ``ridge`` on ``w``, truncated SVD) and
    ``regularised=True``.

    With a start-state *distribution*, Eq. 11 keeps the term ``V(x_0)``; the constant of Eq. 12 is
    then only its mean and the spread of ``V(x_0)`` is left as regression noise. Passing
    ``start_features`` ``phi(x_0)`` (M, k) (e.g. :func:`~nac_robot.estimators.lstdq.
    quadratic_features`, which contains the constant) regresses on ``[psi, phi(x_0)]`` instead,
    i.e. ``V(x_0) = phi(x_0)^T v``; ``J`` is then the batch mean of ``phi(x_0)^T v``. The
    constant column is always included.

    The returned ``fisher`` is the sample covariance of ``psi`` (the Fisher information of the
    rollout distribution when ``gamma = 1``, Appendix A); it is the Schur complement of the
    constant column, so ``fisher @ w`` equals the sample covariance of ``psi`` with ``R`` (for the
    unregularised solution).
    """
    psi = np.asarray(psi, dtype=float)
    R = np.asarray(returns, dtype=float)
    if psi.ndim != 2 or R.shape != (psi.shape[0],):
        raise InvalidInputError(
            f"psi must be (M, n) and returns (M,) with the same M; got {psi.shape} and {R.shape}"
        )
    M, n = psi.shape
    if M < 1 or n < 1:
        raise InvalidInputError(f"need at least one rollout and one parameter, got psi {psi.shape}")
    if not (np.all(np.isfinite(psi)) and np.all(np.isfinite(R))):
        raise InvalidInputError("psi or returns contain NaN or inf")
    if start_features is None:
        basis = np.ones((M, 1))
    else:
        basis = np.asarray(start_features, dtype=float)
        if basis.ndim != 2 or basis.shape[0] != M or not np.all(np.isfinite(basis)):
            raise InvalidInputError(
                f"start_features must be a finite (M, k) array with M = {M}, got {basis.shape}"
            )
        if not np.any(np.all(basis == 1.0, axis=0)):
            basis = np.hstack([basis, np.ones((M, 1))])
    Phi = np.hstack([psi, basis])  # (M, n + k)
    A = Phi.T @ Phi / M
    b = Phi.T @ R / M
    penalised = np.r_[np.ones(n, dtype=bool), np.zeros(basis.shape[1], dtype=bool)]
    sol = solve_regression(A, b, ridge=ridge, penalised=penalised)
    w, v = sol.x[:n], sol.x[n:]
    J = float(np.mean(basis @ v))
    centred = psi - psi.mean(axis=0)
    fisher = centred.T @ centred / M
    return GradientEstimate(w, J, fisher, sol.condition_number, sol.regularised)
