"""DMPs against their closed forms, their demonstrations and other libraries' failure cases."""

from __future__ import annotations

import numpy as np
import pytest

from nac_robot.errors import CheckpointError, ConfigError, InvalidInputError
from nac_robot.primitives import (
    DMP,
    FitSettings,
    basis_centres_widths,
    derivatives,
    fit_dmp,
    phase_closed_form,
    rollout_together,
    timed_primitive,
)


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _demo(duration_s: float = 1.5, n: int = 751) -> tuple[np.ndarray, np.ndarray]:
    """A 3-DOF demonstration that starts and ends at rest; DOF 0 returns to its start."""
    t = np.linspace(0.0, duration_s, n)
    s = t / duration_s
    q = np.stack(
        [
            0.8 * np.sin(np.pi * s) ** 2,  # start == goal
            1.2 * _min_jerk(s) - 0.5 * np.sin(2 * np.pi * s) ** 2,
            -_min_jerk(s) + 0.3 * np.sin(3 * np.pi * s) * np.sin(np.pi * s) ** 2,
        ],
        axis=1,
    )
    return t, q


def _rms_over_range(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean((a - b) ** 2, axis=0)) / np.ptp(b, axis=0)


# ---------------------------------------------------------------- phase and basis
def test_phase_matches_closed_form_and_its_ode():
    dmp = DMP(n_dofs=1, n_basis=5, duration_s=0.8, dt_s=0.001)
    for tau in (0.8, 2.0):
        r = dmp.rollout(duration_s=tau, horizon_s=1.5 * tau)
        np.testing.assert_allclose(r.phase, np.exp(-dmp.alpha_x * r.t_s / tau), rtol=1e-12)
        # tau * dx/dt = -alpha_x * x, checked by central differences (O(dt^2))
        dxdt = (r.phase[2:] - r.phase[:-2]) / (2 * dmp.dt_s)
        np.testing.assert_allclose(tau * dxdt, -dmp.alpha_x * r.phase[1:-1], rtol=1e-5)
    # default alpha_x puts the phase at 0.01 at t = tau
    assert phase_closed_form(np.array([0.8]), 0.8, dmp.alpha_x)[0] == pytest.approx(0.01)


def test_basis_is_normalised_and_gated_by_the_phase():
    dmp = DMP(n_dofs=1, n_basis=8, duration_s=1.0, dt_s=0.01)
    x = np.exp(-dmp.alpha_x * np.linspace(0, 3, 300))
    phi = dmp.basis(x)
    np.testing.assert_allclose(phi.sum(axis=1), x, rtol=1e-12)  # sum_i psi_i/sum psi = 1, times x
    assert np.all(phi >= 0) and np.all(np.isfinite(phi))
    # far beyond the last centre every Gaussian underflows: still finite (log-sum-exp)
    assert np.all(np.isfinite(dmp.basis(np.array([1e-300, 0.0]))))
    c, h = basis_centres_widths(8, dmp.alpha_x)
    # neighbours cross at half height
    np.testing.assert_allclose(np.exp(-h[:-1] * ((c[:-1] - c[1:]) / 2) ** 2), 0.5)


# ---------------------------------------------------------------- goal convergence
def test_reaches_the_goal_for_any_weights():
    rng = np.random.default_rng(0)
    dmp = DMP(n_dofs=2, n_basis=10, duration_s=1.0, dt_s=0.002, start=[0.3, -1.0], goal=[1.2, 0.5])
    params = rng.normal(0.0, 2.0, size=(4, dmp.n_params))
    r = dmp.rollout(params, horizon_s=3.0)
    np.testing.assert_allclose(r.q[:, -1], np.broadcast_to(dmp.goal, (4, 2)), atol=1e-4)
    np.testing.assert_allclose(r.qd[:, -1], 0.0, atol=1e-3)
    # starts at rest with zero acceleration (the goal term cancels the spring's pull)
    np.testing.assert_allclose(r.qd[:, 0], 0.0)
    np.testing.assert_allclose(
        r.qdd[:, 0], dmp.mean_acceleration(params, r.q[:, 0], 0 * r.q[:, 0], 1.0)
    )


def test_zero_weights_is_a_critically_damped_step_without_overshoot():
    dmp = DMP(n_dofs=1, n_basis=5, duration_s=1.0, dt_s=0.001, start=[0.0], goal=[1.0])
    r = dmp.rollout(horizon_s=2.0)
    q = r.q[0, :, 0]
    assert np.all(np.diff(q) >= -1e-12)  # monotone
    assert q.max() <= 1.0 + 1e-9  # no overshoot
    assert q[-1] == pytest.approx(1.0, abs=1e-3)


