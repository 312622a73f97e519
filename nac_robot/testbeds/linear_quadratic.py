"""Discounted linear-quadratic tasks with closed-form returns and gradients (plain numpy/scipy).

Task: ``x_{t+1} = A x_t + B u_t + e_t`` with ``e_t ~ N(0, W)``, start ``x_0 ~ N(mu0, Sigma0)``,
scalar action ``u``, reward ``r_t = -(x_t^T Q x_t + R u_t^2)`` (the paper writes the quadratic
form and maximises the return, so the reward is its negative), discount ``gamma`` in (0, 1).
Policy: the linear-Gaussian controller ``u ~ N(K x, s^2)``
(:mod:`nac_robot.policies.linear_gaussian`).

Closed forms, with ``A_K = A + B K`` (must satisfy ``rho(sqrt(gamma) A_K) < 1``) and
``h = R + gamma B^T P B``:

* value ``V(x) = -(x^T P x + c)``, ``P = Q + R K^T K + gamma A_K^T P A_K`` (discrete Lyapunov),
  ``c = (s^2 h + gamma tr(P W)) / (1 - gamma)``;
* expected return ``J(K, s) = E[sum_t gamma^t r_t] = -(tr(P X0) + c)``, ``X0 = Sigma0 + mu0 mu0^T``;
* discounted state moment ``S = sum_t gamma^t E[x_t x_t^T]``
  ``= X0 + gamma A_K S A_K^T + gamma (s^2 B B^T + W) / (1 - gamma)``;
* vanilla gradient ``dJ/dK = -2 (h K + gamma B^T P A) S``, ``dJ/ds = -2 s h / (1 - gamma)``;
* Fisher information (all-action matrix weighted by the discounted state distribution, Eq. 4)
  ``F = blockdiag(S / s^2, 2 / (s^2 (1 - gamma)))``;
* natural gradient ``w = F^-1 grad J``: ``w_K = -2 s^2 (h K + gamma B^T P A)`` (S cancels),
  ``w_s = -s^3 h``; the same structure as the paper's Section 3.2 (Bradtke's Q-learning).

The advantage function of this task lies exactly in the span of the compatible features
``grad log pi`` (Fig. 2), so eNAC and LSTD-Q with a quadratic value basis estimate exactly this
``w``. In ``theta = [K, eta]`` coordinates the chain rule with ``s' = ds/deta`` gives
``dJ/deta = s' dJ/ds``, ``F_eta = s'^2 F_s`` and ``w_eta = w_s / s'``. The Riccati gain
``K* = -gamma (R + gamma B^T P* B)^-1 B^T P* A`` maximises J for every ``s`` (the exploration
enters additively; certainty equivalence).

Cart-pole (Section 4.1, :mod:`nac_robot.testbeds.cartpole`): the paper's ``K* ~ [5.71, 11.3,
-82.1, -21.6]`` is reproduced by the zero-order-hold discretisation (:func:`zoh_discretise`) at
``h = 1/60 s`` with discount gamma = 0.99, cost on ``(x_t, u_t)``, policy mean ``u = +K x``
(``tests/test_cartpole.py`` holds it to 1.2 %; the README compares Euler and gamma = 1).

The 1-D LQR of Fig. 1 (:func:`lqr_task`): the paper shows the return landscape of "a simple
problem as 1d linear-quadratic regulation" over the gain ``k`` and the exploration ``s`` of
``u ~ N(k x, s^2)`` but gives no constants (they come from its reference [21]). We use the
textbook integrator::

    x_{t+1} = x_t + u_t,      r_t = -(x_t^2 + 0.1 u_t^2),      gamma = 0.9,      x_0 ~ N(0, 1),

which has the Riccati gain ``k* = -0.9076`` and is stabilised for ``-2.054 < k < 0.054``
(``|1 + k| < 1/sqrt(gamma)``). These constants are our choice, not the paper's; the qualitative
picture of Fig. 1 (vanilla gradients dominated by the exploration axis and vanishing near the
stability border, natural gradients pointing at the optimum) does not depend on them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import scipy.linalg as sla

from nac_robot.errors import InvalidInputError
from nac_robot.policies.linear_gaussian import dsigma_deta, sigma_of_eta


def zoh_discretise(Ac: np.ndarray, Bc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of ``xdot = Ac x + Bc u`` for ``u`` held constant over ``dt`` [s].

    ``Ac`` (n, n), ``Bc`` (n,); returns ``A = expm(Ac dt)``, ``B = int_0^dt expm(Ac s) ds Bc``.
    """
    Ac = np.asarray(Ac, dtype=float)
    Bc = np.asarray(Bc, dtype=float).reshape(-1)
    n = Ac.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = Ac
    M[:n, n] = Bc
    E = sla.expm(M * dt)
    return E[:n, :n], E[:n, n]


