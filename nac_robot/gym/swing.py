"""``TBallSwing-v0``: the swing as a step-based Gymnasium environment, one step per DMP step.

The paper's per-step exploration (Peters & Schaal 2008, Section 4.2 and Table 2: the motor
primitive's acceleration plus Gaussian noise at every step) made an environment: at each 2 ms
step of the imitated primitive the agent adds an acceleration to the DMP's own, and the arm
tracks the resulting path with the drives and the computed-torque law learn-swing uses
(:mod:`~nac_robot.tball.inverse_dynamics`), inside the drives' envelopes and the joint limits.

* **Action** ``(7,)`` in ``[-1, 1]``: the acceleration correction per joint,
  ``action_scale_radps2 * action`` [rad/s^2] added to the DMP's at this step (clipped to the box).
  Why accelerations rather than joint targets: the DMP keeps every swing smooth, starting and
  ending at rest, so an agent explores *around a swing* (learn-swing's own exploration, sigma
  50 rad/s^2 per step) instead of having to discover one from servo set-points; and the reward's
  effort term is defined on the planned accelerations. The default scale, 150 rad/s^2, is three
  of learn-swing's exploration sigmas.
* **Observation** ``(35,)`` float64, in :data:`OBSERVATION_FIELDS` order: the arm's joint angles
  [rad] and velocities [rad/s], the ball's position [m] and velocity [m/s], the swing's phase
  (time over the primitive's duration, 0 to 1 and beyond in the hold after it), and the
  primitive's desired joint angles [rad] and velocities [rad/s] at the plan's head (the DMP's
  own state, which with the phase makes the plan Markov).
* **Timing.** The tracking law feeds forward the planned acceleration at each grid point as the
  batch simulator computes it, by a central difference of the planned velocities, which needs the
  plan one step ahead. So the physics runs one control step behind the plan: after action ``k``
  the arm has been simulated to ``t_k`` and the plan is known to ``t_k+1``; action ``k`` first
  moves the arm over ``[t_k, t_k+1)``, simulated in the next step. The first step leaves the arm
  at rest (its observation is the reset's, phase 0).
* **Reward**: each step pays the effort of the acceleration the primitive planned at that step
  (its mean, the correction not counted: :func:`~nac_robot.swing.reward.acceleration_effort`);
  the last step pays everything else of the swing's return (distance, miss shaping, penalties),
  so an episode's rewards sum to the return learn-swing scores for the same exploration to
  rounding (1e-9 m in the tests). That outcome is the batch simulator's
  (:class:`~nac_robot.swing.task.TBallSwingTask`) on the swing the actions made, with the ball's
  flight integrated to its landing; the observations come from the same physics stepped control
  step by control step (agreeing with it to 1e-6 rad before the contact: tested).
* **Episode end**: at once if the physics becomes unstable (non-finite: an invalid episode, the
  observation the last finite one), else after the primitive's last step (450 steps for the
  shipped imitation) and the servos' 0.1 s hold: ``terminated`` when the ball has landed, missed
  or the episode is invalid; ``truncated`` when a hit ball is still in the air at the
  simulator's time limit (6 s).
  ``info`` then holds the outcome as :class:`~nac_robot.gym.primitive.TBallPrimitiveEnv`'s does.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from nac_robot.errors import InvalidInputError
from nac_robot.gym.primitive import check_render_mode, load_primitive, outcome_info
from nac_robot.gym.render import Frames
from nac_robot.primitives import DMP, DMPStepper
from nac_robot.swing.reward import SwingRewardWeights, acceleration_effort
from nac_robot.swing.task import TBallSwingTask
from nac_robot.tball import TBallSimulator
from nac_robot.tball import constants as C
from nac_robot.tball.impact_stepping import ModelStepper
from nac_robot.tball.inverse_dynamics import ArmInverseDynamics
from nac_robot.tball.readouts import QPOS_IN_STATE, layout
from nac_robot.tball.stepping import STATE_SPEC
from nac_robot.tball.targets import servo_controls

ACTION_SCALE_RADPS2 = 150.0
"""Acceleration correction [rad/s^2] of a full action (+-1): three of learn-swing's per-step
exploration sigmas (50 rad/s^2)."""

OBSERVATION_FIELDS: tuple[tuple[str, int], ...] = (
    ("arm_qpos_rad", 7),
    ("arm_qvel_radps", 7),
    ("ball_position_m", 3),
    ("ball_velocity_mps", 3),
    ("phase", 1),
    ("desired_qpos_rad", 7),
    ("desired_qvel_radps", 7),
)
"""The observation's entries, in order, with their sizes (35 in all)."""
N_OBSERVATION = sum(n for _, n in OBSERVATION_FIELDS)
OBSERVATION_BOUNDS: dict[str, float] = {
    "arm_qpos_rad": 4 * math.pi,
    "arm_qvel_radps": 500.0,
    "ball_position_m": 1000.0,
    "ball_velocity_mps": 500.0,
    "phase": 100.0,
    "desired_qpos_rad": 1e3,
    "desired_qvel_radps": 1e4,
}
"""Bounds of the observation space, far beyond anything the world does (the drives' top speed is
about 60 rad/s, the ball's 60 m/s, its carry 150 m, the phase at the time limit 6.7): a finite box
for libraries that scale by it. An unstable (invalid) episode can leave it; it ends then."""


