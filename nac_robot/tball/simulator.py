"""Batch simulation of T-ball swings: joint targets in, one typed outcome record per episode out.

An episode has up to three phases. The MuJoCo phases run natively in ``mujoco.rollout`` on a
precomputed control sequence (:mod:`~nac_robot.tball.targets`), never a Python loop per step:

1. **Swing** (full model: arm + bat + ball + tee): the drives track the targets on the time grid
   ``t_s`` by computed torque, PD on the error plus the arm's inverse dynamics along the targets
   (:mod:`~nac_robot.tball.inverse_dynamics`; ``tracking="pd"``: the PD law alone), then hold the
   last target for ``post_swing_s`` more seconds (:mod:`~nac_robot.tball.readouts`).
2. **Continuation** (full model, servos holding the last target): a ball still within the arm's
   reach (a dribble, a ball falling off the tee) goes on in chunks until it is out of reach
   (``flight="ode"``) or lands (:mod:`~nac_robot.tball.continuation`).
3. **Flight**, one of (``flight``):

   * ``"ode"`` (default): from a hit ball's launch (:mod:`~nac_robot.tball.launch`) the published
     baseball aerodynamics are integrated to the first ground touch
     (:mod:`~nac_robot.tball.free_flight`); a ball never launched (left on the tee, a miss)
     keeps the full model's result.
   * ``"mujoco"``: once out of the arm's reach (only gravity, air, the tee and the ground can act
     on it) the ball flies on in MuJoCo's scene without the robot, with MuJoCo's fluid model
     (:func:`~nac_robot.tball.world.build_flight_model`; same integrator and time step).
   * ``"full"``: the whole flight in the full model (slow; for tests).

Threads. The batch is split in ``n_threads`` equal parts, simulated at once on as many *lanes*,
Python worker threads with their own ``MjData`` that run each phase through ``mujoco.rollout``
on their own thread (the GIL is released while it steps), so a lane's numpy work between phases
overlaps the other lanes' physics, where one ``mujoco.rollout`` pool would leave cores idle.

Determinism: every episode starts from a full physics state with a zeroed warm start, on its own
``MjData``; the rollout equals a plain ``mj_step`` loop bit for bit (``backend="python"``,
:func:`~nac_robot.tball.stepping.python_rollout`).
"""

from __future__ import annotations

import contextlib
import copy
import functools
import math
import queue
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from typing import NamedTuple

import mujoco
import numpy as np
from mujoco import rollout

from nac_robot.errors import InvalidInputError, SimulationError
from nac_robot.tball import constants as C
from nac_robot.tball import world
from nac_robot.tball.constants import ARM_REACH_M
from nac_robot.tball.continuation import (
    FLIGHT_BALL_ONLY,
    FLIGHT_FULL,
    REACH_CHUNK_S,
    EpisodeEnds,
    Phase,
    PhaseRollout,
    Track,
    continue_episodes,
    episode_launches,
    fly_from_launches,
    free_flights,
)
from nac_robot.tball.drives import Drives
from nac_robot.tball.impact_stepping import (
    IMPACT_SUBSTEPS,
    Impact,
    ImpactStepping,
    RolloutFn,
    impact_stepping,
    step_with_impacts,
    wood_bat_restitution,
)
from nac_robot.tball.inverse_dynamics import ArmInverseDynamics
from nac_robot.tball.launch import SECOND_CONTACT_GAP_S
from nac_robot.tball.outcome import SwingBatch, SwingOutcome
from nac_robot.tball.readouts import (
    QPOS_IN_STATE,
    ball_contacts,
    ball_rows,
    is_fatal,
    layout,
    read_swing,
)
from nac_robot.tball.recorded import Part, join_parts, record_states
from nac_robot.tball.scoring import swing_outcomes
from nac_robot.tball.stepping import (
    STATE_SPEC,
    attribute_warnings,
    default_n_threads,
    python_rollout,
    shared_state_indices,
)
from nac_robot.tball.targets import checked_targets, control_warnings, servo_controls
from nac_robot.tball.tee_contact import FineContact

_CTRL_SPEC = mujoco.mjtState.mjSTATE_CTRL