class ExactGradients(NamedTuple):
    """Closed-form quantities at one policy ``theta`` (in the coordinates asked for)."""

    J: float  # expected discounted return
    vanilla: np.ndarray  # (n+1,) dJ/dtheta
    natural: np.ndarray  # (n+1,) F^-1 dJ/dtheta
    fisher: np.ndarray  # (n+1, n+1)


@dataclass(frozen=True, eq=False)  # eq=False: array fields, identity semantics
class LinearQuadraticTask:
    """A discounted LQ task with scalar action (see module docstring for the closed forms)."""

    A: np.ndarray  # (n, n) state transition
    B: np.ndarray  # (n,) input vector
    Q: np.ndarray  # (n, n) state cost, positive semi-definite
    R: float  # action cost, > 0
    gamma: float  # discount in (0, 1)
    x0_mean: np.ndarray  # (n,) start-state mean
    x0_cov: np.ndarray  # (n, n) start-state covariance
    process_cov: np.ndarray | None = field(default=None)  # (n, n) transition noise W; None: 0

    def __post_init__(self) -> None:
        A = np.atleast_2d(np.asarray(self.A, dtype=float))
        n = A.shape[0]
        B = np.asarray(self.B, dtype=float).reshape(-1)
        Q = np.atleast_2d(np.asarray(self.Q, dtype=float))
        mu = np.asarray(self.x0_mean, dtype=float).reshape(-1)
        S0 = np.atleast_2d(np.asarray(self.x0_cov, dtype=float))
        W = np.zeros((n, n)) if self.process_cov is None else np.atleast_2d(self.process_cov)
        if A.shape != (n, n) or B.shape != (n,) or Q.shape != (n, n) or mu.shape != (n,):
            raise InvalidInputError(
                f"LQ task needs A (n,n), B (n,), Q (n,n), x0_mean (n,); got {A.shape}, {B.shape}, "
                f"{Q.shape}, {mu.shape}"
            )
        if S0.shape != (n, n) or W.shape != (n, n):
            raise InvalidInputError("x0_cov and process_cov must be (n, n)")
        if not 0.0 < self.gamma < 1.0:
            raise InvalidInputError(
                f"gamma must be in (0, 1) for a finite return, got {self.gamma}"
            )
        if not self.R > 0:
            raise InvalidInputError(f"action cost R must be > 0, got {self.R}")
        for name, v in (("A", A), ("B", B), ("Q", Q), ("x0_mean", mu), ("x0_cov", S0), ("W", W)):
            object.__setattr__(self, name if name != "W" else "process_cov", v)
            if not np.all(np.isfinite(v)):
                raise InvalidInputError(f"{name} contains NaN or inf")

    @property
    def n_state(self) -> int:
        return int(self.A.shape[0])

    @property
    def X0(self) -> np.ndarray:
        """Start-state second moment ``E[x0 x0^T]`` (n, n)."""
        return self.x0_cov + np.outer(self.x0_mean, self.x0_mean)

    def closed_loop(self, K: np.ndarray) -> np.ndarray:
        """``A + B K`` (n, n) for the mean policy ``u = K x``."""
        return self.A + np.outer(self.B, self._gain(K))

    def _gain(self, K: np.ndarray) -> np.ndarray:
        K = np.asarray(K, dtype=float).reshape(-1)
        if K.shape != (self.n_state,):
            raise InvalidInputError(f"gain K must have shape ({self.n_state},), got {K.shape}")
        return K

    def is_stabilising(self, K: np.ndarray) -> bool:
        """``True`` if the discounted closed loop is stable, ``rho(sqrt(gamma)(A + B K)) < 1``."""
        eig = np.linalg.eigvals(np.sqrt(self.gamma) * self.closed_loop(K))
        return bool(np.max(np.abs(eig)) < 1.0)

    def _stable_gain(self, K: np.ndarray) -> np.ndarray:
        K = self._gain(K)
        if not self.is_stabilising(K):
            raise InvalidInputError(
                f"gain K = {np.asarray(K).ravel()} does not stabilise the discounted system; "
                "the expected return is -inf and has no gradient"
            )
        return K

    def _P(self, K: np.ndarray) -> np.ndarray:
        """``P`` for a checked gain ``K`` (one discrete Lyapunov solve, symmetrised)."""
        P = sla.solve_discrete_lyapunov(
            np.sqrt(self.gamma) * self.closed_loop(K).T, self.Q + self.R * np.outer(K, K)
        )
        return 0.5 * (P + P.T)

    def _S(self, K: np.ndarray, sigma: float) -> np.ndarray:
        """``S`` for a checked gain ``K`` (one discrete Lyapunov solve, symmetrised)."""
        W = self.process_cov
        assert W is not None
        g = self.gamma
        rhs = self.X0 + g * (sigma**2 * np.outer(self.B, self.B) + W) / (1.0 - g)
        S = sla.solve_discrete_lyapunov(np.sqrt(g) * self.closed_loop(K), rhs)
        return 0.5 * (S + S.T)

    def _offset(self, P: np.ndarray, sigma: float) -> float:
        h = self.R + self.gamma * self.B @ P @ self.B
        W = self.process_cov
        assert W is not None
        return float((sigma**2 * h + self.gamma * np.trace(P @ W)) / (1.0 - self.gamma))

    def _h_and_G(self, K: np.ndarray, P: np.ndarray) -> tuple[float, np.ndarray]:
        h = float(self.R + self.gamma * self.B @ P @ self.B)
        return h, h * K + self.gamma * self.B @ P @ self.A  # G (n,)

    def value_matrix(self, K: np.ndarray) -> np.ndarray:
        """``P`` of ``V(x) = -(x^T P x + c)``: ``P = Q + R K^T K + gamma A_K^T P A_K``."""
        return self._P(self._stable_gain(K))

    def value_offset(self, K: np.ndarray, sigma: float) -> float:
        """``c = (s^2 (R + gamma B^T P B) + gamma tr(P W)) / (1 - gamma)``."""
        return self._offset(self.value_matrix(K), sigma)

    def state_moment(self, K: np.ndarray, sigma: float) -> np.ndarray:
        """Discounted state moment ``S = sum_t gamma^t E[x_t x_t^T]`` (n, n)."""
        return self._S(self._stable_gain(K), sigma)

    def expected_return(self, K: np.ndarray, sigma: float) -> float:
        """``J(K, s) = -(tr(P X0) + c)``; ``-inf`` if K does not stabilise."""
        if not self.is_stabilising(K):
            return -np.inf
        P = self.value_matrix(K)
        return -float(np.trace(P @ self.X0)) - self._offset(P, sigma)

    def vanilla_gradient_sigma(self, K: np.ndarray, sigma: float) -> np.ndarray:
        """``[dJ/dK, dJ/ds]`` (n+1,) = ``[-2 (h K + gamma B^T P A) S, -2 s h / (1 - gamma)]``."""
        return self.exact_sigma(K, sigma).vanilla

    def fisher_sigma(self, K: np.ndarray, sigma: float) -> np.ndarray:
        """Fisher in ``(K, s)``: ``blockdiag(S / s^2, 2 / (s^2 (1 - gamma)))`` (Eq. 4)."""
        return self._fisher(self.state_moment(K, sigma), sigma)

    def _fisher(self, S: np.ndarray, sigma: float) -> np.ndarray:
        n = self.n_state
        F = np.zeros((n + 1, n + 1))
        F[:n, :n] = S / sigma**2
        F[n, n] = 2.0 / (sigma**2 * (1.0 - self.gamma))
        return F

    def natural_gradient_sigma(self, K: np.ndarray, sigma: float) -> np.ndarray:
        """``F^-1 grad J`` in ``(K, s)``: ``[-2 s^2 (h K + gamma B^T P A), -s^3 h]`` (Eq. 6)."""
        return self.exact_sigma(K, sigma).natural

    def exact(self, theta: np.ndarray) -> ExactGradients:
        """J, vanilla and natural gradient and Fisher at ``theta = [K, eta]`` (Section 4.1)."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.n_state + 1,):
            raise InvalidInputError(f"theta must be [K ({self.n_state}), eta], got {theta.shape}")
        K, eta = theta[:-1], theta[-1]
        s = float(sigma_of_eta(eta))
        ds = float(dsigma_deta(eta))
        J, g, w, F = self.exact_sigma(K, s)
        g[-1] *= ds
        F[-1, -1] *= ds**2
        w[-1] = w[-1] / ds if ds != 0.0 else 0.0
        return ExactGradients(J, g, w, F)

    def exact_sigma(self, K: np.ndarray, sigma: float) -> ExactGradients:
        """As :meth:`exact`, in the coordinates ``(K, s)`` of Fig. 1 (one P and one S solve)."""
        K = self._stable_gain(K)
        P = self._P(K)
        S = self._S(K, sigma)
        h, G = self._h_and_G(K, P)
        J = -float(np.trace(P @ self.X0)) - self._offset(P, sigma)
        vanilla = np.r_[-2.0 * G @ S, -2.0 * sigma * h / (1.0 - self.gamma)]
        natural = np.r_[-2.0 * sigma**2 * G, -(sigma**3) * h]
        return ExactGradients(J, vanilla, natural, self._fisher(S, sigma))

    def riccati(self) -> tuple[np.ndarray, np.ndarray]:
        """Optimal gain ``K*`` (n,) and value matrix ``P*`` (n, n) of the discounted Riccati eq."""
        g = self.gamma
        Bm = self.B.reshape(-1, 1)
        P = sla.solve_discrete_are(
            np.sqrt(g) * self.A, np.sqrt(g) * Bm, self.Q, np.array([[self.R]])
        )
        K = -g * (self.B @ P @ self.A) / (self.R + g * self.B @ P @ self.B)
        return K, 0.5 * (P + P.T)

    def riccati_gain(self) -> np.ndarray:
        """Optimal feedback gain ``K*`` (n,) for the policy mean ``u = K x``."""
        return self.riccati()[0]

    def sample_start(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """``size`` start states (size, n) from ``N(mu0, Sigma0)``."""
        return rng.multivariate_normal(self.x0_mean, self.x0_cov, size=size, method="cholesky")

    def step(self, x: np.ndarray, u: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``x' = A x + B u + e`` for a batch: ``x`` ``(..., n)``, ``u`` ``(...)``."""
        W = self.process_cov
        assert W is not None
        x_next = x @ self.A.T + np.asarray(u)[..., None] * self.B
        if np.any(W):
            x_next = x_next + rng.multivariate_normal(
                np.zeros(self.n_state), W, size=x.shape[:-1], method="cholesky"
            )
        return x_next

    def reward(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``r = -(x^T Q x + R u^2)`` for a batch ``x`` ``(..., n)``, ``u`` ``(...)``."""
        return -(np.einsum("...i,ij,...j->...", x, self.Q, x) + self.R * np.asarray(u) ** 2)


#: Constants of our 1-D LQR (see module docstring).
A_1D = 1.0
B_1D = 1.0
Q_1D = 1.0
R_1D = 0.1
GAMMA_1D = 0.9
X0_STD_1D = 1.0


def lqr_task(
    *,
    a: float = A_1D,
    b: float = B_1D,
    q: float = Q_1D,
    r: float = R_1D,
    gamma: float = GAMMA_1D,
    x0_std: float = X0_STD_1D,
) -> LinearQuadraticTask:
    """The 1-D LQR ``x' = a x + b u``, ``r = -(q x^2 + r u^2)``, ``x0 ~ N(0, x0_std^2)``."""
    A, B, Q, x0_cov = np.array([[a]]), np.array([b]), np.array([[q]]), np.array([[x0_std**2]])
    return LinearQuadraticTask(A, B, Q, r, gamma, np.zeros(1), x0_cov)
