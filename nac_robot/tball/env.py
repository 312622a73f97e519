"""A ``dm_env`` environment over the T-ball world, for users who bring their own agent.

Laid out like dm_control's ``suite/cartpole.py``: :class:`TBallPhysics` (a ``mujoco.Physics``
subclass with named read-outs of the world) and :class:`HitTask` (episode start, observation,
reward, termination), joined by :func:`load` into a ``dm_control.rl.control.Environment``.

* Action (7,): the servo position targets [rad] of the 7 joints, clipped to the joint limits,
  for the drives' servos (:mod:`~nac_robot.tball.drives`), held over the control step. A held
  target has no desired velocity or acceleration, and gravity is compensated by the actuators,
  so the simulator's computed-torque law (:mod:`~nac_robot.tball.inverse_dynamics`) of such a
  target is this PD law: the same controller.
* Observation: ``arm_qpos`` (7,) [rad], ``arm_qvel`` (7,) [rad/s], ``ball_position`` (3,) [m],
  ``ball_velocity`` (3,) [m/s], ``sweet_spot_position`` (3,) [m], ``sweet_spot_velocity`` (3,)
  [m/s], ``ball_landed`` (1,) (1.0 once the ball has touched the ground).
* Reward: the ball's displacement along the field direction (+x) during the control step, up to
  its first ground touch (interpolated between physics steps), so the return of an episode is
  the landing point's x [m], or the ball's final x if it did not land. The physics is MuJoCo's
  throughout, flight included, stepped as the simulator steps it (fine steps around bat-ball
  impacts): the landing point equals :class:`~nac_robot.tball.simulator.TBallSimulator`'s with
  ``flight="mujoco"`` to 0.1 mm (the fine windows start at other steps).
* Termination: when the ball lands (discount 0), or at the time limit.
"""

from __future__ import annotations

import collections

import mujoco as mujoco_sim
import numpy as np
from dm_control import mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from nac_robot.errors import InvalidInputError
from nac_robot.tball import constants as C
from nac_robot.tball import world
from nac_robot.tball.drives import Drives
from nac_robot.tball.impact_stepping import impact_stepping, step_with_impacts, wood_bat_restitution
from nac_robot.tball.readouts import QPOS_IN_STATE, first_crossing, layout
from nac_robot.tball.stepping import STATE_SPEC, python_rollout

DEFAULT_TIME_LIMIT_S = 4.0
DEFAULT_CONTROL_TIMESTEP_S = 0.01
_OBSERVED: tuple[str, ...] = ("arm_qpos", "arm_qvel", "ball_position", "ball_velocity")
_OBSERVED += ("sweet_spot_position", "sweet_spot_velocity")


