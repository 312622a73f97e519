"""What one simulated swing produced: the typed outcome record, and a batch's recorded states."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from nac_robot.storage.json_io import jsonable


class SwingOutcome(NamedTuple):
    """What happened in one episode. Units in the names; NaN where a quantity does not exist."""

    valid: bool
    """False if the state became non-finite or implausibly fast: then the other fields are not to
    be trusted (NaN / False where they could not be computed)."""
    hit: bool
    """The bat touched the ball."""
    landed: bool
    """The ball touched the ground before the time limit."""
    landing_point_m: tuple[float, float, float]
    """Ball centre at the first ground touch [m] in ``flight_model``, interpolated (NaN: none)."""
    distance_m: float
    """The distance the swing scores [m]: ``carry_m`` if fair, else 0 (NaN: invalid episode); for a
    ball that did not land, the same for its final position (0 for a ball left on the tee)."""
    carry_m: float
    """Horizontal distance from the tee to the landing point (or final position) [m], any way."""
    fair: bool
    """The ball landed (or, not landed, lies) between the foul lines, the lines included."""
    landing_azimuth_deg: float
    """Direction of the landing point (or final position) from the tee, +x towards +y [deg]."""
    flight_time_s: float
    """From the launch to the first ground touch [s] (NaN if not hit or not landed)."""
    launch_speed_mps: float
    """Ball speed at the launch [m/s] (NaN: no hit)."""
    launch_angle_deg: float
    """Elevation of the launch velocity above the horizontal [deg] (NaN: no hit)."""
    launch_direction_deg: float
    """Azimuth of the launch velocity from +x towards +y [deg] (NaN: no hit)."""
    launch_time_s: float
    """Time of the launch [s] (:mod:`nac_robot.tball.launch`; NaN: no hit)."""
    launch_position_m: tuple[float, float, float]
    """Ball centre at the launch, world frame [m] (NaN: no hit)."""
    launch_velocity_mps: tuple[float, float, float]
    """Ball velocity at the launch, world frame [m/s] (NaN: no hit)."""
    launch_spin_radps: tuple[float, float, float]
    """Ball angular velocity at the launch, world frame [rad/s] (NaN: no hit); backspin of a ball
    flying along +x points along -y."""
    landing_spin_radps: tuple[float, float, float]
    """Ball angular velocity at the first ground touch, world frame [rad/s] (NaN: not landed)."""
    flight_model: str
    """What gave the flight: ``"ode"`` (:mod:`nac_robot.tball.free_flight` from the launch),
    ``"mujoco_ball_only"`` or ``"mujoco_full"`` (also a ball never launched)."""
    peak_sweet_spot_speed_mps: float
    """Largest speed of the bat's sweet-spot site during the swing phase [m/s]."""
    sweet_spot_speed_at_contact_mps: float
    """Speed of the sweet-spot site at the first bat-ball contact [m/s] (NaN: no hit)."""
    contact_duration_s: float
    """How long the first bat-ball contact lasted [s], resolved by the fine steps around impacts
    (:mod:`nac_robot.tball.impact_stepping`; NaN: no hit, or a contact not resolved finely)."""
    impact_from_barrel_end_m: float
    """Where on the bat the first contact was: from the barrel end along the bat's axis to the
    ball's centre at the deepest penetration [m] (the sweet spot is at 0.16; NaN as above)."""
    torque_saturation_fraction: float
    """Fraction in [0, 1] of the swing phase's (time step, joint) pairs with torque at its limit."""
    joint_limit_hits: int
    """Onsets of an active joint-limit constraint in the swing phase, summed over the 7 joints."""
    tee_or_ground_contact: bool
    """Arm or bat touched the tee or the ground (robot_tee_contact or robot_ground_contact)."""
    robot_tee_contact: bool
    """Arm or bat touched the tee (tee_strike or tee_touch_after_contact)."""
    robot_ground_contact: bool
    """Arm or bat touched the ground."""
    tee_strike: bool
    """Arm or bat touched the tee before the ball's first contact with the bat (any touch, if no
    hit; :func:`nac_robot.tball.tee_contact.classify_tee_contact`)."""
    tee_touch_after_contact: bool
    """Arm or bat touched the tee at or after the step of the ball's first contact with the bat
    (the follow-through clipping the cup)."""
    ball_arm_contact: bool
    """The ball touched the arm itself (not the bat) in the swing phase."""
    second_bat_contact: bool
    """The bat touched the ball again, :data:`nac_robot.tball.launch.SECOND_CONTACT_GAP_S` after a
    first contact had ended, before the ball left the arm's reach or landed."""
    final_ball_position_m: tuple[float, float, float]
    """Ball centre at the end of the simulation (landing step or time limit) [m]."""
    sim_time_s: float
    """Simulated time at the end of the episode [s]."""
    warnings: tuple[str, ...]
    """Simulator warnings (MuJoCo's, and this module's checks), empty if none."""

    @property
    def first_contact_s(self) -> float:
        """When the first bat-ball contact began [s]: the launch less that contact's duration (its
        start when it is the ball's only touch); inf for a miss or a contact not resolved finely."""
        start = self.launch_time_s - self.contact_duration_s if self.hit else np.inf
        return float(start) if np.isfinite(start) else np.inf

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: NaN -> None, tuples -> lists (:func:`~nac_robot.storage.jsonable`)."""
        return jsonable(self._asdict())  # type: ignore[no-any-return]


@dataclass(frozen=True)
class SwingBatch:
    """Outcomes of a batch, and (if ``record_every > 0``) the executed swing-phase states.

    Recorded arrays (empty, shape ``(B, 0, ...)``, when ``record_every == 0``):

    * ``time_s`` (N,): times of the recorded states [s]: the initial state (t = 0), then every
      ``record_every``-th physics step of the swing phase.
    * ``qpos`` (B, N, nq): full-model ``qpos`` at those times (body poses by
      ``mujoco.mj_kinematics``); the ball in it is the free flight's after the launch.
    * ``q_arm_rad`` (B, N, 7): executed arm joint angles; ``q_des_rad`` (B, N, 7): the targets
      (interpolated) at the same times, so ``q_des_rad - q_arm_rad`` is the servo tracking lag.
    * ``ball_time_s`` / ``ball_pos_m``: per episode, the ball's path, ``(M,)`` and ``(M, 3)``:
      the free flight from the launch (``flight_model == "ode"``), every integration step, else
      MuJoCo's path after the swing phase, every physics step, each up to the landing.
    """

    outcomes: list[SwingOutcome]
    timestep_s: float
    n_swing_steps: int
    time_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    qpos: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    q_arm_rad: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 7)))
    q_des_rad: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 7)))
    ball_time_s: list[np.ndarray] = field(default_factory=list)
    ball_pos_m: list[np.ndarray] = field(default_factory=list)
    n_flight_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    """(B,) physics steps each episode ran in the ball-only flight model (work done, for
    benchmarks: a rollout chunk counts whole even if the ball landed inside it)."""
    n_continuation_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    """(B,) full-model steps each episode ran after the swing phase (ball still within reach)."""

    def distances_m(self) -> np.ndarray:
        """``distance_m`` of every episode, (B,)."""
        return np.array([o.distance_m for o in self.outcomes])


def tracking_rms_rad(batch: SwingBatch, episode: int) -> tuple[np.ndarray, np.ndarray]:
    """RMS per joint (7,) [rad] of the recorded tracking error ``q_des_rad - q_arm_rad`` of one
    episode before its first bat-ball contact (:attr:`SwingOutcome.first_contact_s`; the whole
    swing phase for a miss) and from it on (zeros where no record falls)."""
    lag = batch.q_des_rad[episode] - batch.q_arm_rad[episode]  # (N, 7)
    before = batch.time_s < batch.outcomes[episode].first_contact_s

    def rms(rows: np.ndarray) -> np.ndarray:
        return np.sqrt(np.mean(rows**2, axis=0)) if rows.shape[0] else np.zeros(lag.shape[1])

    return rms(lag[before]), rms(lag[~before])


def append_flight(
    time_s: np.ndarray,
    qpos: np.ndarray,
    flight_time_s: np.ndarray,
    flight_ball_m: np.ndarray,
    ball_qpos_adr: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Swing-phase frames (``time_s`` (N,) [s], full-model ``qpos`` (N, nq)) followed by flight
    frames at ``flight_time_s`` (M,) [s], in which the arm holds its last pose and the ball's
    centre (at ``ball_qpos_adr`` in ``qpos``) is ``flight_ball_m`` (M, 3) [m]: times (N + M,) and
    ``qpos`` (N + M, nq)."""
    flight = np.repeat(qpos[-1:], flight_time_s.size, axis=0)
    flight[:, ball_qpos_adr : ball_qpos_adr + 3] = flight_ball_m
    return np.concatenate([time_s, flight_time_s]), np.concatenate([qpos, flight])