# ---------------------------------------------------------------- imitation
def test_fit_reproduces_a_demonstration_below_one_percent_of_its_range():
    t, q = _demo()
    dmp = fit_dmp(t, q, n_basis=20)
    assert dmp.duration_s == pytest.approx(1.5) and dmp.dt_s == pytest.approx(0.002)
    np.testing.assert_allclose(dmp.start, q[0])
    np.testing.assert_allclose(dmp.goal, q[-1])
    r = dmp.rollout()
    assert r.q.shape == (1, 751, 3)
    err = _rms_over_range(r.q[0], q)
    assert np.all(err < 0.01), err
    assert np.all(err < 0.003), err  # what we actually get is ~0.1%


def test_fit_is_robust_to_measurement_noise_and_nonuniform_sampling():
    t, q = _demo()
    rng = np.random.default_rng(1)
    noisy = q + rng.normal(0.0, 5e-4, q.shape)
    err = _rms_over_range(fit_dmp(t, noisy, n_basis=20).rollout().q[0], q)
    assert np.all(err < 0.01), err
    # jittered time stamps: resampled onto a uniform grid before differentiation
    tj = np.sort(t + rng.uniform(-2e-4, 2e-4, t.shape))
    tj[0], tj[-1] = 0.0, t[-1]
    s = tj / t[-1]
    qj = np.stack([0.8 * np.sin(np.pi * s) ** 2, 1.2 * _min_jerk(s), -_min_jerk(s)], axis=1)
    dmp = fit_dmp(tj, qj, n_basis=20)
    ref = np.stack(
        [0.8 * np.sin(np.pi * t / 1.5) ** 2, 1.2 * _min_jerk(t / 1.5), -_min_jerk(t / 1.5)], 1
    )
    assert np.all(_rms_over_range(dmp.rollout().q[0], ref) < 0.01)


def test_fit_with_given_derivatives_equals_fit_with_estimated_ones():
    t, q = _demo()
    qd = np.gradient(q, t, axis=0, edge_order=2)
    qdd = np.gradient(qd, t, axis=0, edge_order=2)
    a = fit_dmp(t, q, 15, qd=qd, qdd=qdd).rollout().q
    b = fit_dmp(t, q, 15).rollout().q
    assert np.max(np.abs(a - b)) < 2e-3


def test_savitzky_golay_derivatives_are_exact_for_cubics():
    t = np.linspace(0.0, 2.0, 201)
    q = (1.0 - 2.0 * t + 0.5 * t**2 - 0.3 * t**3)[:, None]
    qd, qdd = derivatives(t, q)
    np.testing.assert_allclose(qd[:, 0], -2.0 + t - 0.9 * t**2, atol=1e-9)
    np.testing.assert_allclose(qdd[:, 0], 1.0 - 1.8 * t, atol=1e-8)


# ---------------------------------------------------------------- temporal scaling
@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_temporal_scaling_preserves_the_path(factor):
    t, q = _demo()
    dmp = fit_dmp(t, q, n_basis=20, settings=FitSettings(dt_s=0.0005))
    base = dmp.rollout()
    scaled = dmp.rollout(duration_s=factor * dmp.duration_s)
    assert scaled.t_s[-1] == pytest.approx(factor * dmp.duration_s)
    # same path at the same normalised time s = t / tau (interpolate onto base's samples)
    s_base = base.t_s / dmp.duration_s
    s_new = scaled.t_s / (factor * dmp.duration_s)
    for d in range(3):
        q_new = np.interp(s_base, s_new, scaled.q[0, :, d])
        assert np.max(np.abs(q_new - base.q[0, :, d])) < 2e-3 * np.ptp(q[:, d])
        # velocities scale with 1/factor, accelerations with 1/factor^2
        qd_new = np.interp(s_base, s_new, scaled.qd[0, :, d])
        assert np.max(np.abs(factor * qd_new - base.qd[0, :, d])) < 0.02 * np.ptp(base.qd[0, :, d])


def test_duration_shorter_than_the_step_allows_is_refused():
    dmp = DMP(n_dofs=1, n_basis=5, duration_s=1.0, dt_s=0.01)
    with pytest.raises(ConfigError, match="too coarse"):
        dmp.rollout(duration_s=0.2)  # alpha_z*dt/tau = 1.25
    with pytest.raises(ConfigError, match="too coarse"):
        DMP(n_dofs=1, n_basis=5, duration_s=0.1, dt_s=0.01)


