"""The ask/tell learner: eNAC on objectives with closed-form gradients, KL-bounded steps, resume.

The learner is :class:`~nac_robot.learners.enac.EpisodicNAC` in its batch-critic setting
(``reuse="none"``, ``max_critic_batches=1``, no ESS floor, fixed sigmas): every update regresses
its fresh batch alone (Eq. 12, ridge in the Fisher metric) and steps along the estimate.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from nac_robot.errors import ConfigError, InvalidInputError
from nac_robot.estimators import enac_gradient
from nac_robot.learners import CriticInfo, ENACSettings, EpisodicNAC, Proposal, UpdateInfo
from nac_robot.policies.exploration import GaussianExploration, primitive_exploration
from nac_robot.primitives import DMP, DMPRollout, FitSettings, fit_dmp
from nac_robot.primitives.timing import timed_primitive

N = 4
Q = np.diag([4.0, 2.0, 1.0, 0.5])
THETA_STAR = np.array([1.0, -2.0, 0.5, 3.0])


def quadratic_return(params: np.ndarray) -> np.ndarray:
    """R(x) = -(x - x*)^T Q (x - x*) for each row of params (M, n)."""
    d = params - THETA_STAR
    return -np.einsum("mi,ij,mj->m", d, Q, d)


def param_exploration(sigma: float, n: int = N) -> GaussianExploration:
    """theta_m = theta + eps_m, eps_m ~ N(0, sigma^2 I), sigma fixed."""
    return GaussianExploration(kind="parameter", n_w=n, sigma0=sigma, learn_sigma=False)


def batch_enac(
    theta0: np.ndarray,
    exploration: GaussianExploration,
    *,
    batch_size: int,
    step_size: float,
    step_rule: str = "kl",
    ridge: float = 0.0,
    seed: int = 0,
) -> EpisodicNAC:
    """The batch eNAC: each fresh batch regressed alone, one actor step per batch."""
    settings = ENACSettings(
        batch_size=batch_size,
        step_size=step_size,
        step_rule=step_rule,  # type: ignore[arg-type]
        ridge=ridge,
        reuse="none",
        max_critic_batches=1,
        ess_floor=0.0,
        learn_sigma=False,
        memory=max(300, batch_size),
    )
    return EpisodicNAC(theta0, exploration, settings, seed=seed)


class PerStepLinear:
    """Per-step exploration of a linear 'primitive': u_k = Phi_k theta + eps_k.

    K steps, 1 DOF; eps_k ~ N(0, s^2) i.i.d., so grad log pi summed over the episode is
    psi = sum_k Phi_k eps_k / s^2 and the exact Fisher is Phi^T Phi / s^2. The exploration is a
    :class:`GaussianExploration` with the acceleration Jacobian ``J_k = Phi_k`` (K, 1, n).
    """

    def __init__(self, K: int = 30, n: int = N, sigma: float = 0.5) -> None:
        t = np.linspace(0, 1, K)
        centres = np.linspace(0, 1, n)
        self.Phi = np.exp(-((t[:, None] - centres[None, :]) ** 2) / (2 * 0.15**2))  # (K, n)
        self.sigma = sigma
        self.K = K
        self.exploration = GaussianExploration(
            kind="per_step", jacobian=self.Phi[:, None, :], sigma0=sigma, learn_sigma=False
        )

    def returns(self, proposal: Proposal, target: np.ndarray) -> np.ndarray:
        u = proposal.params @ self.Phi.T + proposal.accel_noise[:, :, 0]  # (M, K)
        return -np.sum((u - target) ** 2, axis=1)


def test_per_step_stand_in_has_the_closed_form_psi_noise_and_fisher() -> None:
    """The linear stand-in's exploration is what its docstring says, from the seeds alone."""
    lin = PerStepLinear()
    theta = np.array([0.3, -0.1, 0.2, 0.0])
    seeds = np.array([3, 1, 4], dtype=np.int64)
    p = lin.exploration.perturb(theta, seeds)
    eps = np.stack(
        [np.random.default_rng(int(s)).standard_normal(lin.K) * lin.sigma for s in seeds]
    )
    np.testing.assert_array_equal(p.accel_noise[:, :, 0], eps)
    np.testing.assert_array_equal(p.params, np.broadcast_to(theta, (3, N)))
    np.testing.assert_allclose(p.psi, eps @ lin.Phi / lin.sigma**2, rtol=1e-12)
    exact = lin.Phi.T @ lin.Phi / lin.sigma**2
    np.testing.assert_allclose(lin.exploration.fisher(theta), exact, rtol=1e-12)


