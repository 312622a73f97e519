"""Learned Gaussian exploration: psi, the exact Fisher and the closed-form reuse, against
mathematics (finite differences, Monte Carlo, the direct log-likelihood of recorded rollouts)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.policies.exploration import PrimitiveExploration
from nac_robot.policies.learned_exploration import (
    LearnedGaussianExploration,
    primitive_exploration,
)
from nac_robot.policies.primitive import ParameterExplorationPolicy, StepExplorationPolicy
from nac_robot.primitives import DMP
from nac_robot.primitives.timing import timed_primitive

DMP_2D = DMP(n_dofs=2, n_basis=3, duration_s=0.3, dt_s=0.01, start=[0.0, 0.1], goal=[1.0, -0.5])
SIGMA = {"per_step": np.array([5.0, 2.0]), "parameter": np.array([0.3, 0.5])}
CASES = [(k, d) for k in ("per_step", "parameter") for d in (None, 0.1)]


def _make(kind: str, duration_sigma: float | None, learn_sigma: bool = True):
    ex = primitive_exploration(
        DMP_2D, kind, SIGMA[kind], duration_sigma0=duration_sigma, learn_sigma=learn_sigma
    )
    t0 = DMP_2D.get_params()
    if duration_sigma is not None:
        t0 = np.append(t0, 0.05)
    return ex, t0, ex.initial_theta(t0)


@pytest.mark.parametrize(("kind", "duration_sigma"), CASES)
def test_psi_is_the_gradient_of_the_log_likelihood_at_any_theta(kind, duration_sigma):
    """psi of a rollout re-evaluated at theta' (not the theta it was drawn at) equals the finite
    difference of its closed-form log-likelihood at theta'."""
    ex, _, theta = _make(kind, duration_sigma)
    stats = ex.perturb(theta, np.arange(6)).stats
    theta2 = theta + 0.05 * np.random.default_rng(1).standard_normal(theta.size)
    psi = ex.score(theta2, stats)
    h = 1e-6
    fd = np.empty_like(psi)
    for i in range(theta.size):
        e = np.zeros(theta.size)
        e[i] = h
        fd[:, i] = (ex.log_prob(theta2 + e, stats) - ex.log_prob(theta2 - e, stats)) / (2 * h)
    np.testing.assert_allclose(psi, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize(("kind", "duration_sigma"), CASES)
def test_draws_equal_the_fixed_sigma_exploration(kind, duration_sigma):
    """At sigma0 the rollouts and their weight-psi are those of PrimitiveExploration (same seeds,
    same draws; sigma = exp(log sigma0) may differ from sigma0 in the last bit)."""
    ex, t0, theta = _make(kind, duration_sigma)
    pol = (
        StepExplorationPolicy(DMP_2D, SIGMA[kind])
        if kind == "per_step"
        else ParameterExplorationPolicy(DMP_2D, np.repeat(SIGMA[kind], 3))
    )
    old = PrimitiveExploration(pol, duration_sigma).perturb(t0, np.arange(5))
    new = ex.perturb(theta, np.arange(5))
    np.testing.assert_allclose(old.params, new.params, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(old.psi, new.psi[:, : t0.size], rtol=1e-12, atol=1e-12)
    if kind == "per_step":
        np.testing.assert_allclose(old.accel_noise, new.accel_noise, rtol=1e-14)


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
        pol = StepExplorationPolicy(d_m, sig2)
        direct.append(pol.log_prob(w2, r.q, r.qd, r.qdd).sum())
    closed = ex.log_prob(theta2, pert.stats)
    if duration_sigma:
        closed = closed + math.log(sd2) + 0.5 * (pert.stats.s - s2) ** 2 / sd2**2
    offset = np.array(direct) - closed  # the Gaussian's 2 pi constant only
    np.testing.assert_allclose(offset, offset[0], atol=1e-8)
    n, d = ex.jacobian.shape[:2]
    np.testing.assert_allclose(offset[0], -0.5 * n * d * math.log(2 * math.pi), rtol=1e-10)


@pytest.mark.parametrize(("kind", "duration_sigma"), CASES)
def test_fisher_block_structure_and_closed_form(kind, duration_sigma):
    """The exact Fisher against E[psi psi^T] by Monte Carlo (60 000 rollouts: ~1 % error), and
    its sigma block against the closed form 2 N_g (per joint) and 2 (duration)."""
    ex, _, theta = _make(kind, duration_sigma)
    f = ex.fisher(theta)
    psi = ex.perturb(theta, np.arange(60_000)).psi
    f_mc = psi.T @ psi / psi.shape[0]
    scale = np.sqrt(np.outer(np.diag(f), np.diag(f)))
    assert np.max(np.abs(f - f_mc) / scale) < 0.04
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


def test_sigma_gradient_sign_on_a_noise_cost():
    """For the return R = -||eps||^2 (pure cost of exploring), the natural gradient w.r.t. the
    log sigma of group g is exactly -sigma_g^2 (E[R psi_rho] = -2 N_g sigma_g^2, F = 2 N_g) and
    0 w.r.t. the mean; the regression of Eq. 12 recovers it."""
    ex, _, theta = _make("parameter", None)
    pert = ex.perturb(theta, np.arange(4000))
    eps = pert.params - DMP_2D.get_params()
    returns = -np.sum(eps**2, axis=1)
    from nac_robot.estimators.fisher_ridge import enac_fisher_ridge  # noqa: PLC0415

    w = enac_fisher_ridge(pert.psi, returns, ex.fisher(theta)).w
    np.testing.assert_allclose(w[ex.n_task :], -(SIGMA["parameter"] ** 2), rtol=0.1)
    assert np.max(np.abs(w[: ex.n_task])) < 0.05 * SIGMA["parameter"].min() ** 2 / 0.3


def test_bad_inputs_are_reported():
    with pytest.raises(InvalidInputError, match="kind"):
        LearnedGaussianExploration(kind="other", n_w=3)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="Jacobian"):
        LearnedGaussianExploration(kind="per_step")
    with pytest.raises(InvalidInputError, match="partition"):
        LearnedGaussianExploration(kind="parameter", n_w=3, groups=((0, 1),))
    with pytest.raises(InvalidInputError, match="sigma0"):
        LearnedGaussianExploration(kind="parameter", n_w=3, sigma0=-1.0)
    ex, _, theta = _make("parameter", None)
    with pytest.raises(InvalidInputError, match="shape"):
        ex.fisher(theta[:-1])