# ---------------------------------------------------------------- batch
def test_batch_integration_equals_one_by_one():
    rng = np.random.default_rng(2)
    dmp = DMP(
        n_dofs=3, n_basis=6, duration_s=1.0, dt_s=0.005, goal=[1.0, -1.0, 0.0], learn_goal=True
    )
    params = rng.normal(size=(5, dmp.n_params))
    noise = rng.normal(scale=3.0, size=(5, dmp.n_steps(), 3))
    starts = rng.normal(size=(5, 3))
    batch = dmp.rollout(params, noise, start=starts)
    for b in range(5):
        one = dmp.rollout(params[b], noise[b], start=starts[b])
        np.testing.assert_array_equal(batch.q[b], one.q[0])
        np.testing.assert_array_equal(batch.qd[b], one.qd[0])
        np.testing.assert_array_equal(batch.qdd[b], one.qdd[0])
    # one parameter vector broadcast over a batch of noise
    many = dmp.rollout(params[0], noise)
    np.testing.assert_array_equal(many.q[3], dmp.rollout(params[0], noise[3]).q[0])


def test_primitives_rolled_out_together_equal_their_own_rollouts_bit_for_bit():
    """One primitive at five time scales (the learned duration: the same step count, each its
    own step and gains) and one of another length, with and without noise: the shared loop gives
    each primitive's own rollout exactly."""
    rng = np.random.default_rng(4)
    dmp = DMP(
        n_dofs=3, n_basis=6, duration_s=0.8, dt_s=0.004, goal=[1.0, -1.0, 0.0], learn_goal=True
    )
    thetas = np.hstack([rng.normal(size=(5, dmp.n_params)), rng.uniform(-0.5, 0.4, (5, 1))])
    dmps = [timed_primitive(dmp, th) for th in thetas]
    dmps.append(dmp.replace(duration_s=0.6).with_params(thetas[0, :-1]))  # 150 steps, not 200
    noises = [rng.normal(scale=2.0, size=(d.n_steps(), 3)) for d in dmps]
    noises[2] = None
    together = rollout_together(dmps, noises)
    assert {r.t_s.size for r in together} == {201, 151}
    for d, n, r in zip(dmps, noises, together, strict=True):
        one = d.rollout(None, n)
        for a, b in zip(one, r, strict=True):
            np.testing.assert_array_equal(a, b)
    with pytest.raises(InvalidInputError, match="one rollout per primitive"):
        rollout_together(dmps[:1], [np.zeros((2, dmp.n_steps(), 3))])
    with pytest.raises(InvalidInputError, match="2 primitives but 1 noise"):
        rollout_together(dmps[:2], [None])


