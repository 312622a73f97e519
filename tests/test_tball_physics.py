"""Physics of the T-ball world, checked against closed forms and measured sports physics.

Ball at rest on the tee, ballistics with and without drag, restitution against a fixed bat, no
tunnelling at the arm's top bat speed, energy in flight, servo lag and saturation, and the two
scripted swings (a hit that flies forward, a swing over the ball that leaves it on the tee).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from nac_robot.tball import constants as C
from nac_robot.tball import world
from nac_robot.tball.probes import SCENE_DRAG_COEFFICIENT as CD_NOMINAL
from nac_robot.tball.probes import (
    ball_addresses,
    fire_at_fixed_bat,
    flight_models,
    free_flight,
    landing,
    no_air,
    quadratic_drag_landing,
)
from nac_robot.tball.scripted import (
    ABOVE_AIM,
    HIT_AIM,
    SCRIPTED_TRACKING,
    hold_pose,
    min_jerk_swing,
)
from nac_robot.tball.simulator import TBallSimulator

G = C.GRAVITY_MPS2
AREA = np.pi * C.BALL_RADIUS_M**2


@pytest.fixture(scope="module")
def sim() -> TBallSimulator:
    s = TBallSimulator(n_threads=2, tracking=SCRIPTED_TRACKING)
    yield s
    s.close()


# ---- the ball at rest -----------------------------------------------------------------------
def test_ball_stays_on_the_tee_for_3_s_with_the_arm_at_ready(sim):
    t, q = hold_pose(C.READY_POSE_RAD, 3.0)
    batch = TBallSimulator(n_threads=1, post_swing_s=0.0, tracking=SCRIPTED_TRACKING).simulate(
        t, q, record_every=40
    )
    o = batch.outcomes[0]
    assert o.valid and not o.hit and not o.landed and not o.tee_or_ground_contact
    ball = batch.qpos[0, :, -7:-4]
    assert batch.time_s[-1] == pytest.approx(3.0)
    assert np.max(np.linalg.norm(ball - C.BALL_REST_POSITION_M, axis=1)) < 1e-3
    # gravity compensation + servo: the arm holds its pose to within 1 mrad
    assert np.max(np.abs(batch.q_arm_rad[0] - C.READY_POSE_RAD)) < 1e-3


# ---- ballistics ---------------------------------------------------------------------------------
@pytest.mark.parametrize("which", [0, 1], ids=["full", "flight"])
def test_ballistics_without_drag_matches_the_projectile_formula(which):
    name, model, qa, va, hold = flight_models()[which]
    no_air(model)
    p0, v0 = np.array([0.0, 0.0, 1.0]), np.array([20.0, 3.0, 15.0])
    times, pos, _ = free_flight(model, qa, va, p0, v0, t_max=3.5, arm_hold=hold)
    (x, y, _), t_land = landing(times, pos)
    # z(t) = z0 + vz t - g t^2 / 2 = r
    tf = (v0[2] + np.sqrt(v0[2] ** 2 + 2 * G * (p0[2] - C.BALL_RADIUS_M))) / G
    assert t_land == pytest.approx(tf, rel=1e-3)
    assert x == pytest.approx(v0[0] * tf, rel=0.01)
    assert y == pytest.approx(v0[1] * tf, rel=0.01)


def test_drag_coefficient_of_theball_addresses():
    model = world.build_flight_model()
    qa, va = ball_addresses(model)
    d = mujoco.MjData(model)
    for v in (10.0, 30.0, 45.0):
        mujoco.mj_resetData(model, d)
        d.qpos[qa + 2] = 5.0
        d.qvel[va : va + 3] = [v, 0.0, 0.0]
        mujoco.mj_forward(model, d)
        force = d.qfrc_passive[va : va + 3]
        assert force[0] < 0 and abs(force[1]) < 1e-12 and abs(force[2]) < 1e-12
        cd = 2 * -force[0] / (C.AIR_DENSITY_KG_PER_M3 * AREA * v * v)
        assert 0.3 <= cd <= 0.5
        assert cd == pytest.approx(CD_NOMINAL, rel=0.01)  # plus a Stokes term ~1e-4 relative


@pytest.mark.parametrize("which", [0, 1], ids=["full", "flight"])
def test_drag_shortens_the_flight_as_quadratic_drag_says(which):
    name, model, qa, va, hold = flight_models()[which]
    # from 10 cm above the tee's cup (from the cup itself the rim would catch the ball)
    p0, v0 = np.array([0.0, 0.0, 0.9]), np.array([30.0, 0.0, 15.0])
    times, pos, _ = free_flight(model, qa, va, p0, v0, t_max=4.5, arm_hold=hold)
    (x, y, _), _t = landing(times, pos)
    x_ref = quadratic_drag_landing(p0, v0, CD_NOMINAL)[0]
    tf = (v0[2] + np.sqrt(v0[2] ** 2 + 2 * G * (p0[2] - C.BALL_RADIUS_M))) / G
    assert x < 0.85 * v0[0] * tf  # drag matters at 33 m/s: >15 % shorter than in vacuum
    assert x == pytest.approx(x_ref, rel=0.02)
    assert abs(y) < 1e-9


def test_backspin_lifts_theball_addresses():
    model = world.build_flight_model()
    p0, v0 = np.array([0.0, 0.0, 0.9]), np.array([30.0, 0.0, 10.0])
    x0 = landing(*free_flight(model, *ball_addresses(model), p0, v0, t_max=5.0)[:2])[0][0]
    # backspin for a ball flying +x: angular velocity about -y (w x v points up)
    spun = free_flight(model, *ball_addresses(model), p0, v0, t_max=5.0, w0=(0, -200.0, 0))
    x1 = landing(*spun[:2])[0][0]
    assert x1 > x0 + 1.0


def test_energy_in_flight():
    model = no_air(world.build_flight_model())
    p0, v0 = np.array([0.0, 0.0, 1.0]), np.array([20.0, 0.0, 15.0])
    t, pos, vel = free_flight(model, *ball_addresses(model), p0, v0, t_max=2.5)
    e = 0.5 * np.sum(vel**2, axis=1) + G * pos[:, 2]  # per unit mass [J/kg]
    # semi-implicit Euler in uniform gravity loses exactly g^2 dt^2 / 2 per step, nothing else
    dt = model.opt.timestep
    np.testing.assert_allclose(e - e[0], -(G**2) * dt * t / 2, rtol=1e-6, atol=1e-9)
    assert abs(e[-1] - e[0]) / e[0] < 1e-3
    model = world.build_flight_model()
    _t, pos, vel = free_flight(model, *ball_addresses(model), p0, v0, t_max=2.5)
    e = 0.5 * np.sum(vel**2, axis=1) + G * pos[:, 2]
    assert np.all(np.diff(e) < 0)  # air only takes energy away


# ---- bat-ball contact ---------------------------------------------------------------------------
def test_restitution_against_the_fixed_bat_falls_with_speed_as_a_baseballs_does():
    """A baseball's coefficient of restitution falls with speed: 0.546 +- 0.032 at the 26 m/s of
    the league's test against a rigid wall (Nathan 2003, Am. J. Phys. 71, 134; Adair 2002),
    ~0.50 at 40-60 m/s. Bands: 0.52-0.58 at 20-26 m/s, 0.47-0.53 at 40-60 m/s, falling in
    between. The contact's 8 mm ramped onset (scene.xml) makes the rebound independent of where
    within a fine step the surfaces meet: the spread over contact phases at one speed is below
    0.01."""
    speeds = [15.0, 20.0, 26.0, 40.0, 50.0, 60.0]
    shots = fire_at_fixed_bat(speeds, C.SWEET_SPOT_X_ON_BAT_M)
    per_phase = shots.restitution.reshape(len(speeds), -1)
    assert np.all(np.ptp(per_phase, axis=1) < 0.01), np.ptp(per_phase, axis=1)
    e = dict(zip(speeds, per_phase.mean(axis=1), strict=True))
    assert all(0.52 <= e[v] <= 0.58 for v in (20.0, 26.0)), e
    assert all(0.47 <= e[v] <= 0.53 for v in (40.0, 50.0, 60.0)), e
    assert np.all(np.diff(per_phase.mean(axis=1)) < 0), e


def test_contact_lasts_as_long_as_a_baseball_on_a_bat():
    """A baseball stays on a bat ~0.7 ms (Adair 2002; Nathan 2000, Am. J. Phys. 68, 979): the
    simulated contact, stepped at the simulator's impact step, lasts 0.5-1.0 ms at 15-50 m/s and
    shortens as the speed rises (the ball stiffens as it is compressed)."""
    speeds = [15.0, 20.0, 30.0, 40.0, 50.0]
    shots = fire_at_fixed_bat(speeds, C.SWEET_SPOT_X_ON_BAT_M, n_phase=4)
    duration = shots.contact_duration_s.reshape(len(speeds), -1).mean(axis=1)
    assert np.all((duration >= 0.5e-3) & (duration <= 1.0e-3)), duration
    assert duration[0] > duration[-1]


@pytest.mark.parametrize("angle_deg", [15.0, 25.0, 35.0])
def test_an_oblique_hit_leaves_the_ball_rolling_off_the_bat(angle_deg):
    """Baseballs leave an oblique impact close to rolling (Nathan, Cantakos, Kesman, Mathew,
    Lukasiewicz 2012, Am. J. Phys. 80, 978; Cross 2011, ch. 9): the spin ``r w`` over the
    tangential speed at separation, in the contact frame, is within 10 % of 1 at 20-40 m/s (it
    was 0.62-0.64 with a slow, soft frictional reference and a pyramidal cone)."""
    shots = fire_at_fixed_bat(
        [20.0, 30.0, 40.0], C.SWEET_SPOT_X_ON_BAT_M, n_phase=3, oblique_deg=angle_deg
    )
    assert np.all(np.abs(shots.spin_to_rolling - 1.0) <= 0.10), shots.spin_to_rolling


def test_no_tunnelling_at_one_and_a_half_times_the_top_speed_at_contact():
    """Fire the ball at 1.5x the arm's top sweet-spot speed at contact
    (C.TOP_SWEET_SPOT_SPEED_AT_CONTACT_MPS; points beyond the sweet spot move up to ~1.3x
    faster) at the handle, taper, sweet spot and near the barrel end: it must bounce back
    without its centre ever coming within a quarter of the radii of the bat's axis."""
    v = 1.5 * C.TOP_SWEET_SPOT_SPEED_AT_CONTACT_MPS
    for x_on_bat in (0.0, 0.30, C.SWEET_SPOT_X_ON_BAT_M, 0.70):
        shots = fire_at_fixed_bat([v], x_on_bat, n_phase=6)
        assert np.all(shots.restitution > 0.3), (x_on_bat, shots.restitution)
        assert np.all(shots.closest_gap_m > 0.25 * shots.contact_radius_m), x_on_bat


