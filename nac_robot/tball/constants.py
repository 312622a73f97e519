"""Names, paths and fixed numbers of the T-ball world (one place for all of them).

Every name here is the *compiled* name in the model returned by
:func:`nac_robot.tball.world.build_model`: ``dm_control.mjcf`` prefixes the elements of an attached
model with its model name, so the arm's joints are ``arm/shoulder_yaw`` ... and the bat, attached at
the arm's hand, is ``arm/bat/...``. World frame: z up, field direction +x, tee at the origin.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

# --- asset paths: package data nac_robot.assets (assets/, mapped by pyproject.toml) ----------
ASSETS_DIR: Path = Path(str(resources.files("nac_robot.assets")))
ARM_XML: Path = ASSETS_DIR / "arm.xml"
BAT_XML: Path = ASSETS_DIR / "bat.xml"
SCENE_XML: Path = ASSETS_DIR / "scene.xml"

# --- name scopes given by the composition in world.py ------------------------------------------
ARM_PREFIX = "arm/"
BAT_PREFIX = "arm/bat/"

# --- arm ---------------------------------------------------------------------------------------
_ARM_JOINT_LOCAL = tuple(
    "shoulder_yaw shoulder_pitch shoulder_roll elbow wrist_roll wrist_pitch wrist_yaw".split()
)
N_ARM_JOINTS = 7
ARM_JOINTS: tuple[str, ...] = tuple(ARM_PREFIX + n for n in _ARM_JOINT_LOCAL)
"""The 7 hinge joints, shoulder to wrist."""
ARM_ACTUATORS: tuple[str, ...] = tuple(ARM_PREFIX + n for n in _ARM_JOINT_LOCAL)
"""One drive per joint (the PD servo within its torque-speed envelope), same order as
:data:`ARM_JOINTS`; its control is the servo target [rad] (:mod:`~nac_robot.tball.drives`)."""
ARM_BACK_EMF_ACTUATORS: tuple[str, ...] = tuple(
    ARM_PREFIX + n + "_back_emf" for n in _ARM_JOINT_LOCAL
)
"""Each drive's back-EMF torque ``-b qdot`` (no control), same order as :data:`ARM_JOINTS`."""
ARM_BASE_BODY = ARM_PREFIX + "base"
ARM_BODIES: tuple[str, ...] = tuple(
    ARM_PREFIX + n
    for n in (
        "base shoulder_yaw_link shoulder_pitch_link upper_arm forearm wrist_roll_link "
        "wrist_pitch_link hand"
    ).split()
)
HAND_BODY = ARM_PREFIX + "hand"
GRIP_SITE = ARM_PREFIX + "grip"
ARM_GEOMS: tuple[str, ...] = tuple(
    ARM_PREFIX + n
    for n in (
        "base_housing shoulder_yaw_housing upper_arm_link elbow_housing forearm_link "
        "wrist_housing palm"
    ).split()
)

# Link lengths [m] (arm.xml, bat.xml).
UPPER_ARM_LENGTH_M = 0.30
FOREARM_LENGTH_M = 0.28
HAND_LENGTH_M = 0.08  # wrist centre -> grip site

# Joint limits [rad], (7,) each, same order as ARM_JOINTS (arm.xml `range`).
JOINT_LOWER_RAD: np.ndarray = np.array([-2.6, -1.9, -2.8, -0.2, -2.6, -1.4, -1.2])
JOINT_UPPER_RAD: np.ndarray = np.array([2.6, 1.9, 2.8, 2.6, 2.6, 1.4, 1.6])
# Torque limits [N m] of each joint's drive, its peak (current-limited) torque (arm.xml
# `actuatorfrcrange`), (7,).
TORQUE_LIMIT_NM: np.ndarray = np.array([150.0, 150.0, 80.0, 70.0, 20.0, 25.0, 25.0])
# Servo gains of the PD law (arm.xml's drive and back-EMF actuators together), (7,) each.
SERVO_KP_NM_PER_RAD: np.ndarray = np.array([1000.0, 1000.0, 400.0, 500.0, 40.0, 80.0, 80.0])
SERVO_KV_NMS_PER_RAD: np.ndarray = np.array([50.0, 50.0, 15.0, 25.0, 1.0, 5.0, 5.0])

