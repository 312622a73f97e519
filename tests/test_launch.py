"""The launch and the free flight from it: every distance is explained by its launch.

The launch read-outs on constructed contact arrays; the spin in the world frame against MuJoCo's
own; a second bat contact and a ball-arm contact in constructed swings; fair and foul hits; and
real swings whose recorded launch state (position, velocity, spin), re-integrated by the
independent scipy reference (``nac_robot.tball.reference_flight``), lands within 1 % of
``distance_m`` (of the carry for a foul ball).
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.primitives import DMP
from nac_robot.swing.reward import SwingRewardWeights
from nac_robot.swing.task import TBallSwingTask
from nac_robot.tball import TBallSimulator, world
from nac_robot.tball import constants as C
from nac_robot.tball.launch import (
    contact_onsets,
    last_touch_step,
    launch_from_track,
    world_spin,
)
from nac_robot.tball.reference_flight import launch_errors
from nac_robot.tball.scripted import (
    HIT_AIM,
    SCRIPTED_TRACKING,
    min_jerk_swing,
    varied_swings,
    yaw_swing,
)

SWINGS = Path(__file__).parent / "data" / "swings"


def _rows(n, *spans):
    """A (1, n) bool array, True inside each ``[a, b)`` of ``spans``."""
    a = np.zeros((1, n), dtype=bool)
    for lo, hi in spans:
        a[0, lo:hi] = True
    return a


# ---- read-outs on constructed arrays ------------------------------------------------------------
@pytest.mark.parametrize(
    ("touch", "ground", "step"),
    [
        ([(0, 40), (60, 66)], [], 65),  # resting on the tee, hit: the last bat contact
        ([(0, 40), (60, 66), (70, 72)], [], 71),  # the tee touches it again after the bat
        ([(0, 40), (60, 66), (90, 95)], [(80, 85)], 65),  # touched after landing: not counted
        ([], [(10, 20)], -1),  # never touched
        ([(50, 55)], [(10, 20)], -1),  # touched only after landing
    ],
)
def test_launch_is_the_last_touch_before_the_first_ground_contact(touch, ground, step):
    k = last_touch_step(_rows(100, *touch), _rows(100, *ground))
    assert k.tolist() == [step]


def test_launch_state_is_the_state_after_that_step():
    n = 50
    time_s = (np.arange(n) + 1.0)[None] * 1e-3
    ball = np.zeros((1, n, 13))
    ball[0, :, 0] = np.arange(n)  # x = step index
    ball[0, :, 3] = 1.0  # identity orientation
    ball[0, :, 7:10] = [20.0, 1.0, 5.0]
    ball[0, :, 10:13] = [0.0, -150.0, 0.0]
    lau = launch_from_track(time_s, ball, _rows(n, (0, 30)), _rows(n))
    assert lau.step[0] == 29 and lau.time_s[0] == pytest.approx(0.030)
    assert lau.position_m[0, 0] == 29.0
    np.testing.assert_array_equal(lau.velocity_mps[0], [20.0, 1.0, 5.0])
    np.testing.assert_allclose(lau.spin_radps[0], [0.0, -150.0, 0.0])
    none = launch_from_track(time_s, ball, _rows(n), _rows(n))
    assert none.step[0] == -1 and np.isnan(none.time_s[0]) and np.all(np.isnan(none.spin_radps))


def test_separate_contacts_need_a_gap():
    c = np.concatenate(
        [
            _rows(60, (10, 17)),  # one contact
            _rows(60, (10, 14), (15, 18)),  # one step of chatter within one impact
            _rows(60, (10, 14), (30, 36)),  # two
            _rows(60, (5, 8), (20, 22), (40, 41)),  # three
            _rows(60),  # none
        ]
    )
    assert contact_onsets(c, min_gap_steps=4).tolist() == [1, 1, 2, 3, 0]
    with pytest.raises(InvalidInputError, match="min_gap_steps"):
        contact_onsets(c, 0)
    with pytest.raises(InvalidInputError, match=r"\(B, N\)"):
        last_touch_step(np.zeros(3, bool), np.zeros(3, bool))


def test_spin_in_the_world_frame_is_mujocos():
    """MuJoCo's free joint holds the angular velocity in the ball's body frame; rotated by the
    ball's orientation it is the world-frame angular velocity MuJoCo itself reports."""
    model = world.build_flight_model()
    d = mujoco.MjData(model)
    j = model.joint(C.BALL_JOINT)
    rng = np.random.default_rng(4)
    for _ in range(10):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        body = rng.normal(scale=100.0, size=3)
        d.qpos[j.qposadr[0] + 3 : j.qposadr[0] + 7] = quat
        d.qvel[j.dofadr[0] + 3 : j.dofadr[0] + 6] = body
        mujoco.mj_forward(model, d)
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(model, d, mujoco.mjtObj.mjOBJ_BODY, model.body(C.BALL_BODY).id,
                                 vel, 0)  # fmt: skip
        np.testing.assert_allclose(world_spin(quat, body), vel[:3], atol=1e-9)
        assert not np.allclose(body, vel[:3])


