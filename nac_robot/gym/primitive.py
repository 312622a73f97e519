"""``TBallPrimitive-v0``: the swing as an episodic (black-box) Gymnasium environment.

As fancy_gym's black-box environments do for motor primitives (Otto et al. 2023), one ``step`` is
one whole episode: the action is the primitive's parameter vector, the reward is the episode's
return, and the episode ends with that step. It is the task the comparison's learners face
(:class:`~nac_robot.swing.task.TBallSwingTask`, the same simulator and reward), so a black-box
optimiser driven through it is measured against the same numbers.

* **Action** ``(n,)`` in ``[-1, 1]`` (float64): the primitive's parameters scaled around the
  imitation, ``theta = theta_0 + action_scale_rad * action`` for the ``7 x n_basis`` DMP weights
  [rad] (``n_basis`` 15 for the shipped imitation: 105 weights) and, with ``learn_duration``, one
  more entry, the log time scale ``s = log_time_scale_per_unit * action[-1]`` (the swing's
  duration times ``exp(s)``, :mod:`~nac_robot.primitives.timing`). Actions outside the box are
  clipped to it (``info["action_clipped"]`` says so). ``theta_0`` is the imitation's:
  :data:`DEFAULT_PRIMITIVE`, the primitive ``nac-robot imitate`` writes, shipped with the package.
* **Observation** ``(3,)``: the ball's position on the tee [m], the task's context; constant here
  (every swing faces the same ball), kept so that a varied tee is an observation, not a new space.
* **Reward**: the swing's return [m] (:func:`~nac_robot.swing.reward.swing_reward`): the distance
  a fair ball carries less effort and penalties. ``terminated`` is always True after the step.
* **info**: ``outcome``, the :class:`~nac_robot.tball.outcome.SwingOutcome` as a dict (its
  ``to_dict``: every field, None where a miss has no number, and ``min_bat_ball_distance_m``),
  ``reward_terms`` (:class:`~nac_robot.swing.reward.RewardTerms` as a dict), ``params`` (theta),
  and the outcome's headline figures flat: ``distance_m``, ``hit``, ``fair``, ``tee_strike``,
  ``launch_speed_mps``, ``launch_angle_deg``, ``backspin_rpm`` (the launch spin about the field's
  left axis), ``min_bat_ball_distance_m``, ``action_clipped``. Plain values, so that Gymnasium's
  checker can compare two equal episodes (it cannot compare NaN).

:class:`TBallPrimitiveVectorEnv` simulates a batch of such swings in one call of the batch
simulator (``mujoco.rollout`` on every core), the fast way to evaluate a population.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from nac_robot.errors import InvalidInputError
from nac_robot.gym.render import Frames
from nac_robot.primitives import DMP
from nac_robot.storage.json_io import jsonable
from nac_robot.swing.reward import SwingRewardWeights
from nac_robot.swing.task import BatchResult, TaskOutcome, TBallSwingTask
from nac_robot.tball import TBallSimulator
from nac_robot.tball import constants as C
from nac_robot.tball.constants import ASSETS_DIR

DEFAULT_PRIMITIVE: Path = ASSETS_DIR / "imitation_primitive.npz"
"""The imitation's primitive (``runs/imitation/primitive.npz`` of ``nac-robot imitate``), shipped
with the package so that an environment needs no run folder."""

ACTION_SCALE_RAD = 5.0
"""Weight change [rad] of a full action (+-1): the comparison's learners move the weights by up to
2.2 (CMA-ES) and 6.3 (PoWER) rad from the imitation in 300 episodes."""
LOG_TIME_SCALE_PER_UNIT = 0.5
"""Log time scale of a full duration action: the swing 0.61 to 1.65 times the imitation's."""


def load_primitive(primitive: str | Path | DMP | None) -> DMP:
    """The primitive an environment starts from: a DMP, a ``.npz`` path, or None for
    :data:`DEFAULT_PRIMITIVE`."""
    if isinstance(primitive, DMP):
        return primitive
    path = Path(DEFAULT_PRIMITIVE if primitive is None else primitive)
    if not path.is_file():
        raise InvalidInputError(
            f"primitive file {path} does not exist (write one with `nac-robot imitate`)"
        )
    return DMP.load(path)


def outcome_info(result: BatchResult, b: int, params: np.ndarray, clipped: bool) -> dict[str, Any]:
    """The ``info`` of episode ``b`` of a batch (module docstring): plain values, None where the
    outcome has no number (a miss has no launch), so that equal episodes give equal infos."""
    o = result.outcomes[b]
    assert isinstance(o, TaskOutcome)
    out = o.outcome
    spin = np.asarray(out.launch_spin_radps, dtype=float)
    headline = {
        "distance_m": out.distance_m,
        "hit": out.hit,
        "fair": out.fair,
        "tee_strike": out.tee_strike,
        "launch_speed_mps": out.launch_speed_mps,
        "launch_angle_deg": out.launch_angle_deg,
        "backspin_rpm": -spin[1] * 60.0 / (2 * math.pi),  # about the field's left axis (-y)
        "min_bat_ball_distance_m": o.min_bat_ball_distance_m,
    }
    return {
        "outcome": o.to_dict(),
        "reward_terms": result.terms[b].as_dict(),
        "params": np.array(params, dtype=float),
        **jsonable(headline),
        "action_clipped": bool(clipped),
    }