# The drives' torque-speed envelope (arm.xml's header: the datasheet, the derivation and why
# these gear ratios): the motor of the T-Motor AK80-6 at 24 V, geared N:1 per joint.
MOTOR_SUPPLY_V = 24.0
MOTOR_TORQUE_CONSTANT_NM_PER_A = 0.091
MOTOR_SPEED_CONSTANT_RPM_PER_V = 100.0
MOTOR_RESISTANCE_OHM = 0.170
"""Phase-to-phase winding resistance [ohm]."""
MOTOR_PEAK_TORQUE_NM = 2.184
"""The motor's current-limited peak torque [N m] (24 A)."""
MOTOR_NO_LOAD_SPEED_RADPS = MOTOR_SPEED_CONSTANT_RPM_PER_V * MOTOR_SUPPLY_V * 2 * np.pi / 60
"""251.3 rad/s at 24 V."""
MOTOR_STALL_TORQUE_NM = MOTOR_TORQUE_CONSTANT_NM_PER_A * MOTOR_SUPPLY_V / MOTOR_RESISTANCE_OHM
"""12.85 N m: the torque of the stall current U / R, beyond the peak current."""
DRIVE_GEAR_RATIO: np.ndarray = np.array([16.0, 16.0, 12.0, 20.0, 10.0, 16.0, 16.0])
"""Gear ratio N of each joint's drive (a choice, arm.xml), (7,)."""
STALL_TORQUE_NM: np.ndarray = np.array([882.4, 882.4, 470.6, 411.8, 117.6, 147.1, 147.1])
"""Stall torque of each joint's drive [N m] (arm.xml drive `forcerange`), (7,):
``TORQUE_LIMIT_NM * MOTOR_STALL_TORQUE_NM / MOTOR_PEAK_TORQUE_NM``, rounded."""
BACK_EMF_NMS_PER_RAD: np.ndarray = np.array([56.17, 56.17, 22.47, 32.77, 4.68, 9.36, 9.36])
"""Slope b of each drive's speed-torque line [N m s/rad] (arm.xml back-EMF `biasprm`), (7,):
``STALL_TORQUE_NM / (MOTOR_NO_LOAD_SPEED_RADPS / DRIVE_GEAR_RATIO)``, rounded."""
NO_LOAD_SPEED_RADPS: np.ndarray = STALL_TORQUE_NM / BACK_EMF_NMS_PER_RAD
"""Each joint's no-load speed [rad/s], (7,): its velocity limit, 15.7 rad/s at the shoulder."""

# --- bat ---------------------------------------------------------------------------------------
BAT_BODY = BAT_PREFIX + "bat"
BAT_GEOMS: tuple[str, ...] = tuple(BAT_PREFIX + n for n in ("knob", "handle", "taper", "barrel"))
BAT_BARREL_GEOM = BAT_PREFIX + "barrel"
SWEET_SPOT_SITE = BAT_PREFIX + "sweet_spot"
BARREL_END_SITE = BAT_PREFIX + "barrel_end"
SWEET_SPOT_X_ON_BAT_M = 0.60
"""Sweet spot along the bat's axis from the grip point [m] (bat.xml)."""
BAT_LENGTH_M = 0.84
BAT_MASS_KG = 0.90
BAT_GRIP_FROM_KNOB_M = 0.08
SWEET_SPOT_FROM_BARREL_END_M = 0.16
BAT_BARREL_RADIUS_M = 0.033

# The arm's limits within its drives' torque-speed envelopes, measured by CMA-ES over swings
# (`python experiments/arm_limits.py --budget 2,60,16,1,40`, seed 0, 5 120 episodes; its
# summary.json says where they occur): the best of two such runs, the later with every knot
# swing held to 0.8 s (35.54 and 28.19 m/s); each top swing gives the same speed re-simulated.
TOP_SWEET_SPOT_SPEED_MPS = 37.55
"""The largest sweet-spot speed any swing of servo targets reaches [m/s]."""
TOP_SWEET_SPOT_SPEED_AT_CONTACT_MPS = 31.82
"""The largest sweet-spot speed at the first bat-ball contact of a swing that hits [m/s], as
``experiments/arm_limits.py`` searched it (a twelfth of its full budget): a lower bound, which
the ceiling's longer search (``experiments/results/ceiling.json``) passes with 33.3 m/s."""