# ---- constructed swings -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def sim():
    """Computed-torque tracking, for the primitives."""
    with TBallSimulator(n_threads=2) as s:
        yield s


@pytest.fixture(scope="module")
def pd_sim():
    """The PD law the scripted swings were aimed for."""
    with TBallSimulator(n_threads=2, tracking=SCRIPTED_TRACKING) as s:
        yield s


def test_a_bat_that_catches_up_with_the_ball_is_a_second_bat_contact(pd_sim):
    """A sweep that meets the ball while still speeding up: the ball leaves faster than the bat
    (about 1.2x), the accelerating bat catches it again; a sweep that meets it at full speed
    touches it once."""
    double = pd_sim.simulate(*yaw_swing(0.2, 1.0, 0.5)).outcomes[0]
    single = pd_sim.simulate(*min_jerk_swing(0.3, HIT_AIM)).outcomes[0]
    assert double.hit and double.second_bat_contact and not double.ball_arm_contact
    assert single.hit and not single.second_bat_contact and not single.ball_arm_contact
    # the launch is after the last of the contacts: the ball it describes flies where it lands
    assert double.flight_model == "ode" and double.launch_time_s > 0.25


def test_a_ball_within_the_forearms_reach_touches_the_arm():
    """With the tee moved within the forearm's reach (0.5 m from the shoulder), a sweep of the
    arm pitched down at the ball strikes it with the forearm: ball-arm contact, no hit."""
    pitch = math.asin(0.30 / 0.50)  # the shoulder 0.30 m above the ball, 0.50 m from it
    root = world.build_mjcf()
    y = C.SHOULDER_POSITION_M[1] - 0.50 * math.cos(pitch)
    root.find("body", C.TEE_BODY).pos = [0.0, y, 0.0]
    root.find("body", C.BALL_BODY).pos = [0.0, y, C.BALL_REST_POSITION_M[2]]
    q0 = np.array(C.CONTACT_POSE_RAD)
    q0[1] = pitch
    q1 = q0.copy()
    q0[0], q1[0] = -1.2, 1.2
    t = np.linspace(0.0, 0.6, 41)
    s = t / 0.6
    q = q0 + np.outer(10 * s**3 - 15 * s**4 + 6 * s**5, q1 - q0)
    with TBallSimulator(world.compile_mjcf(root), n_threads=1) as near:
        o = near.simulate(t, q).outcomes[0]
    assert o.valid and o.ball_arm_contact and not o.hit