def test_learner_ask_tell_and_state_round_trip() -> None:
    """The contract every learner follows, checked by behaviour: ask a batch, tell its returns,
    get the report, save and restore the state, and ask the very same next batch."""
    expl = param_exploration(0.3)
    learner = batch_enac(np.zeros(N), expl, batch_size=8, step_size=0.1, seed=7)
    assert learner.n_params == N and learner.exploration is expl
    np.testing.assert_array_equal(learner.theta, learner.mean())  # fixed sigmas: theta = mean
    np.testing.assert_allclose(learner.step_metric(learner.theta), np.eye(N) / 0.3**2)
    p = learner.ask()
    assert isinstance(p, Proposal) and p.update == 0
    assert p.params.shape == (8, N) and p.psi.shape == (8, N) and p.noise_seeds.shape == (8,)
    assert p.accel_noise is None
    np.testing.assert_array_equal(p.theta, np.zeros(N))
    R = quadratic_return(p.params)
    info = learner.tell(p, R)
    assert isinstance(info, UpdateInfo) and isinstance(info.critic, CriticInfo)
    assert info.update == 0 and learner.update == 1
    assert info.mean_return == pytest.approx(R.mean()) and info.max_return == R.max()
    assert info.critic.stepped and info.critic.actor_steps == 1
    assert info.step_norm == pytest.approx(np.linalg.norm(learner.mean()))
    state = learner.state_dict()
    restored = batch_enac(np.zeros(N), expl, batch_size=8, step_size=0.1, seed=7)
    restored.load_state_dict(state)
    assert restored.update == 1
    np.testing.assert_array_equal(restored.theta, learner.theta)
    a, b = learner.ask(), restored.ask()
    assert a.update == b.update == 1
    np.testing.assert_array_equal(a.noise_seeds, b.noise_seeds)
    np.testing.assert_array_equal(a.params, b.params)
    np.testing.assert_array_equal(a.psi, b.psi)


def test_parameter_exploration_gradient_matches_closed_form_natural_gradient() -> None:
    """J(theta) = E R(theta + eps) = -(theta-x*)^T Q (theta-x*) - tr(Q Sigma),
    grad = -2 Q (theta-x*); the Fisher of N(theta, Sigma) is Sigma^-1, so natural = Sigma grad."""
    sigma = 0.2
    theta = np.zeros(N)
    expl = param_exploration(sigma)
    M = 4000
    learner = batch_enac(theta, expl, batch_size=M, step_size=1.0, step_rule="fixed", seed=3)
    prop = learner.ask()
    np.testing.assert_allclose(prop.psi, (prop.params - theta) / sigma**2)
    est = enac_gradient(prop.psi, quadratic_return(prop.params))
    natural = sigma**2 * (-2.0 * Q @ (theta - THETA_STAR))
    cos = est.w @ natural / np.linalg.norm(est.w) / np.linalg.norm(natural)
    assert cos > 0.999
    np.testing.assert_allclose(est.w, natural, atol=0.03 * np.linalg.norm(natural))
    J_exact = -(theta - THETA_STAR) @ Q @ (theta - THETA_STAR) - sigma**2 * np.trace(Q)
    assert est.J == pytest.approx(J_exact, rel=0.01)
    # the learner's own critic (Fisher ridge 0, M >> n) gives the same regression, and the
    # fixed step of size 1 is the natural gradient itself
    info = learner.tell(prop, quadratic_return(prop.params))
    np.testing.assert_allclose(learner.mean() - theta, est.w, rtol=1e-8, atol=1e-12)
    assert info.J == pytest.approx(est.J, rel=1e-8)