def test_scripted_swings_stay_below_the_top_sweet_spot_speed(sim):
    """Torque-saturated scripted swings are fast, and the searched top bounds them."""
    swings = [min_jerk_swing(d, ABOVE_AIM) for d in (0.2, 0.25, 0.3)]
    peaks = [sim.simulate(*s[:3]).outcomes[0].peak_sweet_spot_speed_mps for s in swings]
    assert 15.0 < max(peaks) <= 1.01 * C.TOP_SWEET_SPOT_SPEED_MPS, peaks


# ---- the arm's servos and the scripted swings -----------------------------------------------
def test_fast_swing_shows_servo_lag_and_torque_saturation_a_slow_one_tracks(sim):
    t, q, qd = min_jerk_swing(0.3, ABOVE_AIM)
    fast = sim.simulate(t, q, qd, record_every=4)
    t2, q2, qd2 = min_jerk_swing(2.0, ABOVE_AIM)
    slow = sim.simulate(t2, q2, qd2, record_every=40)
    lag_fast = np.max(np.abs(fast.q_des_rad[0] - fast.q_arm_rad[0]), axis=0)
    lag_slow = np.max(np.abs(slow.q_des_rad[0] - slow.q_arm_rad[0]), axis=0)
    assert lag_fast[0] > 0.1  # shoulder yaw lags by more than 0.1 rad in a 0.3 s swing
    assert fast.outcomes[0].torque_saturation_fraction > 0.05
    assert lag_slow[0] < 0.03 and np.all(lag_slow < 0.1)  # the soft wrist servos lag most
    assert lag_fast.max() > 5 * lag_slow.max()
    assert slow.outcomes[0].torque_saturation_fraction == 0.0


