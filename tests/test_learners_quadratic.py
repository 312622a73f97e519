"""Every learner of the comparison improves a quadratic objective through the Learner interface.

Two quadratic tasks, each with its optimum known in closed form:

* per-step exploration (eNAC per-step, REINFORCE, GPOMDP): a 1-DOF DMP with 4 weights tracks the
  path of the DMP with weights ``STEP_STAR``; step t is rewarded ``-c (q_{t+1} - q*_{t+1})^2``.
  The DMP is linear in its weights and in the acceleration noise, so the return is a quadratic in
  theta (maximum 0 at ``THETA_STAR``).
* parameter exploration (eNAC parameter, CMA-ES, PoWER): ``J(theta) = -||theta - THETA_STAR||^2``.

Plus the vanilla learners against the estimators (nac_robot.estimators.vanilla), the GPOMDP =
REINFORCE identity for a terminal reward, the KL length of the step, and determinism/resumption.
"""

from __future__ import annotations

import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.estimators import gpomdp_gradient, reinforce_gradient
from nac_robot.learners import (
    CMAES,
    ENACSettings,
    EpisodicNAC,
    Learner,
    PoWER,
    Proposal,
    UpdateInfo,
    VanillaPolicyGradient,
)
from nac_robot.learners.power import power_weights
from nac_robot.learners.vanilla import effort_step_rewards, terminal_step_rewards
from nac_robot.policies.exploration import GaussianExploration, primitive_exploration
from nac_robot.primitives import DMP
from nac_robot.swing.reward import acceleration_effort

# ------------------------------------------------------------------ per-step task (a tiny DMP)
DMP_1D = DMP(n_dofs=1, n_basis=4, duration_s=0.5, dt_s=0.01, start=[0.0], goal=[1.0])
STEP_STAR = np.array([2.0, -1.5, 1.0, 0.5])
REF_Q = DMP_1D.rollout(STEP_STAR).q[0]  # (K, 1) the path to track
TRACK_COST = 100.0


def tracking_rewards(proposal: Proposal, returns: np.ndarray | None = None) -> np.ndarray:
    """Per-step rewards (M, N): the action of step t moves q_{t+1}."""
    q = DMP_1D.rollout(proposal.params, proposal.accel_noise).q  # (M, K, 1)
    return -TRACK_COST * np.sum((q[:, 1:] - REF_Q[None, 1:]) ** 2, axis=-1)


def tracking_J(theta: np.ndarray) -> float:
    p = Proposal(0, theta, np.zeros(1, dtype=np.int64), theta[None], None, None)
    return float(tracking_rewards(p).sum())


STEP_SIGMA = 20.0  # [rad/s^2]
STEP_EXPL = primitive_exploration(DMP_1D, "per_step", STEP_SIGMA)


def batch_enac_settings(batch_size: int, step_size: float) -> ENACSettings:
    """eNAC's batch critic: each fresh batch regressed alone, a KL step after every batch."""
    return ENACSettings(
        batch_size=batch_size,
        step_size=step_size,
        step_rule="kl",
        reuse="none",
        max_critic_batches=1,
        ess_floor=0.0,
        learn_sigma=False,
    )


def _per_step_learner(name: str, seed: int, batch_size: int = 10, **kwargs) -> Learner:
    theta0 = np.zeros(4)
    if name == "enac_step":
        return EpisodicNAC(theta0, STEP_EXPL, batch_enac_settings(batch_size, 2.0), seed=seed)
    return VanillaPolicyGradient(
        theta0,
        STEP_EXPL,
        estimator=name,  # type: ignore[arg-type]
        batch_size=batch_size,
        step_size=2.0,
        seed=seed,
        step_rewards=tracking_rewards if name == "gpomdp" else None,
        **kwargs,
    )


def _drive(learner: Learner, episodes: int, returns_of) -> Learner:
    while learner.update * learner.batch_size < episodes:
        proposal = learner.ask()
        learner.tell(proposal, returns_of(proposal))
    return learner


