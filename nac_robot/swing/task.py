"""The swing as a task for the learning loop: primitive parameters in, returns and outcomes out.

The loop (:mod:`nac_robot.swing.loop`) only sees the :class:`SwingTask` protocol, which is how the
tests drive it with a quadratic stand-in; :class:`TBallSwingTask` is the T-ball world's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import mujoco
import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.primitives import DMP, rollout_together, timed_primitive
from nac_robot.storage.json_io import jsonable
from nac_robot.swing.records import Outcome
from nac_robot.swing.reward import (
    RewardTerms,
    SwingRewardWeights,
    acceleration_effort,
    swing_reward,
)
from nac_robot.tball import (
    SwingBatch,
    SwingOutcome,
    TBallSimulator,
    append_flight,
    closest_approach,
    constants,
)


class TaskOutcome(NamedTuple):
    """One rollout of the swing task: the simulator's outcome and the closest bat-ball approach.
    It reads like the outcome (the attributes :func:`~nac_robot.swing.reward.swing_reward` and the
    loop need); its JSON form is the outcome's with ``min_bat_ball_distance_m`` added."""

    outcome: SwingOutcome
    min_bat_ball_distance_m: float | None
    """Closest gap [m] between the ball and the bat's barrel or taper in the swing phase (0 for a
    hit, None for an invalid episode): the reward's shaping of a miss."""

    @property
    def distance_m(self) -> float:
        return self.outcome.distance_m

    @property
    def hit(self) -> bool:
        return self.outcome.hit

    @property
    def valid(self) -> bool:
        return self.outcome.valid

    @property
    def joint_limit_hits(self) -> int:
        return self.outcome.joint_limit_hits

    @property
    def torque_saturation_fraction(self) -> float:
        return self.outcome.torque_saturation_fraction

    @property
    def tee_or_ground_contact(self) -> bool:
        return self.outcome.tee_or_ground_contact

    @property
    def robot_ground_contact(self) -> bool:
        return self.outcome.robot_ground_contact

    @property
    def tee_strike(self) -> bool:
        return self.outcome.tee_strike

    @property
    def tee_touch_after_contact(self) -> bool:
        return self.outcome.tee_touch_after_contact

    def to_dict(self) -> dict[str, Any]:
        return {
            **self.outcome.to_dict(),
            "min_bat_ball_distance_m": jsonable(self.min_bat_ball_distance_m),
        }


class BatchResult(NamedTuple):
    """What a :class:`SwingTask` returns for a batch of B rollouts."""

    returns: np.ndarray  # (B,) episode returns (RewardTerms.total)
    terms: list[RewardTerms]  # (B,) the reward terms of each rollout
    outcomes: Sequence[Outcome]  # (B,) the outcome of each rollout
    frames: list[tuple[np.ndarray, np.ndarray]] | None
    """Per rollout, if recording was asked for: frame times ``(N_b,)`` [s] since the episode's
    start and the model's ``qpos`` ``(N_b, nq)`` at those times."""


class SwingTask(Protocol):
    """A batch simulator of parameterised swings with a reward (see :class:`TBallSwingTask`)."""

    n_params: int

    def initial_params(self) -> np.ndarray: ...
    def run(
        self, params: np.ndarray, accel_noise: np.ndarray | None, record: bool
    ) -> BatchResult: ...
    def save_policy(self, path: Path, theta: np.ndarray) -> None: ...