def test_scripted_fast_swing_hits_the_ball_forward(sim):
    t, q, qd = min_jerk_swing(0.3, HIT_AIM)
    o = sim.simulate(t, q, qd).outcomes[0]
    assert o.valid and o.hit and o.landed, o
    assert o.distance_m > 5.0  # several metres forward
    assert 10.0 < o.launch_speed_mps < 50.0
    assert -60 < o.launch_direction_deg < 60 and -10 < o.launch_angle_deg < 60
    # a ball at rest hit by a bat at speed v leaves at most at (1 + e) v, e <= 0.6, times the
    # ratio of contact-point to sweet-spot speed (< 1.25 along the barrel)
    assert o.launch_speed_mps < 1.6 * 1.25 * o.peak_sweet_spot_speed_mps
    assert o.flight_time_s > 0.3


def _closest_bat_approach(model, qpos):
    """Closest point of the bat's axis (grip -> barrel end) to the resting ball's centre over
    the recorded states: (distance [m], that point (3,))."""
    d = mujoco.MjData(model)
    p = C.BALL_REST_POSITION_M
    best = (np.inf, None)
    for qp in qpos:
        d.qpos[:] = qp
        mujoco.mj_kinematics(model, d)
        a, e = d.site(C.GRIP_SITE).xpos, d.site(C.BARREL_END_SITE).xpos
        u = e - a
        c = a + np.clip((p - a) @ u / (u @ u), 0, 1) * u
        if np.linalg.norm(p - c) < best[0]:
            best = (float(np.linalg.norm(p - c)), c.copy())
    return best


def test_swing_above_the_ball_leaves_it_on_the_tee(sim):
    # the hitting swing of the previous test with the shoulder lifted by 0.2 rad
    t, q, qd = min_jerk_swing(0.3, (HIT_AIM[0] - 0.2, *HIT_AIM[1:]))
    batch = sim.simulate(t, q, qd, record_every=1)
    o = batch.outcomes[0]
    dist, point = _closest_bat_approach(sim.model, batch.qpos[0])
    # it passes right over the ball, close but clear of it
    assert C.BALL_RADIUS_M + C.BAT_BARREL_RADIUS_M < dist < 0.3
    assert point[2] > C.BALL_REST_POSITION_M[2] and np.linalg.norm(point[:2]) < 0.05
    assert o.valid and not o.hit and not o.landed
    assert o.peak_sweet_spot_speed_mps > 15.0  # it was a fast swing
    assert np.linalg.norm(np.array(o.final_ball_position_m) - C.BALL_REST_POSITION_M) < 1e-3
    assert o.distance_m == pytest.approx(0.0, abs=1e-3)