@pytest.mark.parametrize("name", ["enac_step", "reinforce", "gpomdp"])
@pytest.mark.parametrize("seed", [0, 1])
def test_per_step_learners_improve_the_tracking_quadratic(name, seed):
    J0, J_star = tracking_J(np.zeros(4)), tracking_J(STEP_STAR)
    assert J_star == 0.0 and J0 < -800
    learner = _drive(_per_step_learner(name, seed), 200, lambda p: tracking_rewards(p).sum(axis=1))
    J = tracking_J(learner.mean())
    assert (J - J0) / (J_star - J0) > 0.35, f"{name}: J {J0:.1f} -> {J:.1f} (optimum 0)"


# ------------------------------------------------------------------ parameter-space task
PARAM_STAR = np.array([1.5, -2.0, 0.5, 1.0, -0.5, 2.0])


def quadratic(params: np.ndarray) -> np.ndarray:
    return -np.sum((np.atleast_2d(params) - PARAM_STAR) ** 2, axis=1)


def _param_learner(name: str, seed: int) -> Learner:
    theta0 = np.zeros(PARAM_STAR.size)
    if name == "enac_param":
        expl = GaussianExploration(kind="parameter", n_w=theta0.size, sigma0=1.0, learn_sigma=False)
        return EpisodicNAC(theta0, expl, batch_enac_settings(10, 0.1), seed=seed)
    if name == "cma_es":
        return CMAES(theta0, 1.0, seed=seed)
    return PoWER(theta0, 1.0, batch_size=5, n_best=10, beta=5.0, seed=seed)


@pytest.mark.parametrize("name", ["enac_param", "cma_es", "power"])
@pytest.mark.parametrize("seed", [0, 1])
def test_parameter_learners_improve_the_quadratic(name, seed):
    learner = _param_learner(name, seed)
    J0 = float(quadratic(learner.mean())[0])  # -13.75
    _drive(learner, 200, lambda p: quadratic(p.params))
    J = float(quadratic(learner.mean())[0])
    assert J > 0.1 * J0, f"{name}: J {J0:.2f} -> {J:.3f} (optimum 0)"


ALL_LEARNERS = ["enac_step", "reinforce", "gpomdp", "enac_param", "cma_es", "power"]


def _any_learner(name: str, seed: int) -> Learner:
    if name in ("enac_step", "reinforce", "gpomdp"):
        return _per_step_learner(name, seed)
    return _param_learner(name, seed)


def _returns_of(name: str):
    if name in ("enac_step", "reinforce", "gpomdp"):
        return lambda p: tracking_rewards(p).sum(axis=1)
    return lambda p: quadratic(p.params)


@pytest.mark.parametrize("name", ALL_LEARNERS)
def test_every_learner_follows_the_ask_tell_contract(name):
    """What the loop relies on, checked by behaviour for each learner: ask a batch of
    ``batch_size`` rollouts for the current update, tell it once, get one report; the state
    restores a learner that asks the very same next batch; the step metric is the exploration's
    exact Fisher (CMA-ES: none)."""
    returns_of = _returns_of(name)
    learner = _any_learner(name, seed=2)
    n = learner.n_params
    np.testing.assert_array_equal(learner.theta[: learner.mean().size], learner.mean())
    p = learner.ask()
    assert isinstance(p, Proposal) and p.update == 0
    assert p.params.shape == (learner.batch_size, n)
    assert p.noise_seeds.shape == (learner.batch_size,)
    np.testing.assert_array_equal(p.theta, learner.mean())
    R = returns_of(p)
    info = learner.tell(p, R)
    assert isinstance(info, UpdateInfo) and info.update == 0 and learner.update == 1
    assert info.mean_return == pytest.approx(float(np.mean(R)))
    assert info.max_return == pytest.approx(float(np.max(R)))
    assert info.step_norm == pytest.approx(float(np.linalg.norm(learner.mean() - p.theta)))
    with pytest.raises(InvalidInputError, match="update 0"):
        learner.tell(p, R)  # each proposal once, in order
    metric = learner.step_metric(learner.theta)
    if name == "cma_es":
        assert metric is None and learner.exploration is None
    else:
        assert learner.exploration is not None
        np.testing.assert_allclose(metric, learner.exploration.fisher(learner.theta))
    state = learner.state_dict()
    restored = _any_learner(name, seed=2)
    restored.load_state_dict(state)
    assert restored.update == 1
    np.testing.assert_array_equal(restored.mean(), learner.mean())
    a, b = learner.ask(), restored.ask()
    np.testing.assert_array_equal(a.noise_seeds, b.noise_seeds)
    np.testing.assert_array_equal(a.params, b.params)
    learner.tell(a, returns_of(a))
    restored.tell(b, returns_of(b))
    np.testing.assert_array_equal(restored.mean(), learner.mean())