def _tee_turned_about_the_shoulder(angle_rad: float) -> TBallSimulator:
    """The world with tee and ball turned by ``angle_rad`` about the shoulder's vertical axis:
    the scripted hit meets the ball ``angle_rad`` earlier on its arc, so the ball leaves turned
    by that angle from the field direction."""
    root = world.build_mjcf()
    r = float(C.SHOULDER_POSITION_M[1])  # the ball's horizontal distance from the shoulder
    x, y = r * math.sin(angle_rad), r - r * math.cos(angle_rad)
    root.find("body", C.TEE_BODY).pos = [x, y, 0.0]
    root.find("body", C.BALL_BODY).pos = [x, y, C.BALL_REST_POSITION_M[2]]
    return TBallSimulator(world.compile_mjcf(root), n_threads=1, tracking=SCRIPTED_TRACKING)


def test_fair_and_foul(pd_sim):
    """A hit inside the foul lines scores its carry, one outside them nothing: the scripted hit
    (it lands ~23 deg right of the field direction), and the same swing meeting a ball placed
    15 deg earlier on its arc (measured: it lands 51 deg right, foul)."""
    swing = min_jerk_swing(0.3, HIT_AIM)
    fair = pd_sim.simulate(*swing).outcomes[0]
    with _tee_turned_about_the_shoulder(math.radians(-15.0)) as turned:
        foul = turned.simulate(*swing).outcomes[0]
    for o in (fair, foul):
        assert o.hit and o.landed and o.flight_model == "ode"
        dx, dy = np.subtract(o.landing_point_m[:2], C.TEE_POSITION_M[:2])
        assert o.carry_m == pytest.approx(math.hypot(dx, dy))
        assert o.landing_azimuth_deg == pytest.approx(math.degrees(math.atan2(dy, dx)))
    assert fair.fair and abs(fair.landing_azimuth_deg) < 45.0
    assert fair.distance_m == fair.carry_m > 5.0
    assert not foul.fair and foul.landing_azimuth_deg < -45.0
    assert foul.distance_m == 0.0 and foul.carry_m > 1.0


# ---- every distance explained by its launch ----------------------------------------------------
def assert_explained_by_launch(outcomes, min_flights):
    """Every ODE flight of ``outcomes`` re-integrated from its recorded launch state by the
    independent reference lands within 1 % of the distance it scores (of its carry if foul)."""
    errors = launch_errors(outcomes)
    assert np.all(errors[:, 0] <= 0.01), errors
    assert np.all(errors[:, 1] <= 0.01), errors
    assert len(errors) >= min_flights


def test_every_distance_of_scripted_swings_is_explained_by_its_launch(pd_sim):
    swings = varied_swings()
    outcomes = []
    for t, q, qd in swings:
        outcomes += pd_sim.simulate(t, q, qd).outcomes
    assert_explained_by_launch(outcomes, min_flights=20)
    # and the outcome's distance is the fair carry
    for o in outcomes:
        if o.valid:
            assert o.distance_m == (o.carry_m if o.fair else 0.0)


def _primitive_swings(sim) -> list[tuple[str, tuple[np.ndarray, np.ndarray, np.ndarray]]]:
    """The imitated primitive and the mean policies learn-swing learned from it, seeds 0-4
    (``tests/data/swings/``: ``nac-robot imitate``, ``nac-robot learn-swing --seed S``)."""
    out = []
    for path in sorted(SWINGS.glob("*.npz")):
        dmp = DMP.load(path)
        task = TBallSwingTask(dmp, weights=SwingRewardWeights(), simulator=sim)
        t, q, qd, _effort = task.targets(dmp.get_params()[None], None)
        out.append((path.stem, (t, q, qd)))
    return out


def test_every_distance_of_the_imitation_and_learned_swings_is_explained_by_its_launch(sim):
    swings = _primitive_swings(sim)
    assert [name for name, _ in swings] == ["imitation"] + [f"learned_seed{s}" for s in range(5)]
    outcomes = [sim.simulate(*targets).outcomes[0] for _, targets in swings]
    assert all(o.hit and o.landed and o.flight_model == "ode" for o in outcomes)
    assert_explained_by_launch(outcomes, min_flights=6)
    learned = [o.distance_m for o in outcomes[1:]]
    assert min(learned) > 1.3 * outcomes[0].distance_m  # they are learned swings, and far ones