class TBallSwingEnv(gym.Env[np.ndarray, np.ndarray]):
    """The step-based swing (module docstring).

    Args:
        primitive: the primitive the agent corrects (a DMP or a ``.npz``; default the imitation
            shipped with the package, :data:`~nac_robot.gym.primitive.DEFAULT_PRIMITIVE`).
        action_scale_radps2: the acceleration correction of a full action [rad/s^2].
        reward: the reward's weights (default learn-swing's).
        render_mode: None or ``"rgb_array"`` (the world at the physics' current state).
        width, height: frame size [pixels].
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        primitive: str | Path | DMP | None = None,
        *,
        action_scale_radps2: float = ACTION_SCALE_RADPS2,
        reward: SwingRewardWeights | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        if not (math.isfinite(action_scale_radps2) and action_scale_radps2 > 0):
            raise InvalidInputError(
                f"action_scale_radps2 must be a finite number > 0, got {action_scale_radps2!r}"
            )
        self.render_mode = check_render_mode(render_mode)
        self.dmp = load_primitive(primitive)
        if self.dmp.n_dofs != C.N_ARM_JOINTS:
            raise InvalidInputError(
                f"the primitive must have {C.N_ARM_JOINTS} degrees of freedom, got "
                f"{self.dmp.n_dofs}"
            )
        self.scale = float(action_scale_radps2)
        self.weights = reward or SwingRewardWeights()
        self.task = TBallSwingTask(
            self.dmp,
            weights=self.weights,
            simulator=TBallSimulator(n_threads=1),
            record_max_frames=None,
        )
        sim = self.task.sim
        self.model = sim.model
        self.data = mujoco.MjData(self.model)
        self._physics = ModelStepper(self.model)
        self._inverse = ArmInverseDynamics(self.model)
        self._lay = layout(self.model)
        self._lower = np.asarray(C.JOINT_LOWER_RAD, dtype=float)
        self._upper = np.asarray(C.JOINT_UPPER_RAD, dtype=float)
        self._frames = Frames(self.model, width, height) if render_mode else None

        self.action_space = spaces.Box(-1.0, 1.0, shape=(C.N_ARM_JOINTS,), dtype=np.float64)
        bound = np.concatenate(
            [np.full(n, OBSERVATION_BOUNDS[name]) for name, n in OBSERVATION_FIELDS]
        )
        self.observation_space = spaces.Box(-bound, bound, dtype=np.float64)
        # the time grids: the plan's (K = N + 1 points) and the physics steps of the swing phase
        stepper = self.dmp.stepper()
        self.n_steps = stepper.n_steps
        self._t = stepper.t_s
        self._dt = float(self.model.opt.timestep)
        n_swing = int(math.ceil((self._t[-1] + sim.post_swing_s) / self._dt - 1e-9))
        t_steps = np.arange(n_swing) * self._dt
        segment = np.clip(np.searchsorted(self._t, t_steps, side="right") - 1, 0, self.n_steps)
        # physics steps of each grid interval [t_k, t_k+1); the last one holds the hold after it
        edges = np.searchsorted(segment, np.arange(self.n_steps + 1))
        self._steps = [t_steps[edges[k] : edges[k + 1]] for k in range(self.n_steps - 1)] + [
            t_steps[edges[self.n_steps - 1] :]
        ]
        self._stepper: DMPStepper | None = None
        self._state: np.ndarray = np.zeros(0)  # the physics' full state (reset sets it)
        self._last_finite: np.ndarray = self._state

    # -- the plan ------------------------------------------------------------------------------
    def _reset_plan(self) -> None:
        self._stepper = self.dmp.stepper()
        k1 = self.n_steps + 1
        self._q = np.empty((k1, C.N_ARM_JOINTS))  # planned, clipped to the joint limits
        self._qd = np.empty((k1, C.N_ARM_JOINTS))
        self._ff = np.empty((k1, C.N_ARM_JOINTS))  # feed-forward over kp [rad]
        self._noise = np.zeros((self.n_steps, C.N_ARM_JOINTS))
        self._q[0] = np.clip(self._stepper.q[0], self._lower, self._upper)
        self._qd[0] = self._stepper.qd[0]

    def _feedforward(self, k: int) -> None:
        """The feed-forward at grid point ``k``: the arm's inverse dynamics along the plan with
        the acceleration ``np.gradient`` gives there (as the batch simulator computes it)."""
        lo, hi = max(k - 1, 0), min(k + 2, self.n_steps + 1)
        qdd = np.gradient(self._qd[lo:hi], self._t[lo:hi], axis=0)[k - lo]
        torques = self._inverse(self._q[k][None, None], self._qd[k][None, None], qdd[None, None])
        self._ff[k] = torques.feedforward_nm[0, 0] / self.task.sim.drives.kp_nm_per_rad

    def _simulate_interval(self, k: int) -> None:
        """Physics over the grid interval ``[t_k, t_k+1)`` (the last one with the hold)."""
        t_steps = self._steps[k]
        if t_steps.size == 0:
            return
        w = slice(k, k + 2)
        drives = self.task.sim.drives
        servo, _ = servo_controls(
            self._t[w], self._q[None, w], self._qd[None, w], t_steps, drives.kv_over_kp_s,
            ff_over_kp=self._ff[None, w],
        )  # fmt: skip
        states, _, _, _ = self._physics(self._state[None], drives.controls(servo))
        self._last_finite = self._state
        self._state = states[0, -1].copy()
        self._time_s = float(t_steps[-1] + self._dt)

    # -- Gymnasium's interface -----------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """The arm at rest at the primitive's start, the ball on the tee; the task is
        deterministic (``seed`` seeds the spaces' sampling only)."""
        super().reset(seed=seed)
        self._reset_plan()
        self._state = self.task.sim.initial_states(self._q[0][None])[0]
        self._last_finite = self._state
        self._time_s = 0.0
        self._effort_paid = 0.0
        self._done = False
        return self._observation(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._stepper is None or self._done:
            raise InvalidInputError("call reset() before step() (the episode has ended)")
        a = np.asarray(action, dtype=float)
        if a.shape != (C.N_ARM_JOINTS,) or not np.all(np.isfinite(a)):
            raise InvalidInputError(
                f"action must be {C.N_ARM_JOINTS} finite numbers, got {np.shape(action)}"
            )
        k = self._stepper.k
        noise = self.scale * np.clip(a, -1.0, 1.0)
        self._noise[k] = noise
        qdd = self._stepper.step(noise)
        self._q[k + 1] = np.clip(self._stepper.q[0], self._lower, self._upper)
        self._qd[k + 1] = self._stepper.qd[0]
        planned = (qdd - noise)[None, None]  # the policy mean's, as the task's effort
        effort = float(acceleration_effort(planned, self.dmp.dt_s)[0])
        reward = -self.weights.effort_per_unit * effort
        self._feedforward(k)
        if k >= 1:
            self._simulate_interval(k - 1)
        if not np.all(np.isfinite(self._state)):  # unstable: the episode is invalid, it ends
            self._state = self._last_finite
            return self._finish()
        if not self._stepper.done:
            self._effort_paid += reward
            return self._observation(), reward, False, False, {}
        self._feedforward(k + 1)
        self._simulate_interval(k)
        return self._finish()

    def _finish(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The last step: the swing's outcome and the rest of its return."""
        self._done = True
        theta = self.task.initial_params()
        result = self.task.run(theta[None], self._noise[None], record=False)
        total = float(result.returns[0])
        info = outcome_info(result, 0, theta, False)
        info["accel_correction_radps2"] = self._noise.copy()
        out = info["outcome"]
        truncated = bool(out["valid"] and out["hit"] and not out["landed"])
        return self._observation(), total - self._effort_paid, not truncated, truncated, info

    def _observation(self) -> np.ndarray:
        s, lay = self._state, self._lay
        qpos = s[QPOS_IN_STATE : QPOS_IN_STATE + self.model.nq]
        qvel = s[QPOS_IN_STATE + self.model.nq : QPOS_IN_STATE + self.model.nq + self.model.nv]
        assert self._stepper is not None
        return np.concatenate(
            [
                qpos[lay.arm_qpos],
                qvel[lay.arm_qvel],
                qpos[lay.ball_qpos : lay.ball_qpos + 3],
                qvel[lay.ball_qvel : lay.ball_qvel + 3],
                [self._time_s / self.dmp.duration_s],
                self._stepper.q[0],
                self._stepper.qd[0],
            ]
        )

    def render(self) -> np.ndarray | None:
        if self._frames is None:
            return None
        if self._stepper is None:
            mujoco.mj_resetData(self.model, self.data)
        else:
            mujoco.mj_setState(self.model, self.data, self._state, STATE_SPEC)
        mujoco.mj_forward(self.model, self.data)
        return self._frames(self.data)

    def close(self) -> None:
        self.task.sim.close()
        if self._frames is not None:
            self._frames.close()
            self._frames = None
