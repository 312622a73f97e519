"""Contract tests of the T-ball assets: every file compiles, every constant names a real element,
and the numbers in the MJCF are the physical ones the issue asks for."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest

from nac_robot.tball import constants as C
from nac_robot.tball import world


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return world.build_model()


@pytest.mark.parametrize("path", [C.ARM_XML, C.BAT_XML, C.SCENE_XML])
def test_every_asset_compiles_on_its_own(path):
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.nbody >= 2


def test_composed_and_auxiliary_models_compile(model):
    assert (model.nq, model.nv, model.nu) == (7 + 7, 7 + 6, 7)
    assert world.build_flight_model().nq == 7
    assert world.build_fixed_bat_model().nq == 7


def _exists(model, objtype, name):
    return mujoco.mj_name2id(model, objtype, name) >= 0


def test_every_name_in_constants_exists(model):
    O = mujoco.mjtObj
    checks = (
        [(O.mjOBJ_JOINT, n) for n in (*C.ARM_JOINTS, C.BALL_JOINT)]
        + [(O.mjOBJ_ACTUATOR, n) for n in C.ARM_ACTUATORS]
        + [
            (O.mjOBJ_BODY, n)
            for n in (
                *C.ARM_BODIES,
                C.HAND_BODY,
                C.ARM_BASE_BODY,
                C.BAT_BODY,
                C.TEE_BODY,
                C.PEDESTAL_BODY,
                C.BALL_BODY,
            )
        ]
        + [
            (O.mjOBJ_SITE, n)
            for n in (
                C.SWEET_SPOT_SITE,
                C.BARREL_END_SITE,
                C.GRIP_SITE,
                C.TEE_TOP_SITE,
                C.ARM_MOUNT_SITE,
            )
        ]
        + [
            (O.mjOBJ_GEOM, n)
            for n in (
                *C.ARM_GEOMS,
                *C.BAT_GEOMS,
                C.BAT_BARREL_GEOM,
                *C.TEE_GEOMS,
                C.TEE_POST_GEOM,
                C.PEDESTAL_GEOM,
                C.GROUND_GEOM,
                C.BALL_GEOM,
            )
        ]
    )
    missing = [name for objtype, name in checks if not _exists(model, objtype, name)]
    assert not missing
    assert len(C.ARM_JOINTS) == C.N_ARM_JOINTS == 7
    # shoulder to wrist: each joint's body is a descendant of the previous one's
    bodies = [model.jnt_bodyid[model.joint(n).id] for n in C.ARM_JOINTS]
    for parent, child in itertools.pairwise(bodies):
        b = child
        while b not in (parent, 0):
            b = model.body_parentid[b]
        assert b == parent
    for j, a in zip(C.ARM_JOINTS, C.ARM_ACTUATORS, strict=True):
        assert model.actuator_trnid[model.actuator(a).id, 0] == model.joint(j).id


def test_every_named_element_of_the_model_is_in_constants(model):
    """The reverse direction: nothing in the compiled world lacks a constant."""
    names = {v for v in vars(C).values() if isinstance(v, str)}
    names |= {n for v in vars(C).values() if isinstance(v, tuple) for n in v}
    O = mujoco.mjtObj
    for objtype, count in ((O.mjOBJ_BODY, model.nbody), (O.mjOBJ_JOINT, model.njnt),
                           (O.mjOBJ_GEOM, model.ngeom), (O.mjOBJ_SITE, model.nsite),
                           (O.mjOBJ_ACTUATOR, model.nu)):  # fmt: skip
        for i in range(count):
            name = mujoco.mj_id2name(model, objtype, i)
            assert name in names or (objtype == O.mjOBJ_BODY and name == "world"), name


def test_limits_gains_and_torques_match_constants(model):
    ids = [model.joint(n).id for n in C.ARM_JOINTS]
    np.testing.assert_array_equal(model.jnt_range[ids, 0], C.JOINT_LOWER_RAD)
    np.testing.assert_array_equal(model.jnt_range[ids, 1], C.JOINT_UPPER_RAD)
    assert model.jnt_limited[ids].all() and model.jnt_actfrclimited[ids].all()
    np.testing.assert_array_equal(model.jnt_actfrcrange[ids, 1], C.TORQUE_LIMIT_NM)
    np.testing.assert_array_equal(model.actuator_gainprm[:, 0], C.SERVO_KP_NM_PER_RAD)
    np.testing.assert_array_equal(-model.actuator_biasprm[:, 2], C.SERVO_KV_NMS_PER_RAD)
    # WAM/SARCOS/human class: shoulder 100-150, elbow 50-80, wrist 10-30 N m
    assert np.all((C.TORQUE_LIMIT_NM[:2] >= 100) & (C.TORQUE_LIMIT_NM[:2] <= 150))
    assert 50 <= C.TORQUE_LIMIT_NM[3] <= 80
    assert np.all((C.TORQUE_LIMIT_NM[4:] >= 10) & (C.TORQUE_LIMIT_NM[4:] <= 30))
    assert np.all(model.dof_damping[[model.joint(n).dofadr[0] for n in C.ARM_JOINTS]] > 0)
    assert np.all(model.dof_armature[[model.joint(n).dofadr[0] for n in C.ARM_JOINTS]] > 0)


def test_arm_proportions_and_masses(model):
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)  # qpos0: arm straight along the mount's +x
    shoulder = d.body(C.ARM_PREFIX + "shoulder_yaw_link").xpos
    elbow = d.body(C.ARM_PREFIX + "forearm").xpos
    wrist = d.body(C.ARM_PREFIX + "wrist_roll_link").xpos
    assert np.linalg.norm(elbow - shoulder) == pytest.approx(0.30, abs=0.03)
    assert np.linalg.norm(wrist - elbow) == pytest.approx(0.28, abs=0.03)
    np.testing.assert_allclose(shoulder, C.SHOULDER_POSITION_M, atol=1e-12)
    arm_ids = [model.body(n).id for n in C.ARM_BODIES[1:]]
    masses = model.body_mass[arm_ids]
    assert 3.0 <= masses.sum() <= 8.0  # a human arm is ~3.8 kg; a WAM forearm+upper arm ~5 kg
    upper, fore = model.body(C.ARM_PREFIX + "upper_arm"), model.body(C.ARM_PREFIX + "forearm")
    assert 1.5 <= upper.mass[0] <= 3.5 and 0.8 <= fore.mass[0] <= 2.5
    # inertia of a link is that of a rod of its mass and length, within a factor 2
    for body, length in ((upper, 0.30), (fore, 0.28)):
        rod = body.mass[0] * length**2 / 12
        assert rod / 2 < body.inertia.max() < 2 * rod


def test_bat_length_mass_and_moment_of_inertia(model):
    bat = model.body(C.BAT_BODY)
    assert bat.mass[0] == pytest.approx(C.BAT_MASS_KG)
    m_fixed = world.build_fixed_bat_model()
    d = mujoco.MjData(m_fixed)
    mujoco.mj_kinematics(m_fixed, d)
    end = d.site("bat/barrel_end").xpos
    knob_geom = m_fixed.geom("bat/knob")
    knob_end = d.geom("bat/knob").xpos - [knob_geom.size[1], 0, 0]
    assert np.linalg.norm(end - knob_end) == pytest.approx(C.BAT_LENGTH_M, abs=1e-9)
    sweet = d.site("bat/sweet_spot").xpos
    assert np.linalg.norm(end - sweet) == pytest.approx(0.16, abs=0.01)  # 0.15-0.17 m
    # parallel-axis theorem about the knob and the standard 6-inch pivot
    com_from_knob = np.linalg.norm(d.xipos[m_fixed.body("bat/bat").id] - knob_end)
    i_cm = bat.inertia[1]
    i_knob = i_cm + bat.mass[0] * com_from_knob**2
    i_6in = i_cm + bat.mass[0] * (com_from_knob - 0.1524) ** 2
    assert 0.28 <= i_knob <= 0.38, i_knob  # wood bats: ~0.30-0.35 kg m^2
    assert 0.17 <= i_6in <= 0.23, i_6in  # measured wood bats: 0.18-0.22 kg m^2
    assert 0.50 <= com_from_knob <= 0.60


def test_ball_and_air(model):
    assert model.body(C.BALL_BODY).mass[0] == pytest.approx(C.BALL_MASS_KG)
    assert model.geom(C.BALL_GEOM).size[0] == pytest.approx(C.BALL_RADIUS_M)
    assert model.opt.density == pytest.approx(C.AIR_DENSITY_KG_PER_M3)
    assert model.opt.viscosity == pytest.approx(C.AIR_VISCOSITY_PA_S)
    assert model.geom_fluid[model.geom(C.BALL_GEOM).id, 0] == 1.0  # ellipsoid fluid model on
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    np.testing.assert_allclose(d.body(C.BALL_BODY).xpos, C.BALL_REST_POSITION_M)
    np.testing.assert_allclose(
        d.site(C.TEE_TOP_SITE).xpos[2] + C.BALL_RADIUS_M, C.BALL_REST_POSITION_M[2]
    )


def _set_arm(model, d, q):
    d.qpos[[model.joint(n).qposadr[0] for n in C.ARM_JOINTS]] = q
    mujoco.mj_forward(model, d)


def test_contact_pose_puts_the_sweet_spot_on_the_ball(model):
    d = mujoco.MjData(model)
    _set_arm(model, d, C.CONTACT_POSE_RAD)
    np.testing.assert_allclose(d.site(C.SWEET_SPOT_SITE).xpos, C.BALL_REST_POSITION_M, atol=2e-3)


def test_ready_pose_is_inside_the_limits_and_touches_nothing(model):
    assert np.all(C.READY_POSE_RAD > C.JOINT_LOWER_RAD)
    assert np.all(C.READY_POSE_RAD < C.JOINT_UPPER_RAD)
    d = mujoco.MjData(model)
    _set_arm(model, d, C.READY_POSE_RAD)
    ball = model.geom(C.BALL_GEOM).id
    tee = model.geom(C.TEE_POST_GEOM).id
    for c in d.contact[: d.ncon]:
        assert {c.geom1, c.geom2} == {ball, tee}, "only the ball on the tee may touch"
    assert np.linalg.norm(d.site(C.SWEET_SPOT_SITE).xpos - C.BALL_REST_POSITION_M) > 0.5


def test_collision_filter(model):
    def collide(a, b):
        ga, gb = model.geom(a), model.geom(b)
        return bool((ga.contype[0] & gb.conaffinity[0]) or (gb.contype[0] & ga.conaffinity[0]))

    robot = (*C.ARM_GEOMS, *C.BAT_GEOMS)
    assert not any(collide(a, b) for a, b in itertools.combinations(robot, 2))
    assert all(collide(C.BALL_GEOM, g) for g in (*robot, C.GROUND_GEOM, C.TEE_POST_GEOM))
    assert all(collide(g, C.GROUND_GEOM) and collide(g, C.TEE_POST_GEOM) for g in robot)
    # every ball contact uses the ball's (restitution-tuned) parameters
    assert model.geom(C.BALL_GEOM).priority[0] > max(model.geom(g).priority[0] for g in robot)
