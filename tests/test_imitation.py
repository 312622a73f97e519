"""Imitation: mink IK against forward kinematics, the DMP fit, and the executed default swing."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from nac_robot.errors import ConfigError, InvalidInputError
from nac_robot.primitives import fit_primitive
from nac_robot.swing.demonstration import Demonstration, save_demonstration
from nac_robot.swing.ik import IKSettings, solve_ik
from nac_robot.swing.imitation import ImitationConfig, sweet_spot_path
from nac_robot.swing.kinetic_chain import default_demonstration
from nac_robot.tball import constants as C
from nac_robot.tball.simulator import TBallSimulator
from nac_robot.tball.world import build_model

V_MAX = np.array(ImitationConfig().velocity_limits_radps)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model()


def _ik(model, demo, velocity_limits_radps=V_MAX, **settings):
    return solve_ik(
        model,
        demo,
        joint_names=C.ARM_JOINTS,
        site_name=C.SWEET_SPOT_SITE,
        q_start_rad=C.READY_POSE_RAD,
        velocity_limits_radps=velocity_limits_radps,
        settings=IKSettings(**settings),
    )


@pytest.fixture(scope="module")
def default_ik(model):
    demo = default_demonstration()
    return demo, _ik(model, demo)


def _site_quat(model, data) -> np.ndarray:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, data.site_xmat[model.site(C.SWEET_SPOT_SITE).id])
    return quat


def test_ik_tracks_the_default_demonstration_within_limits(model, default_ik) -> None:
    demo, ik = default_ik
    err = ik.error_summary()
    assert err["ik_position_error_mm"]["max"] < 5.0
    assert err["ik_orientation_error_deg"]["max"] < 2.0
    # Joint limits hold along the whole path, and so do the velocity limits between samples.
    assert (ik.joint_limit_margin_rad >= 0.0).all()
    assert (ik.q_rad >= C.JOINT_LOWER_RAD).all() and (ik.q_rad <= C.JOINT_UPPER_RAD).all()
    speed = np.abs(np.diff(ik.q_rad, axis=0)) / np.diff(ik.t_s)[:, None]
    assert (speed <= V_MAX * (1 + 1e-9)).all()
    # The reported errors are those of an independent forward kinematics of the joint path.
    fk = sweet_spot_path(model, ik.q_rad)
    np.testing.assert_allclose(fk, ik.position_m, atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.norm(fk - demo.position_m, axis=1), ik.position_error_m, atol=1e-12
    )
    # A continuous path: no joint jumps more than the velocity limit allows in one sample.
    assert np.abs(np.diff(ik.q_rad, axis=0)).max() < 0.05


def test_ik_recovers_a_path_made_by_forward_kinematics(model) -> None:
    """A swing generated from a known joint path is exactly reachable. Without a posture task the
    IK reproduces its Cartesian path to round-off; the posture task (cost c per rad against 1 per
    m) pulls the solution off by an error that scales as c^2: the weighted least-squares
    optimum of two competing tasks."""
    data = mujoco.MjData(model)
    qadr = [model.joint(j).qposadr[0] for j in C.ARM_JOINTS]
    t = np.linspace(0.0, 0.5, 251)
    shape = np.sin(0.5 * np.pi * t / 0.5) ** 2  # rest -> moving
    q_true = C.READY_POSE_RAD + np.outer(shape, [1.2, -0.2, 0.3, 0.4, 0.3, -0.3, -0.4])
    pos, quat = [], []
    for q in q_true:
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        pos.append(data.site_xpos[model.site(C.SWEET_SPOT_SITE).id].copy())
        quat.append(_site_quat(model, data))
    demo = Demonstration(t, np.array(pos), np.array(quat))
    exact = _ik(model, demo, posture_cost=0.0)
    assert exact.position_error_m.max() < 1e-9
    assert np.degrees(exact.orientation_error_rad.max()) < 1e-4
    assert np.abs(exact.q_rad[0] - C.READY_POSE_RAD).max() < 1e-3  # starts where it should
    default = _ik(model, demo)  # posture cost 1e-3
    assert default.position_error_m.max() < 2e-5  # 20 micrometres
    strong = _ik(model, demo, posture_cost=1e-2)
    ratio = strong.position_error_m.max() / default.position_error_m.max()
    assert ratio == pytest.approx(100.0, rel=0.02)


def test_velocity_limit_holds_and_a_too_fast_demo_is_refused(model) -> None:
    demo = default_demonstration()
    slow = np.full(7, 4.0)  # the default swing needs 8.4 rad/s at the shoulder
    ik = _ik(model, demo, velocity_limits_radps=slow, check_reach=False)
    speed = np.abs(np.diff(ik.q_rad, axis=0)) / np.diff(ik.t_s)[:, None]
    assert speed.max() <= 4.0 * (1 + 1e-9)  # enforced exactly between samples
    assert ik.joint_speed_fraction.max() == pytest.approx(1.0, abs=1e-6)  # and active
    with pytest.raises(InvalidInputError, match=r"row \d+ .*fast enough \(shoulder_yaw at its 4"):
        _ik(model, demo, velocity_limits_radps=slow)


def test_unreachable_row_is_named(model, tmp_path) -> None:
    demo = default_demonstration()
    pos = demo.position_m.copy()
    pos[200:] += [0.0, -1.5, 0.0]  # 1.5 m further from the shoulder than the arm reaches
    path = save_demonstration(Demonstration(demo.t_s, pos, demo.quat_wxyz), tmp_path / "far.csv")
    from nac_robot.swing.demonstration import load_demonstration  # noqa: PLC0415

    with pytest.raises(InvalidInputError, match=r"far.csv: row 200 \(line 202\).*cannot"):
        _ik(model, load_demonstration(path))
    with pytest.raises(InvalidInputError, match=r"row 0 .*cannot reach this pose"):
        _ik(model, Demonstration(demo.t_s, pos + [0.0, 0.0, 2.0], demo.quat_wxyz))


def test_dmp_fit_reproduces_the_ik_paths(default_ik) -> None:
    _, ik = default_ik
    fit = fit_primitive(ik.t_s, ik.q_rad, ImitationConfig().n_basis)
    assert fit.dmp.n_dofs == 7 and fit.dmp.n_params == 7 * 15
    # RMS below 1% of each joint's range: of its range of motion in the swing, and (weaker) of
    # its joint-limit range.
    assert (fit.rmse_rad < 0.01 * fit.motion_range_rad).all(), fit.rmse_rad / fit.motion_range_rad
    assert (fit.rmse_rad < 0.01 * (C.JOINT_UPPER_RAD - C.JOINT_LOWER_RAD)).all()
    # One shared phase: start, goal and duration are the path's; the rollout starts at rest.
    np.testing.assert_allclose(fit.q_rad[0], ik.q_rad[0], atol=1e-12)
    np.testing.assert_allclose(fit.dmp.goal, ik.q_rad[-1], atol=1e-12)
    assert fit.dmp.duration_s == pytest.approx(ik.t_s[-1])
    assert np.abs(fit.qd_radps[0]).max() == 0.0


def test_default_imitated_swing_hits_without_a_tee_strike(model, default_ik) -> None:
    """The imitated swing meets the ball first (its follow-through may clip the cup afterwards)
    within the joint limits; its tracking and distance: ``tests/test_computed_torque.py``."""
    _, ik = default_ik
    fit = fit_primitive(ik.t_s, ik.q_rad, ImitationConfig().n_basis)
    with TBallSimulator(model, n_threads=1) as sim:
        outcome = sim.simulate(fit.t_s, fit.q_rad[None], fit.qd_radps[None]).outcomes[0]
    assert outcome.valid and outcome.hit and outcome.fair, outcome
    assert not outcome.tee_strike and not outcome.robot_ground_contact
    assert outcome.joint_limit_hits == 0


def test_imitation_config_validation() -> None:
    with pytest.raises(ConfigError, match="n_basis must be an integer >= 2"):
        ImitationConfig(n_basis=1)
    with pytest.raises(ConfigError, match="velocity_limits_radps must be 7 positive"):
        ImitationConfig(velocity_limits_radps=(1.0, 2.0))
    assert math.isclose(ImitationConfig().dmp_dt_s, 0.002)


@pytest.mark.slow
@pytest.mark.parametrize(
    "change",
    [
        {"attack_angle_deg": 7.0},
        {"attack_angle_deg": 13.0},
        {"undercut_m": 0.017},
        {"undercut_m": 0.028},
        {"contact_speed_mps": 17.0},
    ],
)
def test_imitated_swing_hits_near_the_default(model, change) -> None:
    """The hit is not a knife-edge of the default demonstration: nearby demonstrations hit too."""
    from nac_robot.swing.kinetic_chain import SwingDemoConfig  # noqa: PLC0415

    demo = default_demonstration(SwingDemoConfig(**change))
    ik = _ik(model, demo)
    assert ik.position_error_m.max() < 5e-3
    fit = fit_primitive(ik.t_s, ik.q_rad, ImitationConfig().n_basis)
    with TBallSimulator(model, n_threads=1) as sim:
        outcome = sim.simulate(fit.t_s, fit.q_rad[None], fit.qd_radps[None]).outcomes[0]
    assert outcome.valid and outcome.hit, (change, outcome)