def test_per_step_exploration_gradient_matches_closed_form() -> None:
    """R = -||Phi theta + eps - y||^2: J = -||Phi theta - y||^2 - K s^2,
    grad = -2 Phi^T (Phi theta - y), Fisher = Phi^T Phi / s^2, so the natural gradient is
    -2 s^2 (theta - theta_ls) with theta_ls the least-squares fit."""
    lin = PerStepLinear()
    y = np.sin(np.linspace(0, 3, lin.K))
    theta = np.zeros(N)
    learner = batch_enac(
        theta, lin.exploration, batch_size=3000, step_size=1.0, step_rule="fixed", seed=5
    )
    prop = learner.ask()
    est = enac_gradient(prop.psi, lin.returns(prop, y))
    theta_ls = np.linalg.lstsq(lin.Phi, y, rcond=None)[0]
    natural = -2 * lin.sigma**2 * (theta - theta_ls)
    cos = est.w @ natural / np.linalg.norm(est.w) / np.linalg.norm(natural)
    assert cos > 0.995
    np.testing.assert_allclose(np.linalg.norm(est.w), np.linalg.norm(natural), rtol=0.05)


@pytest.mark.parametrize("step_rule,step_size", [("kl", 0.05), ("fixed", 0.5)])
def test_learner_improves_quadratic_on_tiny_budget(step_rule: str, step_size: float) -> None:
    expl = param_exploration(0.3)
    learner = batch_enac(
        np.zeros(N), expl, batch_size=10, step_size=step_size, step_rule=step_rule, seed=0
    )
    j0 = float(quadratic_return(learner.mean()[None])[0])
    for _ in range(40):  # 400 episodes
        prop = learner.ask()
        learner.tell(prop, quadratic_return(prop.params))
    j1 = float(quadratic_return(learner.mean()[None])[0])
    assert learner.update == 40
    assert j1 > 0.05 * j0  # at least 95 % of the initial cost removed (returns are <= 0)


def test_per_step_learner_converges_towards_least_squares_fit() -> None:
    lin = PerStepLinear()
    y = np.sin(np.linspace(0, 3, lin.K))
    theta_ls = np.linalg.lstsq(lin.Phi, y, rcond=None)[0]
    learner = batch_enac(np.zeros(N), lin.exploration, batch_size=12, step_size=0.1, seed=1)
    e0 = np.linalg.norm(learner.mean() - theta_ls)
    for _ in range(30):
        prop = learner.ask()
        learner.tell(prop, lin.returns(prop, y))
    assert np.linalg.norm(learner.mean() - theta_ls) < 0.1 * e0


def test_kl_step_has_the_requested_kl_and_fixed_step_the_requested_length() -> None:
    sigma = 0.3
    expl = param_exploration(sigma)
    learner = batch_enac(np.zeros(N), expl, batch_size=20, step_size=0.02, seed=2)
    prop = learner.ask()
    info = learner.tell(prop, quadratic_return(prop.params))
    assert info.kl_step == pytest.approx(0.02, rel=1e-9)
    assert info.step_norm == pytest.approx(np.linalg.norm(learner.mean() - prop.theta))
    d = learner.mean() - prop.theta  # KL of N(theta, s^2 I) -> N(theta + d, s^2 I)
    assert 0.5 * d @ d / sigma**2 == pytest.approx(0.02, rel=1e-9)
    fixed = batch_enac(np.zeros(N), expl, batch_size=20, step_size=0.5, step_rule="fixed", seed=2)
    p = fixed.ask()
    np.testing.assert_array_equal(p.noise_seeds, prop.noise_seeds)  # the same batch
    fixed.tell(p, quadratic_return(p.params))
    # same regression, so the fixed step is 0.5 w and the KL step is along the same w
    w_dir = d / np.linalg.norm(d)
    step = fixed.mean() - p.theta
    assert info.gradient_norm == pytest.approx(np.linalg.norm(step) / 0.5, rel=1e-9)
    np.testing.assert_allclose(step / np.linalg.norm(step), w_dir, rtol=1e-9)