def test_rollout_is_the_semi_implicit_euler_of_the_mean_acceleration():
    rng = np.random.default_rng(3)
    dmp = DMP(n_dofs=2, n_basis=4, duration_s=0.5, dt_s=0.005, goal=[0.4, 0.9], start=[0.1, 0.0])
    theta = rng.normal(size=dmp.n_params)
    noise = rng.normal(size=(dmp.n_steps(), 2))
    r = dmp.rollout(theta, noise)
    for k in (0, 7, 50, dmp.n_steps() - 1):
        mu = dmp.mean_acceleration(theta, r.q[:, k], r.qd[:, k], r.phase[k])
        np.testing.assert_allclose(r.qdd[:, k], mu + noise[k], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(r.qd[:, k + 1], r.qd[:, k] + dmp.dt_s * r.qdd[:, k], atol=1e-12)
        np.testing.assert_allclose(r.q[:, k + 1], r.q[:, k] + dmp.dt_s * r.qd[:, k + 1], atol=1e-12)


def test_trajectory_is_affine_in_theta_and_jacobian_matches():
    """The trajectory is affine in (w, g): the basis of the Fig. 4 closed-form optimum."""
    rng = np.random.default_rng(4)
    dmp = DMP(n_dofs=1, n_basis=5, duration_s=1.0, dt_s=0.01, learn_goal=True)
    a, b = rng.normal(size=(2, dmp.n_params))
    qa, qb, qab = (dmp.rollout(p).q for p in (a, b, 0.3 * a + 0.7 * b))
    np.testing.assert_allclose(qab, 0.3 * qa + 0.7 * qb, atol=1e-12)
    # d mu / d theta at a fixed state, against central finite differences of mean_acceleration
    jac = dmp.acceleration_jacobian()
    r = dmp.rollout(a)
    eps = 1e-6
    for k in (0, 30, 99):
        fd = np.empty(dmp.n_params)
        for i in range(dmp.n_params):
            e = np.zeros(dmp.n_params)
            e[i] = eps
            mu_p = dmp.mean_acceleration(a + e, r.q[:, k], r.qd[:, k], r.phase[k])
            mu_m = dmp.mean_acceleration(a - e, r.q[:, k], r.qd[:, k], r.phase[k])
            fd[i] = (mu_p - mu_m)[0, 0] / (2 * eps)
        np.testing.assert_allclose(jac[k, 0], fd, rtol=1e-6, atol=1e-6)


# ---------------------------------------------------------------- failure cases
def test_start_equal_to_goal_is_fitted_and_run_without_nan():
    t = np.linspace(0.0, 1.0, 501)
    q = (0.6 * np.sin(np.pi * t) ** 2 * np.sin(2 * np.pi * t))[:, None]  # returns to its start
    q[-1] = q[0]  # exactly: the 2013 form would divide by g - y0 = 0 here
    dmp = fit_dmp(t, q, n_basis=20)
    assert dmp.start[0] == dmp.goal[0]
    r = dmp.rollout()
    assert np.all(np.isfinite(r.q))
    assert _rms_over_range(r.q[0], q)[0] < 0.01
    # and with zero weights it stays exactly where it is
    still = DMP(n_dofs=1, n_basis=5, duration_s=1.0, dt_s=0.01, start=[0.7], goal=[0.7])
    np.testing.assert_array_equal(still.rollout().q, 0.7)


@pytest.mark.parametrize("fraction", [0.02, 0.0, -0.5])
def test_goal_moved_towards_or_past_the_start_neither_mirrors_nor_blows_up(fraction):
    """A new goal g' = y0 + fraction*(g - y0) changes the path by exactly (g'-g)*s(t).

    s(t) is the unit-step response of the zero-weight DMP: monotone from 0 to 1. The Ijspeert
    2013 form would instead multiply the whole shape by `fraction` (mirrored for fraction < 0).
    """
    t, q = _demo()
    dmp = fit_dmp(t, q, n_basis=20)
    y0, g = dmp.start, dmp.goal
    g_new = y0 + fraction * (g - y0)
    base = dmp.rollout().q[0]
    moved = dmp.rollout(goal=g_new).q[0]
    step = DMP(n_dofs=3, n_basis=20, duration_s=dmp.duration_s, dt_s=dmp.dt_s, goal=np.ones(3))
    s = step.rollout().q[0, :, 0]
    assert np.all(np.diff(s) >= -1e-12) and 0.0 <= s.min() and s.max() <= 1.0
    np.testing.assert_allclose(moved - base, (g_new - g)[None, :] * s[:, None], atol=1e-10)
    # bounded by the demonstrated excursion plus the goal shift
    assert np.all(np.abs(moved - base).max(axis=0) <= np.abs(g_new - g) + 1e-12)
    # the shape (excursion beyond the straight spring response) keeps its sign: no mirroring
    d = 2  # DOF with an S-shaped wiggle
    shape_base = base[:, d] - (y0[d] + (g[d] - y0[d]) * s)
    shape_moved = moved[:, d] - (y0[d] + (g_new[d] - y0[d]) * s)
    np.testing.assert_allclose(shape_moved, shape_base, atol=1e-10)


def test_bad_inputs_raise_errors_that_say_what_is_allowed():
    dmp = DMP(n_dofs=2, n_basis=3, duration_s=1.0, dt_s=0.01)
    with pytest.raises(InvalidInputError, match=r"shape \(6,\) or \(B, 6\)"):
        dmp.rollout(np.zeros(5))
    with pytest.raises(InvalidInputError, match="finite"):
        dmp.rollout(np.full(6, np.nan))
    with pytest.raises(InvalidInputError, match=r"accel_noise must have shape \(B, 100, 2\)"):
        dmp.rollout(accel_noise=np.zeros((3, 99, 2)))
    with pytest.raises(InvalidInputError, match="strictly increasing"):
        fit_dmp(np.array([0, 0.1, 0.1, 0.3, 0.4, 0.5]), np.zeros(6), n_basis=3)
    with pytest.raises(InvalidInputError, match="NaN"):
        fit_dmp(np.linspace(0, 1, 10), np.r_[np.zeros(9), np.nan], n_basis=3)
    with pytest.raises(ConfigError, match="n_basis"):
        DMP(n_dofs=1, n_basis=0, duration_s=1.0, dt_s=0.01)
    with pytest.raises(InvalidInputError, match="learned parameters"):
        dmp.replace(learn_goal=True).rollout(goal=[0.0, 0.0])


# ---------------------------------------------------------------- parameters and files
def test_flat_parameter_vector_round_trips():
    rng = np.random.default_rng(5)
    dmp = DMP(n_dofs=2, n_basis=4, duration_s=1.0, dt_s=0.01, learn_goal=True)
    assert dmp.n_params == 2 * 4 + 2
    theta = rng.normal(size=dmp.n_params)
    new = dmp.with_params(theta)
    np.testing.assert_array_equal(new.get_params(), theta)
    np.testing.assert_array_equal(new.weights, theta[:8].reshape(2, 4))
    np.testing.assert_array_equal(new.goal, theta[8:])
    np.testing.assert_array_equal(dmp.get_params(), 0.0)  # the original is unchanged
    np.testing.assert_array_equal(new.rollout().q, dmp.rollout(theta).q)
    assert DMP(n_dofs=2, n_basis=4, duration_s=1.0, dt_s=0.01).n_params == 8


def test_save_load_round_trip_and_corrupt_files(tmp_path):
    t, q = _demo()
    dmp = fit_dmp(t, q, n_basis=12, settings=FitSettings(learn_goal=True))
    path = dmp.save(tmp_path / "sub" / "primitive.npz")
    back = DMP.load(path)
    np.testing.assert_array_equal(back.get_params(), dmp.get_params())
    np.testing.assert_array_equal(back.rollout().q, dmp.rollout().q)
    assert (back.alpha_x, back.learn_goal, back.duration_s) == (dmp.alpha_x, True, dmp.duration_s)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(path.read_bytes()[:100])
    with pytest.raises(CheckpointError, match="cannot read"):
        DMP.load(truncated)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(CheckpointError, match="not a DMP file"):
        DMP.load(other)
    with pytest.raises(CheckpointError, match="does not exist"):
        DMP.load(tmp_path / "missing.npz")


def test_batches_of_starts_and_goals_broadcast_against_one_parameter_vector():
    dmp = DMP(n_dofs=2, n_basis=4, duration_s=1.0, dt_s=0.01, goal=[1.0, 2.0])
    theta = np.arange(8.0) / 8
    starts = np.array([[0.0, 0.0], [0.5, -0.5], [1.0, 1.0]])
    goals = np.array([[1.0, 2.0], [0.0, 0.0], [-1.0, 3.0]])
    batch = dmp.rollout(theta, start=starts, goal=goals)
    assert batch.q.shape == (3, 101, 2)
    for b in range(3):
        one = dmp.rollout(theta, start=starts[b], goal=goals[b])
        np.testing.assert_array_equal(batch.q[b], one.q[0])
    with pytest.raises(InvalidInputError, match="batch sizes must be equal or 1"):
        dmp.rollout(np.zeros((2, 8)), start=starts)


def test_the_stepper_integrates_as_the_rollout_bit_for_bit() -> None:
    """Step by step, each noise chosen after seeing the state, the path is the batch rollout's
    (alone or as one row of a batch), and so is each step's applied acceleration."""
    rng = np.random.default_rng(5)
    dmp = DMP(n_dofs=3, n_basis=6, duration_s=0.5, dt_s=0.002, start=[0.1, -0.2, 0.3],
              goal=[1.0, 0.5, -0.4], weights=rng.normal(size=(3, 6)))  # fmt: skip
    theta = dmp.get_params() + 0.1 * rng.standard_normal(dmp.n_params)
    noise = 30.0 * rng.standard_normal((dmp.n_steps(), 3))
    batch = dmp.rollout(np.stack([theta] * 4), np.stack([noise] * 4))
    stepper = dmp.stepper(theta)
    q, qd, qdd = [stepper.q[0]], [stepper.qd[0]], []
    while not stepper.done:
        qdd.append(stepper.step(noise[stepper.k]))
        q.append(stepper.q[0])
        qd.append(stepper.qd[0])
    qdd.append(stepper.mean_acceleration())
    for name, got in (("q", q), ("qd", qd), ("qdd", qdd)):
        np.testing.assert_array_equal(np.array(got), getattr(batch, name)[2], err_msg=name)
    np.testing.assert_array_equal(stepper.t_s, batch.t_s)
    with pytest.raises(InvalidInputError, match="has ended"):
        stepper.step(np.zeros(3))
    with pytest.raises(InvalidInputError, match="3 finite"):
        dmp.stepper(theta).step(np.zeros(2))
    with pytest.raises(InvalidInputError, match="one primitive"):
        dmp.stepper(np.stack([theta, theta]))
