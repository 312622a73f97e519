"""The Fig. 4 toy task: closed-form costs and optima, and eNAC vs GPOMDP against them."""

from __future__ import annotations

import numpy as np
import pytest

from nac_robot.errors import ConfigError, InvalidInputError
from nac_robot.estimators import enac_gradient, gpomdp_gradient
from nac_robot.policies.exploration import GaussianExploration
from nac_robot.testbeds.motor_toy import MotorToyTask

SIGMA = 10.0  # [rad/s^2], the experiment's default exploration


def per_step_noise(task: MotorToyTask, m: int, rng: np.random.Generator) -> np.ndarray:
    """(m, N, 1) per-step acceleration noise of std SIGMA [rad/s^2]."""
    return rng.standard_normal((m, task.n_steps, 1)) * SIGMA


@pytest.fixture(scope="module")
def task() -> MotorToyTask:
    return MotorToyTask()


def test_zero_parameters_do_not_move_and_cost_c2_g_squared(task):
    """Fig. 4(a) starts at an expected cost of 1000 = c2 g^2: zero parameters, no movement."""
    r = task.dmp().rollout(np.zeros(task.n_params))
    np.testing.assert_array_equal(r.q, 0.0)
    assert task.cost(r.q, r.qd)[0] == pytest.approx(1000.0)
    assert task.deterministic_cost(np.zeros(task.n_params)) == pytest.approx(1000.0)


def test_closed_form_costs_equal_simulated_costs(task):
    rng = np.random.default_rng(0)
    theta = rng.normal(size=(3, task.n_params))
    r = task.dmp().rollout(theta)
    np.testing.assert_allclose(task.deterministic_cost(theta), task.cost(r.q, r.qd), rtol=1e-10)
    # per-step costs sum to the rollout cost
    np.testing.assert_allclose(task.step_costs(r.q, r.qd).sum(1), task.cost(r.q, r.qd))
    # expected cost under noise: Monte Carlo within 4 standard errors
    ro = task.dmp().rollout(theta[0], per_step_noise(task, 20000, rng))
    c = task.cost(ro.q, ro.qd)
    se = c.std() / np.sqrt(c.size)
    assert abs(c.mean() - task.expected_cost(theta[0], SIGMA)) < 4 * se
    assert task.noise_cost(SIGMA) > 0


def test_primitive_optimum_is_a_stationary_point_of_the_simulated_cost(task):
    opt = task.primitive_optimum()
    dmp = task.dmp()

    def sim_cost(th):
        r = dmp.rollout(th)
        return task.cost(r.q, r.qd)[0]

    eps = 1e-4
    grad = np.array(
        [
            (sim_cost(opt.theta + eps * e) - sim_cost(opt.theta - eps * e)) / (2 * eps)
            for e in np.eye(task.n_params)
        ]
    )
    assert np.max(np.abs(grad)) < 1e-6 * np.abs(task.hessian()).max()
    # a strict minimum: random directions all increase the cost
    rng = np.random.default_rng(1)
    for d in rng.normal(size=(20, task.n_params)):
        assert sim_cost(opt.theta + 1e-2 * d) > opt.cost
    # close to, but above, the best trajectory of any shape ("nicely approximated")
    free = task.unconstrained_optimum()
    assert free.cost < opt.cost < 1.02 * free.cost
    assert opt.q[-1] == pytest.approx(free.q[-1], abs=0.01)


def test_unconstrained_optimum_matches_numerical_least_squares(task):
    """Free velocities v_1..v_N, q_N = dt * sum v: minimise c1 |v|^2 + c2 (q_N - g)^2."""
    n, dt = task.n_steps, task.dt_s
    rows = np.vstack([np.sqrt(task.c1) * np.eye(n), np.sqrt(task.c2) * dt * np.ones((1, n))])
    rhs = np.r_[np.zeros(n), np.sqrt(task.c2) * task.goal_rad]
    v, *_ = np.linalg.lstsq(rows, rhs, rcond=None)
    free = task.unconstrained_optimum()
    np.testing.assert_allclose(free.qd[1:], v, rtol=1e-10)
    assert free.cost == pytest.approx(float(np.sum((rows @ v - rhs) ** 2)), rel=1e-10)
    assert task.cost(free.q[None], free.qd[None])[0] == pytest.approx(free.cost, rel=1e-10)


def test_exploration_is_the_per_step_gaussian_of_the_toy_primitive(task):
    """psi = sum_k J_k^T eps_k / sigma^2 with the DMP's Jacobian, the per-step scores sum to it,
    and the exact Fisher sum_k J_k^T J_k / sigma^2 is the covariance of psi (Monte Carlo)."""
    expl = task.exploration(SIGMA)
    assert expl.kind == "per_step" and expl.n_params == task.n_params and not expl.learn_sigma
    theta = 0.5 * task.primitive_optimum().theta
    noise = per_step_noise(task, 4000, np.random.default_rng(3))
    pert = expl.from_noise(theta, noise)
    jac = task.dmp().acceleration_jacobian()  # (N, 1, n)
    np.testing.assert_allclose(pert.psi, np.einsum("kdn,mkd->mn", jac, noise) / SIGMA**2)
    steps = expl.step_scores(theta, pert)
    assert steps.shape == (4000, task.n_steps, task.n_params)
    np.testing.assert_allclose(steps.sum(axis=1), pert.psi, rtol=1e-10, atol=1e-12)
    F = np.einsum("kdn,kdm->nm", jac, jac) / SIGMA**2
    np.testing.assert_allclose(expl.fisher(theta), F, rtol=1e-12)
    emp = pert.psi.T @ pert.psi / len(noise)
    scale = np.sqrt(np.outer(np.diag(F), np.diag(F)))
    assert np.max(np.abs(emp - F) / scale) < 0.1  # ~ 3/sqrt(M) per entry


