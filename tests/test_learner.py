"""The ask/tell learner: eNAC on objectives with closed-form gradients, KL-bounded steps, resume."""

from __future__ import annotations

import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.estimators import enac_gradient
from nac_robot.learners import EpisodicNAC, Learner, Proposal
from nac_robot.policies.exploration import (
    Exploration,
    GaussianParameterExploration,
    Perturbation,
    PrimitiveExploration,
)
from nac_robot.policies.primitive import ParameterExplorationPolicy, StepExplorationPolicy
from nac_robot.primitives import DMP, FitSettings, fit_dmp
from nac_robot.primitives.timing import timed_primitive

N = 4
Q = np.diag([4.0, 2.0, 1.0, 0.5])
THETA_STAR = np.array([1.0, -2.0, 0.5, 3.0])


def quadratic_return(params: np.ndarray) -> np.ndarray:
    """R(x) = -(x - x*)^T Q (x - x*) for each row of params (M, n)."""
    d = params - THETA_STAR
    return -np.einsum("mi,ij,mj->m", d, Q, d)


class PerStepLinear:
    """Stand-in for per-step exploration on a primitive: u_k = Phi_k theta + eps_k.

    K steps, 1 DOF; eps_k ~ N(0, s^2) i.i.d., so grad log pi summed over the episode is
    psi = sum_k Phi_k eps_k / s^2 and the exact Fisher is Phi^T Phi / s^2.
    """

    kind = "per_step"

    def __init__(self, K: int = 30, n: int = N, sigma: float = 0.5) -> None:
        t = np.linspace(0, 1, K)
        centres = np.linspace(0, 1, n)
        self.Phi = np.exp(-((t[:, None] - centres[None, :]) ** 2) / (2 * 0.15**2))  # (K, n)
        self.sigma = sigma
        self.K = K

    def perturb(self, theta: np.ndarray, noise_seeds: np.ndarray) -> Perturbation:
        eps = np.stack(
            [
                np.random.default_rng(int(s)).standard_normal(self.K) * self.sigma
                for s in noise_seeds
            ]
        )  # (M, K)
        psi = eps @ self.Phi / self.sigma**2  # (M, n)
        params = np.broadcast_to(theta, (len(noise_seeds), theta.size)).copy()
        return Perturbation(params=params, psi=psi, accel_noise=eps[:, :, None])

    def returns(self, proposal: Proposal, target: np.ndarray) -> np.ndarray:
        u = proposal.params @ self.Phi.T + proposal.accel_noise[:, :, 0]  # (M, K)
        return -np.sum((u - target) ** 2, axis=1)


def test_protocols_are_satisfied() -> None:
    expl = GaussianParameterExploration(sigma=0.3, n_params=N)
    learner = EpisodicNAC(np.zeros(N), expl, batch_size=8, step_size=0.1)
    assert isinstance(expl, Exploration)
    assert isinstance(PerStepLinear(), Exploration)
    assert isinstance(learner, Learner)


def test_parameter_exploration_gradient_matches_closed_form_natural_gradient() -> None:
    """J(theta) = E R(theta + eps) = -(theta-x*)^T Q (theta-x*) - tr(Q Sigma),
    grad = -2 Q (theta-x*); the Fisher of N(theta, Sigma) is Sigma^-1, so natural = Sigma grad."""
    sigma = 0.2
    theta = np.zeros(N)
    expl = GaussianParameterExploration(sigma=sigma, n_params=N)
    M = 4000
    learner = EpisodicNAC(theta, expl, batch_size=M, step_size=1.0, step_rule="fixed", seed=3)
    prop = learner.ask()
    np.testing.assert_allclose(prop.psi, (prop.params - theta) / sigma**2)
    est = enac_gradient(prop.psi, quadratic_return(prop.params))
    natural = sigma**2 * (-2.0 * Q @ (theta - THETA_STAR))
    cos = est.w @ natural / np.linalg.norm(est.w) / np.linalg.norm(natural)
    assert cos > 0.999
    np.testing.assert_allclose(est.w, natural, atol=0.03 * np.linalg.norm(natural))
    J_exact = -(theta - THETA_STAR) @ Q @ (theta - THETA_STAR) - sigma**2 * np.trace(Q)
    assert est.J == pytest.approx(J_exact, rel=0.01)


