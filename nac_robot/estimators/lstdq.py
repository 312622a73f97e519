"""The LSTD-Q(lambda) critic of the Natural Actor-Critic (Peters & Schaal 2008, Table 1, Eqs. 9-10).

The Bellman equation written with the compatible advantage and a linear value function (Eq. 9)::

    grad log pi(u_t|x_t)^T w + phi(x_t)^T v = r_t + gamma phi(x_{t+1})^T v + eps_t

is solved by LSTD(lambda) with the basis functions of Eq. 10,
``phi_hat_t = [phi(x_t); grad log pi(u_t|x_t)]`` and ``phi_tilde_t = [phi(x_{t+1}); 0]``::

    z_{t+1} = lambda z_t + phi_hat_t
    A_{t+1} = A_t + z_{t+1} (phi_hat_t - gamma phi_tilde_t)^T
    b_{t+1} = b_t + z_{t+1} r_t
    [v; w]  = A^-1 b                                              (Table 1, lines 4.1-4.3)

The actor that uses this critic is :class:`nac_robot.learners.actor_critic.NaturalActorCritic`.
:class:`LSTDQCritic` keeps the statistics for a *batch* of ``P`` independent learners (one stream
each), so one numpy call advances e.g. the 100 initial policies of Fig. 3 at once.
:func:`quadratic_features` is the value basis that makes the critic exact on linear-quadratic
tasks (``V(x) = -(x^T P x + c)``).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from nac_robot.errors import InvalidInputError
from nac_robot.estimators.estimate import MAX_CONDITION, GradientEstimate, solve_regression


def quadratic_features(x: np.ndarray) -> np.ndarray:
    """Value basis ``phi(x) = [x_i x_j for i <= j, 1]``. # (..., n) -> (..., n(n+1)/2 + 1)"""
    x = np.asarray(x, dtype=float)
    n = x.shape[-1]
    i, j = np.triu_indices(n)
    return np.concatenate([x[..., i] * x[..., j], np.ones(x.shape[:-1] + (1,))], axis=-1)


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle [rad] between vectors along the last axis, ``(...)``; ``pi/2`` if either is zero."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    na = np.linalg.norm(a, axis=-1)
    nb = np.linalg.norm(b, axis=-1)
    denom = na * nb
    cos = np.divide(np.sum(a * b, axis=-1), denom, out=np.zeros_like(denom), where=denom > 0)
    return np.arccos(np.clip(cos, -1.0, 1.0))