def test_enac_and_gpomdp_estimate_the_exact_natural_and_vanilla_gradients(task):
    """With the per-step rewards aligned to the actions, both estimators are unbiased."""
    rng = np.random.default_rng(2)
    theta = 0.5 * task.primitive_optimum().theta
    expl = task.exploration(SIGMA)
    grad = -task.hessian() @ (theta - task.primitive_optimum().theta)  # d(-J)/d theta, exact
    natural = np.linalg.solve(expl.fisher(theta), grad)
    dmp = task.dmp()
    errors = []
    for m in (500, 8000):
        noise = per_step_noise(task, m, rng)
        ro = dmp.rollout(theta, noise)
        pert = expl.from_noise(theta, noise)
        rewards = -task.step_costs(ro.q, ro.qd)
        w = enac_gradient(pert.psi, rewards.sum(1)).w
        g = gpomdp_gradient(expl.step_scores(theta, pert), rewards).w
        errors.append(
            (
                np.linalg.norm(w - natural) / np.linalg.norm(natural),
                np.linalg.norm(g - grad) / np.linalg.norm(grad),
            )
        )
    # relative errors ~ 1/sqrt(M): about 3-4% at M = 8000 for both estimators
    assert errors[1][0] < 0.1 and errors[1][1] < 0.12, errors
    assert errors[1][0] < errors[0][0] and errors[1][1] < errors[0][1], errors


def test_enac_with_parameter_exploration_estimates_sigma_times_the_gradient(task):
    """theta' ~ N(theta, Sigma), J quadratic: exact natural gradient -Sigma H (theta - theta*)."""
    rng = np.random.default_rng(5)
    opt = task.primitive_optimum().theta
    theta = 0.5 * opt
    std = 0.02 * (np.abs(opt) + 0.1)  # [rad], per parameter
    n = task.n_params
    expl = GaussianExploration(
        kind="parameter", groups=tuple((i,) for i in range(n)), sigma0=std, learn_sigma=False
    )
    np.testing.assert_allclose(expl.fisher(theta), np.diag(1.0 / std**2), rtol=1e-12)
    natural = -np.diag(std**2) @ task.hessian() @ (theta - opt)
    noise = rng.standard_normal((8000, n)) * std
    pert = expl.from_noise(theta, noise)
    np.testing.assert_allclose(pert.params, theta + noise)
    np.testing.assert_allclose(pert.psi, noise / std**2, rtol=1e-12)
    ro = task.dmp().rollout(pert.params)
    w = enac_gradient(pert.psi, -task.cost(ro.q, ro.qd)).w
    assert np.linalg.norm(w - natural) < 0.02 * np.linalg.norm(natural)  # ~0.3% measured


def _learn(task, kind, *, alpha, episodes, batch, seed):
    """Fixed-step learning from theta = 0; returns the exact expected cost after each update."""
    rng = np.random.default_rng(seed)
    expl = task.exploration(SIGMA)
    dmp = task.dmp()
    theta = np.zeros(task.n_params)
    costs = []
    for _ in range(episodes // batch):
        noise = per_step_noise(task, batch, rng)
        ro = dmp.rollout(theta, noise)
        pert = expl.from_noise(theta, noise)
        rewards = -task.step_costs(ro.q, ro.qd)
        if kind == "enac":
            w = enac_gradient(pert.psi, rewards.sum(1)).w
        else:
            w = gpomdp_gradient(expl.step_scores(theta, pert), rewards).w
        theta = theta + alpha * w
        costs.append(float(task.expected_cost(theta, SIGMA)))
    return np.array(costs)


def test_enac_reaches_the_optimum_with_far_fewer_episodes_than_gpomdp(task):
    j_star = float(task.expected_cost(task.primitive_optimum().theta, SIGMA))
    for seed in range(3):
        enac = _learn(task, "enac", alpha=3.0, episodes=660, batch=22, seed=seed)
        assert enac[-5:].max() < 1.02 * j_star, enac[-5:]
    # GPOMDP with its best fixed step in a small grid: far from the optimum after 10x the episodes
    best = min(
        _learn(task, "gpomdp", alpha=a, episodes=6600, batch=22, seed=0)[-20:].mean()
        for a in (1e-4, 3e-4, 5e-4)
    )
    assert best > 1.08 * j_star
    assert best < 0.2 * 1000.0  # but it does learn: the cost fell from 1000


def test_bad_configuration_and_inputs_are_refused(task):
    with pytest.raises(ConfigError, match="dt_s"):
        MotorToyTask(dt_s=0.0)
    with pytest.raises(ConfigError, match="n_basis"):
        MotorToyTask(n_basis=0)
    with pytest.raises(InvalidInputError, match=r"\(M, 101"):
        task.step_costs(np.zeros((2, 50)), np.zeros((2, 50)))