def test_small_batch_below_n_plus_one_is_regularised_and_still_ascends() -> None:
    n = 30
    rng = np.random.default_rng(0)
    target = rng.normal(size=n)

    def ret(p: np.ndarray) -> np.ndarray:
        return -np.sum((p - target) ** 2, axis=1)

    expl = param_exploration(0.2, n)
    learner = batch_enac(np.zeros(n), expl, batch_size=8, step_size=1.0, seed=0)
    j0 = float(ret(learner.mean()[None])[0])
    infos = []
    for _ in range(40):
        prop = learner.ask()
        infos.append(learner.tell(prop, ret(prop.params)))
    # M = 8 < n + 1 = 31: the regression is singular (condition number inf), the estimate the
    # minimum-Fisher-norm solution in the <= M - 1 = 7 directions the centred batch spans
    assert all(i.regularised for i in infos)
    assert all(not np.isfinite(i.condition_number) for i in infos)
    assert all(i.critic is not None and i.critic.effective_dof <= 7 for i in infos)
    assert all(np.isfinite(i.gradient_norm) for i in infos)
    # each step ascends within the span of 8 rollouts
    assert float(ret(learner.mean()[None])[0]) > 0.4 * j0


def test_resume_from_state_dict_equals_uninterrupted_bit_for_bit() -> None:
    expl = param_exploration(0.3)

    def make() -> EpisodicNAC:
        return batch_enac(np.zeros(N), expl, batch_size=6, step_size=0.05, seed=11)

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
    expl = param_exploration(0.3)
    a = batch_enac(np.zeros(N), expl, batch_size=5, step_size=0.05, seed=4).ask()
    b = batch_enac(np.zeros(N), expl, batch_size=5, step_size=0.05, seed=4).ask()
    np.testing.assert_array_equal(a.noise_seeds, b.noise_seeds)
    np.testing.assert_array_equal(a.params, b.params)
    # a rollout is regenerated from its seed alone (what replay relies on)
    again = expl.perturb(a.theta, a.noise_seeds[2:3])
    np.testing.assert_array_equal(again.params[0], a.params[2])
    c = batch_enac(np.zeros(N), expl, batch_size=5, step_size=0.05, seed=5).ask()
    assert not np.array_equal(a.noise_seeds, c.noise_seeds)


def test_bad_arguments_and_misuse_raise() -> None:
    expl = param_exploration(0.3)
    with pytest.raises(ConfigError, match="batch_size"):
        batch_enac(np.zeros(N), expl, batch_size=1, step_size=0.1)
    with pytest.raises(ConfigError, match="step_size"):
        batch_enac(np.zeros(N), expl, batch_size=4, step_size=-1.0)
    with pytest.raises(ConfigError, match="step_rule"):
        batch_enac(np.zeros(N), expl, batch_size=4, step_size=0.1, step_rule="adam")
    with pytest.raises(ConfigError, match="ridge"):
        batch_enac(np.zeros(N), expl, batch_size=4, step_size=0.1, ridge=-1.0)
    with pytest.raises(InvalidInputError, match="sigma"):
        param_exploration(0.0)
    with pytest.raises(InvalidInputError, match="task theta"):
        batch_enac(np.zeros(N + 1), expl, batch_size=4, step_size=0.1)
    learner = batch_enac(np.zeros(N), expl, batch_size=4, step_size=0.1)
    p = learner.ask()
    with pytest.raises(InvalidInputError, match="finite"):
        learner.tell(p, np.array([1.0, np.nan, 0.0, 0.0]))
    learner.tell(p, quadratic_return(p.params))
    with pytest.raises(InvalidInputError, match="update 0"):
        learner.tell(p, quadratic_return(p.params))  # the same proposal twice
    state = learner.state_dict()
    other = batch_enac(np.zeros(N), expl, batch_size=5, step_size=0.1)
    with pytest.raises(InvalidInputError, match="batch_size"):
        other.load_state_dict(state)