class LSTDQCritic:
    """Sufficient statistics of LSTD-Q(lambda) for ``batch`` = P learners (Table 1, line 4).

    ``n_value`` value basis functions ``phi(x)``, ``n_params`` policy parameters (the length of
    ``grad log pi``), discount ``gamma`` in (0, 1], eligibility-trace decay ``lam`` in [0, 1].
    """

    def __init__(self, n_value: int, n_params: int, gamma: float, lam: float, batch: int = 1):
        if n_value < 1 or n_params < 1 or batch < 1:
            raise InvalidInputError("n_value, n_params and batch must be >= 1")
        if not 0.0 < gamma <= 1.0:
            raise InvalidInputError(f"gamma must be in (0, 1], got {gamma}")
        if not 0.0 <= lam <= 1.0:
            raise InvalidInputError(f"lambda must be in [0, 1], got {lam}")
        self.n_value, self.n_params, self.gamma, self.lam = n_value, n_params, gamma, lam
        d = n_value + n_params
        self.A = np.zeros((batch, d, d))
        self.b = np.zeros((batch, d))
        self.z = np.zeros((batch, d))
        self.count = np.zeros(batch)  # transitions since the last forget (effective, beta-weighted)

    @property
    def batch(self) -> int:
        return self.A.shape[0]

    def observe(
        self, phi: np.ndarray, grad_log_pi: np.ndarray, reward: np.ndarray, phi_next: np.ndarray
    ) -> None:
        """Add one transition per learner (lines 4.1-4.2).

        ``phi``, ``phi_next``: (P, n_value) value features of the states and next states;
        ``grad_log_pi``: (P, n_params) compatible features of the actions; ``reward``: (P,).
        """
        P = self.batch
        if (
            phi.shape != (P, self.n_value)
            or phi_next.shape != phi.shape
            or grad_log_pi.shape != (P, self.n_params)
            or np.shape(reward) != (P,)
        ):
            raise InvalidInputError(
                f"observe needs phi/phi_next ({P}, {self.n_value}), grad_log_pi ({P}, "
                f"{self.n_params}), reward ({P},); got {phi.shape}, {phi_next.shape}, "
                f"{grad_log_pi.shape}, {np.shape(reward)}"
            )
        phi_hat = np.concatenate([phi, grad_log_pi], axis=1)
        phi_tilde = np.concatenate([phi_next, np.zeros_like(grad_log_pi)], axis=1)
        self.z = self.lam * self.z + phi_hat
        self.A += self.z[:, :, None] * (phi_hat - self.gamma * phi_tilde)[:, None, :]
        self.b += self.z * np.asarray(reward, dtype=float)[:, None]
        self.count += 1

    def solve(self, ridge: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Critic parameters of every learner (line 4.3).

        Returns ``(v (P, n_value), w (P, n_params), condition_number (P,), regularised (P,))``.
        Singular or ill-conditioned systems are solved by truncated SVD, ``regularised=True``.
        """
        A = self.A
        col = np.linalg.norm(A, axis=1, keepdims=True)  # (P, 1, d) column norms
        col = np.where(col > 0, col, 1.0)
        As = A / col
        row = np.linalg.norm(As, axis=2, keepdims=True)  # (P, d, 1) row norms
        row = np.where(row > 0, row, 1.0)
        As = As / row
        bs = self.b / row[..., 0]
        sv = np.linalg.svd(As, compute_uv=False)  # (P, d)
        safe = np.where(sv[:, -1] > 0, sv[:, -1], 1.0)
        cond = np.where(sv[:, -1] > 0, sv[:, 0] / safe, np.inf)
        good = cond <= MAX_CONDITION
        x = np.zeros_like(self.b)
        if np.any(good):
            y = np.linalg.solve(As[good], bs[good][..., None])[..., 0]
            x[good] = y / col[good][:, 0, :]
        penalised = np.r_[np.zeros(self.n_value, dtype=bool), np.ones(self.n_params, dtype=bool)]
        for p in np.flatnonzero(~good):
            x[p] = solve_regression(A[p], self.b[p], ridge=ridge, penalised=penalised).x
        return x[:, : self.n_value], x[:, self.n_value :], cond, ~good

    def reset_traces(self, which: np.ndarray) -> None:
        """Zero the eligibility traces of the learners in the mask ``which`` (P,) (new episode)."""
        self.z[np.asarray(which, dtype=bool)] = 0.0

    def forget(self, beta: float, which: np.ndarray | None = None) -> None:
        """Multiply the statistics (z, A, b) of the selected learners by ``beta`` (line 5.2)."""
        if not 0.0 <= beta <= 1.0:
            raise InvalidInputError(f"forgetting factor beta must be in [0, 1], got {beta}")
        sel = np.ones(self.batch, dtype=bool) if which is None else np.asarray(which, dtype=bool)
        for stat in (self.A, self.b, self.z, self.count):
            stat[sel] *= beta


def lstdq_gradient(
    phi: np.ndarray,
    grad_log_pi: np.ndarray,
    rewards: np.ndarray,
    phi_next: np.ndarray,
    *,
    gamma: float,
    lam: float = 0.0,
    ridge: float = 0.0,
) -> GradientEstimate:
    """LSTD-Q(lambda) natural-gradient estimate from one stream of ``T`` transitions.

    ``phi``, ``phi_next`` (T, n_value), ``grad_log_pi`` (T, n), ``rewards`` (T,). Returns ``w``
    (n,); ``J`` is the mean of ``phi(x_t)^T v`` over the stream (the critic's value estimate);
    ``fisher`` the sample all-action matrix ``mean_t g_t g_t^T``.
    """
    phi = np.asarray(phi, dtype=float)
    g = np.asarray(grad_log_pi, dtype=float)
    r = np.asarray(rewards, dtype=float)
    phi_next = np.asarray(phi_next, dtype=float)
    T = phi.shape[0]
    if (
        phi.ndim != 2
        or phi_next.shape != phi.shape
        or g.ndim != 2
        or g.shape[0] != T
        or r.shape != (T,)
    ):
        raise InvalidInputError(
            f"need phi/phi_next (T, n_value), grad_log_pi (T, n), rewards (T,); got {phi.shape}, "
            f"{phi_next.shape}, {g.shape}, {r.shape}"
        )
    if not 0.0 < gamma <= 1.0 or not 0.0 <= lam <= 1.0:
        raise InvalidInputError(f"need gamma in (0, 1] and lambda in [0, 1]; got {gamma}, {lam}")
    phi_hat = np.hstack([phi, g])  # (T, d)
    phi_tilde = np.hstack([phi_next, np.zeros_like(g)])
    z = lfilter([1.0], [1.0, -lam], phi_hat, axis=0)  # z_t = lambda z_{t-1} + phi_hat_t
    A = z.T @ (phi_hat - gamma * phi_tilde)
    b = z.T @ r
    penalised = np.r_[np.zeros(phi.shape[1], dtype=bool), np.ones(g.shape[1], dtype=bool)]
    sol = solve_regression(A / T, b / T, ridge=ridge, penalised=penalised)
    v, w = sol.x[: phi.shape[1]], sol.x[phi.shape[1] :]
    fisher = g.T @ g / T
    J = float(np.mean(phi @ v))
    return GradientEstimate(w, J, fisher, sol.condition_number, sol.regularised)
