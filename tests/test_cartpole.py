"""The cart-pole of Section 4.1: physics, reset rule, linearisation. (NAC reaching its Riccati
gain is checked on the experiment itself, ``tests/test_experiments_lq.py``.)"""

import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.testbeds.cartpole import CartPole


def test_energy_is_conserved_without_force():
    cp = CartPole()
    x = np.array([[0.1, 0.3, 0.4, -0.2], [0.0, 0.0, 0.05, 0.0]])
    E0 = cp.energy(x)
    for _ in range(600):  # 10 s, pole falls through large angles
        x = cp.step(x, np.zeros(2))
    np.testing.assert_allclose(cp.energy(x), E0, rtol=1e-7)


def test_momentum_and_pole_falls_the_right_way():
    """No horizontal external force: total horizontal momentum is conserved (F = 0)."""
    cp = CartPole()
    x = np.array([0.0, 0.0, 0.1, 0.0])

    def momentum(s):  # cart + pole tip (tip at x - l sin(theta))
        return cp.mc * s[1] + cp.m * (s[1] - cp.l * np.cos(s[2]) * s[3])

    p0 = momentum(x)
    for _ in range(30):
        x = cp.step(x, np.array(0.0))
    assert momentum(x) == pytest.approx(p0, abs=1e-9)
    assert x[2] > 0.1  # theta > 0 leans towards -x and keeps falling
    # a pole leaning towards -x is caught by moving the cart towards -x (under it): pushing +x
    # makes it fall faster, pushing -x rights it; hence the paper's negative theta-gain in u = K x
    y = cp.step(np.array([0.0, 0.0, 0.1, 0.0]), np.array(20.0))
    z = cp.step(np.array([0.0, 0.0, 0.1, 0.0]), np.array(-20.0))
    assert y[3] > 0 > z[3]


def test_small_motions_follow_the_zoh_linearisation():
    cp = CartPole()
    lt = cp.linearised()
    rng = np.random.default_rng(0)
    x = rng.normal(size=(50, 4)) * 1e-4
    u = rng.normal(size=50) * 1e-3
    np.testing.assert_allclose(cp.step(x, u), x @ lt.A.T + u[:, None] * lt.B, atol=1e-12)


def test_reset_rule_and_start_distribution():
    cp = CartPole()
    rng = np.random.default_rng(1)
    x = np.array([[0.0, 0.0, np.pi / 6 - 1e-3, 5.0], [1.49, 3.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    r, reached, nxt, reset = cp.step_with_reset(x, np.zeros(3), rng)
    assert reset.tolist() == [True, True, False]
    assert np.abs(reached[0, 2]) > np.pi / 6 and np.abs(reached[1, 0]) > 1.5
    assert not np.any(cp.out_of_bounds(nxt))
    np.testing.assert_allclose(nxt[2], reached[2])
    np.testing.assert_allclose(r, -(np.array([1.25, 1, 12, 0.25]) * x**2).sum(axis=1))
    s = cp.sample_start(rng, 20_000)
    np.testing.assert_allclose(s.std(axis=0), cp.start_std, rtol=0.03)
    with pytest.raises(InvalidInputError, match="force"):
        cp.step(np.zeros((2, 4)), np.zeros(3))