class TBallPhysics(mujoco.Physics):
    """Physics of the T-ball world with named read-outs; ``step`` advances one MuJoCo step at a time
    to catch the ball's first ground touch (a bouncing ball may leave it within a control step)."""

    _landing: np.ndarray | None = None

    @classmethod
    def from_world(cls) -> TBallPhysics:
        """The full world of :func:`~nac_robot.tball.world.build_model`."""
        return cls.from_model(wrapper.MjModel(world.build_model()))

    def _index(self) -> None:
        self._lay = layout(self.model.ptr)
        self._stepping = impact_stepping(self.model.ptr, restitution_factor=wood_bat_restitution())
        self._scratch = [mujoco_sim.MjData(self.model.ptr)]
        self._fine_scratch = [mujoco_sim.MjData(self._stepping.fine_model)]
        self._drives = Drives.from_model(self.model.ptr)
        self._sweet = int(self.model.ptr.site(C.SWEET_SPOT_SITE).id)

    # -- read-outs ----------------------------------------------------------------------------
    def arm_qpos(self) -> np.ndarray:
        """Joint angles [rad], (7,), shoulder to wrist."""
        return self.data.qpos[self._lay.arm_qpos].copy()

    def arm_qvel(self) -> np.ndarray:
        """Joint velocities [rad/s], (7,)."""
        return self.data.qvel[self._lay.arm_qvel].copy()

    def ball_position(self) -> np.ndarray:
        """Ball centre [m], (3,), world frame."""
        return self.data.qpos[self._lay.ball_qpos : self._lay.ball_qpos + 3].copy()

    def ball_velocity(self) -> np.ndarray:
        """Ball linear velocity [m/s], (3,), world frame."""
        return self.data.qvel[self._lay.ball_qvel : self._lay.ball_qvel + 3].copy()

    def sweet_spot_position(self) -> np.ndarray:
        """Position of the bat's sweet spot [m], (3,)."""
        return self.data.site_xpos[self._sweet].copy()

    def sweet_spot_velocity(self) -> np.ndarray:
        """Linear velocity of the sweet spot [m/s], (3,) (its sensor, world frame)."""
        return self.data.sensordata[self._lay.s_sweet : self._lay.s_sweet + 3].copy()

    def landing_point(self) -> np.ndarray | None:
        """Ball centre at its first ground touch [m], (3,), or None if it has not landed."""
        return None if self._landing is None else self._landing.copy()

    def set_arm(self, q: np.ndarray) -> None:
        """Put the arm at rest at joint angles ``q`` [rad] (7,) with the servos holding them."""
        self.data.qpos[self._lay.arm_qpos] = q
        self.data.qvel[self._lay.arm_qvel] = 0.0
        self.set_control(q)

    def set_control(self, control: np.ndarray) -> None:
        """Set the 7 servo targets [rad] (the drives' controls; the back-EMF takes none)."""
        if not hasattr(self, "_lay"):
            self._index()
        super().set_control(self._drives.controls(control))

    def clear_landing(self) -> None:
        self._landing = None

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps as :class:`~nac_robot.tball.simulator.TBallSimulator`
        does (fine steps while the bat is near the ball, the wood bat's vibration loss:
        :func:`~nac_robot.tball.impact_stepping.step_with_impacts`), the current controls held,
        noting the ball's first ground touch."""
        if not hasattr(self, "_lay"):
            self._index()
        raw_model, raw_data = self.model.ptr, self.data.ptr
        init = np.empty((1, mujoco_sim.mj_stateSize(raw_model, STATE_SPEC)))
        mujoco_sim.mj_getState(raw_model, raw_data, init[0], STATE_SPEC)
        control = np.repeat(np.array(raw_data.ctrl)[None, None, :], nstep, axis=1)

        def run(m, datas, x0, u):  # type: ignore[no-untyped-def]
            st_, sd_ = python_rollout(m, datas[0], x0, u)
            return st_, sd_, [()] * len(x0)

        states, _sens, _w, _i = step_with_impacts(
            run, raw_model, self._scratch, self._fine_scratch, stepping=self._stepping,
            init=init, control=control,
        )  # fmt: skip
        with self.check_invalid_state():
            mujoco_sim.mj_setState(raw_model, raw_data, states[0, -1], STATE_SPEC)
            mujoco_sim.mj_forward(raw_model, raw_data)
        if self._landing is None:
            bq = QPOS_IN_STATE + self._lay.ball_qpos
            path = np.concatenate([init[:, bq : bq + 3], states[0, :, bq : bq + 3]])
            k = first_crossing(path[None, :, 2], C.BALL_RADIUS_M)[0]
            if k > 0:
                before, after = path[k - 1], path[k]
                a = (before[2] - C.BALL_RADIUS_M) / (before[2] - after[2])
                self._landing = before + a * (after - before)

    def after_reset(self) -> None:
        super().after_reset()
        self._index()
        self.clear_landing()