FLIGHTS = ("ode", "mujoco", "full")
"""The ways :class:`TBallSimulator` can simulate the ball's flight (module docstring)."""

TRACKING = ("computed_torque", "pd")
"""How the drives track the targets (module docstring, :mod:`~nac_robot.tball.targets`)."""


class _Lane(NamedTuple):
    """A rollout object stepping on the calling thread, and its own ``MjData`` of each model."""

    runner: rollout.Rollout
    datas: list[mujoco.MjData]  # [full model]
    fine_datas: list[mujoco.MjData]  # [the full model's fine-step twin]
    flight_datas: list[mujoco.MjData]  # [ball-only flight model]
    inverse: ArmInverseDynamics  # the feed-forward's own MjData


class TBallSimulator:
    """Simulates batches of swings in the T-ball world.

    Args:
        model: the full world (default :func:`~nac_robot.tball.world.build_model`), copied with
            MuJoCo's automatic reset disabled, so that an unstable episode shows up as a
            non-finite state (flagged invalid) instead of silently restarting.
        n_threads: lanes simulating parts of a batch at once (default: the cores available).
        post_swing_s: how long [s] the servos hold the last target in the swing phase.
        time_limit_s: the episode ends at this simulated time [s] if the ball has not landed.
        flight: ``"ode"``, ``"mujoco"`` or ``"full"`` (module docstring).
        flight_timestep_s: time step of the ball-only flight model [s] (default: the full
            model's, which makes its flight identical to the full model's).
        max_batch: episodes simulated together (bounds memory: ~B * steps * 50 doubles).
        impact_substeps: fine steps per time step while the bat is near the ball
            (:mod:`~nac_robot.tball.impact_stepping`); 1 steps everything at the model's time
            step (the bat-ball contact then under-resolved: for comparisons only).
        bat_vibration: the wood bat's vibration loss at each bat-ball separation
            (:func:`~nac_robot.tball.impact_stepping.wood_bat_restitution`); False: a rigid bat.
        tracking: ``"computed_torque"`` (PD plus the inverse-dynamics feed-forward along the
            targets) or ``"pd"`` (the PD law alone).
    """

    def __init__(
        self,
        model: mujoco.MjModel | None = None,
        n_threads: int | None = None,
        *,
        post_swing_s: float = 0.1,
        time_limit_s: float = 6.0,
        flight: str = "ode",
        flight_timestep_s: float | None = None,
        max_batch: int = 64,
        impact_substeps: int = IMPACT_SUBSTEPS,
        bat_vibration: bool = True,
        tracking: str = "computed_torque",
    ) -> None:
        if n_threads is not None and n_threads < 1:
            raise InvalidInputError(f"n_threads must be >= 1, got {n_threads}")
        if post_swing_s < 0:
            raise InvalidInputError(f"post_swing_s must be >= 0 [s], got {post_swing_s}")
        if time_limit_s <= 0:
            raise InvalidInputError(f"time_limit_s must be > 0 [s], got {time_limit_s}")
        if flight not in FLIGHTS:
            raise InvalidInputError(f"flight must be one of {FLIGHTS}, got {flight!r}")
        if tracking not in TRACKING:
            raise InvalidInputError(f"tracking must be one of {TRACKING}, got {tracking!r}")
        self.tracking = tracking
        if int(impact_substeps) != impact_substeps or impact_substeps < 1:
            raise InvalidInputError(
                f"impact_substeps must be an integer >= 1, got {impact_substeps}"
            )
        self.model = copy.copy(model) if model is not None else world.build_model()
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        self.n_threads = int(n_threads or default_n_threads())
        self.post_swing_s = float(post_swing_s)
        self.time_limit_s = float(time_limit_s)
        self.flight = flight
        self.max_batch = int(max_batch)
        self.dt = float(self.model.opt.timestep)
        self._layout = layout(self.model)
        self._nstate = mujoco.mj_stateSize(self.model, STATE_SPEC)
        self.flight_model = world.build_flight_model(flight_timestep_s)
        self.flight_model.opt.integrator = self.model.opt.integrator
        if flight_timestep_s is None:
            self.flight_model.opt.timestep = self.model.opt.timestep
        self.flight_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        self._flight_state_map = shared_state_indices(self.model, self.flight_model)
        ball_joint = self.flight_model.joint(C.BALL_JOINT)
        self._flight_ball_qpos = QPOS_IN_STATE + int(ball_joint.qposadr[0])
        self._flight_ball_qvel = QPOS_IN_STATE + self.flight_model.nq + int(ball_joint.dofadr[0])
        self._ball_qpos = QPOS_IN_STATE + self._layout.ball_qpos
        self._ball_qvel = QPOS_IN_STATE + self.model.nq + self._layout.ball_qvel
        self.impact_substeps = int(impact_substeps)
        self._stepping: ImpactStepping | None = (
            impact_stepping(
                self.model,
                self.impact_substeps,
                wood_bat_restitution() if bat_vibration else None,
            )
            if self.impact_substeps > 1
            else None
        )
        fine_model = self._stepping.fine_model if self._stepping is not None else self.model
        # one lane per thread; each part of a batch is simulated whole on whichever lane is free
        self._lanes = [
            _Lane(
                runner=rollout.Rollout(nthread=0),
                datas=[mujoco.MjData(self.model)],
                fine_datas=[mujoco.MjData(fine_model)],
                flight_datas=[mujoco.MjData(self.flight_model)],
                inverse=ArmInverseDynamics(self.model),
            )
            for _ in range(self.n_threads)
        ]
        self._free_lanes: queue.SimpleQueue[_Lane] = queue.SimpleQueue()
        for lane in self._lanes:
            self._free_lanes.put(lane)
        self._lane_pool = (
            ThreadPoolExecutor(len(self._lanes), thread_name_prefix="tball-lane")
            if len(self._lanes) > 1
            else None
        )
        # the first lane's MjData, for the single-lane paths (python backend, initial states)
        self._datas = self._lanes[0].datas
        self._closed = False
        self.drives = Drives.from_model(self.model)
        self._torque_limit = self.drives.peak_torque_nm
        d = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, d)
        self._shoulder = d.body(C.ARM_PREFIX + "shoulder_yaw_link").xpos.copy()

    # -- lifecycle ---------------------------------------------------------------------------
    def close(self) -> None:
        """Stop the lanes' threads (also on garbage collection)."""
        if getattr(self, "_closed", True):
            return
        self._closed = True
        if self._lane_pool is not None:
            self._lane_pool.shutdown(wait=True)
        for lane in self._lanes:
            lane.runner.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # interpreter shutdown: nothing left to report to
            self.close()

    def __enter__(self) -> TBallSimulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- input checks ------------------------------------------------------------------------
    def validate(
        self,
        t_s: np.ndarray,
        q_des_rad: np.ndarray,
        qd_des_radps: np.ndarray | None,
        qdd_des_radps2: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Checked float64 copies ``t (T,)``, ``q``, ``qd``, ``qdd`` (each (B, T, 7)) of the
        targets (:func:`~nac_robot.tball.targets.checked_targets`)."""
        limits = {"post_swing_s": self.post_swing_s, "time_limit_s": self.time_limit_s}
        return checked_targets(
            t_s, q_des_rad, qd_des_radps, qdd_des_radps2=qdd_des_radps2, **limits
        )

    # -- building blocks ---------------------------------------------------------------------
    def control_sequence(
        self,
        t: np.ndarray,
        q: np.ndarray,
        qd: np.ndarray,
        n_steps: int,
        qdd: np.ndarray | None = None,
        *,
        lane: _Lane | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(ctrl (B, n_steps, nu), q_des_at_steps (B, n_steps, 7))`` for ``n_steps`` physics
        steps (:func:`~nac_robot.tball.targets.servo_controls`, spread over the model's
        actuators by :meth:`~nac_robot.tball.drives.Drives.controls`) from checked targets
        (:meth:`validate`; ``qdd`` None: ``np.gradient(qd, t)``). Computed-torque tracking adds
        the feed-forward of the arm's inverse dynamics along ``q, qd, qdd``, computed with
        ``lane``'s own ``MjData`` (default: the first lane's; one lane per thread)."""
        t_steps = np.arange(n_steps) * self.dt
        ff = None
        if self.tracking == "computed_torque":
            if qdd is None:
                qdd = np.gradient(qd, t, axis=1)
            inverse = (lane or self._lanes[0]).inverse
            ff = inverse(q, qd, qdd).feedforward_nm / self.drives.kp_nm_per_rad
        servo, q_k = servo_controls(t, q, qd, t_steps, self.drives.kv_over_kp_s, ff_over_kp=ff)
        return self.drives.controls(servo), q_k

    def initial_states(self, q0: np.ndarray, qd0: np.ndarray | None = None) -> np.ndarray:
        """Full physics states (B, nstate): arm at ``q0`` (B, 7) [rad], ball at rest on the tee."""
        return self._initial_states(q0, qd0, self._datas[0])

    def _initial_states(
        self, q0: np.ndarray, qd0: np.ndarray | None, d: mujoco.MjData
    ) -> np.ndarray:
        out = np.empty((q0.shape[0], self._nstate))
        for b in range(q0.shape[0]):
            mujoco.mj_resetData(self.model, d)
            d.qpos[self._layout.arm_qpos] = q0[b]
            if qd0 is not None:
                d.qvel[self._layout.arm_qvel] = qd0[b]
            mujoco.mj_getState(self.model, d, out[b], STATE_SPEC)
        return out

    def _rollout(
        self,
        model: mujoco.MjModel,
        datas: list[mujoco.MjData],
        init: np.ndarray,
        control: np.ndarray,
        backend: str,
        *,
        runner: rollout.Rollout | None = None,
    ) -> tuple[np.ndarray, np.ndarray, list[tuple[str, ...]]]:
        """One rollout chunk on one lane's ``datas`` and ``runner`` (default: the first lane's):
        states, sensordata and per-episode MuJoCo warnings."""
        for d in datas:
            d.warning.number[:] = 0  # a view of MjData's counters (140 us per element loop)
        if backend == "python":
            state, sens = python_rollout(model, datas[0], init, control)
        else:
            warm = np.zeros((init.shape[0], model.nv))
            if self._closed:
                raise SimulationError("this TBallSimulator was closed; create a new one")
            state, sens = (runner or self._lanes[0].runner).rollout(
                model, datas, init, control, control_spec=_CTRL_SPEC, initial_warmstart=warm
            )
        warns: list[tuple[str, ...]] = [()] * init.shape[0]
        if any(d.warning.number.any() for d in datas):
            warns = attribute_warnings(model, init, control)
        return state, sens, warns

    def _step(
        self,
        model: mujoco.MjModel,
        datas: list[mujoco.MjData],
        init: np.ndarray,
        control: np.ndarray,
        *,
        backend: str,
        lane: _Lane,
    ) -> tuple[np.ndarray, np.ndarray, list[tuple[str, ...]], list[list[Impact]]]:
        """One chunk of a phase on one lane: in the full model with fine steps around bat-ball
        impacts (:func:`~nac_robot.tball.impact_stepping.step_with_impacts`), in the ball-only
        model plainly. States, sensordata, warnings and impacts per episode."""
        base: RolloutFn = functools.partial(self._rollout, backend=backend, runner=lane.runner)
        if model is self.model and self._stepping is not None:
            return step_with_impacts(
                base, model, datas, lane.fine_datas, stepping=self._stepping, init=init,
                control=control,
            )  # fmt: skip
        state, sens, warns = base(model, datas, init, control)
        return state, sens, warns, [[] for _ in range(init.shape[0])]

    # -- the public entry point --------------------------------------------------------------
    def simulate(
        self,
        t_s: np.ndarray,
        q_des_rad: np.ndarray,
        qd_des_radps: np.ndarray | None = None,
        record_every: int = 0,
        backend: str = "rollout",
        *,
        qdd_des_radps2: np.ndarray | None = None,
    ) -> SwingBatch:
        """Simulate a batch of swings: one :class:`SwingOutcome` per episode.

        Args:
            t_s: (T,) strictly increasing time grid [s], t_s[0] >= 0.
            q_des_rad: (B, T, 7) (or (T, 7)) desired joint angles [rad], within the joint limits;
                the arm starts at rest at ``q_des_rad[:, 0]``.
            qd_des_radps: (B, T, 7) desired joint velocities [rad/s]; default ``np.gradient``.
            qdd_des_radps2: (B, T, 7) desired joint accelerations [rad/s^2], for the
                computed-torque feed-forward; default ``np.gradient`` of the velocities.
            record_every: if > 0, keep every ``record_every``-th state of the swing phase.
            backend: ``"rollout"`` (native, threaded) or ``"python"`` (plain mj_step loop).
        """
        if backend not in ("rollout", "python"):
            raise InvalidInputError(f"backend must be 'rollout' or 'python', got {backend!r}")
        if record_every < 0:
            raise InvalidInputError(f"record_every must be >= 0, got {record_every}")
        t, q, qd, qdd = self.validate(t_s, q_des_rad, qd_des_radps, qdd_des_radps2)
        n_swing = int(math.ceil((t[-1] + self.post_swing_s) / self.dt - 1e-9))
        # each max_batch episodes split in one part per lane (an episode's outcome does not
        # depend on its batch); more, smaller parts only add numpy calls per episode
        n_lanes = len(self._lanes) if backend == "rollout" else 1
        bounds: list[tuple[int, int]] = []
        for s in range(0, q.shape[0], self.max_batch):
            e = min(q.shape[0], s + self.max_batch)
            n_parts = min(e - s, n_lanes)
            edges = s + (np.arange(n_parts + 1) * (e - s)) // n_parts
            bounds += [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]

        def run_part(ab: tuple[int, int]) -> Part:
            lane = self._free_lanes.get()  # a lane is free: as many workers as lanes
            try:
                return self._simulate_chunk(
                    t,
                    q[ab[0] : ab[1]],
                    qd[ab[0] : ab[1]],
                    qdd[ab[0] : ab[1]],
                    n_swing=n_swing,
                    record_every=record_every,
                    backend=backend,
                    lane=lane,
                )
            finally:
                self._free_lanes.put(lane)

        if self._closed:
            raise SimulationError("this TBallSimulator was closed; create a new one")
        if self._lane_pool is None or len(bounds) == 1:
            parts = [run_part(ab) for ab in bounds]
        else:
            parts = list(self._lane_pool.map(run_part, bounds))
        return join_parts(parts, timestep_s=self.dt, n_swing_steps=n_swing)

    def _simulate_chunk(
        self,
        t: np.ndarray,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        *,
        n_swing: int,
        record_every: int,
        backend: str,
        lane: _Lane,
    ) -> Part:
        """All phases of one part of a batch on one lane: outcomes, records, step counts."""
        ctrl, q_at_steps = self.control_sequence(t, q, qd, n_swing, qdd, lane=lane)
        init = self._initial_states(q[:, 0], None, lane.datas[0])
        rollout: PhaseRollout = functools.partial(self._step, backend=backend, lane=lane)

        state, sens, warns, impacts = rollout(self.model, lane.datas, init, ctrl)
        warnings = [list(w) + c for w, c in zip(warns, control_warnings(ctrl), strict=True)]
        fine = [
            FineContact(i[0].window_rows, i[0].tee_touch_before_contact,
                        i[0].tee_touch_from_contact, i[0].tee_impulse_during_contact_ns)
            if i else None
            for i in impacts
        ]  # fmt: skip
        r = read_swing(state, sens, self._layout, self.model.nq, self._torque_limit, fine=fine)

        # ---- landing within the swing phase, or hand over -------------------------------------
        bq, bv = self._ball_qpos, self._ball_qvel
        # (B, n_swing + 1, 13): position, quaternion, velocity, body-frame spin
        ball = np.concatenate([ball_rows(init, bq, bv)[:, None], ball_rows(state, bq, bv)], axis=1)
        times_swing = np.concatenate([[0.0], (np.arange(n_swing) + 1) * self.dt])
        valid: np.ndarray = r.finite & ~r.fast & ~np.array([is_fatal(w) for w in warnings], bool)
        ends = EpisodeEnds.after_swing(times_swing, ball, valid, warnings, impacts)

        # ---- the MuJoCo phases after the swing phase (module docstring) ----------------------
        last, end = state[:, -1], ball[:, -1]  # the last swing-phase state, its ball's
        out_of_reach = np.linalg.norm(end[:, 0:3] - self._shoulder, axis=1) > ARM_REACH_M
        at_rest = (np.linalg.norm(end[:, 7:10], axis=1) < 1e-3) & (
            np.linalg.norm(end[:, 0:3] - C.BALL_REST_POSITION_M, axis=1) < 0.01
        )
        pending = ends.valid & ~ends.landed() & ~at_rest
        full = Phase(
            self.model,
            lane.datas,
            ball_qpos=bq,
            ball_qvel=bv,
            ctrl_hold=ctrl[:, -1],
            steps=ends.n_continuation,
            flight_model=FLIGHT_FULL,
            sensors=self._layout,
        )
        # (episodes, phase): a hit ball in the "ode" flight continues only while within reach
        if self.flight == "ode":
            to_reach = replace(full, reach=(self._shoulder, ARM_REACH_M), chunk_s=REACH_CHUNK_S)
            phases = [(pending & r.hit & ~out_of_reach, to_reach), (pending & ~r.hit, full)]
        elif self.flight == "mujoco":
            ball_only = Phase(
                self.flight_model,
                lane.flight_datas,
                ball_qpos=self._flight_ball_qpos,
                ball_qvel=self._flight_ball_qvel,
                ctrl_hold=None,
                steps=ends.n_flight,
                flight_model=FLIGHT_BALL_ONLY,
            )
            phases = [(pending & out_of_reach, ball_only), (pending & ~out_of_reach, full)]
        else:
            phases = [(pending, full)]
        for which, phase in phases:
            idx = np.flatnonzero(which)
            if idx.size == 0:
                continue
            start = last[idx].copy()
            if phase.model is self.flight_model:  # the same joints' states, by name
                src, dst = self._flight_state_map
                start = np.zeros((idx.size, mujoco.mj_stateSize(self.flight_model, STATE_SPEC)))
                start[:, dst] = last[idx][:, src]
            continue_episodes(rollout, phase, idx, start, ends, time_limit_s=self.time_limit_s)

        # ---- the launch, and the free flight from it ----------------------------------------
        swing = Track(state[:, :, 0], ball[:, 1:], *ball_contacts(sens, self._layout))
        gap = max(1, int(round(SECOND_CONTACT_GAP_S / self.dt)))
        launch, bat_contacts = episode_launches(swing, ends, gap)
        if self.flight == "ode":
            fly = free_flights(swing, ends, launch, r.hit, time_limit_s=self.time_limit_s)
            if fly.size:
                fly_from_launches(
                    ends, launch, fly, time_limit_s=self.time_limit_s, record=record_every > 0
                )

        outcomes = swing_outcomes(r, ends, launch, bat_contacts)
        rec = None
        if record_every > 0:
            rec = record_states(
                init,
                state,
                q_at_steps,
                every=record_every,
                dt=self.dt,
                ends=ends,
                nq=self.model.nq,
                arm_qpos=self._layout.arm_qpos,
                ball_qpos=self._layout.ball_qpos,
            )
        return Part(outcomes, rec, ends.n_flight, ends.n_continuation)


def simulate_one(
    t_s: np.ndarray,
    q_des_rad: np.ndarray,
    qd_des_radps: np.ndarray | None = None,
    simulator: TBallSimulator | None = None,
) -> SwingOutcome:
    """Simulate one swing (targets (T, 7)) and return its outcome."""
    sim = simulator or TBallSimulator(n_threads=1)
    q = np.asarray(q_des_rad, dtype=float)
    qd = None if qd_des_radps is None else np.asarray(qd_des_radps, dtype=float)[None]
    return sim.simulate(t_s, q[None] if q.ndim == 2 else q, qd).outcomes[0]