def test_exact_fisher_sets_the_metric_of_the_kl_step() -> None:
    """The step's KL is measured with the exploration's exact Fisher, Phi^T Phi / s^2."""
    lin = PerStepLinear()
    exact = lin.Phi.T @ lin.Phi / lin.sigma**2  # Fisher of the per-step Gaussian exploration
    y = np.sin(np.linspace(0, 3, lin.K))
    learner = batch_enac(np.zeros(N), lin.exploration, batch_size=6, step_size=0.03, seed=4)
    np.testing.assert_allclose(learner.step_metric(learner.theta), exact, rtol=1e-12)
    prop = learner.ask()
    info = learner.tell(prop, lin.returns(prop, y))
    d = learner.mean() - prop.theta
    assert 0.5 * d @ exact @ d == pytest.approx(0.03, rel=1e-9)
    assert info.kl_step == pytest.approx(0.03, rel=1e-9)
    # the metric comes with the exploration: anything that is not one is refused
    not_gaussian: Any = object()
    with pytest.raises(InvalidInputError, match="GaussianExploration"):
        batch_enac(np.zeros(N), not_gaussian, batch_size=6, step_size=0.1)
    with pytest.raises(InvalidInputError, match="ENACSettings"):
        EpisodicNAC(np.zeros(N), lin.exploration, {"batch_size": 6})  # type: ignore[arg-type]


def _per_step_log_density(
    dmp: DMP, theta: np.ndarray, sigma: float, rollout: DMPRollout
) -> np.ndarray:
    """sum_k log N(qdd_k; mu(s_k; theta), sigma^2) of recorded rollouts (M,), up to a constant:
    the density of the actions (the accelerations) at the states the primitive visited."""
    n = dmp.n_steps()
    q, qd, qdd = rollout.q, rollout.qd, rollout.qdd
    out = np.zeros(q.shape[0])
    for k in range(n):
        mu = dmp.mean_acceleration(theta, q[:, k], qd[:, k], rollout.phase[k])
        out -= 0.5 * np.sum(((qdd[:, k] - mu) / sigma) ** 2, axis=1)
    return out


def test_primitive_exploration_regenerates_noise_and_psi_from_seeds() -> None:
    t = np.linspace(0, 0.5, 251)
    q = np.stack([np.sin(2 * t), t**2, np.cos(t)], axis=1)
    dmp = fit_dmp(t, q, 4, settings=FitSettings(dt_s=0.002))
    theta = dmp.get_params()
    sigma = 30.0
    seeds = np.array([11, 12, 13], dtype=np.int64)
    step = primitive_exploration(dmp, "per_step", sigma)
    p = step.perturb(theta, seeds)
    assert step.kind == "per_step" and p.accel_noise.shape == (3, dmp.n_steps(), 3)
    np.testing.assert_array_equal(p.params, np.broadcast_to(theta, (3, theta.size)))
    # rollout m's noise is default_rng(seed_m)'s standard normals (1, N, D) times sigma
    for m, s in enumerate(seeds):
        z = np.random.default_rng(int(s)).standard_normal((1, dmp.n_steps(), 3))
        np.testing.assert_array_equal(p.accel_noise[m], z[0] * sigma)
    # psi = sum_k J_k^T eps_k / sigma^2 with the DMP's own acceleration Jacobian
    jac = dmp.acceleration_jacobian()
    psi = np.einsum("kdn,mkd->mn", jac, p.accel_noise / sigma**2)
    np.testing.assert_allclose(p.psi, psi, rtol=1e-12, atol=1e-12 * np.abs(psi).max())
    again = step.perturb(theta, seeds[1:2])  # one rollout alone, from its seed: bit-identical
    np.testing.assert_array_equal(again.accel_noise[0], p.accel_noise[1])
    np.testing.assert_array_equal(again.psi[0], p.psi[1])
    fisher = np.einsum("kdn,kdm->nm", jac, jac) / sigma**2
    np.testing.assert_allclose(step.fisher(theta), fisher, rtol=1e-12)
    # psi is grad_theta of the density of the recorded actions at the recorded states:
    # central differences (exact for a quadratic, up to rounding) of the Gaussian log density
    r = dmp.rollout(theta, p.accel_noise[:2])
    h = 1e-3

    def logp(th: np.ndarray) -> np.ndarray:
        return _per_step_log_density(dmp, th, sigma, r)

    fd = fd_at(logp, theta, h)
    np.testing.assert_allclose(fd, p.psi[:2], rtol=1e-6, atol=1e-6 * np.abs(p.psi[:2]).max())
    # the closed-form log_prob at another theta is that density (the same actions' likelihood)
    theta2 = theta + 0.05 * np.random.default_rng(0).standard_normal(theta.size)
    stats = p.stats.take(np.arange(2))
    np.testing.assert_allclose(
        step.log_prob(theta2, stats) - step.log_prob(theta, stats),
        logp(theta2) - logp(theta),
        rtol=1e-7,
    )
    np.testing.assert_allclose(step.score(theta2, stats), fd_at(logp, theta2, h), rtol=1e-6)
    par = primitive_exploration(dmp, "parameter", 0.1)
    pp = par.perturb(theta, seeds)
    assert par.kind == "parameter" and pp.accel_noise is None
    np.testing.assert_allclose(pp.psi, (pp.params - theta) / 0.1**2, rtol=1e-12)
    np.testing.assert_allclose(par.fisher(theta), np.eye(theta.size) / 0.1**2)


