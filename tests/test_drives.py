"""The arm's drives in simulation: the delivered torque follows the motor's torque-speed envelope,
a joint under full command saturates at its no-load speed, unsaturated tracking is the PD law,
and exploration swings stay within the velocity limits (nac_robot.tball.drives, assets/arm.xml).

Each single-joint test drives one joint of the full world with gravity off (so the gravity
compensation is zero and the delivered torque is the drive's alone), the ball moved out of the
way, the other joints servoed to the contact pose."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest
from _exploration_swings import exploration_targets

from nac_robot.tball import constants as C
from nac_robot.tball import world
from nac_robot.tball.drives import Drives, envelope_torque
from nac_robot.tball.readouts import QPOS_IN_STATE
from nac_robot.tball.simulator import TBallSimulator

SHOULDER_YAW, WRIST_YAW = 0, 6


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    m = world.build_model()
    m.opt.gravity[:] = 0.0  # no gravity compensation either
    return m


@pytest.fixture(scope="module")
def drives(model) -> Drives:
    return Drives.from_model(model)


def _start(model: mujoco.MjModel, j: int, q_j: float, qd_j: float = 0.0) -> mujoco.MjData:
    """The arm at the contact pose but joint ``j`` at ``q_j`` [rad] turning at ``qd_j`` [rad/s],
    the ball 5 m to the side."""
    d = mujoco.MjData(model)
    q0 = np.array(C.CONTACT_POSE_RAD)
    q0[j] = q_j
    d.qpos[[model.joint(n).qposadr[0] for n in C.ARM_JOINTS]] = q0
    d.qvel[model.joint(C.ARM_JOINTS[j]).dofadr[0]] = qd_j
    ball = model.joint(C.BALL_JOINT).qposadr[0]
    d.qpos[ball : ball + 3] = [0.0, -5.0, 3.0]
    mujoco.mj_forward(model, d)
    return d


def test_the_drive_numbers_follow_from_the_motor_datasheet():
    """arm.xml's stall torques and back-EMF slopes are the datasheet's, geared (to rounding)."""
    np.testing.assert_allclose(
        C.STALL_TORQUE_NM,
        C.TORQUE_LIMIT_NM * C.MOTOR_STALL_TORQUE_NM / C.MOTOR_PEAK_TORQUE_NM,
        rtol=5e-4,
    )
    np.testing.assert_allclose(
        C.NO_LOAD_SPEED_RADPS, C.MOTOR_NO_LOAD_SPEED_RADPS / C.DRIVE_GEAR_RATIO, rtol=2e-3
    )
    assert C.MOTOR_STALL_TORQUE_NM == pytest.approx(12.85, abs=0.01)
    assert C.MOTOR_NO_LOAD_SPEED_RADPS == pytest.approx(251.3, abs=0.1)


def test_envelope_function_is_the_current_limit_under_the_back_emf_line():
    w = np.array([0.0, 5.0, 14.0, 15.0, 16.0, -3.0])
    tau = envelope_torque(
        np.full_like(w, 1e4), w, stall_nm=np.array(600.0), peak_nm=np.array(150.0),
        back_emf_nms_per_rad=np.array(40.0),
    )  # fmt: skip
    np.testing.assert_allclose(tau, [150.0, 150.0, 40.0, 0.0, -40.0, 150.0])
    # braking a forward-turning joint: the current limit only
    assert envelope_torque(-1e4, 10.0, stall_nm=600.0, peak_nm=150.0,
                           back_emf_nms_per_rad=40.0) == -150.0  # fmt: skip


@pytest.mark.parametrize("j", [SHOULDER_YAW, WRIST_YAW])
def test_delivered_torque_follows_the_envelope_at_several_speeds(model, drives, j):
    """Full command at speeds from 0 to beyond the no-load speed: the joint torque (its
    JOINTACTFRC read-out, the sum of the drive and back-EMF actuators clamped to the current
    limit) equals the envelope at the joint's speed within 1 % of the peak torque."""
    w0 = drives.no_load_speed_radps[j]
    sensor = int(model.sensor("torque_" + C.ARM_JOINTS[j].split("/")[-1]).adr[0])
    dof = model.joint(C.ARM_JOINTS[j]).dofadr[0]
    for frac in (0.0, 0.3, 0.6, 0.85, 0.9, 0.95, 1.0, 1.05):
        for sign in (1.0, -1.0):
            d = _start(model, j, 0.0, sign * frac * w0)
            u = np.array(C.CONTACT_POSE_RAD)
            u[j] = sign * 1e4  # far beyond any joint limit: a full command
            d.ctrl[:] = drives.controls(u)
            mujoco.mj_forward(model, d)
            expected = drives.delivered_torque(sign * 1e9, d.qvel[dof])[j]
            got = d.sensordata[sensor]
            assert got == pytest.approx(expected, abs=0.01 * drives.peak_torque_nm[j]), (frac, sign)
            if frac >= 0.95:  # on the back-EMF line, not at the current limit
                assert abs(got) < drives.peak_torque_nm[j]


