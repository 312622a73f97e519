"""The weighted eNAC regression with a Fisher ridge: covariance under reparameterisation (Theorem 1
kept), its limits, and the importance weights against their definition."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.estimators.estimate import solve_regression
from nac_robot.estimators.fisher_ridge import enac_fisher_ridge, fisher_angle_deg
from nac_robot.estimators.importance import (
    effective_sample_size,
    mixture_log_weights,
    normalised_weights,
    truncated_log_weights,
)


def _problem(m: int, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    fisher = a @ a.T + 0.5 * np.eye(n)
    # psi ~ N(0, F): the on-policy distribution of the scores
    psi = rng.standard_normal((m, n)) @ np.linalg.cholesky(fisher).T
    w_true = rng.standard_normal(n)
    returns = psi @ w_true + 3.0 + 0.3 * rng.standard_normal(m)
    weights = rng.uniform(0.2, 2.0, m)
    return psi, returns, fisher, weights, w_true


@pytest.mark.parametrize(("m", "n"), [(40, 8), (5, 8)])  # determined and under-determined
@pytest.mark.parametrize("ridge", [0.0, 0.3, 10.0])
def test_step_is_covariant_under_linear_reparameterisation(m, n, ridge):
    """theta = C phi: psi_phi = C^T psi, F_phi = C^T F C. The Fisher-ridge estimate satisfies
    w_phi = C^-1 w_theta (the same step in theta), for every lambda and also when M < n."""
    psi, returns, fisher, weights, _ = _problem(m, n)
    c = np.random.default_rng(5).standard_normal((n, n)) + 3 * np.eye(n)
    est = enac_fisher_ridge(psi, returns, fisher, ridge=ridge, weights=weights)
    est_phi = enac_fisher_ridge(psi @ c, returns, c.T @ fisher @ c, ridge=ridge, weights=weights)
    np.testing.assert_allclose(c @ est_phi.w, est.w, rtol=1e-7, atol=1e-9 * np.abs(est.w).max())
    assert est_phi.J == pytest.approx(est.J, rel=1e-9)


def test_the_plain_ridge_is_not_covariant():
    """The equilibrated ridge of solve_regression changes the step under the same
    reparameterisation (what the Fisher ridge fixes)."""
    psi, returns, fisher, _, _ = _problem(5, 8)
    c = np.random.default_rng(5).standard_normal((8, 8)) + 3 * np.eye(8)

    def plain(p: np.ndarray) -> np.ndarray:
        phi = np.hstack([p, np.ones((5, 1))])
        mask = np.r_[np.ones(8, bool), False]
        return solve_regression(phi.T @ phi / 5, phi.T @ returns / 5, 1e-6, mask).x[:8]

    w, w_phi = plain(psi), plain(psi @ c)
    assert fisher_angle_deg(c @ w_phi, w, fisher) > 5.0


def test_unweighted_determined_regression_is_ordinary_enac():
    """lambda = 0, equal weights, M > n: least squares on [psi, 1] (Eq. 12)."""
    psi, returns, fisher, _, _ = _problem(40, 8)
    est = enac_fisher_ridge(psi, returns, fisher)
    phi = np.hstack([psi, np.ones((40, 1))])
    ref, *_ = np.linalg.lstsq(phi, returns, rcond=None)
    np.testing.assert_allclose(est.w, ref[:8], rtol=1e-9)
    assert est.J == pytest.approx(ref[8], rel=1e-9)
    assert est.effective_dof == 8


def test_weighted_regression_equals_weighted_least_squares():
    psi, returns, fisher, weights, _ = _problem(30, 6)
    est = enac_fisher_ridge(psi, returns, fisher, weights=weights)
    phi = np.hstack([psi, np.ones((30, 1))]) * np.sqrt(weights)[:, None]
    ref, *_ = np.linalg.lstsq(phi, returns * np.sqrt(weights), rcond=None)
    np.testing.assert_allclose(est.w, ref[:6], rtol=1e-9)


def test_large_ridge_tends_to_inverse_fisher_times_vanilla_gradient():
    """lambda -> inf: lambda w -> F^-1 Cov(psi, R), the likelihood-ratio (NES) natural gradient."""
    psi, returns, fisher, _, _ = _problem(5, 8)
    lam = 1e8
    est = enac_fisher_ridge(psi, returns, fisher, ridge=lam)
    g = (psi - psi.mean(0)).T @ (returns - returns.mean()) / 5
    np.testing.assert_allclose(lam * est.w, np.linalg.solve(fisher, g), rtol=1e-6)


def test_zero_ridge_under_determined_is_minimum_fisher_norm():
    """M < n, lambda = 0: among all exact fits the solution has the least w^T F w."""
    psi, returns, fisher, _, _ = _problem(5, 8)
    est = enac_fisher_ridge(psi, returns, fisher)
    d = psi - psi.mean(0)
    np.testing.assert_allclose(d @ est.w, returns - returns.mean(), atol=1e-8)
    # any other exact fit (w + a null-space direction of d) has a larger Fisher norm
    null = np.linalg.svd(d)[2][5:]
    for v in null:
        other = est.w + 0.1 * v
        assert other @ fisher @ other > est.w @ fisher @ est.w


def test_fisher_angle():
    f = np.diag([1.0, 4.0])
    assert fisher_angle_deg(np.array([1.0, 0]), np.array([0, 1.0]), f) == pytest.approx(90.0)
    # (1, 0) and (1, 0.5): cos = 1 / sqrt(1 + 1) in the metric diag(1, 4)
    assert fisher_angle_deg(np.array([1.0, 0]), np.array([1.0, 0.5]), f) == pytest.approx(45.0)
    assert math.isnan(fisher_angle_deg(np.zeros(2), np.ones(2), f))


def test_mixture_weights_against_their_definition_and_ess():
    rng = np.random.default_rng(0)
    lt = rng.standard_normal(6)
    ls = rng.standard_normal((6, 2))
    counts = np.array([4, 2])
    lw = mixture_log_weights(lt, ls, counts)
    ref = np.exp(lt) / (np.exp(ls) @ (counts / 6))
    np.testing.assert_allclose(np.exp(lw), ref, rtol=1e-12)
    w = normalised_weights(lw)
    assert effective_sample_size(lw) == pytest.approx(1.0 / np.sum(w**2))
    assert effective_sample_size(np.zeros(7)) == pytest.approx(7.0)
    capped = normalised_weights(truncated_log_weights(np.r_[5.0, np.zeros(8)], 3.0))
    assert capped[0] <= 3.0 / 9 * (1 + 1e-12) or np.isclose(capped[0], capped.max())


def test_ess_of_a_shifted_gaussian_is_exp_minus_two_kl():
    """One-dimensional check of the rule ESS/N ~ exp(-2 KL): samples of N(0, 1) reweighted to
    N(d, 1) (KL = d^2 / 2) have ESS/N -> exp(-d^2)."""
    rng = np.random.default_rng(1)
    x = rng.standard_normal(400_000)
    for d in (0.3, 0.7):
        lw = -0.5 * (x - d) ** 2 + 0.5 * x**2
        assert effective_sample_size(lw) / x.size == pytest.approx(math.exp(-(d**2)), rel=0.02)


def test_bad_inputs():
    psi, returns, fisher, _, _ = _problem(5, 3)
    with pytest.raises(InvalidInputError, match="positive definite"):
        enac_fisher_ridge(psi, returns, -fisher)
    with pytest.raises(InvalidInputError, match="ridge"):
        enac_fisher_ridge(psi, returns, fisher, ridge=-1.0)
    with pytest.raises(InvalidInputError, match="weights"):
        enac_fisher_ridge(psi, returns, fisher, weights=np.zeros(5))
    with pytest.raises(InvalidInputError, match="sum to M"):
        mixture_log_weights(np.zeros(3), np.zeros((3, 2)), np.array([1, 1]))
