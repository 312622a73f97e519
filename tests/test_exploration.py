"""Gaussian exploration of a primitive (per step and per parameter, fixed or learned sigmas):
psi, the per-step scores, the exact Fisher and the closed-form reuse, against mathematics (finite
differences of the direct density of the recorded actions, Monte Carlo, closed forms)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nac_robot.errors import ConfigError, InvalidInputError
from nac_robot.estimators.fisher_ridge import enac_fisher_ridge
from nac_robot.policies.exploration import (
    ExplorationSettings,
    GaussianExploration,
    primitive_exploration,
)
from nac_robot.primitives import DMP
from nac_robot.primitives.timing import timed_primitive

DMP_2D = DMP(n_dofs=2, n_basis=3, duration_s=0.3, dt_s=0.01, start=[0.0, 0.1], goal=[1.0, -0.5])
SIGMA = {"per_step": np.array([5.0, 2.0]), "parameter": np.array([0.3, 0.5])}
CASES = [(k, d) for k in ("per_step", "parameter") for d in (None, 0.1)]


def _make(kind: str, duration_sigma: float | None, learn_sigma: bool = True, dmp: DMP = DMP_2D):
    ex = primitive_exploration(
        dmp, kind, SIGMA[kind], duration_sigma0=duration_sigma, learn_sigma=learn_sigma
    )
    t0 = dmp.get_params()
    if duration_sigma is not None:
        t0 = np.append(t0, 0.05)
    return ex, t0, ex.initial_theta(t0)


def _direct_log_pi(dmp: DMP, w: np.ndarray, sigma: np.ndarray, r) -> np.ndarray:
    """``(M, N)`` the Gaussian log density of the recorded accelerations ``r.qdd[:, k]`` (the
    actions) around the mean acceleration of ``w`` at the recorded states ``(r.q, r.qd)[:, k]``:
    the definition of the per-step policy."""
    n = dmp.n_steps()
    assert dmp.alpha_x is not None
    phase = np.exp(-dmp.alpha_x * np.arange(n) * dmp.dt_s / dmp.duration_s)
    const = -np.sum(np.log(sigma)) - 0.5 * dmp.n_dofs * math.log(2 * math.pi)
    out = np.empty((r.q.shape[0], n))
    for k in range(n):
        mu = dmp.mean_acceleration(w, r.q[:, k], r.qd[:, k], phase[k])
        out[:, k] = const - 0.5 * np.sum(((r.qdd[:, k] - mu) / sigma) ** 2, axis=1)
    return out


def _fd(f, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of a vector-valued ``f(x) -> (...)``, giving ``(..., n)``."""
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("learn_goal", [True, False])
def test_per_step_scores_are_the_gradients_of_the_direct_density(learn_goal):
    """Per step: ``J_k^T eps_k / sigma^2`` (and ``eps_k^2 / sigma^2 - 1`` for a joint's log
    sigma) equals the finite difference of the Gaussian density of the recorded action around the
    mean acceleration at the recorded state; psi is their sum over the steps."""
    dmp = DMP_2D.replace(learn_goal=learn_goal)
    ex, _, theta = _make("per_step", None, dmp=dmp)
    theta = theta + 0.1 * np.random.default_rng(0).standard_normal(theta.size)
    pert = ex.perturb(theta, np.arange(3))
    w, _, sigma, _ = ex.split(theta)
    r = dmp.rollout(pert.params, pert.accel_noise)
    scores = ex.step_scores(theta, pert)  # (M, N, n)
    assert scores.shape == (3, dmp.n_steps(), ex.n_params)
    fd_w = _fd(lambda x: _direct_log_pi(dmp, x, sigma, r), w)  # states held fixed
    np.testing.assert_allclose(scores[:, :, : ex.n_w], fd_w, rtol=1e-6, atol=1e-6)
    fd_rho = _fd(lambda rho: _direct_log_pi(dmp, w, np.exp(rho), r), np.log(sigma))
    np.testing.assert_allclose(scores[:, :, ex.n_w :], fd_rho, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(scores.sum(axis=1), pert.psi, rtol=1e-10, atol=1e-10)
    # the recorded actions are the mean's plus exactly the noise drawn
    lp = _direct_log_pi(dmp, w, sigma, r)
    ref = -0.5 * np.sum((pert.accel_noise / sigma) ** 2, -1) - np.log(sigma).sum()
    np.testing.assert_allclose(lp, ref - np.log(2 * np.pi), rtol=1e-10)


def test_parameter_scores_sit_at_the_first_step():
    """Per parameter the whole psi is drawn once: GPOMDP's per-step scores are psi at step 0,
    and psi is ``eps / sigma^2`` (the gradient of ``log N(theta_m; w, sigma^2)``)."""
    ex, t0, theta = _make("parameter", None, learn_sigma=False)
    pert = ex.perturb(theta, np.arange(5))
    scores = ex.step_scores(theta, pert)
    assert scores.shape == (5, 1, ex.n_params)
    np.testing.assert_array_equal(scores[:, 0], pert.psi)
    eps = pert.params - t0
    inv_var = np.repeat(1.0 / SIGMA["parameter"] ** 2, DMP_2D.n_basis)
    np.testing.assert_allclose(pert.psi, eps * inv_var, rtol=1e-12)
    # each rollout is the noise-free primitive with its perturbed parameters
    assert pert.accel_noise is None


@pytest.mark.parametrize(("kind", "duration_sigma"), CASES)
def test_psi_is_the_gradient_of_the_log_likelihood_at_any_theta(kind, duration_sigma):
    """psi of a rollout re-evaluated at theta' (not the theta it was drawn at) equals the finite
    difference of its closed-form log-likelihood at theta'."""
    ex, _, theta = _make(kind, duration_sigma)
    stats = ex.perturb(theta, np.arange(6)).stats
    theta2 = theta + 0.05 * np.random.default_rng(1).standard_normal(theta.size)
    psi = ex.score(theta2, stats)
    fd = _fd(lambda x: ex.log_prob(x, stats), theta2)
    np.testing.assert_allclose(psi, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize("duration_sigma", [None, 0.1])
def test_closed_form_log_likelihood_equals_the_direct_one_of_the_recorded_rollouts(duration_sigma):
    """Per step: the closed form q_g(w') equals re-evaluating the Gaussian density of the recorded
    accelerations around the mean acceleration of w' at the recorded states."""
    ex, _, theta = _make("per_step", duration_sigma)
    pert = ex.perturb(theta, np.arange(4))
    theta2 = theta + 0.1 * np.random.default_rng(2).standard_normal(theta.size)
    w2, s2, sig2, sd2 = ex.split(theta2)
    direct = []
    for m in range(4):
        d_m = (
            timed_primitive(DMP_2D, pert.params[m])
            if duration_sigma
            else DMP_2D.with_params(pert.params[m])
        )
        r = d_m.rollout(None, pert.accel_noise[m : m + 1])
        direct.append(_direct_log_pi(d_m, w2, sig2, r).sum())
    closed = ex.log_prob(theta2, pert.stats)
    if duration_sigma:
        closed = closed + math.log(sd2) + 0.5 * (pert.stats.s - s2) ** 2 / sd2**2
    offset = np.array(direct) - closed  # the Gaussian's 2 pi constant only
    np.testing.assert_allclose(offset, offset[0], atol=1e-8)
    n, d = ex.jacobian.shape[:2]
    np.testing.assert_allclose(offset[0], -0.5 * n * d * math.log(2 * math.pi), rtol=1e-10)


@pytest.mark.parametrize(("kind", "duration_sigma"), CASES)
def test_fisher_block_structure_and_closed_form(kind, duration_sigma):
    """The exact Fisher against E[psi psi^T] by Monte Carlo (60 000 rollouts: ~1 % error), with
    E[psi] = 0, and its sigma block against the closed form 2 N_g (per joint) and 2 (duration)."""
    ex, _, theta = _make(kind, duration_sigma)
    f = ex.fisher(theta)
    psi = ex.perturb(theta, np.arange(60_000)).psi
    scale = np.sqrt(np.diag(f))
    assert np.all(np.abs(psi.mean(0)) / scale < 5.0 / np.sqrt(psi.shape[0]))
    f_mc = psi.T @ psi / psi.shape[0]
    assert np.max(np.abs(f - f_mc) / np.outer(scale, scale)) < 0.04
    n_groups = ex.n_groups
    k = ex.n_task
    np.testing.assert_allclose(np.diag(f)[k : k + n_groups], 2.0 * ex.noise_counts)
    if duration_sigma:
        assert f[-1, -1] == 2.0
        assert f[k - 1, k - 1] == pytest.approx(1.0 / duration_sigma**2)
    off = f.copy()
    off[: ex.n_w, : ex.n_w] = 0.0
    np.fill_diagonal(off, 0.0)
    assert not np.any(off)  # weights, time scale and the log sigmas are uncoupled


def test_per_step_fisher_is_the_jacobians_gram_by_finite_differences():
    """F_ww = sum_k J_k^T diag(sigma^-2) J_k (= -E[Hessian of log pi]), with J_k, the Jacobian of
    the mean acceleration, by finite differences (it is the same at any state)."""
    ex = primitive_exploration(DMP_2D, "per_step", 3.0)
    theta = DMP_2D.get_params()
    r = DMP_2D.rollout(theta)
    n = DMP_2D.n_steps()
    assert DMP_2D.alpha_x is not None
    x = np.exp(-DMP_2D.alpha_x * np.arange(n) * DMP_2D.dt_s / DMP_2D.duration_s)

    def mean_accel(k):
        return lambda th: DMP_2D.mean_acceleration(th, r.q[:1, k], r.qd[:1, k], x[k])[0]

    jac = np.stack([_fd(mean_accel(k), theta, 1e-5) for k in range(n)])
    np.testing.assert_allclose(np.einsum("kdn,kdm->nm", jac, jac) / 9.0, ex.fisher(theta), 1e-6)


def test_draws_are_reproducible_from_the_seeds_alone():
    """A rollout is a pure function of (theta, its seed): the same seed in another batch, or the
    noise given back to from_noise, gives it bit for bit."""
    for kind in ("per_step", "parameter"):
        ex, _, theta = _make(kind, 0.1)
        a = ex.perturb(theta, np.array([3, 7, 11]))
        b = ex.perturb(theta, np.array([11, 3]))
        np.testing.assert_array_equal(a.params[[2, 0]], b.params)
        np.testing.assert_array_equal(a.psi[[2, 0]], b.psi)
        noise = a.accel_noise if kind == "per_step" else a.params[:, : ex.n_w] - theta[: ex.n_w]
        again = ex.from_noise(theta, noise, a.params[:, ex.n_w] - theta[ex.n_w])
        np.testing.assert_allclose(again.psi, a.psi, rtol=1e-12, atol=1e-12)


def test_mirrored_seeds_come_in_pairs_of_opposite_noise():
    ex = primitive_exploration(DMP_2D, "parameter", 0.3, mirrored=True)
    theta = DMP_2D.get_params()
    seeds = ex.draw_seeds(np.random.default_rng(0), 6)
    pert = ex.perturb(theta, seeds)
    eps = pert.params - theta
    np.testing.assert_array_equal(eps[0::2], -eps[1::2])
    with pytest.raises(InvalidInputError, match="even"):
        ex.draw_seeds(np.random.default_rng(0), 5)


def test_parameter_noise_has_its_standard_deviations():
    std = np.linspace(0.1, 1.0, DMP_2D.n_params)
    ex = GaussianExploration(
        kind="parameter", groups=tuple((i,) for i in range(std.size)), sigma0=std, learn_sigma=False
    )
    theta = np.zeros(std.size)
    eps = ex.perturb(theta, np.arange(40_000)).params
    np.testing.assert_allclose(eps.std(axis=0), std, rtol=0.03)
    np.testing.assert_allclose(ex.fisher(theta), np.diag(1 / std**2))


def test_sigma_gradient_sign_on_a_noise_cost():
    """For the return R = -||eps||^2 (pure cost of exploring), the natural gradient w.r.t. the
    log sigma of group g is exactly -sigma_g^2 (E[R psi_rho] = -2 N_g sigma_g^2, F = 2 N_g) and
    0 w.r.t. the mean; the regression of Eq. 12 recovers it."""
    ex, _, theta = _make("parameter", None)
    pert = ex.perturb(theta, np.arange(4000))
    eps = pert.params - DMP_2D.get_params()
    returns = -np.sum(eps**2, axis=1)
    w = enac_fisher_ridge(pert.psi, returns, ex.fisher(theta)).w
    np.testing.assert_allclose(w[ex.n_task :], -(SIGMA["parameter"] ** 2), rtol=0.1)
    assert np.max(np.abs(w[: ex.n_task])) < 0.05 * SIGMA["parameter"].min() ** 2 / 0.3


def test_bad_inputs_are_reported():
    with pytest.raises(InvalidInputError, match="kind"):
        GaussianExploration(kind="other", n_w=3)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="Jacobian"):
        GaussianExploration(kind="per_step")
    with pytest.raises(InvalidInputError, match="partition"):
        GaussianExploration(kind="parameter", n_w=3, groups=((0, 1),))
    with pytest.raises(InvalidInputError, match="sigma0"):
        GaussianExploration(kind="parameter", n_w=3, sigma0=-1.0)
    ex, _, theta = _make("parameter", None)
    with pytest.raises(InvalidInputError, match="shape"):
        ex.fisher(theta[:-1])
    with pytest.raises(InvalidInputError, match="noise must be"):
        ex.from_noise(theta, np.zeros((2, 3)))
    with pytest.raises(ConfigError, match="accel_sigma_radps2"):
        ExplorationSettings(accel_sigma_radps2=0.0)
    with pytest.raises(ConfigError, match="exploration"):
        ExplorationSettings(exploration="sideways")  # type: ignore[arg-type]