# ------------------------------------------------------------------ vanilla estimators
def _batch(seed: int = 0, m: int = 12, estimator: str = "gpomdp", **kwargs):
    learner = _per_step_learner(estimator, seed, batch_size=m, **kwargs)
    assert isinstance(learner, VanillaPolicyGradient)
    return learner, learner.ask()


def _step_scores(learner: VanillaPolicyGradient, p: Proposal) -> np.ndarray:
    """(M, N, n) the exploration's per-step grad log pi of the proposal's batch."""
    return STEP_EXPL.step_scores(learner.theta, STEP_EXPL.perturb(learner.theta, p.noise_seeds))


def test_per_step_scores_are_the_closed_form_and_sum_to_psi():
    """grad_theta log pi(u_k | s_k) = J_k^T eps_k / sigma^2 per step; their sum is psi."""
    learner, p = _batch()
    scores = _step_scores(learner, p)
    jac = DMP_1D.acceleration_jacobian()  # (N, D, n)
    ref = np.einsum("kdn,mkd->mkn", jac, p.accel_noise / STEP_SIGMA**2)
    np.testing.assert_allclose(scores, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    np.testing.assert_allclose(scores.sum(axis=1), p.psi, rtol=1e-10, atol=1e-12)


def test_vanilla_gradients_are_helper_cs_estimators():
    learner, p = _batch()
    scores = _step_scores(learner, p)  # (M, N, n)
    np.testing.assert_allclose(scores.sum(axis=1), p.psi, rtol=1e-10, atol=1e-12)
    rewards = tracking_rewards(p)
    R = rewards.sum(axis=1)
    np.testing.assert_allclose(
        learner.gradient(p, R), gpomdp_gradient(scores, rewards).w, rtol=1e-12
    )
    reinforce, p2 = _batch(estimator="reinforce")
    np.testing.assert_array_equal(p2.noise_seeds, p.noise_seeds)  # the same batch
    np.testing.assert_allclose(
        reinforce.gradient(p2, R), reinforce_gradient(scores, rewards).w, rtol=1e-10
    )


def test_gpomdp_equals_reinforce_for_a_terminal_reward_only():
    """Terminal reward: GPOMDP's baselines b_t (t < T-1) are 0 and it is REINFORCE exactly;
    with per-step rewards the two differ."""
    learner, p = _batch()
    scores = _step_scores(learner, p)
    rewards = tracking_rewards(p)
    R = rewards.sum(axis=1)
    terminal = terminal_step_rewards(p, R, scores.shape[1])
    g_terminal = gpomdp_gradient(scores, terminal).w
    g_reinforce = reinforce_gradient(scores, rewards).w
    np.testing.assert_allclose(g_terminal, g_reinforce, rtol=1e-9, atol=1e-12)
    g_step = gpomdp_gradient(scores, rewards).w
    assert np.linalg.norm(g_step - g_reinforce) > 1e-3 * np.linalg.norm(g_reinforce)


def test_reinforce_is_unbiased_for_the_parameter_quadratic():
    """E[grad] = dJ/dtheta = -2 (theta - theta*) for J = -||theta - theta*||^2."""
    expl = GaussianExploration(kind="parameter", n_w=PARAM_STAR.size, sigma0=0.5, learn_sigma=False)
    theta = np.array([0.5, 0.0, -0.5, 1.0, 0.0, 0.0])
    learner = VanillaPolicyGradient(
        theta, expl, estimator="reinforce", batch_size=40000, step_size=0.1
    )
    p = learner.ask()
    g = learner.gradient(p, quadratic(p.params))
    exact = -2 * (theta - PARAM_STAR)
    assert np.linalg.norm(g - exact) < 0.03 * np.linalg.norm(exact)


def test_vanilla_kl_step_has_the_requested_length():
    learner, p = _batch()
    info = learner.tell(p, tracking_rewards(p).sum(axis=1))
    assert info.kl_step == pytest.approx(2.0, rel=1e-9)
    dtheta = learner.mean() - p.theta
    jac = DMP_1D.acceleration_jacobian()
    F = np.einsum("kdn,kdm->nm", jac, jac) / STEP_SIGMA**2  # sum_k J_k^T J_k / sigma^2
    np.testing.assert_allclose(STEP_EXPL.fisher(p.theta), F, rtol=1e-12)
    assert 0.5 * dtheta @ F @ dtheta == pytest.approx(2.0, rel=1e-9)


def test_effort_step_rewards_sum_to_the_return_and_charge_the_planned_effort():
    expl = primitive_exploration(DMP_1D, "per_step", 20.0)
    learner = VanillaPolicyGradient(
        np.array([1.0, 0.5, -0.5, 0.0]), expl, estimator="gpomdp", batch_size=4, step_size=0.1
    )
    p = learner.ask()
    returns = np.array([3.0, -1.0, 0.5, 7.25])
    r = effort_step_rewards(DMP_1D, 2e-4)(p, returns)
    np.testing.assert_allclose(r.sum(axis=1), returns, rtol=1e-12)
    planned = DMP_1D.rollout(p.params, p.accel_noise).qdd[:, :-1] - p.accel_noise
    effort = acceleration_effort(planned[:, :-1], DMP_1D.dt_s)  # all steps but the last
    np.testing.assert_allclose(-r[:, :-1].sum(axis=1), 2e-4 * effort, rtol=1e-10)


# ------------------------------------------------------------------ determinism and resumption
@pytest.mark.parametrize("name", ["cma_es", "power"])
def test_black_box_learners_resume_exactly(name):
    def run(stop=None, state=None):
        learner = _param_learner(name, seed=3)
        if state is not None:
            learner.load_state_dict(state)
        while learner.update < 12:
            np.random.seed(1000 + learner.update)  # global state must not matter
            np.random.rand(3)
            p = learner.ask()
            learner.tell(p, quadratic(p.params))
            if learner.update == stop:
                return learner.state_dict()
        return learner.mean()

    uninterrupted = run()
    np.testing.assert_array_equal(run(state=run(stop=5)), uninterrupted)


def test_power_moves_to_the_best_rollout_with_an_importance_set_of_one():
    learner = PoWER(np.zeros(3), 1.0, batch_size=6, n_best=1, seed=0)
    p = learner.ask()
    R = quadratic(np.hstack([p.params, np.zeros((6, 3))]))
    learner.tell(p, R)
    np.testing.assert_array_equal(learner.mean(), p.params[np.argmax(R)])
    q = power_weights(np.array([1.0, 0.0, 0.5]), beta=4.0)
    np.testing.assert_allclose(q, [1.0, np.exp(-4.0), np.exp(-2.0)])


def test_natural_step_rule_preconditions_the_vanilla_gradient_with_the_exact_fisher():
    learner, p = _batch(step_rule="natural")
    R = tracking_rewards(p).sum(axis=1)
    g = learner.gradient(p, R)
    info = learner.tell(p, R)
    dtheta = learner.mean() - p.theta
    jac = DMP_1D.acceleration_jacobian()
    F = np.einsum("kdn,kdm->nm", jac, jac) / STEP_SIGMA**2  # the exact Fisher, closed form
    natural = np.linalg.solve(F, g)
    np.testing.assert_allclose(dtheta / np.linalg.norm(dtheta), natural / np.linalg.norm(natural))
    assert info.kl_step == pytest.approx(2.0, rel=1e-9)
    assert 0.5 * dtheta @ F @ dtheta == pytest.approx(2.0, rel=1e-9)
    with pytest.raises(InvalidInputError, match="step_rule"):
        VanillaPolicyGradient(
            np.zeros(4), STEP_EXPL, estimator="reinforce", batch_size=4, step_size=1.0,
            step_rule="newton",  # type: ignore[arg-type]
        )  # fmt: skip