@pytest.mark.parametrize("j", [SHOULDER_YAW, WRIST_YAW])
@pytest.mark.parametrize("with_friction", [False, True])
def test_full_command_without_load_saturates_at_the_no_load_speed(model, drives, j, with_friction):
    """Joint j (its axis vertical; contacts, air and its joint limit off; the other joints
    held still by an armature of 1e6 kg m^2) under a full command for 1 s: its speed rises to
    the no-load speed and settles there within 0.1 %, never passing it; with the transmission's
    viscous friction c it settles at the drive's and the friction's balance, w0 b / (b + c),
    2-4 % lower."""
    m = copy.copy(model)
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    m.opt.density = m.opt.viscosity = 0.0
    m.jnt_limited[m.joint(C.ARM_JOINTS[j]).id] = 0
    others = [m.joint(n).dofadr[0] for i, n in enumerate(C.ARM_JOINTS) if i != j]
    m.dof_armature[others] = 1e6  # the rest of the arm held still: as good as rigid
    dof = m.joint(C.ARM_JOINTS[j]).dofadr[0]
    if not with_friction:
        m.dof_damping[:] = 0.0
    d = _start(m, j, 0.0)
    u = np.array(C.CONTACT_POSE_RAD)
    u[j] = 1e6
    d.ctrl[:] = drives.controls(u)
    speeds = np.empty(int(1.0 / m.opt.timestep))
    for k in range(speeds.size):
        mujoco.mj_step(m, d)
        speeds[k] = d.qvel[dof]
    w0, b, c = drives.no_load_speed_radps[j], drives.back_emf_nms_per_rad[j], m.dof_damping[dof]
    settled = w0 * b / (b + c)
    assert speeds.max() <= settled * (1 + 1e-3)
    assert speeds[-1] == pytest.approx(settled, rel=1e-3)
    assert np.all(np.abs(speeds[-100:] - speeds[-1]) < 1e-3 * w0)  # settled, not still rising


def test_unsaturated_tracking_is_the_old_pd_law(model, drives):
    """Well inside the envelope the delivered torque is kp (u - q) - kv qdot, the PD servo
    of one position actuator per joint, to rounding."""
    rng = np.random.default_rng(0)
    d = _start(model, SHOULDER_YAW, 0.0)
    arm_q = [model.joint(n).qposadr[0] for n in C.ARM_JOINTS]
    arm_v = [model.joint(n).dofadr[0] for n in C.ARM_JOINTS]
    for _ in range(20):
        d.qpos[arm_q] = np.array(C.CONTACT_POSE_RAD) + rng.normal(0, 0.2, 7)
        d.qvel[arm_v] = rng.normal(0, 0.3, 7)
        u = d.qpos[arm_q] + rng.normal(0, 0.005, 7)
        d.ctrl[:] = drives.controls(u)
        mujoco.mj_forward(model, d)
        pd = drives.kp_nm_per_rad * (u - d.qpos[arm_q]) - drives.kv_nms_per_rad * d.qvel[arm_v]
        assert np.all(np.abs(pd) < 0.5 * drives.peak_torque_nm)  # unsaturated by construction
        np.testing.assert_allclose(d.qfrc_actuator[arm_v], pd, rtol=1e-9, atol=1e-9)


def test_exploration_episodes_stay_within_the_velocity_limits():
    """The exploration of test_arm_limits (per-step noise of 50 rad/s^2, PoWER's parameter noise
    of 1 rad, from the imitation and a learned swing sped up to 0.3 of its duration).

    A drive cannot turn its joint faster than its no-load speed, but the rest of the arm can: a
    distal joint is whipped open by the inertial (velocity-product and reaction) torques of the
    swinging arm, as a batter's wrist is, and its drive can then only brake it, with at most its
    peak torque. So the shoulder joints, which nothing upstream whips, stay within 5 % of their
    no-load speeds (the margin: the bat's reaction on them; measured 1.04), while elbow and wrist
    may pass theirs; they stay within 2.4 times them (measured: elbow 1.10, wrist pitch 1.58,
    wrist yaw 2.17, all in PoWER's parameter noise at 0.3 of a swing's duration; at its own
    duration every joint stays within 1.01)."""
    sim = TBallSimulator(time_limit_s=1.6)  # > the longest swing, 0.9 s x exp(4.5 x 0.1)
    limits = sim.drives.no_load_speed_radps
    arm_v = np.array([sim.model.joint(n).dofadr[0] for n in C.ARM_JOINTS])
    worst = np.zeros(7)
    try:
        for targets in exploration_targets(sim, (1.0, 0.3), per_batch=4):
            t, q, qd, _ = sim.validate(*targets)
            n = int(np.ceil((t[-1] + sim.post_swing_s) / sim.dt))
            ctrl, _ = sim.control_sequence(t, q, qd, n)
            init = sim.initial_states(q[:, 0])
            st, _, _ = sim._rollout(sim.model, sim._datas, init, ctrl, "rollout")
            qvel = st[:, :, QPOS_IN_STATE + sim.model.nq + arm_v]  # (B, n, 7)
            worst = np.maximum(worst, np.abs(qvel).max(axis=(0, 1)))
    finally:
        sim.close()
    ratio = worst / limits
    assert np.all(ratio[:3] <= 1.05), ratio
    assert np.all(ratio[3:] <= 2.4), ratio
    assert worst[SHOULDER_YAW] > 0.5 * limits[SHOULDER_YAW]  # the batch does swing fast