def test_per_step_exploration_gradient_matches_closed_form() -> None:
    """R = -||Phi theta + eps - y||^2: J = -||Phi theta - y||^2 - K s^2,
    grad = -2 Phi^T (Phi theta - y), Fisher = Phi^T Phi / s^2, so the natural gradient is
    -2 s^2 (theta - theta_ls) with theta_ls the least-squares fit."""
    expl = PerStepLinear()
    y = np.sin(np.linspace(0, 3, expl.K))
    theta = np.zeros(N)
    learner = EpisodicNAC(theta, expl, batch_size=3000, step_size=1.0, step_rule="fixed", seed=5)
    prop = learner.ask()
    est = enac_gradient(prop.psi, expl.returns(prop, y))
    theta_ls = np.linalg.lstsq(expl.Phi, y, rcond=None)[0]
    natural = -2 * expl.sigma**2 * (theta - theta_ls)
    cos = est.w @ natural / np.linalg.norm(est.w) / np.linalg.norm(natural)
    assert cos > 0.995
    np.testing.assert_allclose(np.linalg.norm(est.w), np.linalg.norm(natural), rtol=0.05)


@pytest.mark.parametrize("step_rule,step_size", [("kl", 0.05), ("fixed", 0.5)])
def test_learner_improves_quadratic_on_tiny_budget(step_rule: str, step_size: float) -> None:
    expl = GaussianParameterExploration(sigma=0.3, n_params=N)
    learner = EpisodicNAC(
        np.zeros(N), expl, batch_size=10, step_size=step_size, step_rule=step_rule, seed=0
    )  # type: ignore[arg-type]
    j0 = float(quadratic_return(learner.mean()[None])[0])
    for _ in range(40):  # 400 episodes
        prop = learner.ask()
        learner.tell(prop, quadratic_return(prop.params))
    j1 = float(quadratic_return(learner.mean()[None])[0])
    assert learner.update == 40
    assert j1 > 0.05 * j0  # at least 95 % of the initial cost removed (returns are <= 0)


def test_per_step_learner_converges_towards_least_squares_fit() -> None:
    expl = PerStepLinear()
    y = np.sin(np.linspace(0, 3, expl.K))
    theta_ls = np.linalg.lstsq(expl.Phi, y, rcond=None)[0]
    learner = EpisodicNAC(np.zeros(N), expl, batch_size=12, step_size=0.1, seed=1)
    e0 = np.linalg.norm(learner.mean() - theta_ls)
    for _ in range(30):
        prop = learner.ask()
        learner.tell(prop, expl.returns(prop, y))
    assert np.linalg.norm(learner.mean() - theta_ls) < 0.1 * e0


def test_kl_step_has_the_requested_kl_and_fixed_step_the_requested_length() -> None:
    expl = GaussianParameterExploration(sigma=0.3, n_params=N)
    learner = EpisodicNAC(np.zeros(N), expl, batch_size=20, step_size=0.02, seed=2)
    prop = learner.ask()
    info = learner.tell(prop, quadratic_return(prop.params))
    assert info.kl_step == pytest.approx(0.02, rel=1e-9)
    assert info.step_norm == pytest.approx(np.linalg.norm(learner.mean() - prop.theta))


def test_small_batch_below_n_plus_one_is_regularised_and_still_ascends() -> None:
    n = 30
    rng = np.random.default_rng(0)
    target = rng.normal(size=n)

    def ret(p: np.ndarray) -> np.ndarray:
        return -np.sum((p - target) ** 2, axis=1)

    expl = GaussianParameterExploration(sigma=0.2, n_params=n)
    learner = EpisodicNAC(np.zeros(n), expl, batch_size=8, step_size=1.0, seed=0)
    j0 = float(ret(learner.mean()[None])[0])
    infos = []
    for _ in range(40):
        prop = learner.ask()
        infos.append(learner.tell(prop, ret(prop.params)))
    assert all(i.regularised for i in infos)
    assert all(np.isfinite(i.gradient_norm) for i in infos)
    # M = 8 < n + 1 = 31: each step ascends within the span of 8 rollouts (measured: the cost
    # falls to 0.18-0.33 of its start over seeds 0-4)
    assert float(ret(learner.mean()[None])[0]) > 0.4 * j0


