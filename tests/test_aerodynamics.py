"""The aerodynamic model against the published relations and against physics."""

import math

import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.tball.aerodynamics import BaseballAero
from nac_robot.tball.reference_flight import nathan_drag, sawicki_lift

MODEL = BaseballAero()
S_GRID = np.linspace(0.0, 0.5, 501)


def test_lift_coefficient_is_the_published_relation_within_10_percent():
    published = np.array([sawicki_lift(s) for s in S_GRID])
    ours = MODEL.lift_coefficient(S_GRID)
    assert ours[0] == 0.0
    assert np.all(np.abs(ours[1:] - published[1:]) <= 0.10 * published[1:])
    np.testing.assert_allclose(ours, published, rtol=1e-12, atol=1e-15)


def test_lift_coefficient_values_at_the_break_and_at_the_ends():
    np.testing.assert_allclose(
        MODEL.lift_coefficient([0.05, 0.1, 0.2, 0.5]), [0.075, 0.15, 0.21, 0.39]
    )
    assert MODEL.lift_break_spin_parameter == pytest.approx(0.1)


def test_lift_agrees_with_nathans_batted_ball_fit_over_the_measured_range():
    # A second published curve: Nathan's Statcast-fitted C_L = 1.120 S / (0.583 + 2.333 S).
    s = np.linspace(0.1, 0.4, 31)
    nathan = 1.120 * s / (0.583 + 2.333 * s)
    assert np.all(np.abs(MODEL.lift_coefficient(s) / nathan - 1.0) < 0.15)


@pytest.mark.parametrize("speed", [10.0, 25.0, 40.0])
def test_lift_force_has_the_coefficient_of_the_relation(speed):
    # Back out C_L from the acceleration: remove gravity, take the part normal to v.
    spins = S_GRID[1:] * speed / MODEL.radius_m
    v = np.tile([speed * 0.6, speed * 0.8 * 0.6, speed * 0.8 * 0.8], (len(spins), 1))
    axis = np.cross(v[0], [0.0, 0.0, 1.0])
    w = spins[:, None] * axis / np.linalg.norm(axis)
    a = MODEL.acceleration(v, w) + [0.0, 0.0, MODEL.gravity_mps2]
    u = v / speed
    a_normal = a - np.sum(a * u, axis=1, keepdims=True) * u
    cl = np.linalg.norm(a_normal, axis=1) / (MODEL.k_per_m * speed**2)
    published = np.array([sawicki_lift(s) for s in S_GRID[1:]])
    np.testing.assert_allclose(cl, published, rtol=1e-9)
    # and the drag part has C_D of the spin rate
    cd = -np.sum(a * u, axis=1) / (MODEL.k_per_m * speed**2)
    np.testing.assert_allclose(cd, [nathan_drag(x) for x in spins], rtol=1e-9)


def test_drag_coefficient_is_the_published_relation():
    w = np.linspace(0.0, 400.0, 41)
    np.testing.assert_allclose(MODEL.drag_coefficient(w), [nathan_drag(x) for x in w], rtol=1e-12)
    assert MODEL.drag_coefficient(0.0) == pytest.approx(0.3008)
    assert MODEL.drag_coefficient(2500 * 2 * math.pi / 60) == pytest.approx(0.3008 + 0.0292 * 2.5)


def test_spin_parameter_uses_the_spin_normal_to_the_velocity():
    v = np.array([[30.0, 0.0, 0.0]] * 3)
    w = np.array([[0.0, -200.0, 0.0], [200.0, 0.0, 0.0], [100.0, 0.0, 100.0]])
    s = MODEL.spin_parameter(v, w)
    np.testing.assert_allclose(s, [0.0366 * 200 / 30, 0.0, 0.0366 * 100 / 30])
    assert MODEL.spin_parameter(np.zeros((1, 3)), np.ones((1, 3)))[0] == 0.0


def _unit_flight(omega):
    v = np.array([[30.0, 0.0, 0.0]])
    a = MODEL.acceleration(v, np.array([omega], dtype=float))[0]
    return a + [0.0, 0.0, MODEL.gravity_mps2]  # aerodynamic part only


