"""The batch integrator against independent integrations, closed forms and physics."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nac_robot.errors import InvalidInputError
from nac_robot.tball.aerodynamics import BaseballAero
from nac_robot.tball.free_flight import FlightResult, integrate_flight
from nac_robot.tball.reference_flight import (
    BALL_RADIUS_M,
    VACUUM,
    corner_launches,
    launch,
    random_launches,
    reference_flight,
)

R = BALL_RADIUS_M
G = 9.81


@pytest.fixture(scope="module")
def sample():
    p, v, w = random_launches(40, seed=11)
    pc, vc, wc = corner_launches()
    p, v, w = np.concatenate([p, pc]), np.concatenate([v, vc]), np.concatenate([w, wc])
    refs = [reference_flight(p[b], v[b], w[b]) for b in range(len(p))]
    return p, v, w, refs


def test_landing_within_1_cm_and_flight_within_1_percent_of_an_independent_integration(sample):
    p, v, w, refs = sample
    out = integrate_flight(p, v, w)
    assert out.landed.all()
    t_ref = np.array([r[0] for r in refs])
    land_ref = np.array([r[1][:3] for r in refs])
    spin_ref = np.array([r[1][6:9] for r in refs])
    err = np.linalg.norm(out.landing_position_m - land_ref, axis=1)
    assert err.max() < 0.01, err.max()
    carry = np.hypot(*land_ref[:, :2].T)
    carry_ours = np.hypot(*out.landing_position_m[:, :2].T)
    assert np.all(np.abs(carry_ours - carry) <= 0.01 * carry)
    assert np.all(np.abs(out.flight_time_s - t_ref) <= 0.01 * t_ref)
    np.testing.assert_allclose(out.landing_spin_radps, spin_ref, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(out.landing_position_m[:, 2], R)


def test_the_whole_path_follows_the_reference(sample):
    p, v, w, refs = sample
    out = integrate_flight(p, v, w, record_every=4)
    for b, (t_land, _, sol) in enumerate(refs):
        t = out.path_time_s[out.path_time_s < t_land]
        ref = sol.sol(t)[:3].T
        scale = max(1.0, np.hypot(*sol.sol(t_land)[:2]))
        assert np.max(np.linalg.norm(out.path_position_m[: len(t), b] - ref, axis=1)) < 0.01 * scale


def test_step_size_convergence_is_fourth_order():
    p, v, w = launch(35.0, 30.0, backspin=250.0)
    t_ref, y_ref, _ = reference_flight(p[0], v[0], w[0])
    err = []
    for h in (0.2, 0.1, 0.05):
        out = integrate_flight(p, v, w, time_step_s=h, time_limit_s=20.0)
        err.append(np.linalg.norm(out.position_m[0] - y_ref[:3]))
    assert err[2] < 1e-3
    assert err[0] / err[1] > 6.0  # ~16 for a fourth-order method


def test_vacuum_limit_is_the_projectile_formula():
    p, v, w = random_launches(20, seed=5)
    vac = BaseballAero.vacuum()
    out = integrate_flight(p, v, w, model=vac)
    vz = v[:, 2]
    t = (vz + np.sqrt(vz**2 + 2 * G * (p[:, 2] - R))) / G
    np.testing.assert_allclose(out.flight_time_s, t, rtol=1e-12)
    np.testing.assert_allclose(
        out.landing_position_m[:, :2], p[:, :2] + v[:, :2] * t[:, None], atol=1e-9
    )
    np.testing.assert_allclose(out.velocity_mps[:, 2], vz - G * t, atol=1e-9)
    np.testing.assert_allclose(out.spin_radps, w, rtol=1e-14)
    # the independent reference agrees with the same closed form
    tr, yr, _ = reference_flight(p[0], v[0], w[0], model=VACUUM)
    assert tr == pytest.approx(t[0], rel=1e-10)


DRAG_ONLY = BaseballAero(
    lift_slope=0.0,
    lift_offset=0.0,
    lift_slope_high=0.0,
    drag_coefficient_0=0.35,
    drag_coefficient_per_krpm=0.0,
    spin_decay_time_s=math.inf,
)


def test_drag_only_vertical_drop_is_the_closed_form():
    k = DRAG_ONLY.k_per_m * 0.35
    heights = np.array([2.0, 10.0, 50.0, 200.0])
    p = np.zeros((4, 3))
    p[:, 2] = heights
    out = integrate_flight(p, np.zeros((4, 3)), np.zeros((4, 3)), model=DRAG_ONLY, time_limit_s=30)
    # z(t) = H - ln(cosh(sqrt(g k) t)) / k  ->  landing at z = r
    t = np.arccosh(np.exp(k * (heights - R))) / math.sqrt(G * k)
    np.testing.assert_allclose(out.flight_time_s, t, rtol=1e-7)
    np.testing.assert_allclose(
        -out.velocity_mps[:, 2], math.sqrt(G / k) * np.tanh(math.sqrt(G * k) * t), rtol=1e-7
    )


def _polar_drag_reference(speed, elev_deg, z0, k):
    """2-D drag-only flight in speed / flight-path-angle form: another ODE, the same physics."""

    def f(t, y):
        s, th, x, z = y
        return [
            -G * math.sin(th) - k * s * s,
            -G * math.cos(th) / s,
            s * math.cos(th),
            s * math.sin(th),
        ]

    def ground(t, y):
        return y[3] - R

    ground.terminal, ground.direction = True, -1
    sol = solve_ivp(
        f,
        (0, 30),
        [speed, math.radians(elev_deg), 0.0, z0],
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        events=ground,
    )
    return sol.t_events[0][0], sol.y_events[0][0][2]


@pytest.mark.parametrize(("speed", "elev"), [(10, -10), (10, 45), (25, 15), (40, 30), (40, 60)])
def test_drag_only_2d_flight_matches_the_polar_form(speed, elev):
    t_ref, x_ref = _polar_drag_reference(speed, elev, 0.8, DRAG_ONLY.k_per_m * 0.35)
    p, v, w = launch(speed, elev, backspin=300.0)  # spin without lift or spin-drag: no effect
    out = integrate_flight(p, v, w, model=DRAG_ONLY)
    assert out.landing_position_m[0, 0] == pytest.approx(x_ref, abs=1e-3)
    assert out.landing_position_m[0, 1] == 0.0
    assert out.flight_time_s[0] == pytest.approx(t_ref, rel=1e-4)
    vacuum = integrate_flight(p, v, w, model=BaseballAero.vacuum())
    assert out.landing_position_m[0, 0] < vacuum.landing_position_m[0, 0]


def test_energy_never_increases():
    p, v, w = random_launches(16, seed=21)
    m, r = 0.145, R
    inertia = 0.4 * m * r * r
    previous = None
    for t_end in np.arange(0.05, 6.0, 0.05):
        out = integrate_flight(p, v, w, time_limit_s=float(t_end))
        e_trans = 0.5 * m * np.sum(out.velocity_mps**2, axis=1) + m * G * out.position_m[:, 2]
        e_rot = 0.5 * inertia * np.sum(out.spin_radps**2, axis=1)
        if previous is not None:
            assert np.all(e_trans <= previous[0] + 1e-9)
            assert np.all(e_rot <= previous[1] + 1e-12)
        previous = (e_trans, e_rot)


def test_mirror_symmetry():
    p, v, w = random_launches(24, seed=8)
    mirror = np.array([1.0, -1.0, 1.0])
    axial = np.array([-1.0, 1.0, -1.0])  # a pseudo-vector under y -> -y: sidespin flips
    a = integrate_flight(p, v, w)
    b = integrate_flight(p * mirror, v * mirror, w * axial)
    np.testing.assert_allclose(b.position_m, a.position_m * mirror, atol=1e-9)
    np.testing.assert_allclose(b.spin_radps, a.spin_radps * axial, atol=1e-9)
    np.testing.assert_allclose(b.time_s, a.time_s, rtol=1e-12)


def test_magnus_signs_in_flight():
    base = integrate_flight(*launch(30.0, 25.0))
    back = integrate_flight(*launch(30.0, 25.0, backspin=250.0))
    top = integrate_flight(*launch(30.0, 25.0, backspin=-250.0))
    left = integrate_flight(*launch(30.0, 25.0, sidespin=250.0))
    right = integrate_flight(*launch(30.0, 25.0, sidespin=-250.0))
    assert back.flight_time_s[0] > base.flight_time_s[0] > top.flight_time_s[0]
    assert back.position_m[0, 0] > base.position_m[0, 0] > top.position_m[0, 0]
    assert left.position_m[0, 1] > 1.0 and right.position_m[0, 1] < -1.0
    assert base.position_m[0, 1] == 0.0


def test_ball_on_or_below_the_ground_at_the_start():
    p = np.array([[0, 0, R], [1, 0, R - 0.01], [2, 0, R], [3, 0, R - 0.01], [4, 0, R]])
    v = np.array([[5.0, 0, 0], [3.0, 0, -1.0], [10.0, 0, 5.0], [0.0, 0, 0.1], [0.0, 0.0, 0.0]])
    out = integrate_flight(p, v, np.zeros((5, 3)))
    assert out.landed.all()
    # rolling, sunk and falling, at rest: landed at t = 0 where they are, untouched
    for b in (0, 1, 4):
        assert out.time_s[b] == 0.0
        np.testing.assert_array_equal(out.position_m[b], p[b])
        np.testing.assert_array_equal(out.velocity_mps[b], v[b])
    # bouncing up off the ground: a short flight back down to z = r
    assert 0.9 * 2 * 5.0 / G < out.time_s[2] < 2 * 5.0 / G
    assert out.position_m[2, 2] == pytest.approx(R, abs=1e-12)
    assert out.velocity_mps[2, 2] < 0
    # sunk and rising too slowly to get out: lands at the top of its rise, below z = r
    assert out.time_s[3] == pytest.approx(0.1 / G, rel=1e-3)
    assert out.position_m[3, 2] == pytest.approx(R - 0.01 + 0.1**2 / (2 * G), abs=1e-6)
    assert abs(out.velocity_mps[3, 2]) < 1e-9


def test_time_limit_and_a_shortened_last_step():
    p, v, w = launch(35.0, 45.0, backspin=250.0)
    _, _, sol = reference_flight(p[0], v[0], w[0])
    for limit in (1.0, 0.123, 2.0 - 1e-3):
        out = integrate_flight(p, v, w, time_limit_s=limit)
        assert not out.landed[0]
        assert out.time_s[0] == limit
        np.testing.assert_allclose(out.position_m[0], sol.sol(limit)[:3], atol=1e-5)
        assert np.all(np.isnan(out.landing_position_m)) and np.isnan(out.flight_time_s[0])
        np.testing.assert_allclose(out.spin_radps[0], sol.sol(limit)[6:9], rtol=1e-7)


def test_mixed_batch_and_path_recording():
    p = np.array([[0, 0, 0.8], [0, 0, R], [0, 0, 0.8]])
    v = np.array([[30.0, 0, 20.0], [1.0, 0, 0], [5.0, 0.0, 40.0]])
    out = integrate_flight(p, v, np.zeros((3, 3)), time_limit_s=5.0, record_every=3)
    assert out.landed.tolist() == [True, True, False]
    assert out.path_time_s[0] == 0.0 and out.path_time_s[-1] == pytest.approx(5.0)
    assert out.path_position_m.shape == (len(out.path_time_s), 3, 3)
    np.testing.assert_array_equal(out.path_position_m[0], p)
    after = out.path_time_s >= out.time_s[0]
    np.testing.assert_array_equal(
        out.path_position_m[after, 0], np.tile(out.position_m[0], (after.sum(), 1))
    )
    np.testing.assert_array_equal(
        out.path_position_m[:, 1], np.tile(p[1], (len(out.path_time_s), 1))
    )
    np.testing.assert_array_equal(out.path_position_m[-1, 2], out.position_m[2])
    assert np.all(np.diff(out.path_position_m[:, 2, 2])[:5] > 0)


def test_empty_batch_and_determinism():
    empty = integrate_flight(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)))
    assert isinstance(empty, FlightResult) and empty.position_m.shape == (0, 3)
    p, v, w = random_launches(8, seed=1)
    a, b = integrate_flight(p, v, w), integrate_flight(p, v, w)
    np.testing.assert_array_equal(a.position_m, b.position_m)
    # each ball's flight does not depend on the rest of the batch
    single = integrate_flight(p[3:4], v[3:4], w[3:4])
    np.testing.assert_allclose(single.position_m[0], a.position_m[3], atol=1e-12)


ONE = np.zeros((1, 3))


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((np.zeros(3), ONE, ONE), {}, r"position_m must have shape \(B, 3\)"),
        ((ONE, np.zeros((1, 2)), ONE), {}, r"velocity_mps must have shape \(B, 3\)"),
        ((ONE, np.zeros((2, 3)), ONE), {}, "velocity_mps has 2 rows, position_m has 1"),
        ((ONE, np.array([[np.nan, 0, 0]]), ONE), {}, "velocity_mps must be finite"),
        ((ONE, ONE, np.array([[0, np.inf, 0]])), {}, "spin_radps must be finite"),
        ((np.array([["a", "b", "c"]]), ONE, ONE), {}, "position_m must be a numeric"),
        ((ONE, ONE, ONE), {"time_limit_s": 0.0}, "time_limit_s must be finite and > 0"),
        ((ONE, ONE, ONE), {"time_limit_s": math.inf}, "time_limit_s must be finite and > 0"),
        ((ONE, ONE, ONE), {"time_step_s": -0.01}, "time_step_s must be finite and > 0"),
        ((ONE, ONE, ONE), {"time_step_s": math.nan}, "time_step_s must be finite and > 0"),
        ((ONE, ONE, ONE), {"record_every": 0}, "record_every must be None or an int >= 1"),
        ((ONE, ONE, ONE), {"record_every": 2.5}, "record_every must be None or an int >= 1"),
        ((ONE, ONE, ONE), {"record_every": True}, "record_every must be None or an int >= 1"),
        ((ONE, ONE, ONE), {"model": "air"}, "model must be a BaseballAero"),
        ((ONE, ONE, ONE), {"time_limit_s": "10"}, "time_limit_s must be a number"),
    ],
)
def test_bad_inputs_raise(args, kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        integrate_flight(*args, **kwargs)