def test_resume_from_state_dict_equals_uninterrupted_bit_for_bit() -> None:
    expl = GaussianParameterExploration(sigma=0.3, n_params=N)

    def make() -> EpisodicNAC:
        return EpisodicNAC(np.zeros(N), expl, batch_size=6, step_size=0.05, seed=11)

    full = make()
    for _ in range(8):
        p = full.ask()
        full.tell(p, quadratic_return(p.params))

    first = make()
    for _ in range(3):
        p = first.ask()
        first.tell(p, quadratic_return(p.params))
    state = first.state_dict()
    resumed = make()
    resumed.load_state_dict(state)
    for _ in range(5):
        p = resumed.ask()
        resumed.tell(p, quadratic_return(p.params))
    assert resumed.update == full.update == 8
    np.testing.assert_array_equal(resumed.mean(), full.mean())


def test_same_seed_same_batch_and_different_updates_differ() -> None:
    expl = GaussianParameterExploration(sigma=0.3, n_params=N)
    a = EpisodicNAC(np.zeros(N), expl, batch_size=5, step_size=0.05, seed=4).ask()
    b = EpisodicNAC(np.zeros(N), expl, batch_size=5, step_size=0.05, seed=4).ask()
    np.testing.assert_array_equal(a.noise_seeds, b.noise_seeds)
    np.testing.assert_array_equal(a.params, b.params)
    # a rollout is regenerated from its seed alone (what replay relies on)
    again = expl.perturb(a.theta, a.noise_seeds[2:3])
    np.testing.assert_array_equal(again.params[0], a.params[2])
    c = EpisodicNAC(np.zeros(N), expl, batch_size=5, step_size=0.05, seed=5).ask()
    assert not np.array_equal(a.noise_seeds, c.noise_seeds)


def test_bad_arguments_and_misuse_raise() -> None:
    expl = GaussianParameterExploration(sigma=0.3, n_params=N)
    with pytest.raises(InvalidInputError, match="batch_size"):
        EpisodicNAC(np.zeros(N), expl, batch_size=1, step_size=0.1)
    with pytest.raises(InvalidInputError, match="step_size"):
        EpisodicNAC(np.zeros(N), expl, batch_size=4, step_size=-1.0)
    with pytest.raises(InvalidInputError, match="step_rule"):
        EpisodicNAC(np.zeros(N), expl, batch_size=4, step_size=0.1, step_rule="adam")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="sigma"):
        GaussianParameterExploration(sigma=0.0, n_params=N)
    learner = EpisodicNAC(np.zeros(N), expl, batch_size=4, step_size=0.1)
    p = learner.ask()
    with pytest.raises(InvalidInputError, match="finite"):
        learner.tell(p, np.array([1.0, np.nan, 0.0, 0.0]))
    learner.tell(p, quadratic_return(p.params))
    with pytest.raises(InvalidInputError, match="update 0"):
        learner.tell(p, quadratic_return(p.params))  # the same proposal twice
    state = learner.state_dict()
    other = EpisodicNAC(np.zeros(N), expl, batch_size=5, step_size=0.1)
    with pytest.raises(InvalidInputError, match="batch_size"):
        other.load_state_dict(state)


def test_exact_fisher_sets_the_metric_of_the_kl_step() -> None:
    expl = PerStepLinear()
    exact = expl.Phi.T @ expl.Phi / expl.sigma**2  # Fisher of the per-step Gaussian exploration
    y = np.sin(np.linspace(0, 3, expl.K))
    learner = EpisodicNAC(np.zeros(N), expl, batch_size=6, step_size=0.03, fisher=exact, seed=4)
    prop = learner.ask()
    info = learner.tell(prop, expl.returns(prop, y))
    d = learner.mean() - prop.theta
    assert 0.5 * d @ exact @ d == pytest.approx(0.03, rel=1e-9)
    assert info.kl_step == pytest.approx(0.03, rel=1e-9)
    assert learner.state_dict()["exact_fisher"] is True
    with pytest.raises(InvalidInputError, match="fisher"):
        EpisodicNAC(np.zeros(N), expl, batch_size=6, step_size=0.1, fisher=np.eye(N + 1))