class HitTask(base.Task):
    """Hit the ball on the tee as far as possible along +x.

    Args:
        initial_pose_rad: (7,) joint angles [rad] the arm rests at when an episode starts
            (default :data:`~nac_robot.tball.constants.READY_POSE_RAD`).
        init_noise_rad: standard deviation [rad] of a Gaussian perturbation of that pose at
            the start of each episode.
        random: seed or ``np.random.RandomState`` for that perturbation.
    """

    def __init__(
        self,
        initial_pose_rad: np.ndarray | None = None,
        init_noise_rad: float = 0.0,
        random: int | np.random.RandomState | None = None,
    ):
        super().__init__(random=random)
        pose = C.READY_POSE_RAD if initial_pose_rad is None else initial_pose_rad
        self._pose = np.array(pose, dtype=float)
        if self._pose.shape != (C.N_ARM_JOINTS,) or not np.all(np.isfinite(self._pose)):
            raise InvalidInputError(f"initial_pose_rad must be 7 finite angles, got {pose!r}")
        if np.any(self._pose < C.JOINT_LOWER_RAD) or np.any(self._pose > C.JOINT_UPPER_RAD):
            raise InvalidInputError(f"initial_pose_rad {pose!r} is outside the joint limits")
        if init_noise_rad < 0:
            raise InvalidInputError(f"init_noise_rad must be >= 0, got {init_noise_rad}")
        self._init_noise = float(init_noise_rad)
        self._x_before = 0.0
        self._landed_before = False

    def action_spec(self, physics: TBallPhysics) -> specs.BoundedArray:
        return specs.BoundedArray(
            shape=(C.N_ARM_JOINTS,),
            dtype=np.float64,
            minimum=np.array(C.JOINT_LOWER_RAD),
            maximum=np.array(C.JOINT_UPPER_RAD),
            name="servo_targets_rad",
        )

    def initialize_episode(self, physics: TBallPhysics) -> None:
        q0 = self._pose.copy()
        if self._init_noise > 0:
            q0 = q0 + self.random.normal(0.0, self._init_noise, size=q0.shape)
        q0 = np.clip(q0, C.JOINT_LOWER_RAD, C.JOINT_UPPER_RAD)
        physics.set_arm(q0)
        physics.clear_landing()
        super().initialize_episode(physics)

    def before_step(self, action: np.ndarray, physics: TBallPhysics) -> None:
        self._x_before = self._field_x(physics)
        self._landed_before = physics.landing_point() is not None
        physics.set_control(np.clip(action, C.JOINT_LOWER_RAD, C.JOINT_UPPER_RAD))

    @staticmethod
    def _field_x(physics: TBallPhysics) -> float:
        p = physics.landing_point()
        p = physics.ball_position() if p is None else p
        return float((p - C.TEE_POSITION_M) @ C.FIELD_DIRECTION)

    def get_observation(self, physics: TBallPhysics) -> collections.OrderedDict:
        obs = collections.OrderedDict()
        for name in _OBSERVED:
            obs[name] = getattr(physics, name)()
        obs["ball_landed"] = np.array([float(physics.landing_point() is not None)])
        return obs

    def get_reward(self, physics: TBallPhysics) -> float:
        """Displacement of the ball along +x in this control step, up to its landing [m]."""
        return 0.0 if self._landed_before else self._field_x(physics) - self._x_before

    def get_termination(self, physics: TBallPhysics) -> float | None:
        return 0.0 if physics.landing_point() is not None else None


def load(
    time_limit_s: float = DEFAULT_TIME_LIMIT_S,
    control_timestep_s: float = DEFAULT_CONTROL_TIMESTEP_S,
    initial_pose_rad: np.ndarray | None = None,
    init_noise_rad: float = 0.0,
    random: int | np.random.RandomState | None = None,
) -> control.Environment:
    """The T-ball ``dm_env`` environment (module docstring): episodes of ``time_limit_s`` [s]
    unless the ball lands first, an action every ``control_timestep_s`` [s] (a multiple of the
    0.25 ms physics step); the other arguments are :class:`HitTask`'s."""
    if time_limit_s <= 0 or control_timestep_s <= 0:
        raise InvalidInputError(
            f"time_limit_s and control_timestep_s must be > 0, got {time_limit_s}, "
            f"{control_timestep_s}"
        )
    physics = TBallPhysics.from_world()
    task = HitTask(initial_pose_rad=initial_pose_rad, init_noise_rad=init_noise_rad, random=random)
    return control.Environment(
        physics, task, time_limit=time_limit_s, control_timestep=control_timestep_s
    )
