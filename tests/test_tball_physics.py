"""Physics of the T-ball world, checked against closed forms and measured sports physics.

Ball at rest on the tee, ballistics with and without drag, restitution against a fixed bat, no
tunnelling at the arm's top bat speed, energy in flight, servo lag and saturation, and the two
scripted swings (a hit that flies forward, a swing over the ball that leaves it on the tee).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from mujoco import rollout
from scipy.integrate import solve_ivp

from nac_robot.tball import constants as C
from nac_robot.tball import world
from nac_robot.tball.scripted import ABOVE_AIM, HIT_AIM, hold_pose, min_jerk_swing
from nac_robot.tball.simulator import TBallSimulator

G = 9.81
AREA = np.pi * C.BALL_RADIUS_M**2
CD_NOMINAL = 0.35  # scene.xml: fluidcoef[0] = 0.175 = Cd / 2
STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


@pytest.fixture(scope="module")
def sim() -> TBallSimulator:
    s = TBallSimulator(n_threads=2)
    yield s
    s.close()


# ---- helpers ------------------------------------------------------------------------------------
def _free_flight(model, ball_qpos, ball_qvel, p0, v0, *, t_max, w0=(0.0, 0.0, 0.0), arm_hold=None):
    """Launch the ball at p0 [m] with v0 [m/s] (spin w0 [rad/s]); return times, positions."""
    d = mujoco.MjData(model)
    if arm_hold is not None:
        qadr = [model.joint(n).qposadr[0] for n in C.ARM_JOINTS]
        d.qpos[qadr] = arm_hold
    d.qpos[ball_qpos : ball_qpos + 3] = p0
    d.qvel[ball_qvel : ball_qvel + 3] = v0
    d.qvel[ball_qvel + 3 : ball_qvel + 6] = w0
    init = np.empty(mujoco.mj_stateSize(model, STATE))
    mujoco.mj_getState(model, d, init, STATE)
    n = int(t_max / model.opt.timestep)
    ctrl = np.zeros((1, n, model.nu)) if arm_hold is None else np.tile(arm_hold, (1, n, 1))
    st, _ = rollout.rollout(model, d, init[None], ctrl, initial_warmstart=np.zeros((1, model.nv)))
    times = np.concatenate([[0.0], st[0, :, 0]])
    pos = np.concatenate([np.asarray(p0, float)[None], st[0, :, 1 + ball_qpos : 4 + ball_qpos]])
    vel = np.concatenate(
        [np.asarray(v0, float)[None], st[0, :, 1 + model.nq + ball_qvel : 4 + model.nq + ball_qvel]]
    )
    return times, pos, vel


def _landing(times, pos):
    """Interpolated (x, y) and time where the ball centre first comes down to z = r."""
    z = pos[:, 2] - C.BALL_RADIUS_M
    k = int(np.argmax((z[1:] <= 0) & (z[:-1] > 0))) + 1
    assert z[k] <= 0 < z[k - 1], "the ball did not land"
    a = z[k - 1] / (z[k - 1] - z[k])
    return pos[k - 1] + a * (pos[k] - pos[k - 1]), times[k - 1] + a * (times[k] - times[k - 1])


def _no_air(model):
    model.opt.density = 0.0
    model.opt.viscosity = 0.0
    return model


def _quadratic_drag_landing(p0, v0, cd):
    """Reference: m dv/dt = -m g z - 0.5 rho Cd A |v| v, integrated by scipy (RK45, tight tol)."""
    k = 0.5 * C.AIR_DENSITY_KG_PER_M3 * cd * AREA / C.BALL_MASS_KG

    def f(_t, y):
        v = y[3:]
        return np.concatenate([v, -k * np.linalg.norm(v) * v - [0, 0, G]])

    def ground(_t, y):
        return y[2] - C.BALL_RADIUS_M

    ground.terminal, ground.direction = True, -1
    sol = solve_ivp(f, (0, 20), np.concatenate([p0, v0]), events=ground, rtol=1e-10, atol=1e-10)
    return sol.y_events[0][0][:3]


def _ball(model):
    """The ball's qpos and qvel addresses in ``model``."""
    j = model.joint(C.BALL_JOINT)
    return int(j.qposadr[0]), int(j.dofadr[0])


