"""The flexible tee against its design: the ball rests in the cup, the tube's measured stiffness,
natural frequencies and damping are those stated in scene.xml, and a bat-speed strike deflects
the tube (slowing the bat by what the tube's mass allows, never lifting it) and the tube springs
back upright."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.optimize import brentq

from nac_robot.tball import constants as C
from nac_robot.tball import world
from nac_robot.tball.probes import STRIKE_PROBE_MASS_KG as PROBE_MASS_KG
from nac_robot.tball.probes import bare_tee, frequency_and_damping, roll_on, strike_tee
from nac_robot.tball.scripted import hold_pose
from nac_robot.tball.simulator import TBallSimulator

G = C.GRAVITY_MPS2
M_TUBE, L_TUBE = C.TEE_TUBE_MASS_KG, C.TEE_TUBE_LENGTH_M
I_PIVOT = M_TUBE * L_TUBE**2 / 3  # uniform rod about its end [kg m^2]
K_NET = C.TEE_BEND_STIFFNESS_NM_PER_RAD - M_TUBE * G * L_TUBE / 2  # spring minus gravity [N m/rad]


# ---- the ball at rest --------------------------------------------------------------------------
def test_ball_rests_in_the_cup_for_3_s_and_the_tube_stays_upright():
    t, q = hold_pose(C.READY_POSE_RAD, 3.0)
    with TBallSimulator(n_threads=1, post_swing_s=0.0) as sim:
        batch = sim.simulate(t, q, record_every=40)
        m = sim.model
    o = batch.outcomes[0]
    assert o.valid and not o.hit and not o.robot_tee_contact and not o.tee_strike
    bq = m.joint(C.BALL_JOINT).qposadr[0]
    drift = np.linalg.norm(batch.qpos[0, :, bq : bq + 3] - C.BALL_REST_POSITION_M, axis=1)
    assert drift.max() < 1e-4  # 0.1 mm in 3 s (the ball's weight sinks it by micrometres)
    bend = batch.qpos[0][:, [m.joint(j).qposadr[0] for j in C.TEE_BEND_JOINTS]]
    squash = batch.qpos[0][:, m.joint(C.TEE_SQUASH_JOINT).qposadr[0]]
    assert np.abs(bend).max() < 1e-6 and np.abs(squash).max() < 1e-5
    d = mujoco.MjData(m)
    d.qpos[:] = batch.qpos[0, -1]
    mujoco.mj_forward(m, d)
    rim = {m.geom(g).id for g in C.TEE_CUP_GEOMS}
    seats = {c.geom1 if c.geom2 == m.geom(C.BALL_GEOM).id else c.geom2 for c in d.contact[: d.ncon]}
    assert seats == rim  # it sits on all six sides of the rim


# ---- the tube's design --------------------------------------------------------------------------
def test_static_push_at_the_cup_deflects_the_tube_as_designed():
    model, d, _ = bare_tee()
    tube, top = model.body(C.TEE_TUBE_BODY).id, model.site(C.TEE_TOP_SITE).id
    force, n = 5.0, int(3.0 / model.opt.timestep)
    for _ in range(n):  # a constant 5 N along +x at the cup
        d.qfrc_applied[:] = 0.0
        mujoco.mj_applyFT(
            model, d, [force, 0, 0], [0, 0, 0], d.site_xpos[top], tube, d.qfrc_applied
        )
        mujoco.mj_step(model, d)
    lever = C.TEE_TOP_HEIGHT_M - C.TEE_PIVOT_HEIGHT_M
    # statics of the rod: k theta = F lever cos(theta) + m g (L / 2) sin(theta)
    k = C.TEE_BEND_STIFFNESS_NM_PER_RAD
    theta = brentq(
        lambda th: k * th - force * lever * np.cos(th) - M_TUBE * G * L_TUBE / 2 * np.sin(th), 0, 1
    )
    assert d.site_xpos[top][0] == pytest.approx(lever * np.sin(theta), rel=0.01)
    assert 0.045 < d.site_xpos[top][0] < 0.055  # the stated 5 cm under 5 N
    assert abs(d.qvel[model.joint("tee_bend_y").dofadr[0]]) < 1e-4  # settled


def test_bare_tube_bends_at_its_designfrequency_and_damping():
    model, d, _ = bare_tee()
    j = model.joint("tee_bend_y")
    d.qpos[j.qposadr[0]] = 0.05
    st = roll_on(model, d, int(0.6 / model.opt.timestep))
    omega, zeta = frequency_and_damping(st[:, 0], st[:, 1 + j.qposadr[0]])
    assert omega == pytest.approx(np.sqrt(K_NET / I_PIVOT), rel=0.02)  # 70.5 rad/s, 11.2 Hz
    c = C.TEE_BEND_DAMPING_NMS_PER_RAD
    assert zeta == pytest.approx(c / (2 * np.sqrt(K_NET * I_PIVOT)), rel=0.03)  # 0.10


def test_bare_tube_squashes_at_its_designfrequency_and_damping():
    model, d, q_eq = bare_tee()
    j = model.joint(C.TEE_SQUASH_JOINT)
    d.qpos[j.qposadr[0]] = q_eq + 1e-3
    st = roll_on(model, d, int(0.15 / model.opt.timestep))
    omega, zeta = frequency_and_damping(st[:, 0], st[:, 1 + j.qposadr[0]] - q_eq)
    k, c = C.TEE_SQUASH_STIFFNESS_N_PER_M, C.TEE_SQUASH_DAMPING_NS_PER_M
    assert omega == pytest.approx(np.sqrt(k / M_TUBE), rel=0.02)  # 447 rad/s
    assert zeta == pytest.approx(c / (2 * np.sqrt(k * M_TUBE)), rel=0.03)  # 0.10


def test_tee_with_the_ball_in_its_cup_rocks_at_the_frequency_of_rod_plus_ball():
    """The ball rides in the cup as a point mass at its centre would (plus its own inertia)."""
    model = world.build_flight_model()
    d = mujoco.MjData(model)
    j = model.joint("tee_bend_y")
    d.qvel[j.dofadr[0]] = 0.2  # a nudge: 0.2 rad/s, the ball stays seated
    st = roll_on(model, d, int(1.0 / model.opt.timestep))
    theta = st[:, 1 + j.qposadr[0]]
    h = C.BALL_REST_POSITION_M[2] - C.TEE_PIVOT_HEIGHT_M
    inertia = I_PIVOT + C.BALL_MASS_KG * (h**2 + 0.4 * C.BALL_RADIUS_M**2)
    k = K_NET - C.BALL_MASS_KG * G * h
    omega, zeta = frequency_and_damping(st[:, 0], theta)
    assert omega == pytest.approx(np.sqrt(k / inertia), rel=0.03)  # 23 rad/s, 3.7 Hz
    c = C.TEE_BEND_DAMPING_NMS_PER_RAD
    assert zeta == pytest.approx(c / (2 * np.sqrt(k * inertia)), rel=0.1)  # 0.034


# ---- a bat-speed strike ------------------------------------------------------------------------
@pytest.mark.parametrize("v", [20.0, 35.0])
def test_strike_slows_the_bat_by_the_tube_mass_and_the_tube_springs_back(v):
    t, vel, x, theta, touch = strike_tee(v)
    k_end = np.nonzero(touch)[0][-1] + 1
    after = vel[k_end]
    # the bat sweeps the tube over (contact lasts tens of ms) and loses at least what a plastic
    # collision with the tube's effective mass I / h^2 at the strike costs, m_e / (M + m_e),
    # but the tube never holds it: a small fraction of its speed, where a rigid post stops it
    h = 0.6 - C.TEE_PIVOT_HEIGHT_M
    m_e = I_PIVOT / h**2
    loss = 1 - after[0] / v
    assert 0.9 * m_e / (PROBE_MASS_KG + m_e) < loss < 0.2
    *_, rigid_touch = rigid = strike_tee(v, joints=())
    assert rigid[1][np.nonzero(rigid_touch)[0][-1] + 1, 0] < 0.0  # the rigid post throws it back
    assert abs(after[2]) < 0.02 * v and abs(after[1]) < 0.01 * v  # a push back, not a lift
    # the tube swings out (less than its folding limit) without the barrel passing through it:
    # when the barrel's axis is above the pivot, the tube's axis at that height is ahead of it
    assert 0.3 < theta.max() < C.TEE_BEND_LIMIT_RAD
    k_cross = np.argmax(x > 0.0)
    assert h * np.tan(theta[k_cross]) > x[k_cross]
    # ... and it is back upright within 2 s
    assert np.abs(theta[t > 2.0]).max() < 1e-3


def test_strike_sliding_down_the_tube_does_not_lift_the_bat():
    """A barrel moving down along the tube as it strikes it (a low, descending swing) is pushed up
    by friction only as much as the tube's own mass can take: the tube gives way along its axis.
    A tube rigid along its axis (no squash joint) lifts the bat further."""
    v, vz = 25.0, -3.0
    lift = {}
    for joints in (C.TEE_JOINTS, C.TEE_BEND_JOINTS):
        _t, vel, _x, _theta, touch = strike_tee(v, vz, joints=joints)
        lift[len(joints)] = vel[np.nonzero(touch)[0][-1] + 1, 2] - vz
    # friction drags the tube down with the bat: the bat's upward velocity change is at most
    # what moves the tube's mass at the bat's vertical speed, twice over (elastic)
    assert 0.0 < lift[3] < 2 * M_TUBE * abs(vz) / PROBE_MASS_KG
    assert lift[2] > 1.5 * lift[3]