def test_primitive_exploration_adapter_regenerates_noise_and_psi_from_seeds() -> None:
    t = np.linspace(0, 0.5, 251)
    q = np.stack([np.sin(2 * t), t**2, np.cos(t)], axis=1)
    dmp = fit_dmp(t, q, 4, settings=FitSettings(dt_s=0.002))
    theta = dmp.get_params()
    seeds = np.array([11, 12, 13], dtype=np.int64)
    step = PrimitiveExploration(StepExplorationPolicy(dmp, 30.0))
    p = step.perturb(theta, seeds)
    assert step.kind == "per_step" and p.accel_noise.shape == (3, dmp.n_steps(), 3)
    np.testing.assert_array_equal(p.params, np.broadcast_to(theta, (3, theta.size)))
    np.testing.assert_array_equal(p.psi, step.policy.psi(p.accel_noise))
    again = step.perturb(theta, seeds[1:2])  # one rollout alone, from its seed: bit-identical
    np.testing.assert_array_equal(again.accel_noise[0], p.accel_noise[1])
    np.testing.assert_array_equal(again.psi[0], p.psi[1])
    np.testing.assert_allclose(step.fisher(), step.policy.fisher())
    par = PrimitiveExploration(ParameterExplorationPolicy(dmp, 0.1))
    pp = par.perturb(theta, seeds)
    assert par.kind == "parameter" and pp.accel_noise is None
    np.testing.assert_allclose(pp.psi, (pp.params - theta) / 0.1**2, rtol=1e-12)


def _small_dmp() -> DMP:
    t = np.linspace(0, 0.5, 251)
    q = np.stack([np.sin(2 * t), t**2], axis=1)
    return fit_dmp(t, q, 3, settings=FitSettings(dt_s=0.002))


def test_learned_time_scale_traces_the_same_path_slower() -> None:
    """Duration and step both scaled by k: the discrete DMP visits the same positions."""
    dmp = _small_dmp()
    fast = timed_primitive(dmp, np.append(dmp.get_params(), np.log(0.7)))
    assert fast.duration_s == pytest.approx(0.7 * dmp.duration_s)
    a, b = dmp.rollout(), fast.rollout()
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.t_s, 0.7 * a.t_s, rtol=1e-12)
    np.testing.assert_allclose(b.qd, a.qd / 0.7, rtol=1e-9, atol=1e-9)


def test_time_scale_exploration_psi_and_fisher_match_their_definitions() -> None:
    dmp = _small_dmp()
    sigma, sd = 30.0, 0.1
    expl = PrimitiveExploration(StepExplorationPolicy(dmp, sigma), duration_sigma=sd)
    theta = np.append(dmp.get_params(), 0.2)
    seeds = np.arange(6000, dtype=np.int64)
    p = expl.perturb(theta, seeds)
    eps_s = p.params[:, -1] - 0.2
    np.testing.assert_allclose(p.psi[:, -1], eps_s / sd**2)
    # psi_w of rollout m equals B's per-step psi on the primitive at its own duration tau_m
    for m in (0, 1):
        k = np.exp(p.params[m, -1])
        scaled = dmp.replace(duration_s=dmp.duration_s * k, dt_s=dmp.dt_s * k)
        ref = StepExplorationPolicy(scaled, sigma).psi(p.accel_noise[m : m + 1])[0]
        np.testing.assert_allclose(p.psi[m, :-1], ref, rtol=1e-10)
    # the Fisher is the covariance of the score: Monte-Carlo check of the closed form
    F = expl.fisher(theta)
    emp = p.psi.T @ p.psi / len(seeds)
    assert F[-1, -1] == pytest.approx(1 / sd**2) and emp[-1, -1] == pytest.approx(
        F[-1, -1], rel=0.05
    )
    d = np.diag(F)[:-1]
    np.testing.assert_allclose(np.diag(emp)[:-1], d, rtol=0.06)
    np.testing.assert_allclose(emp[-1, :-1], 0.0, atol=0.06 * np.sqrt(d * F[-1, -1]).max())