def fd_at(f: Any, theta: np.ndarray, h: float) -> np.ndarray:
    """(M, n) central differences of f: (n,) -> (M,) at theta."""
    return np.stack(
        [(f(theta + h * e) - f(theta - h * e)) / (2 * h) for e in np.eye(theta.size)], axis=1
    )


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
    expl = primitive_exploration(dmp, "per_step", sigma, duration_sigma0=sd)
    assert expl.timed and expl.n_params == dmp.n_params + 1
    theta = np.append(dmp.get_params(), 0.2)
    seeds = np.arange(6000, dtype=np.int64)
    p = expl.perturb(theta, seeds)
    eps_s = p.params[:, -1] - 0.2
    np.testing.assert_allclose(p.psi[:, -1], eps_s / sd**2)
    # psi_w of rollout m equals the per-step psi on the primitive at its own duration tau_m
    for m in (0, 1):
        k = np.exp(p.params[m, -1])
        scaled = dmp.replace(duration_s=dmp.duration_s * k, dt_s=dmp.dt_s * k)
        jac = scaled.acceleration_jacobian()
        ref = np.einsum("kdn,kd->n", jac, p.accel_noise[m] / sigma**2)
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


@pytest.mark.parametrize("kind,sigma0", [("per_step", 30.0), ("parameter", 0.1)])
@pytest.mark.parametrize("duration_sigma0", [None, 0.1])
def test_learned_sigma_score_is_grad_log_prob_and_fisher_its_covariance(
    kind: str, sigma0: float, duration_sigma0: float | None
) -> None:
    """With the log sigmas in theta: psi is the gradient of the closed-form log likelihood
    (central differences, at a theta the rollouts were not drawn from), the per-step scores sum
    to psi, and the exact Fisher (rho block 2 N_g) is the covariance of psi (Monte Carlo)."""
    dmp = _small_dmp()
    expl = primitive_exploration(
        dmp,
        kind,  # type: ignore[arg-type]
        sigma0,
        duration_sigma0=duration_sigma0,
        learn_sigma=True,
    )
    task0 = np.append(dmp.get_params(), [0.1] if duration_sigma0 else [])
    theta = expl.initial_theta(task0)
    n_rho = dmp.n_dofs + int(duration_sigma0 is not None)
    assert theta.size == task0.size + n_rho
    np.testing.assert_allclose(np.exp(theta[-n_rho:][: dmp.n_dofs]), sigma0)
    p = expl.perturb(theta, np.arange(4000, dtype=np.int64))
    np.testing.assert_allclose(expl.step_scores(theta, p).sum(axis=1), p.psi, rtol=1e-10, atol=1e-9)
    F = expl.fisher(theta)
    counts = dmp.n_steps() if kind == "per_step" else dmp.n_basis  # N_g per joint
    rho = np.arange(task0.size, task0.size + dmp.n_dofs)
    np.testing.assert_allclose(np.diag(F)[rho], 2.0 * counts)
    emp = p.psi.T @ p.psi / 4000
    assert np.max(np.abs(emp - F) / np.sqrt(np.outer(np.diag(F), np.diag(F)))) < 0.1
    theta2 = theta + 0.01 * np.random.default_rng(1).standard_normal(theta.size)
    stats = p.stats.take(np.arange(3))
    fd = fd_at(lambda th: expl.log_prob(th, stats), theta2, 1e-5)
    np.testing.assert_allclose(
        expl.score(theta2, stats), fd, rtol=1e-6, atol=1e-7 * np.abs(fd).max()
    )