def test_backspin_lifts_topspin_sinks_sidespin_curves_along_omega_cross_v():
    assert _unit_flight([0, -250, 0])[2] > 0.5  # backspin of a ball flying along +x: lift up
    assert _unit_flight([0, 250, 0])[2] < -0.5  # topspin: pushed down
    assert _unit_flight([0, 0, 250])[1] > 0.5  # spin about +z: curves to +y (omega x v)
    assert _unit_flight([0, 0, -250])[1] < -0.5
    gyro = _unit_flight([250, 0, 0])  # spin along the velocity: no lift at all
    assert gyro[1] == 0.0 and gyro[2] == 0.0 and gyro[0] < 0.0
    # the lift is normal to v; it has no part along the flight
    for omega in ([0, -250, 0], [0, 0, 250], [30, -200, 90]):
        a = _unit_flight(omega)
        drag_only = -MODEL.k_per_m * nathan_drag(np.linalg.norm(omega)) * 30.0**2
        assert a[0] == pytest.approx(drag_only, rel=1e-12)


def test_air_never_does_positive_work_and_spin_only_decays():
    rng = np.random.default_rng(3)
    v = rng.normal(scale=20.0, size=(2000, 3))
    w = rng.normal(scale=200.0, size=(2000, 3))
    a = MODEL.acceleration(v, w) + [0.0, 0.0, MODEL.gravity_mps2]
    assert np.all(np.sum(a * v, axis=1) <= 1e-12 * np.sum(v * v, axis=1))
    dw = MODEL.spin_acceleration(v, w)
    assert np.all(np.sum(dw * w, axis=1) <= 0.0)
    speed = np.linalg.norm(v, axis=1, keepdims=True)
    np.testing.assert_allclose(dw, -w * speed / (30.0 * 44.704), rtol=1e-12)


def test_no_nan_for_a_ball_at_rest_or_without_spin():
    a = MODEL.acceleration(
        np.array([[0.0, 0.0, 0.0], [10.0, 0, 0]]), np.array([[0, 0, 300.0], [0, 0, 0]])
    )
    assert np.all(np.isfinite(a))
    np.testing.assert_allclose(a[0], [0, 0, -9.81])


def test_vacuum_model_has_gravity_only():
    vac = BaseballAero.vacuum()
    a = vac.acceleration(np.array([[30.0, 5, 10]]), np.array([[0, -300.0, 40]]))
    np.testing.assert_array_equal(a, [[0.0, 0.0, -9.81]])
    assert np.all(
        vac.spin_acceleration(np.array([[30.0, 5, 10]]), np.array([[0, -300.0, 40]])) == 0
    )


def test_linear_lift_option():
    lin = BaseballAero(lift_slope=1.33, lift_offset=math.inf)
    np.testing.assert_allclose(lin.lift_coefficient([0.0, 0.2, 0.5]), [0.0, 0.266, 0.665])
    assert lin.lift_break_spin_parameter == math.inf


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"mass_kg": 0.0}, "mass_kg must be > 0"),
        ({"radius_m": -1.0}, "radius_m must be > 0"),
        ({"air_density_kg_m3": math.nan}, "air_density_kg_m3 must be finite"),
        ({"drag_coefficient_0": -0.1}, "drag_coefficient_0 must be >= 0"),
        ({"lift_slope_high": 2.0}, "lift_slope_high must not exceed lift_slope"),
        ({"gravity_mps2": math.inf}, "gravity_mps2 must be finite"),
        ({"mass_kg": "heavy"}, "mass_kg must be a number"),
        ({"spin_decay_time_s": 0.0}, "spin_decay_time_s must be > 0"),
    ],
)
def test_bad_model_parameters_raise(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        BaseballAero(**kwargs)


def test_bad_coefficient_arguments_raise():
    with pytest.raises(InvalidInputError, match="spin_parameter must be >= 0"):
        MODEL.lift_coefficient(-0.1)
    with pytest.raises(InvalidInputError, match="spin_rate_radps must be finite"):
        MODEL.drag_coefficient(math.nan)
    with pytest.raises(InvalidInputError, match=r"velocity_mps must have shape \(B, 3\)"):
        MODEL.acceleration(np.zeros(3), np.zeros(3))
    with pytest.raises(InvalidInputError, match="spin_radps must have 2 rows"):
        MODEL.acceleration(np.zeros((2, 3)), np.zeros((1, 3)))
