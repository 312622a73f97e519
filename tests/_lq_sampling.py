"""Shared by the learner tests: sample rollouts of a linear-Gaussian policy on an LQ task."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nac_robot.policies.linear_gaussian import LinearGaussianPolicy


class Rollouts(NamedTuple):
    x: np.ndarray  # (M, T+1, n) states
    grad_log_pi: np.ndarray  # (M, T, n+1)
    rewards: np.ndarray  # (M, T)


def sample_rollouts(task, theta, M: int, T: int, rng: np.random.Generator) -> Rollouts:
    """M rollouts of T steps of u ~ N(K x, s^2) on ``task`` (a LinearQuadraticTask)."""
    pol = LinearGaussianPolicy(task.n_state)
    x = task.sample_start(rng, M)
    X = np.zeros((M, T + 1, task.n_state))
    G = np.zeros((M, T, theta.size))
    R = np.zeros((M, T))
    X[:, 0] = x
    for t in range(T):
        u = pol.sample(theta, x, rng)
        G[:, t] = pol.grad_log_prob(theta, x, u)
        R[:, t] = task.reward(x, u)
        x = task.step(x, u, rng)
        X[:, t + 1] = x
    return Rollouts(X, G, R)
