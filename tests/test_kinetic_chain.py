"""The kinetic-chain demonstration: its contact geometry on the demonstrated and on the planned
(IK) path, and the chain's sequence (hands ahead of the barrel, the wrist released, the elbow
extended). The bands are the targets of ``nac_robot.swing.kinetic_chain``'s sources: attack
angle 5-15 deg (good hitters swing up; Driveline 2018, pitches arrive at 4-21 deg and pro
hitters' attack angles lie in that band), undercut 1.5-3 cm below the ball's centre for backspin
(Sawicki, Hubbard & Stronge 2003), contact at the sweet spot 0.16 m from the barrel end."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from _imitation_plan import plan_ik
from scipy.spatial.transform import Rotation

from nac_robot.errors import ConfigError
from nac_robot.swing.kinetic_chain import (
    CONTACT_DISTANCE_M,
    SwingDemoConfig,
    contact_geometry,
    default_demonstration,
    solve_contact,
)
from nac_robot.tball import constants as C
from nac_robot.tball.world import build_model


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model()


@pytest.fixture(scope="module")
def planned(model):
    demo = default_demonstration()
    return demo, plan_ik(model, demo)


def _check_contact(geometry, cfg: SwingDemoConfig) -> None:
    assert geometry is not None
    assert 5.0 <= geometry.attack_angle_deg <= 15.0
    assert 0.015 - 1e-9 <= geometry.undercut_m <= 0.03 + 1e-9  # the band, to rounding
    assert geometry.from_barrel_end_m == pytest.approx(C.SWEET_SPOT_FROM_BARREL_END_M, abs=5e-3)
    assert geometry.speed_mps == pytest.approx(cfg.contact_speed_mps, rel=0.02)
    assert abs(geometry.direction_deg) < 15.0  # towards the field, fair


def test_demonstration_meets_the_ball_as_configured() -> None:
    cfg = SwingDemoConfig()
    demo = default_demonstration(cfg)
    g = contact_geometry(demo.t_s, demo.position_m, demo.rotation_matrices())
    _check_contact(g, cfg)
    assert g.time_s == pytest.approx(cfg.contact_time_s, abs=1e-4)
    assert g.attack_angle_deg == pytest.approx(cfg.attack_angle_deg, abs=0.05)
    assert g.undercut_m == pytest.approx(cfg.undercut_m, abs=2e-4)
    # before contact the bat is clear of the ball (it first touches at contact)
    before = demo.t_s < cfg.contact_time_s - 0.01
    assert g.sample >= int(np.count_nonzero(before))


@pytest.mark.parametrize(
    "change",
    [
        {"attack_angle_deg": 6.0},
        {"attack_angle_deg": 14.0},
        {"undercut_m": 0.016},
        {"contact_speed_mps": 15.0},
    ],
)
def test_contact_holds_across_the_configured_band(change) -> None:
    cfg = SwingDemoConfig(**change)
    demo = default_demonstration(cfg)
    g = contact_geometry(demo.t_s, demo.position_m, demo.rotation_matrices())
    _check_contact(g, cfg)
    assert g.attack_angle_deg == pytest.approx(cfg.attack_angle_deg, abs=0.05)


def test_planned_path_keeps_the_contact(planned) -> None:
    demo, ik = planned
    rotation = Rotation.from_quat(ik.quat_wxyz, scalar_first=True).as_matrix()
    _check_contact(contact_geometry(ik.t_s, ik.position_m, rotation), SwingDemoConfig())
    assert ik.position_error_m.max() < 1e-3


def test_planned_swing_moves_four_joints_by_at_least_0_3_rad(planned) -> None:
    _, ik = planned
    motion = np.ptp(ik.q_rad, axis=0)
    assert np.count_nonzero(motion >= 0.3) >= 4, motion
    elbow, wrist_yaw = (C.ARM_JOINTS.index(C.ARM_PREFIX + n) for n in ("elbow", "wrist_yaw"))
    assert motion[elbow] >= 0.3 and motion[wrist_yaw] >= 0.3


def test_the_chain_sequence(planned) -> None:
    """The elbow extends, the wrist starts cocked and releases through contact, and the hands
    (the grip) lead the barrel along the swing up to contact."""
    demo, ik = planned
    cfg = SwingDemoConfig()
    k_c = int(np.argmin(np.abs(demo.t_s - cfg.contact_time_s)))
    elbow, wrist_yaw = (C.ARM_JOINTS.index(C.ARM_PREFIX + n) for n in ("elbow", "wrist_yaw"))
    q = ik.q_rad
    assert q[0, elbow] - q[k_c, elbow] > 0.8  # extends from bent to nearly straight
    assert q[0, wrist_yaw] - q[k_c, wrist_yaw] > 0.8  # cocked (+) at the start, released
    speed = np.gradient(q[:, wrist_yaw], ik.t_s)
    assert speed[k_c] < 0.0  # still releasing at contact
    # the grip is ahead of the sweet spot along the sweet spot's motion while the bat moves fast
    axis = demo.rotation_matrices()[:, :, 0]
    velocity = demo.velocity_mps()
    fast = np.linalg.norm(velocity, axis=1) > 2.0
    moving = fast & (demo.t_s <= cfg.contact_time_s - 0.005)
    lead = -np.einsum("ij,ij->i", axis, velocity)  # grip = sweet spot - 0.6 m * axis
    assert (lead[moving] > 0.0).all()
    # ... and the wrist has released by contact: the bat meets the ball square to its motion
    square = lead[k_c] / np.linalg.norm(velocity[k_c])
    assert abs(square) < np.sin(np.radians(5.0))


def test_unreachable_contact_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="beyond the arm's reach"):
        solve_contact(SwingDemoConfig(elbow_contact_rad=1.2))


def test_contact_distance_is_ball_plus_barrel() -> None:
    assert CONTACT_DISTANCE_M == pytest.approx(C.BALL_RADIUS_M + C.BAT_BARREL_RADIUS_M)