class PrimitiveActions:
    """The map between actions in ``[-1, 1]^n`` and the primitive's parameters theta (module
    docstring), and the swing task that scores them."""

    def __init__(
        self,
        primitive: str | Path | DMP | None,
        *,
        learn_duration: bool,
        action_scale_rad: float,
        log_time_scale_per_unit: float,
        reward: SwingRewardWeights | None,
        n_threads: int | None,
        record: bool,
    ) -> None:
        for name, value in (
            ("action_scale_rad", action_scale_rad),
            ("log_time_scale_per_unit", log_time_scale_per_unit),
        ):
            if not (math.isfinite(value) and value > 0):
                raise InvalidInputError(f"{name} must be a finite number > 0, got {value!r}")
        self.dmp = load_primitive(primitive)
        self.learn_duration = bool(learn_duration)
        self.task = TBallSwingTask(
            self.dmp,
            weights=reward or SwingRewardWeights(),
            simulator=TBallSimulator(n_threads=n_threads),
            learn_duration=self.learn_duration,
            record_max_frames=None,
        )
        self.record = bool(record)
        self.theta0 = self.task.initial_params()
        n = self.theta0.size
        self.scale = np.full(n, float(action_scale_rad))
        if self.learn_duration:
            self.scale[-1] = float(log_time_scale_per_unit)
        self.space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float64)

    @classmethod
    def with_frames(
        cls,
        primitive: str | Path | DMP | None,
        render_mode: str | None,
        width: int,
        height: int,
        **settings: Any,
    ) -> tuple[PrimitiveActions, SwingFrames | None]:
        """The actions of ``settings`` (swings recorded when rendered) and, with a render mode,
        the frames of their swings."""
        problem = cls(primitive, record=render_mode is not None, **settings)
        frames = SwingFrames(problem.task.model, width, height) if render_mode else None
        return problem, frames

    def params(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """theta ``(B, n)`` of actions ``(B, n)``, and per row whether it was clipped."""
        a = np.asarray(actions, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.theta0.size:
            raise InvalidInputError(
                f"action must have {self.theta0.size} entries (the primitive's parameters), got "
                f"shape {np.shape(actions)[1:] if a.ndim == 2 else np.shape(actions)}"
            )
        if not np.all(np.isfinite(a)):
            raise InvalidInputError("action contains NaN or inf")
        clipped = np.any(np.abs(a) > 1.0, axis=1)
        return self.theta0 + self.scale * np.clip(a, -1.0, 1.0), clipped

    def action_of(self, theta: np.ndarray) -> np.ndarray:
        """The action ``(n,)`` whose parameters are ``theta`` (unclipped)."""
        return (np.asarray(theta, dtype=float) - self.theta0) / self.scale

    def run(self, actions: np.ndarray) -> tuple[BatchResult, np.ndarray, np.ndarray]:
        """Simulate a batch of swings: their result, theta and clipping flags."""
        theta, clipped = self.params(actions)
        return self.task.run(theta, None, record=self.record), theta, clipped


def check_render_mode(render_mode: str | None) -> str | None:
    """``render_mode`` if the environments offer it (None or ``"rgb_array"``)."""
    if render_mode not in (None, "rgb_array"):
        raise InvalidInputError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
    return render_mode


def _context() -> np.ndarray:
    return np.asarray(C.BALL_REST_POSITION_M, dtype=np.float64).copy()


CONTEXT_SPACE = spaces.Box(-10.0, 10.0, shape=(3,), dtype=np.float64)
"""The observation: the ball's position on the tee [m]."""


class SwingFrames:
    """The frame of a simulated swing at the bat-ball contact (or its last frame if it missed),
    for ``render_mode="rgb_array"``."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.frames = Frames(model, width, height)

    def __call__(self, result: BatchResult, b: int) -> np.ndarray:
        assert result.frames is not None
        t, qpos = result.frames[b]
        outcome = result.outcomes[b]
        assert isinstance(outcome, TaskOutcome)
        at = outcome.outcome.first_contact_s
        k = int(np.argmin(np.abs(t - at))) if math.isfinite(at) else t.size - 1
        self.data.qpos[:] = qpos[k]
        mujoco.mj_forward(self.model, self.data)
        return self.frames(self.data)

    def blank(self) -> np.ndarray:
        """The world at rest (before any swing)."""
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        return self.frames(self.data)


class TBallPrimitiveEnv(gym.Env[np.ndarray, np.ndarray]):
    """One swing per step (module docstring).

    Args:
        primitive: the primitive whose parameters the action moves (a DMP or a ``.npz``;
            default :data:`DEFAULT_PRIMITIVE`).
        learn_duration: the last action entry scales the swing's duration.
        action_scale_rad, log_time_scale_per_unit: what a full action changes.
        reward: the reward's weights (default learn-swing's).
        n_threads: simulation threads (default 1: one swing needs one core).
        render_mode: None or ``"rgb_array"`` (the frame at the bat-ball contact).
        width, height: frame size [pixels].
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        primitive: str | Path | DMP | None = None,
        *,
        learn_duration: bool = False,
        action_scale_rad: float = ACTION_SCALE_RAD,
        log_time_scale_per_unit: float = LOG_TIME_SCALE_PER_UNIT,
        reward: SwingRewardWeights | None = None,
        n_threads: int | None = 1,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        self.render_mode = check_render_mode(render_mode)
        self.problem, self._frames = PrimitiveActions.with_frames(
            primitive, render_mode, width, height, learn_duration=learn_duration,
            action_scale_rad=action_scale_rad, log_time_scale_per_unit=log_time_scale_per_unit,
            reward=reward, n_threads=n_threads,
        )  # fmt: skip
        self.action_space = self.problem.space
        self.observation_space = CONTEXT_SPACE
        self._last: tuple[BatchResult, int] | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode; the swing is deterministic, ``seed`` seeds the spaces' sampling only."""
        super().reset(seed=seed)
        self._last = None
        return _context(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        result, theta, clipped = self.problem.run(np.asarray(action, dtype=float)[None])
        self._last = (result, 0)
        info = outcome_info(result, 0, theta[0], bool(clipped[0]))
        return _context(), float(result.returns[0]), True, False, info

    def render(self) -> np.ndarray | None:
        if self._frames is None:
            return None
        if self._last is None:
            return self._frames.blank()
        return self._frames(*self._last)

    def close(self) -> None:
        self.problem.task.sim.close()
        if self._frames is not None:
            self._frames.frames.close()
            self._frames = None


class TBallPrimitiveVectorEnv(VectorEnv):
    """``num_envs`` episodic swings per step, simulated together (one batch-simulator call over
    every core). Each sub-environment's episode ends with every step and starts again at once
    (``AutoresetMode.SAME_STEP``: the observation returned is the next episode's, the constant
    context). ``infos`` holds the single environment's entries as arrays (``outcome`` and
    ``reward_terms`` as object arrays). Arguments as :class:`TBallPrimitiveEnv`'s; ``n_threads``
    None uses every core."""

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 30,
        "autoreset_mode": AutoresetMode.SAME_STEP,
    }

    def __init__(
        self,
        num_envs: int = 64,
        primitive: str | Path | DMP | None = None,
        *,
        learn_duration: bool = False,
        action_scale_rad: float = ACTION_SCALE_RAD,
        log_time_scale_per_unit: float = LOG_TIME_SCALE_PER_UNIT,
        reward: SwingRewardWeights | None = None,
        n_threads: int | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        if int(num_envs) != num_envs or num_envs < 1:
            raise InvalidInputError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.num_envs = int(num_envs)
        self.render_mode = check_render_mode(render_mode)
        self.problem, self._frames = PrimitiveActions.with_frames(
            primitive, render_mode, width, height, learn_duration=learn_duration,
            action_scale_rad=action_scale_rad, log_time_scale_per_unit=log_time_scale_per_unit,
            reward=reward, n_threads=n_threads,
        )  # fmt: skip
        self.single_action_space = self.problem.space
        self.single_observation_space = CONTEXT_SPACE
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._last: BatchResult | None = None

    def _observations(self) -> np.ndarray:
        return np.repeat(_context()[None], self.num_envs, axis=0)

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if isinstance(seed, int | np.integer) or seed is None:
            self._np_random_seed = seed
            self._np_random, _ = gym.utils.seeding.np_random(seed)
            if seed is not None:
                self.action_space.seed(int(seed))
        self._last = None
        return self._observations(), {}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        a = np.asarray(actions, dtype=float)
        if a.shape[:1] != (self.num_envs,):
            raise InvalidInputError(
                f"actions must have shape ({self.num_envs}, {self.problem.theta0.size}), got "
                f"{a.shape}"
            )
        result, theta, clipped = self.problem.run(a)
        self._last = result
        infos: dict[str, Any] = {}
        for b in range(self.num_envs):
            infos = self._add_info(infos, outcome_info(result, b, theta[b], bool(clipped[b])), b)
        done = np.ones(self.num_envs, dtype=bool)
        return (
            self._observations(),
            result.returns.astype(np.float64),
            done,
            np.zeros(self.num_envs, dtype=bool),
            infos,
        )

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self._frames is None:
            return None
        if self._last is None:
            return tuple(self._frames.blank() for _ in range(self.num_envs))
        return tuple(self._frames(self._last, b) for b in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        self.problem.task.sim.close()
        if self._frames is not None:
            self._frames.frames.close()
            self._frames = None
