"""Tee strike vs tee touch after the first contact: the pure classification on constructed arrays,
and the simulator's outcome on real swings (a clean hit, a strike, a follow-through touch)."""

from __future__ import annotations

import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.tball import world
from nac_robot.tball.scripted import SCRIPTED_TRACKING, min_jerk_swing
from nac_robot.tball.simulator import TBallSimulator
from nac_robot.tball.tee_contact import classify_tee_contact


def _rows(n, **spans):
    """A (1, n) contact array, 1 inside each ``[a, b)`` of ``spans['on']``."""
    a = np.zeros((1, n))
    for lo, hi in spans.get("on", ()):
        a[0, lo:hi] = 1
    return a


@pytest.mark.parametrize(
    ("ball", "tee", "strike", "after"),
    [
        ([(40, 46)], [], False, False),  # clean hit
        ([(40, 46)], [(30, 33)], True, False),  # tee before the ball
        ([(40, 46)], [(38, 41)], True, True),  # from before the first contact into it
        ([(40, 46)], [(40, 41)], False, True),  # at the first contact step: the ball is on the bat
        ([(40, 46)], [(44, 50)], False, True),  # during contact and on after it
        ([(40, 46)], [(46, 60)], False, True),  # from the step after the last contact
        (
            [(40, 43), (50, 52)],
            [(45, 47)],
            False,
            True,
        ),  # between two bat contacts: after the first
        ([], [(10, 12)], True, False),  # a miss that strikes the tee
        ([], [], False, False),  # a clean miss
    ],
)
def test_classification_of_constructed_contact_sequences(ball, tee, strike, after):
    c = classify_tee_contact(_rows(80, on=ball), _rows(80, on=tee))
    assert c.strike.shape == c.touch_after_contact.shape == (1,)
    assert bool(c.strike[0]) is strike and bool(c.touch_after_contact[0]) is after


def test_classification_is_per_episode_and_accepts_counts_and_bools():
    ball = np.concatenate([_rows(50, on=[(20, 25)]), _rows(50, on=[(20, 25)])])
    tee = np.concatenate([_rows(50, on=[(10, 11)]), _rows(50, on=[(30, 31)])]) * 3  # counts
    c = classify_tee_contact(ball > 0, tee)
    np.testing.assert_array_equal(c.strike, [True, False])
    np.testing.assert_array_equal(c.touch_after_contact, [False, True])


@pytest.mark.parametrize(
    ("ball", "tee", "match"),
    [
        (np.zeros(5), np.zeros(5), r"\(B, N\)"),
        (np.zeros((2, 5)), np.zeros((2, 4)), "one shape"),
        (np.full((1, 3), np.nan), np.zeros((1, 3)), "ball_bat contains NaN"),
    ],
)
def test_bad_arrays_raise(ball, tee, match):
    with pytest.raises(InvalidInputError, match=match):
        classify_tee_contact(ball, tee)


def test_simulator_reports_strikes_and_later_touches_of_real_swings():
    # min-jerk swings (duration [s], aim): a level hit that touches nothing; the scripted hit,
    # whose bat (below the ball's centre, for lift) clips the cup after its first contact with
    # the ball; a slow low swing whose follow-through brushes the tee; a lower swing that
    # strikes the tee first and then hits the ball; a low swing that strikes the tee and misses
    cases = [
        (0.25, (0.06, 0.2, 0.0, 0.0)),
        (0.3, (0.1, 0.2, 0.0, 0.0)),
        (0.4, (0.1, 0.3, 0.0, 0.0)),
        (0.3, (0.14, 0.2, 0.0, 0.0)),
        (0.3, (0.22, 0.1, 0.0, 0.0)),
    ]
    with (
        TBallSimulator(n_threads=2, tracking=SCRIPTED_TRACKING) as sim,
        TBallSimulator(
            world.build_model(robot_tee_collisions=False), n_threads=2, tracking=SCRIPTED_TRACKING
        ) as free,
    ):
        out = [sim.simulate(*min_jerk_swing(d, aim)).outcomes[0] for d, aim in cases]
        ref = [free.simulate(*min_jerk_swing(d, aim)).outcomes[0] for d, aim in cases]
    got = [(o.hit, o.tee_strike, o.tee_touch_after_contact) for o in out]
    assert got == [(True, False, False), (True, False, True), (True, False, True),
                   (True, True, True), (False, True, False)]  # fmt: skip
    for o in out:
        assert o.robot_tee_contact == (o.tee_strike or o.tee_touch_after_contact)
        assert o.tee_or_ground_contact == (o.robot_tee_contact or o.robot_ground_contact)
    # without robot-tee collisions nothing touches the tee; a touch after the first contact
    # did not change the flight, a strike before it did (it slowed the bat: a shorter hit)
    assert not any(r.robot_tee_contact or r.tee_strike for r in ref)
    for k in (0, 1, 2):
        assert out[k].distance_m == pytest.approx(ref[k].distance_m, rel=0.01)
    assert out[3].distance_m < ref[3].distance_m
    # the ball knocked off the tee by the strike is no hit
    assert not out[4].hit and not ref[4].hit
