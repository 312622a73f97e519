r"""The 1-DOF motor-primitive task of Fig. 4 (Peters & Schaal 2008, Section 4.2), with its optima.

A single-DOF DMP starts at rest at :math:`q_0 = 0` and should reach :math:`g` cheaply. The cost
of one rollout (the paper's reward, negated) is

.. math::

    C = \sum_{i=0}^{N} c_1\,\dot q_i^2 + c_2\,(q_N - g)^2,\qquad c_1 = 1,\ c_2 = 1000 .

Choices the paper leaves open, read off Fig. 4: time axis 0..1 s, so :math:`\tau = 1` s; position
axis 0..1 rad, so :math:`g = 1` rad; the expected cost starts at 1000 = :math:`c_2 g^2`, what
*zero parameters* give when the goal is a parameter (the primitive does not move). So theta = [10
basis weights, goal] of a :class:`~nac_robot.primitives.DMP` with ``learn_goal=True`` at
:math:`\Delta t` = 0.01 s (N = 100 steps). The sum is over samples, unscaled, as in the paper.

Because the DMP is affine in theta (and in the exploration noise), the trajectory is :math:`\dot q =
A\theta + B\epsilon`, :math:`q_N = a^\top\theta + b^\top\epsilon`, and the expected cost under
per-step acceleration noise :math:`\epsilon\sim\mathcal N(0,\sigma^2 I)` is an exact quadratic

.. math::

    J(\theta) = c_1\|A\theta\|^2 + c_2(a^\top\theta - g)^2
              + \sigma^2\big(c_1\|B\|_F^2 + c_2\|b\|^2\big),

whose minimiser, the best the primitive can do, is a least-squares problem
(:meth:`MotorToyTask.primitive_optimum`). The paper's "analytically optimal solution, which is
unachievable for the motor primitives" is the best trajectory of any shape
(:meth:`MotorToyTask.unconstrained_optimum`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from nac_robot.errors import ConfigError, InvalidInputError
from nac_robot.policies.exploration import GaussianExploration, primitive_exploration
from nac_robot.primitives.dmp import DMP


class ToyOptimum(NamedTuple):
    """An optimal solution of the toy task."""

    theta: np.ndarray | None  # (n,) parameters, None for the unconstrained optimum
    cost: float  # noise-free cost C
    t_s: np.ndarray  # (K,) [s]
    q: np.ndarray  # (K,) position [rad]
    qd: np.ndarray  # (K,) velocity [rad/s]
    qdd: np.ndarray  # (K,) acceleration [rad/s^2]


class LinearMap(NamedTuple):
    """The task's trajectory as an affine map of theta and noise (exact for the Euler DMP)."""

    velocity: np.ndarray  # (K, n): qd = velocity @ theta + noise_velocity @ eps
    final_position: np.ndarray  # (n,): q_N = final_position @ theta + noise_final @ eps
    noise_velocity: np.ndarray  # (K, N)
    noise_final: np.ndarray  # (N,)