def _models():
    """(name, model, ball qpos address, ball qvel address, arm pose to hold or None)."""
    full = world.build_model()
    flight = world.build_flight_model()
    return [
        ("full", full, *_ball(full), np.array(C.READY_POSE_RAD)),
        ("flight", flight, *_ball(flight), None),
    ]


# ---- the ball at rest -----------------------------------------------------------------------
def test_ball_stays_on_the_tee_for_3_s_with_the_arm_at_ready(sim):
    t, q = hold_pose(C.READY_POSE_RAD, 3.0)
    batch = TBallSimulator(n_threads=1, post_swing_s=0.0).simulate(t, q, record_every=40)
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
    name, model, qa, va, hold = _models()[which]
    _no_air(model)
    p0, v0 = np.array([0.0, 0.0, 1.0]), np.array([20.0, 3.0, 15.0])
    times, pos, _ = _free_flight(model, qa, va, p0, v0, t_max=3.5, arm_hold=hold)
    (x, y, _), t_land = _landing(times, pos)
    # z(t) = z0 + vz t - g t^2 / 2 = r
    tf = (v0[2] + np.sqrt(v0[2] ** 2 + 2 * G * (p0[2] - C.BALL_RADIUS_M))) / G
    assert t_land == pytest.approx(tf, rel=1e-3)
    assert x == pytest.approx(v0[0] * tf, rel=0.01)
    assert y == pytest.approx(v0[1] * tf, rel=0.01)


def test_drag_coefficient_of_the_ball():
    model = world.build_flight_model()
    qa, va = _ball(model)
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
    name, model, qa, va, hold = _models()[which]
    # from 10 cm above the tee's cup (from the cup itself the rim would catch the ball)
    p0, v0 = np.array([0.0, 0.0, 0.9]), np.array([30.0, 0.0, 15.0])
    times, pos, _ = _free_flight(model, qa, va, p0, v0, t_max=4.5, arm_hold=hold)
    (x, y, _), _t = _landing(times, pos)
    x_ref = _quadratic_drag_landing(p0, v0, CD_NOMINAL)[0]
    tf = (v0[2] + np.sqrt(v0[2] ** 2 + 2 * G * (p0[2] - C.BALL_RADIUS_M))) / G
    assert x < 0.85 * v0[0] * tf  # drag matters at 33 m/s: >15 % shorter than in vacuum
    assert x == pytest.approx(x_ref, rel=0.02)
    assert abs(y) < 1e-9


def test_backspin_lifts_the_ball():
    model = world.build_flight_model()
    p0, v0 = np.array([0.0, 0.0, 0.9]), np.array([30.0, 0.0, 10.0])
    x0 = _landing(*_free_flight(model, *_ball(model), p0, v0, t_max=5.0)[:2])[0][0]
    # backspin for a ball flying +x: angular velocity about -y (w x v points up)
    spun = _free_flight(model, *_ball(model), p0, v0, t_max=5.0, w0=(0, -200.0, 0))
    x1 = _landing(*spun[:2])[0][0]
    assert x1 > x0 + 1.0


def test_energy_in_flight():
    model = _no_air(world.build_flight_model())
    p0, v0 = np.array([0.0, 0.0, 1.0]), np.array([20.0, 0.0, 15.0])
    t, pos, vel = _free_flight(model, *_ball(model), p0, v0, t_max=2.5)
    e = 0.5 * np.sum(vel**2, axis=1) + G * pos[:, 2]  # per unit mass [J/kg]
    # semi-implicit Euler in uniform gravity loses exactly g^2 dt^2 / 2 per step, nothing else
    dt = model.opt.timestep
    np.testing.assert_allclose(e - e[0], -(G**2) * dt * t / 2, rtol=1e-6, atol=1e-9)
    assert abs(e[-1] - e[0]) / e[0] < 1e-3
    model = world.build_flight_model()
    _t, pos, vel = _free_flight(model, *_ball(model), p0, v0, t_max=2.5)
    e = 0.5 * np.sum(vel**2, axis=1) + G * pos[:, 2]
    assert np.all(np.diff(e) < 0)  # air only takes energy away


