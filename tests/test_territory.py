"""Fair territory: the foul lines at +-FOUL_LINE_DEG, on them, near them, behind the tee."""

import math

import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.tball import territory
from nac_robot.tball.territory import FOUL_LINE_DEG, fair_territory


def test_on_the_foul_lines_is_fair():
    pts = np.array([[10.0, 10.0, 0.0366], [10.0, -10.0, 0.0], [1e-3, 1e-3, 0], [73.3, -73.3, 0]])
    out = fair_territory(pts)
    assert out.fair.all()
    np.testing.assert_allclose(np.abs(out.azimuth_deg), 45.0)
    np.testing.assert_allclose(out.carry_m, np.hypot(pts[:, 0], pts[:, 1]))


def _landings(azimuth_deg: np.ndarray, radius_m: float = 60.0) -> np.ndarray:
    angles = np.radians(azimuth_deg)
    return radius_m * np.stack([np.cos(angles), np.sin(angles)], axis=1)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_just_inside_and_just_outside_the_lines(side):
    line = FOUL_LINE_DEG
    azimuths = side * np.array([line - 1e-3, line - 1e-9, line + 1e-9, line + 1e-3, 90.0, 0.0])
    out = fair_territory(_landings(azimuths))
    assert out.fair.tolist() == [True, True, False, False, False, True]
    np.testing.assert_allclose(out.azimuth_deg, azimuths, atol=1e-9)
    np.testing.assert_allclose(out.carry_m, 60.0)


@pytest.mark.parametrize("line", [30.0, 60.0])
def test_the_foul_lines_are_where_the_constant_says(monkeypatch, line):
    monkeypatch.setattr(territory, "FOUL_LINE_DEG", line)
    for side in (1.0, -1.0):
        azimuths = side * np.array([line - 1e-6, line + 1e-6, 45.0])
        assert fair_territory(_landings(azimuths)).fair.tolist() == [True, False, line > 45.0]


def test_behind_the_tee_and_at_the_tee():
    out = fair_territory(np.array([[-5.0, 0.0, 0], [-5.0, 4.0, 0], [0.0, 0.0, 0], [0.0, 1e-12, 0]]))
    assert out.fair.tolist() == [False, False, True, False]
    assert out.carry_m[2] == 0.0
    assert out.azimuth_deg[0] == pytest.approx(180.0)


def test_tee_offset_moves_the_vertex():
    out = fair_territory(
        np.array([[12.0, 2.0, 0.0], [3.0, 0.0, 0.0]]), tee_position_m=[2.0, 2.0, 0.8]
    )
    assert out.fair.tolist() == [True, False]
    assert out.carry_m[0] == pytest.approx(10.0)
    assert out.azimuth_deg[0] == 0.0
    assert out.azimuth_deg[1] == pytest.approx(-math.degrees(math.atan2(2, 1)))


def test_a_ball_that_did_not_land_is_not_fair():
    out = fair_territory(np.array([[np.nan] * 3, [20.0, 1.0, 0.0]]))
    assert out.fair.tolist() == [False, True]
    assert np.isnan(out.carry_m[0]) and np.isnan(out.azimuth_deg[0])


@pytest.mark.parametrize(
    ("pts", "tee", "match"),
    [
        (np.zeros(3), None, r"shape \(B, 3\) or \(B, 2\)"),
        (np.zeros((2, 4)), None, r"shape \(B, 3\) or \(B, 2\)"),
        (np.array([[np.nan, 1.0, 0.0]]), None, "all NaN for a ball that did not land"),
        (np.array([[np.inf, 1.0, 0.0]]), None, "all NaN for a ball that did not land"),
        (np.zeros((1, 3)), [np.nan, 0.0], "tee_position_m must be a finite"),
        (np.zeros((1, 3)), [0.0], "tee_position_m must be a finite"),
        ([["a", "b"]], None, "must be numeric"),
    ],
)
def test_bad_inputs_raise(pts, tee, match):
    with pytest.raises(InvalidInputError, match=match):
        fair_territory(pts, tee)