@dataclass(frozen=True)
class MotorToyTask:
    """The Fig. 4 task. Every field has the paper's value or the one read off Fig. 4."""

    goal_rad: float = 1.0
    """Target position g [rad] (Fig. 4(b) position axis 0..1 rad)."""
    duration_s: float = 1.0
    """Movement duration tau [s] (Fig. 4(b,c) time axis 0..1 s)."""
    dt_s: float = 0.01
    """Integration step [s]; N = duration/dt = 100 actions."""
    n_basis: int = 10
    """Gaussian basis functions of the DMP; theta has n_basis + 1 entries (weights and goal)."""
    c1: float = 1.0
    """Weight of the squared velocity per sample [1/(rad/s)^2]."""
    c2: float = 1000.0
    """Weight of the squared final position error [1/rad^2]."""

    def __post_init__(self) -> None:
        for name in ("duration_s", "dt_s", "c1", "c2"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive number, got {value}")
        if not np.isfinite(self.goal_rad):
            raise ConfigError(f"goal_rad must be finite, got {self.goal_rad}")
        if int(self.n_basis) != self.n_basis or self.n_basis < 1:
            raise ConfigError(f"n_basis must be a positive integer, got {self.n_basis}")

    def dmp(self) -> DMP:
        """The primitive with zero parameters: start 0, goal 0 (learned), weights 0."""
        return DMP(1, self.n_basis, self.duration_s, self.dt_s, learn_goal=True)

    def exploration(self, sigma: float) -> GaussianExploration:
        """Per-step exploration with std ``sigma`` [rad/s^2] on the acceleration."""
        return primitive_exploration(self.dmp(), "per_step", sigma)

    @property
    def n_params(self) -> int:
        """Length of theta: n_basis weights and the goal."""
        return self.n_basis + 1

    @property
    def n_steps(self) -> int:
        """Number of actions N."""
        return self.dmp().n_steps()

    def step_costs(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Per-action costs (M, N) that sum to the rollout cost C; ``q``, ``qd``: (M, K[, 1]).

        The action at step k (acceleration on [t_k, t_k+1)) is charged the velocity it produces,
        ``c1 * qd[k+1]**2``; the last one also gets ``c2 * (q_N - g)**2``, the first
        ``c1 * qd[0]**2`` (zero: the primitive starts at rest).
        """
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        if q.ndim == 3:
            q, qd = q[..., 0], qd[..., 0]
        if q.ndim != 2 or q.shape != qd.shape or q.shape[1] != self.n_steps + 1:
            raise InvalidInputError(
                f"q and qd must be (M, {self.n_steps + 1}[, 1]); got {q.shape} and {qd.shape}"
            )
        c = self.c1 * qd[:, 1:] ** 2
        c[:, 0] += self.c1 * qd[:, 0] ** 2
        c[:, -1] += self.c2 * (q[:, -1] - self.goal_rad) ** 2
        return c

    def cost(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Rollout cost C (M,) = sum_i c1 qd_i^2 + c2 (q_N - g)^2."""
        return self.step_costs(q, qd).sum(axis=1)

    @cached_property
    def linear_map(self) -> LinearMap:
        """Columns of the affine map from theta and noise to (qd, q_N), by unit rollouts."""
        dmp = self.dmp()
        n, big_n = self.n_params, self.n_steps
        zero = dmp.rollout(np.zeros(n))
        if np.any(zero.q != 0.0) or np.any(zero.qd != 0.0):
            raise AssertionError("zero parameters must leave the primitive at rest")
        unit = dmp.rollout(np.eye(n))  # (n, K, 1)
        noise = dmp.rollout(np.zeros(n), np.eye(big_n)[:, :, None])  # (N, K, 1)
        return LinearMap(
            unit.qd[:, :, 0].T, unit.q[:, -1, 0], noise.qd[:, :, 0].T, noise.q[:, -1, 0]
        )

    def noise_cost(self, sigma: float) -> float:
        """Expected extra cost of per-step acceleration noise of std sigma [rad/s^2]."""
        lm = self.linear_map
        return float(
            sigma**2
            * (self.c1 * np.sum(lm.noise_velocity**2) + self.c2 * np.sum(lm.noise_final**2))
        )

    def deterministic_cost(self, theta: np.ndarray) -> np.ndarray:
        """Noise-free cost C(theta) for theta (n,) or (B, n), exact; scalar or (B,)."""
        th = np.asarray(theta, dtype=float)
        qd = th @ self.linear_map.velocity.T
        qn = th @ self.linear_map.final_position
        return self.c1 * np.sum(qd**2, axis=-1) + self.c2 * (qn - self.goal_rad) ** 2

    def expected_cost(self, theta: np.ndarray, sigma: float) -> np.ndarray:
        """Exact expected cost J(theta) under per-step noise of std sigma [rad/s^2]."""
        return self.deterministic_cost(theta) + self.noise_cost(sigma)

    def _lstsq(self) -> tuple[np.ndarray, np.ndarray]:
        lm = self.linear_map
        rows = np.vstack([np.sqrt(self.c1) * lm.velocity, np.sqrt(self.c2) * lm.final_position])
        rhs = np.r_[np.zeros(lm.velocity.shape[0]), np.sqrt(self.c2) * self.goal_rad]
        return rows, rhs

    def primitive_optimum(self) -> ToyOptimum:
        """The best the primitive can do: argmin_theta C(theta) by least squares (also argmin J)."""
        rows, rhs = self._lstsq()
        theta, *_ = np.linalg.lstsq(rows, rhs, rcond=None)
        r = self.dmp().rollout(theta)
        cost = float(self.deterministic_cost(theta))
        return ToyOptimum(theta, cost, r.t_s, r.q[0, :, 0], r.qd[0, :, 0], r.qdd[0, :, 0])

    def hessian(self) -> np.ndarray:
        """Hessian of J(theta), (n, n): 2 (c1 A^T A + c2 a a^T); it does not depend on sigma."""
        rows, _ = self._lstsq()
        return 2.0 * rows.T @ rows

    def unconstrained_optimum(self) -> ToyOptimum:
        """The best trajectory of any shape under the same discretisation (not a DMP).

        Velocities v_1..v_N are free and q_N = dt * sum v (semi-implicit Euler), so all v_i are
        equal: v = c2 dt g / (c1 + c2 N dt^2), cost N c1 v^2 + c2 (N dt v - g)^2. The velocity
        jumps from 0 to v at t = 0: an infinite acceleration, which no primitive can reproduce.
        """
        n, dt, g = self.n_steps, self.dt_s, self.goal_rad
        v = self.c2 * dt * g / (self.c1 + self.c2 * n * dt**2)
        t_s = np.arange(n + 1) * dt
        qd = np.r_[0.0, np.full(n, v)]
        q = np.cumsum(qd) * dt
        qdd = np.r_[v / dt, np.zeros(n)]
        cost = n * self.c1 * v**2 + self.c2 * (n * dt * v - g) ** 2
        return ToyOptimum(theta=None, cost=float(cost), t_s=t_s, q=q, qd=qd, qdd=qdd)
