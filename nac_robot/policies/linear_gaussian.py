"""The linear-Gaussian controller of Section 4.1: ``u ~ N(K x, s^2)``, ``s = 0.1 + 1/(1 +
exp(eta))``.

The parameter vector is ``theta = [K, eta]`` with ``K`` ``(n,)`` the feedback gain on the state
``x`` ``(n,)`` and ``eta`` a scalar; the action ``u`` is a scalar (a force [N] for the cart-pole).
The squashing keeps the exploration in ``(0.1, 1.1)``; ``s -> 0.1`` as ``eta -> inf``.

Everything broadcasts over leading batch axes: ``theta`` ``(..., n+1)``, ``x`` ``(..., n)``,
``u`` ``(...)``, so one call serves many rollouts and many independent policies at once.

Derivatives (``d = u - K x``, ``s' = ds/deta = -e^eta / (1 + e^eta)^2``)::

    d log pi / dK   = d x / s^2
    d log pi / deta = (d^2 / s^2 - 1) / s * s'

and the all-action matrix of Eq. 5 in closed form (the off-diagonal block vanishes because the
third central moment of a Gaussian is zero)::

    F(theta, x) = E_u[grad log pi grad log pi^T] = [[x x^T / s^2, 0], [0, 2 s'^2 / s^2]].

Appendix A of the paper shows that its state average is the Fisher information ``G(theta)``;
``tests/test_linear_gaussian.py`` checks both identities numerically.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import expit

from nac_robot.errors import InvalidInputError

#: Lower bound of the exploration standard deviation, ``s = SIGMA_MIN + 1/(1 + exp(eta))``.
SIGMA_MIN = 0.1


def sigma_of_eta(eta: np.ndarray | float) -> np.ndarray:
    """Exploration std ``s = 0.1 + 1/(1 + exp(eta))`` (Section 4.1), same shape as ``eta``."""
    return SIGMA_MIN + expit(-np.asarray(eta, dtype=float))


def dsigma_deta(eta: np.ndarray | float) -> np.ndarray:
    """``ds/deta = -e^eta / (1 + e^eta)^2``, numerically stable for any ``eta``."""
    eta = np.asarray(eta, dtype=float)
    return -expit(eta) * expit(-eta)


def eta_of_sigma(sigma: np.ndarray | float) -> np.ndarray:
    """Inverse of :func:`sigma_of_eta`; ``sigma`` must lie in ``(0.1, 1.1)``."""
    s = np.asarray(sigma, dtype=float) - SIGMA_MIN
    if np.any(s <= 0) or np.any(s >= 1):
        raise InvalidInputError(
            f"sigma must lie in (0.1, 1.1) for this parameterisation, got {sigma}"
        )
    return np.log1p(-s) - np.log(s)


@dataclass(frozen=True)
class LinearGaussianPolicy:
    """``u ~ N(K x, s(eta)^2)`` with ``theta = [K, eta]`` of length ``n_state + 1``."""

    n_state: int  # dimension n of the state x (4 for the cart-pole, 1 for the 1-D LQR)

    def __post_init__(self) -> None:
        if int(self.n_state) != self.n_state or self.n_state < 1:
            raise InvalidInputError(f"n_state must be a positive integer, got {self.n_state}")

    @property
    def n_params(self) -> int:
        """Length of ``theta``: ``n_state + 1``."""
        return self.n_state + 1

    def make_theta(self, K: np.ndarray, sigma: float) -> np.ndarray:
        """``theta = [K, eta(sigma)]`` from a gain ``(n,)`` and an exploration std in (0.1, 1.1)."""
        K = np.asarray(K, dtype=float)
        if K.shape[-1:] != (self.n_state,):
            raise InvalidInputError(f"K must end in shape ({self.n_state},), got {K.shape}")
        eta = eta_of_sigma(sigma)
        return np.concatenate([K, np.broadcast_to(eta, K.shape[:-1])[..., None]], axis=-1)

    def _split(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        theta = np.asarray(theta, dtype=float)
        if theta.shape[-1:] != (self.n_params,):
            raise InvalidInputError(
                f"theta must end in shape ({self.n_params},) = [K ({self.n_state}), eta]; "
                f"got {theta.shape}"
            )
        return theta[..., : self.n_state], theta[..., self.n_state]

    def _check_x(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.shape[-1:] != (self.n_state,):
            raise InvalidInputError(f"state x must end in shape ({self.n_state},), got {x.shape}")
        return x

    def gain(self, theta: np.ndarray) -> np.ndarray:
        """Feedback gain ``K`` ``(..., n)``."""
        return self._split(theta)[0]

    def sigma(self, theta: np.ndarray) -> np.ndarray:
        """Exploration std ``s`` ``(...)`` [units of u]."""
        return sigma_of_eta(self._split(theta)[1])

    def mean(self, theta: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Mean action ``K x`` ``(...)``."""
        K, _ = self._split(theta)
        return np.sum(K * self._check_x(x), axis=-1)

    def sample(self, theta: np.ndarray, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw ``u ~ N(K x, s^2)``; shape is the broadcast batch shape of theta and x."""
        mu = self.mean(theta, x)
        s = self.sigma(theta)
        return mu + s * rng.standard_normal(np.broadcast_shapes(mu.shape, np.shape(s)))

    def log_prob(self, theta: np.ndarray, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``log pi(u | x)`` ``(...)``."""
        s = self.sigma(theta)
        d = np.asarray(u, dtype=float) - self.mean(theta, x)
        return -0.5 * (d / s) ** 2 - np.log(s) - 0.5 * np.log(2.0 * np.pi)

    def grad_log_prob(self, theta: np.ndarray, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``grad_theta log pi(u | x)`` ``(..., n+1)`` = ``[d x / s^2, (d^2/s^2 - 1)/s * s']``."""
        x = self._check_x(x)
        _, eta = self._split(theta)
        s = sigma_of_eta(eta)
        d = np.asarray(u, dtype=float) - self.mean(theta, x)
        g_K = (d / s**2)[..., None] * x
        g_eta = ((d / s) ** 2 - 1.0) / s * dsigma_deta(eta)
        batch = np.broadcast_shapes(g_K.shape[:-1], np.shape(g_eta))
        g_K = np.broadcast_to(g_K, (*batch, self.n_state))
        g_eta = np.broadcast_to(g_eta, batch)[..., None]
        return np.concatenate([g_K, g_eta], axis=-1)

    def fisher(self, theta: np.ndarray, x: np.ndarray) -> np.ndarray:
        """All-action matrix ``F(theta, x)`` of Eq. 5 in closed form, averaged over states:
        ``theta`` ``(n+1,)`` (one policy), ``x`` ``(n,)`` or ``(B, n)``; returns ``(n+1, n+1)``
        ``= mean_b [[x_b x_b^T / s^2, 0], [0, 2 s'^2 / s^2]]`` (Appendix A, Eq. A.4)."""
        xs = self._check_x(x).reshape(-1, self.n_state)  # (B, n)
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.n_params,):
            raise InvalidInputError(f"fisher takes one theta of shape ({self.n_params},)")
        _, eta = self._split(theta)
        s = float(sigma_of_eta(eta))
        F = np.zeros((self.n_params, self.n_params))
        F[: self.n_state, : self.n_state] = xs.T @ xs / (xs.shape[0] * s**2)
        F[-1, -1] = 2.0 * float(dsigma_deta(eta)) ** 2 / s**2
        return F