class TBallSwingTask:
    """The T-ball swing as a :class:`SwingTask`: DMP rollouts -> ``TBallSimulator`` -> reward.

    Row ``b`` of a batch: the primitive with parameters ``params[b]`` (its flat parameters are
    theta) and acceleration noise ``accel_noise[b]`` is integrated; its positions, clipped to the
    joint limits, and velocities are the servo targets of one episode; the outcome and
    :func:`~nac_robot.swing.reward.acceleration_effort` of the planned accelerations give the
    return (:func:`~nac_robot.swing.reward.swing_reward`).

    Args:
        n_threads: simulation threads (None or 0: every core).
        record_every: physics steps between the recorded states the task reads (closest
            approach) and records.
        record_max_frames: frames per episode handed to the recorder (None: all).
        learn_duration: the last parameter is the log time scale ``s``: row ``b`` runs the
            primitive with duration and integration step both multiplied by ``exp(s_b)``
            (clipped to :data:`~nac_robot.primitives.timing.LOG_TIME_SCALE_BOUNDS`), the same
            joint paths ``exp(s_b)`` times slower, resampled (linearly) on one time grid at the
            primitive's step, each row holding its last target once it has ended.
        simulator: a ``TBallSimulator`` to reuse (default: a new one).
    """

    def __init__(
        self,
        dmp: DMP,
        *,
        weights: SwingRewardWeights,
        n_threads: int | None = None,
        record_every: int = 4,
        record_max_frames: int | None = 40,
        learn_duration: bool = False,
        simulator: TBallSimulator | None = None,
    ) -> None:
        self.dmp = dmp
        self.learn_duration = bool(learn_duration)
        self.n_params = int(dmp.n_params) + (1 if self.learn_duration else 0)
        self.weights = weights
        self.record_every = int(record_every)
        self.record_max_frames = record_max_frames
        self.sim = (
            simulator if simulator is not None else TBallSimulator(n_threads=n_threads or None)
        )
        self.lower = np.asarray(constants.JOINT_LOWER_RAD, dtype=float)
        self.upper = np.asarray(constants.JOINT_UPPER_RAD, dtype=float)

    @property
    def model(self) -> mujoco.MjModel:
        """The compiled MuJoCo model the episodes run in (for the recorder)."""
        return self.sim.model

    def initial_params(self) -> np.ndarray:
        theta = self.dmp.get_params()
        return np.append(theta, 0.0) if self.learn_duration else theta

    def primitive(self, theta: np.ndarray) -> DMP:
        """The DMP that ``theta`` (n_params,) stands for (duration scaled when it is learned)."""
        return (
            timed_primitive(self.dmp, theta) if self.learn_duration else self.dmp.with_params(theta)
        )

    def targets(
        self, params: np.ndarray, accel_noise: np.ndarray | None, grid_end_s: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Servo targets ``t_s (K,)``, ``q (B, K, 7)``, ``qd (B, K, 7)`` and the effort ``(B,)`` of
        the mean accelerations the policy planned at the visited states (the exploration noise
        subtracted: its energy would add variance to the returns, not information about theta)."""
        if self.learn_duration:
            return self._timed_targets(params, accel_noise, grid_end_s)
        r = self.dmp.rollout(params, accel_noise)
        q = np.clip(r.q, self.lower, self.upper)
        planned = r.qdd[:, :-1] if accel_noise is None else r.qdd[:, :-1] - accel_noise
        effort = acceleration_effort(planned, self.dmp.dt_s)  # of the policy mean, not the noise
        return r.t_s, q, r.qd, effort

    def grid_end_s(self, params: np.ndarray) -> float:
        """End [s] of the shared time grid of a batch: the end of its longest swing."""
        if not self.learn_duration:
            return 0.0
        primitives = [self.primitive(theta) for theta in np.atleast_2d(params)]
        return max(d.n_steps() * d.dt_s for d in primitives)  # DMP.rollout's t_s[-1], bit for bit

    def _timed_targets(
        self, params: np.ndarray, accel_noise: np.ndarray | None, grid_end_s: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        params = np.atleast_2d(params)
        dmps = [self.primitive(theta) for theta in params]
        noises = [None if accel_noise is None else accel_noise[b] for b in range(len(dmps))]
        rows = []
        for dmp_b, noise_b, r in zip(dmps, noises, rollout_together(dmps, noises), strict=True):
            planned = r.qdd[:, :-1] if noise_b is None else r.qdd[:, :-1] - noise_b
            rows.append((r, acceleration_effort(planned, dmp_b.dt_s)[0]))
        dt = self.dmp.dt_s
        t_end = max(grid_end_s, *(float(r.t_s[-1]) for r, _ in rows))
        t_s = np.arange(int(math.ceil(t_end / dt - 1e-9)) + 1) * dt
        q = np.empty((len(rows), t_s.size, self.dmp.n_dofs))
        qd = np.empty_like(q)
        for b, (r, _) in enumerate(rows):
            for j in range(self.dmp.n_dofs):
                q[b, :, j] = np.interp(t_s, r.t_s, r.q[0, :, j])  # holds the last target after
                qd[b, :, j] = np.interp(t_s, r.t_s, r.qd[0, :, j], right=0.0)
        q = np.clip(q, self.lower, self.upper)
        return t_s, q, qd, np.array([e for _, e in rows])

    def run(
        self,
        params: np.ndarray,
        accel_noise: np.ndarray | None,
        record: bool,
        record_every: int | None = None,
        grid_end_s: float = 0.0,
    ) -> BatchResult:
        """Simulate B swings. For replay: ``record_every`` (physics steps) overrides the task's,
        ``grid_end_s`` extends the shared time grid to that of the batch being replayed."""
        t_s, q, qd, effort = self.targets(params, accel_noise, grid_end_s)
        every = self.record_every if record_every is None else int(record_every)
        if every < 1 or self.record_every % every:
            raise InvalidInputError(
                f"record_every={every} must divide the task's record_every={self.record_every}"
            )
        batch = self.sim.simulate(t_s, q, qd, record_every=every)
        stride = self.record_every // every  # the same states whatever the recording rate
        gaps = closest_approach(self.model, batch, stride)
        outcomes = [TaskOutcome(o, d) for o, d in zip(batch.outcomes, gaps, strict=True)]
        terms = [
            swing_reward(o, float(e), self.weights) for o, e in zip(outcomes, effort, strict=True)
        ]
        max_frames = None if record_every else self.record_max_frames
        return BatchResult(
            returns=np.array([t.total for t in terms]),
            terms=terms,
            outcomes=outcomes,
            frames=self._frames(batch, max_frames) if record else None,
        )

    def _frames(
        self, batch: SwingBatch, max_frames: int | None
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Swing-phase states, then the ball's flight (arm holding its last recorded pose); with
        ``max_frames``, at most 60 % of them on the (short, fast) swing phase and the rest on the
        (long, slow) flight, each evenly spaced."""
        model = self.sim.model
        ball_adr = int(model.jnt_qposadr[model.joint(constants.BALL_JOINT).id])

        def pick(n: int, budget: int | None) -> np.ndarray:
            if budget is None or n <= budget:
                return np.arange(n)
            return np.unique(np.round(np.linspace(0, n - 1, max(budget, 2))).astype(int))

        swing_budget = None if max_frames is None else max(2, int(0.6 * max_frames))
        frames = []
        for b in range(batch.qpos.shape[0]):
            keep_s = pick(batch.time_s.size, swing_budget)
            t, qpos = batch.time_s[keep_s], batch.qpos[b][keep_s]
            if b < len(batch.ball_time_s) and len(batch.ball_time_s[b]):
                bt = np.asarray(batch.ball_time_s[b], dtype=float)
                bp = np.asarray(batch.ball_pos_m[b], dtype=float)
                after = np.nonzero(bt > t[-1])[0]
                budget = None if max_frames is None else max(2, max_frames - keep_s.size)
                after = after[pick(after.size, budget)]
                t, qpos = append_flight(t, qpos, bt[after], bp[after], ball_adr)
            frames.append((t, qpos))
        return frames

    def save_policy(self, path: Path, theta: np.ndarray) -> None:
        self.primitive(theta).save(path)