# --- scene -------------------------------------------------------------------------------------
GROUND_GEOM = "ground"
TEE_BODY = "tee"
"""The tee's heavy base (static); the tube is its child body."""
TEE_TUBE_BODY = "tee_tube"
TEE_BEND_JOINTS: tuple[str, ...] = ("tee_bend_x", "tee_bend_y")
"""The tube's universal joint at the base: bending about world x, then about world y."""
TEE_SQUASH_JOINT = "tee_squash"
"""The tube's axial compliance: a slide along its own axis (positive: longer)."""
TEE_JOINTS: tuple[str, ...] = (*TEE_BEND_JOINTS, TEE_SQUASH_JOINT)
TEE_POST_GEOM = "tee_post"
"""The tube's cylinder."""
TEE_CUP_GEOMS: tuple[str, ...] = tuple(f"tee_cup_{i}" for i in range(6))
"""The cup's rim: six capsules on a hexagon, on which the ball rests."""
TEE_GEOMS: tuple[str, ...] = ("tee_base", TEE_POST_GEOM, *TEE_CUP_GEOMS)
TEE_TOP_SITE = "tee_top"
"""On the tube's axis at the bottom of the resting ball."""
PEDESTAL_BODY = "pedestal"
PEDESTAL_GEOM = "pedestal_column"
ARM_MOUNT_SITE = "arm_mount"
BALL_BODY = "ball"
BALL_GEOM = "ball"
BALL_JOINT = "ball_free"

BALL_MASS_KG = 0.145
BALL_RADIUS_M = 0.0366
TEE_POSITION_M: np.ndarray = np.array([0.0, 0.0, 0.0])
TEE_TOP_HEIGHT_M = 0.7634
"""Height of the resting ball's bottom, in the tee's cup [m]."""

# The tee's tube (scene.xml, where each number is justified): a uniform rod on a universal joint
# whose two hinges are torsion springs with viscous damping.
TEE_PIVOT_HEIGHT_M = 0.02
TEE_TUBE_MASS_KG = 0.06
TEE_TUBE_LENGTH_M = 0.742
"""Pivot to the cup's rim [m]; the rod's centre of mass is at half of it."""
TEE_BEND_STIFFNESS_NM_PER_RAD = 55.0
TEE_BEND_DAMPING_NMS_PER_RAD = 0.155
TEE_BEND_LIMIT_RAD = 1.4
TEE_SQUASH_STIFFNESS_N_PER_M = 12000.0
TEE_SQUASH_DAMPING_NS_PER_M = 5.4

# Collision bits (scene.xml): contype / conaffinity of the static world, the robot, the ball.
COLLISION_BIT_WORLD = 1
COLLISION_BIT_ROBOT = 2
COLLISION_BIT_BALL = 4
BALL_REST_POSITION_M: np.ndarray = np.array([0.0, 0.0, TEE_TOP_HEIGHT_M + BALL_RADIUS_M])
"""Centre of the ball resting on the tee [m], (3,)."""
SHOULDER_POSITION_M: np.ndarray = np.array([0.0, 1.2238, 1.10])
ARM_REACH_M = (
    UPPER_ARM_LENGTH_M
    + FOREARM_LENGTH_M
    + HAND_LENGTH_M
    + (BAT_LENGTH_M - BAT_GRIP_FROM_KNOB_M)
    + BAT_BARREL_RADIUS_M
    + BALL_RADIUS_M
    + 0.05
)
"""The ball cannot be touched again once it is farther than this [m] from the shoulder: upper
arm + forearm + hand + bat from grip to barrel end + barrel and ball radii + a 5 cm margin."""
FIELD_DIRECTION: np.ndarray = np.array([1.0, 0.0, 0.0])
"""Unit vector along which the flight distance is measured (a ball hit backwards is negative)."""
AIR_DENSITY_KG_PER_M3 = 1.2
AIR_VISCOSITY_PA_S = 1.8e-5
GRAVITY_MPS2 = 9.81
"""Gravitational acceleration [m/s^2], along -z (scene.xml ``<option gravity>``)."""

# --- poses [rad], (7,) ---------------------------------------------------------------------------
READY_POSE_RAD: np.ndarray = np.array([-1.45, 0.2403, 0.0, 0.35, 0.0, 0.0, 0.8])
"""Arm holding the bat cocked behind the batter, ~1.2 m from the ball: the start of a swing."""
CONTACT_POSE_RAD: np.ndarray = np.array([0.0, 0.2403, 0.0, 0.0, 0.0, 0.0, 0.0])
"""Arm and bat in one straight line with the sweet spot at the ball's centre (scene.xml)."""

for _a in [v for v in globals().values() if isinstance(v, np.ndarray)]:
    _a.flags.writeable = False  # every array constant is read-only
del _a