# ---- bat-ball contact ---------------------------------------------------------------------------
def _fire_at_fixed_bat(speeds, x_on_bat, n_phase=8, seed=0):
    """Fire the ball straight down onto the fixed, horizontal bat at ``x_on_bat`` [m] from the
    grip, with random contact phases within a time step; no gravity, no air. Returns
    (speeds (N,), rebound vz / incoming speed (N,), closest centre-axis distance (N,),
    contact radius sum (N,))."""
    model = _no_air(world.build_fixed_bat_model())
    model.opt.gravity[:] = 0.0
    d = mujoco.MjData(model)
    o = np.array(world.FIXED_BAT_ORIGIN_M)
    axis_point = o + [x_on_bat, 0, 0]
    geom = next(
        model.geom(f"bat/{g}")
        for g in ("handle", "taper", "barrel")
        if abs(model.geom(f"bat/{g}").pos[0] - x_on_bat) <= model.geom(f"bat/{g}").size[1]
    )
    rsum = C.BALL_RADIUS_M + geom.size[0]
    rng = np.random.default_rng(seed)
    v_all = np.repeat(np.asarray(speeds, float), n_phase)
    init = np.empty((v_all.size, mujoco.mj_stateSize(model, STATE)))
    for i, v in enumerate(v_all):
        mujoco.mj_resetData(model, d)
        d.qpos[:3] = axis_point + [0, 0, rsum + 1e-3 + rng.uniform(0, v * model.opt.timestep)]
        d.qvel[:3] = [0, 0, -v]
        mujoco.mj_getState(model, d, init[i], STATE)
    n = int(0.006 / model.opt.timestep)
    st, _ = rollout.rollout(
        model,
        d,
        init,
        np.zeros((v_all.size, n, 0)),
        initial_warmstart=np.zeros((v_all.size, model.nv)),
    )
    gap = st[:, :, 3] - axis_point[2]  # ball centre height above the bat's axis
    return v_all, st[:, -1, 1 + 7 + 2] / v_all, gap.min(axis=1), rsum


def test_restitution_against_the_fixed_bat_is_that_of_a_baseball():
    """A baseball on a wood bat: e ~ 0.5 (Nathan 2003). The contact's ramped onset (scene.xml)
    makes the rebound independent of where within a time step the surfaces meet: the spread
    over contact phases at one speed is a hundredth, where a stiff onset gives ~0.09."""
    speeds, e, _gap, _r = _fire_at_fixed_bat([5.0, 15.0, 30.0, 45.0], C.SWEET_SPOT_X_ON_BAT_M)
    assert np.all((e >= 0.4) & (e <= 0.6)), e
    assert 0.45 <= e.mean() <= 0.55
    per_phase = e.reshape(4, -1)
    assert np.all(np.ptp(per_phase, axis=1) < 0.02), np.ptp(per_phase, axis=1)
    # a linear damped spring with a ramped onset: e grows a little with speed, then levels off
    per_speed = per_phase.mean(axis=1)
    assert np.ptp(per_speed) < 0.12, per_speed
    assert np.ptp(per_speed[1:]) < 0.05, per_speed


def test_no_tunnelling_at_one_and_a_half_times_the_top_speed_at_contact():
    """Fire the ball at 1.5x the arm's top sweet-spot speed at contact
    (C.TOP_SWEET_SPOT_SPEED_AT_CONTACT_MPS; points beyond the sweet spot move up to ~1.3x
    faster) at the handle, taper, sweet spot and near the barrel end: it must bounce back
    (vz > 0) without its centre ever reaching the bat's axis."""
    v = 1.5 * C.TOP_SWEET_SPOT_SPEED_AT_CONTACT_MPS
    for x_on_bat in (0.0, 0.30, C.SWEET_SPOT_X_ON_BAT_M, 0.70):
        _v, e, gap, rsum = _fire_at_fixed_bat([v], x_on_bat, n_phase=6)
        assert np.all(e > 0.3), (x_on_bat, e)
        assert np.all(gap > 0.25 * rsum), (x_on_bat, gap)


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
