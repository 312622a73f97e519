"""Batch simulation of T-ball swings: joint targets in, one typed outcome record per episode out.

An episode has up to three phases, each run natively by ``mujoco.rollout`` (threads = cores) on a
precomputed control sequence, never a Python loop per step:

1. **Swing** (full model: arm + bat + ball + tee): the position servos track the targets on the
   time grid ``t_s``, then hold the last target for ``post_swing_s`` more seconds.
2. **Flight** (ball-only model, :func:`~nac_robot.tball.world.build_flight_model`): once the ball
   is out of the arm's reach (farther from the shoulder than arm + bat can ever get), nothing but
   gravity, air, the tee and the ground can act on it, so its remaining flight is integrated in the
   scene without the robot (same integrator and time step, ~5x cheaper per step) until it first
   touches the ground or the time limit. ``tests/test_tball_simulator.py`` shows it lands where
   the full model lands, within 1 cm (in fact within micrometres).
3. **Continuation** (full model, servos holding the last target): for a ball still within reach
   at the end of the swing (a dribble, a ball falling off the tee), until landing or time limit.

Servo law. Each joint has a MuJoCo ``<position kp kv>`` actuator, force
``kp (u - q) - kv qdot`` [N m], clamped (with gravity compensation) to the joint's torque limit.
Feeding the control ``u = q_des + (kv / kp) qd_des`` makes it exactly the PD tracking law
``kp (q_des - q) + kv (qd_des - qdot)``: desired velocities enter without a second actuator, and
the implicit integrator still treats the ``kv`` damping implicitly (stable at high gains).

Threads. The batch is split in ``n_threads`` equal parts, simulated at once on as many *lanes*:
a lane is a Python worker thread with its own ``MjData`` that runs each phase of its part through
``mujoco.rollout`` on its own thread (the GIL is released while it steps). A lane's numpy work
between its phases (read-outs, landing checks, the next phase's inputs) then overlaps the other
lanes' physics. One ``mujoco.rollout`` thread pool over the whole batch instead leaves cores idle
during that serial work and while the last episodes of each phase finish (~80 % of the 2-core
physical limit in ``make bench`` against ~95 % of the 1-core limit; see
``benchmarks/bench_tball.py``); two such pools side by side cost more CPU time (4 stepping threads
on 2 cores) than they save.

Determinism: every episode starts from a full physics state with a zeroed warm start, on its own
``MjData``; the rollout equals a plain ``mj_step`` loop bit for bit (``backend="python"`` runs that
loop, for tests and benchmarks), so the same inputs give bit-identical outcomes.
"""

from __future__ import annotations

import copy
import math
import os
import queue
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import mujoco
import numpy as np
from mujoco import rollout

from nac_robot.errors import InvalidInputError, SimulationError
from nac_robot.tball import constants as C
from nac_robot.tball import world

_STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
_CTRL_SPEC = mujoco.mjtState.mjSTATE_CTRL

# The ball cannot be touched again once it is farther from the shoulder than the arm's reach:
# upper arm + forearm + hand + bat from grip to barrel end + barrel and ball radii + margin [m].
ARM_REACH_M = (
    C.UPPER_ARM_LENGTH_M
    + C.FOREARM_LENGTH_M
    + C.HAND_LENGTH_M
    + (C.BAT_LENGTH_M - C.BAT_GRIP_FROM_KNOB_M)
    + C.BAT_BARREL_RADIUS_M
    + C.BALL_RADIUS_M
    + 0.05
)
# Episodes whose states exceed these are flagged unstable (invalid) [m/s], [rad/s].
MAX_PLAUSIBLE_BALL_SPEED_MPS = 150.0
MAX_PLAUSIBLE_JOINT_SPEED_RADPS = 200.0
# MuJoCo warnings that mean the episode's physics cannot be trusted (MuJoCo zeroes a bad
# control and, with auto-reset disabled, lets a bad state propagate).
_FATAL_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADCTRL")


def _fatal(warnings: tuple[str, ...] | list[str]) -> bool:
    return any(f in w for w in warnings for f in _FATAL_WARNINGS)


class SwingOutcome(NamedTuple):
    """What happened in one episode. Units in the names; NaN where a quantity does not exist.

    ``to_dict()`` gives a JSON-ready dict (NaN -> None, arrays -> lists).
    """

    valid: bool
    """False if the state became non-finite or implausibly fast (unstable); then the other
    fields are not to be trusted (they are NaN / False where they could not be computed)."""
    hit: bool
    """The bat touched the ball."""
    landed: bool
    """The ball touched the ground before the time limit."""
    landing_point_m: tuple[float, float, float]
    """Ball centre at the first ground touch, interpolated between time steps [m] (NaN if not
    landed)."""
    distance_m: float
    """Landing point minus tee position along the field direction (+x) [m]; negative backwards.
    If the ball did not land: the same for its final position (0 for a ball left on the tee)."""
    flight_time_s: float
    """From the ball leaving the bat to the first ground touch [s] (NaN if not hit or landed)."""
    launch_speed_mps: float
    """Ball speed on leaving the bat (state after the last bat-ball contact) [m/s] (NaN: no hit)."""
    launch_angle_deg: float
    """Elevation of the launch velocity above the horizontal [deg] (NaN: no hit)."""
    launch_direction_deg: float
    """Azimuth of the launch velocity from +x towards +y [deg] (NaN: no hit)."""
    peak_sweet_spot_speed_mps: float
    """Largest speed of the bat's sweet-spot site during the swing phase [m/s]."""
    torque_saturation_fraction: float
    """Fraction of (time step, joint) pairs of the swing phase in which a joint's drive torque
    (servo + gravity compensation) sits at its limit, in [0, 1]."""
    joint_limit_hits: int
    """Number of times a joint ran into one of its limits during the swing phase (onsets of an
    active limit constraint, summed over the 7 joints)."""
    tee_or_ground_contact: bool
    """Arm or bat touched the tee or the ground (robot_tee_contact or robot_ground_contact)."""
    robot_tee_contact: bool
    robot_ground_contact: bool
    ball_arm_contact: bool
    """The ball touched the arm itself (not the bat)."""
    final_ball_position_m: tuple[float, float, float]
    """Ball centre at the end of the simulation (landing step or time limit) [m]."""
    sim_time_s: float
    """Simulated time of the episode: end of swing phase, flight or continuation [s]."""
    warnings: tuple[str, ...]
    """Simulator warnings (MuJoCo's, and this module's checks), empty if none."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: NaN -> None, tuples -> lists."""

        def clean(v: Any) -> Any:
            if isinstance(v, float | np.floating):
                return None if not math.isfinite(float(v)) else float(v)
            if isinstance(v, tuple | list):
                return [clean(x) for x in v]
            if isinstance(v, np.bool_ | bool):
                return bool(v)
            if isinstance(v, np.integer):
                return int(v)
            return v

        return {k: clean(v) for k, v in self._asdict().items()}


@dataclass(frozen=True)
class SwingBatch:
    """Outcomes of a batch, and (if ``record_every > 0``) the executed swing-phase states.

    Recorded arrays (empty, shape ``(B, 0, ...)``, when ``record_every == 0``):

    * ``time_s`` (N,): times of the recorded states [s]; index 0 is the initial state (t = 0),
      then every ``record_every``-th physics step of the swing phase.
    * ``qpos`` (B, N, nq): full-model ``qpos`` at those times; any body pose follows from
      ``mujoco.mj_kinematics`` (e.g. for logging to rerun).
    * ``q_arm_rad`` (B, N, 7): executed arm joint angles; ``q_des_rad`` (B, N, 7): the targets
      (interpolated) at the same times, so ``q_des_rad - q_arm_rad`` is the servo tracking lag.
    * ``ball_time_s`` / ``ball_pos_m``: per episode, the ball's path after the swing phase
      (flight or continuation), ``(M,)`` and ``(M, 3)``, ending at the landing step.

    Always filled: ``n_swing_steps`` (the same for every episode), ``n_flight_steps`` and
    ``n_continuation_steps`` (B,).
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


def default_n_threads() -> int:
    """Number of CPU cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover (non-Linux)
        return max(1, os.cpu_count() or 1)


def _interp_weights(t_grid: np.ndarray, t_query: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices i and weights w such that f(t_query) = (1 - w) f[i] + w f[i + 1] (clamped)."""
    i = np.clip(np.searchsorted(t_grid, t_query, side="right") - 1, 0, len(t_grid) - 2)
    w = (t_query - t_grid[i]) / (t_grid[i + 1] - t_grid[i])
    return i, np.clip(w, 0.0, 1.0)


def _first_crossing(z: np.ndarray, level: float) -> np.ndarray:
    """Per row of ``z`` (B, M): first index k >= 1 with z[k] <= level < z[k-1]; -1 if none."""
    below = z[:, 1:] <= level
    above_before = z[:, :-1] > level
    hit: np.ndarray = below & above_before
    any_hit = hit.any(axis=1)
    k = np.argmax(hit, axis=1) + 1
    return np.where(any_hit, k, -1)


class _Layout(NamedTuple):
    """Where things are in the full model's state and sensor vectors."""

    arm_qpos: np.ndarray  # (7,) indices into qpos
    arm_qvel: np.ndarray  # (7,) indices into qvel
    ball_qpos: int  # first index of the ball's 7 free-joint qpos
    ball_qvel: int  # first index of its 6 qvel
    s_sweet: int  # sensordata index of the sweet-spot linear velocity (3)
    s_torque: int  # 7 joint actuator torques
    s_limit: int  # 7 joint-limit forces
    s_ball_bat: int
    s_ball_arm: int
    s_robot_tee: int
    s_robot_ground: int


class _Lane(NamedTuple):
    """One stream of rollouts (module docstring, Threads): a rollout object without a thread
    pool (it steps on the calling thread) and its own ``MjData`` of each model."""

    runner: rollout.Rollout
    datas: list[mujoco.MjData]  # [full model]
    flight_datas: list[mujoco.MjData]  # [ball-only flight model]


def _layout(model: mujoco.MjModel) -> _Layout:
    def sensor(name: str) -> int:
        return int(model.sensor(name).adr[0])

    return _Layout(
        arm_qpos=np.array([model.joint(n).qposadr[0] for n in C.ARM_JOINTS]),
        arm_qvel=np.array([model.joint(n).dofadr[0] for n in C.ARM_JOINTS]),
        ball_qpos=int(model.joint(C.BALL_JOINT).qposadr[0]),
        ball_qvel=int(model.joint(C.BALL_JOINT).dofadr[0]),
        s_sweet=sensor("sweet_spot_linvel"),
        s_torque=sensor("torque_shoulder_yaw"),
        s_limit=sensor("limit_shoulder_yaw"),
        s_ball_bat=sensor("contact_ball_bat"),
        s_ball_arm=sensor("contact_ball_arm"),
        s_robot_tee=sensor("contact_robot_tee"),
        s_robot_ground=sensor("contact_robot_ground"),
    )


def python_rollout(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    initial_state: np.ndarray,
    control: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The plain ``mj_step`` loop that ``mujoco.rollout`` replaces (reference and benchmark).

    Args:
        initial_state: (B, nstate) full physics states.
        control: (B, nstep, nu) controls; step k applies ``control[:, k]``.
    Returns:
        state (B, nstep, nstate) after each step, sensordata (B, nstep, nsensordata).
    """
    nbatch, nstep, _ = control.shape
    nstate = mujoco.mj_stateSize(model, _STATE_SPEC)
    state = np.empty((nbatch, nstep, nstate))
    sensordata = np.empty((nbatch, nstep, model.nsensordata))
    for b in range(nbatch):
        mujoco.mj_resetData(model, data)
        mujoco.mj_setState(model, data, initial_state[b], _STATE_SPEC)
        data.qacc_warmstart[:] = 0.0
        for k in range(nstep):
            data.ctrl[:] = control[b, k]
            mujoco.mj_step(model, data)
            mujoco.mj_getState(model, data, state[b, k], _STATE_SPEC)
            sensordata[b, k] = data.sensordata
    return state, sensordata


class TBallSimulator:
    """Simulates batches of swings in the T-ball world.

    Args:
        model: the full world (default :func:`~nac_robot.tball.world.build_model`). The simulator
            works on a copy with MuJoCo's automatic reset on divergence disabled, so that an
            unstable episode shows up as a non-finite state (and is flagged invalid) instead of
            silently restarting.
        n_threads: threads, i.e. lanes simulating parts of a batch at once (default: the
            cores available to this process; see the module docstring).
        post_swing_s: how long [s] the servos hold the last target in the swing phase.
        time_limit_s: the episode ends at this simulated time [s] if the ball has not landed.
        flight_model: use the ball-only flight model once the ball is out of reach (default);
            False simulates the whole flight with the full model (slower; for tests).
        flight_timestep_s: time step of the ball-only flight model [s] (default: the full
            model's, which makes the flight identical to the full model's).
        max_batch: episodes simulated together (bounds memory: ~B * steps * 50 doubles).
    """

    def __init__(
        self,
        model: mujoco.MjModel | None = None,
        n_threads: int | None = None,
        *,
        post_swing_s: float = 0.1,
        time_limit_s: float = 6.0,
        flight_model: bool = True,
        flight_timestep_s: float | None = None,
        max_batch: int = 64,
    ) -> None:
        if n_threads is not None and n_threads < 1:
            raise InvalidInputError(f"n_threads must be >= 1, got {n_threads}")
        if post_swing_s < 0:
            raise InvalidInputError(f"post_swing_s must be >= 0 [s], got {post_swing_s}")
        if time_limit_s <= 0:
            raise InvalidInputError(f"time_limit_s must be > 0 [s], got {time_limit_s}")
        self.model = copy.copy(model) if model is not None else world.build_model()
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        self.n_threads = int(n_threads or default_n_threads())
        self.post_swing_s = float(post_swing_s)
        self.time_limit_s = float(time_limit_s)
        self.use_flight_model = bool(flight_model)
        self.max_batch = int(max_batch)
        self.dt = float(self.model.opt.timestep)
        self._layout = _layout(self.model)
        self._nstate = mujoco.mj_stateSize(self.model, _STATE_SPEC)
        self.flight_model = world.build_flight_model(flight_timestep_s)
        self.flight_model.opt.integrator = self.model.opt.integrator
        if flight_timestep_s is None:
            self.flight_model.opt.timestep = self.model.opt.timestep
        self.flight_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        # one lane per thread (see _Lane); each part of a batch is simulated whole (all its
        # phases) on whichever lane is free
        self._lanes = [self._make_lane() for _ in range(self.n_threads)]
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
        self._flight_datas = self._lanes[0].flight_datas
        self._closed = False
        kp = self.model.actuator_gainprm[:, 0]
        kv = -self.model.actuator_biasprm[:, 2]
        self._kv_over_kp = kv / kp  # (7,) [s]
        self._torque_limit = self.model.jnt_actfrcrange[
            [self.model.joint(n).id for n in C.ARM_JOINTS], 1
        ]
        self._shoulder = self._shoulder_position()

    # -- lifecycle ---------------------------------------------------------------------------
    def _make_lane(self) -> _Lane:
        return _Lane(
            runner=rollout.Rollout(nthread=0),
            datas=[mujoco.MjData(self.model)],
            flight_datas=[mujoco.MjData(self.flight_model)],
        )

    def close(self) -> None:
        """Stop the lanes' threads (also done when the simulator is garbage-collected)."""
        if getattr(self, "_closed", True):
            return
        self._closed = True
        if self._lane_pool is not None:
            self._lane_pool.shutdown(wait=True)
        for lane in self._lanes:
            lane.runner.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 (interpreter shutdown: nothing left to report to)
            pass

    def __enter__(self) -> TBallSimulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _shoulder_position(self) -> np.ndarray:
        d = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, d)
        return d.body(C.ARM_PREFIX + "shoulder_yaw_link").xpos.copy()

    # -- input checks ------------------------------------------------------------------------
    def validate(
        self, t_s: np.ndarray, q_des_rad: np.ndarray, qd_des_radps: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Check and convert the inputs; raise :class:`InvalidInputError` saying what is wrong.

        Returns float64 copies ``t (T,)``, ``q (B, T, 7)``, ``qd (B, T, 7)`` (``qd`` from
        ``np.gradient(q, t)`` when ``qd_des_radps`` is None).
        """
        t = np.asarray(t_s, dtype=float)
        q = np.asarray(q_des_rad, dtype=float)
        if t.ndim != 1 or t.shape[0] < 2:
            raise InvalidInputError(
                f"time grid t must be 1-D with at least 2 samples, got shape {t.shape}"
            )
        if q.ndim == 2:
            q = q[None]
        if q.ndim != 3 or q.shape[1:] != (t.shape[0], C.N_ARM_JOINTS):
            raise InvalidInputError(
                f"joint targets q must have shape (B, T, 7) or (T, 7) with T = len(t) = "
                f"{t.shape[0]}, got {np.shape(q_des_rad)}"
            )
        if q.shape[0] == 0:
            raise InvalidInputError("the batch is empty (B = 0)")
        if not np.all(np.isfinite(t)):
            raise InvalidInputError("time grid t contains NaN or inf")
        if not np.all(np.diff(t) > 0):
            k = int(np.argmax(np.diff(t) <= 0))
            raise InvalidInputError(
                f"time grid t must be strictly increasing; t[{k + 1}] = {t[k + 1]} <= "
                f"t[{k}] = {t[k]}"
            )
        if t[0] < 0:
            raise InvalidInputError(f"time grid must start at t >= 0 s, got t[0] = {t[0]}")
        if t[-1] + self.post_swing_s >= self.time_limit_s:
            raise InvalidInputError(
                f"the swing lasts until t = {t[-1]:.3f} s; with post_swing_s it must end "
                f"before the time limit {self.time_limit_s} s"
            )
        if not np.all(np.isfinite(q)):
            raise InvalidInputError("joint targets q contain NaN or inf")
        lo, hi = C.JOINT_LOWER_RAD, C.JOINT_UPPER_RAD
        bad = (q < lo - 1e-9) | (q > hi + 1e-9)
        if bad.any():
            b, k, j = (int(x[0]) for x in np.nonzero(bad))
            raise InvalidInputError(
                f"joint target outside its limits: episode {b}, sample {k}, joint "
                f"{C.ARM_JOINTS[j]} = {q[b, k, j]:.4f} rad, allowed [{lo[j]}, {hi[j]}] rad"
            )
        if qd_des_radps is None:
            qd = np.gradient(q, t, axis=1)
        else:
            qd = np.asarray(qd_des_radps, dtype=float)
            if qd.ndim == 2:
                qd = qd[None]
            if qd.shape != q.shape:
                raise InvalidInputError(
                    f"desired velocities qd must have the shape of q {q.shape}, got "
                    f"{np.shape(qd_des_radps)}"
                )
            if not np.all(np.isfinite(qd)):
                raise InvalidInputError("desired velocities qd contain NaN or inf")
        return t, q, qd

    # -- building blocks ---------------------------------------------------------------------
    def control_sequence(
        self, t: np.ndarray, q: np.ndarray, qd: np.ndarray, n_steps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Servo controls for ``n_steps`` physics steps, (B, n_steps, 7), and the targets.

        Step k (time k dt) applies ``u = q_des(k dt) + (kv/kp) qd_des(k dt)``, the targets
        linearly interpolated on the grid; before ``t[0]`` the first and after ``t[-1]`` the last
        target is held with zero desired velocity. Returns ``(ctrl, q_des_at_steps)``.
        """
        tk = np.arange(n_steps) * self.dt
        i, w = _interp_weights(t, tk)
        w = w[None, :, None]
        q_k = (1 - w) * q[:, i] + w * q[:, i + 1]
        inside = ((tk >= t[0]) & (tk <= t[-1]))[None, :, None]
        qd_k = np.where(inside, (1 - w) * qd[:, i] + w * qd[:, i + 1], 0.0)
        return q_k + self._kv_over_kp * qd_k, q_k

    def initial_states(self, q0: np.ndarray, qd0: np.ndarray | None = None) -> np.ndarray:
        """Full physics states (B, nstate): arm at ``q0`` (B, 7) [rad], ball at rest on the tee."""
        return self._initial_states(q0, qd0, self._datas[0])

    def _initial_states(
        self, q0: np.ndarray, qd0: np.ndarray | None, d: mujoco.MjData
    ) -> np.ndarray:
        out = np.empty((q0.shape[0], self._nstate))
        L = self._layout
        for b in range(q0.shape[0]):
            mujoco.mj_resetData(self.model, d)
            d.qpos[L.arm_qpos] = q0[b]
            if qd0 is not None:
                d.qvel[L.arm_qvel] = qd0[b]
            mujoco.mj_getState(self.model, d, out[b], _STATE_SPEC)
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
        """One rollout chunk; returns states, sensordata and per-episode MuJoCo warnings.

        ``datas`` and ``runner`` belong to one lane (default: the first lane's thread pool).
        """
        for d in datas:
            for w in d.warning:
                w.number = 0
        if backend == "python":
            state, sens = python_rollout(model, datas[0], init, control)
        else:
            warm = np.zeros((init.shape[0], model.nv))
            if self._closed:
                raise SimulationError("this TBallSimulator was closed; create a new one")
            state, sens = (runner or self._lanes[0].runner).rollout(
                model,
                datas,
                init,
                control,
                control_spec=_CTRL_SPEC,
                initial_warmstart=warm,
            )
        warns: list[tuple[str, ...]] = [()] * init.shape[0]
        if any(w.number for d in datas for w in d.warning):
            warns = self._attribute_warnings(model, init, control)
        return state, sens, warns

    def _attribute_warnings(
        self, model: mujoco.MjModel, init: np.ndarray, control: np.ndarray
    ) -> list[tuple[str, ...]]:
        """Rare path: rerun episode by episode on one MjData to know whose step warned.

        ``mujoco.rollout`` clears an MjData's warning counters at the start of each episode, so
        after a batch they show only the last episode each thread ran: a warning seen there
        triggers this rerun, but one raised earlier on the same thread is not seen. The
        per-episode checks that do not depend on the counters are in ``_simulate_chunk``:
        non-finite or implausibly fast states (auto-reset is off, so a diverged episode keeps
        its bad state) and controls beyond ``mujoco.mjMAXVAL`` (which MuJoCo would zero)."""
        d = mujoco.MjData(model)
        out = []
        for b in range(init.shape[0]):
            python_rollout(model, d, init[b : b + 1], control[b : b + 1])
            out.append(
                tuple(
                    f"MuJoCo {mujoco.mjtWarning(i).name} x{w.number}"
                    for i, w in enumerate(d.warning)
                    if w.number
                )
            )
            for w in d.warning:
                w.number = 0
        return out

    # -- the public entry point --------------------------------------------------------------
    def simulate(
        self,
        t_s: np.ndarray,
        q_des_rad: np.ndarray,
        qd_des_radps: np.ndarray | None = None,
        record_every: int = 0,
        backend: str = "rollout",
    ) -> SwingBatch:
        """Simulate a batch of swings.

        Args:
            t_s: (T,) strictly increasing time grid [s], t_s[0] >= 0.
            q_des_rad: (B, T, 7) (or (T, 7)) desired joint angles [rad], within the joint limits.
                The arm starts at rest at ``q_des_rad[:, 0]``.
            qd_des_radps: (B, T, 7) desired joint velocities [rad/s]; default ``np.gradient``.
            record_every: if > 0, keep every ``record_every``-th state of the swing phase.
            backend: ``"rollout"`` (native, threaded) or ``"python"`` (plain mj_step loop).
        Returns:
            A :class:`SwingBatch` with one :class:`SwingOutcome` per episode.
        """
        if backend not in ("rollout", "python"):
            raise InvalidInputError(f"backend must be 'rollout' or 'python', got {backend!r}")
        if record_every < 0:
            raise InvalidInputError(f"record_every must be >= 0, got {record_every}")
        t, q, qd = self.validate(t_s, q_des_rad, qd_des_radps)
        n_swing = int(math.ceil((t[-1] + self.post_swing_s) / self.dt - 1e-9))
        # parts of at most max_batch episodes, each max_batch split in one part per lane (an
        # episode's outcome does not depend on the batch it is simulated in); more, smaller parts
        # measured no faster (more numpy calls per episode)
        n_lanes = len(self._lanes) if backend == "rollout" else 1
        bounds: list[tuple[int, int]] = []
        for s in range(0, q.shape[0], self.max_batch):
            e = min(q.shape[0], s + self.max_batch)
            n_parts = min(e - s, n_lanes)
            edges = s + (np.arange(n_parts + 1) * (e - s)) // n_parts
            bounds += [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]

        def run_part(ab: tuple[int, int]) -> tuple[Any, ...]:
            lane = self._free_lanes.get()  # a lane is free: as many workers as lanes
            try:
                return self._simulate_chunk(
                    t,
                    q[ab[0] : ab[1]],
                    qd[ab[0] : ab[1]],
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
        outcomes = [o for p in parts for o in p[0]]
        n_flight = np.concatenate([p[2][0] for p in parts])
        n_cont = np.concatenate([p[2][1] for p in parts])
        if record_every > 0:
            rec = [p[1] for p in parts]
            return SwingBatch(
                outcomes=outcomes,
                timestep_s=self.dt,
                n_swing_steps=n_swing,
                time_s=rec[0]["time_s"],
                qpos=np.concatenate([r["qpos"] for r in rec]),
                q_arm_rad=np.concatenate([r["q_arm"] for r in rec]),
                q_des_rad=np.concatenate([r["q_des"] for r in rec]),
                ball_time_s=[x for r in rec for x in r["ball_t"]],
                ball_pos_m=[x for r in rec for x in r["ball_p"]],
                n_flight_steps=n_flight,
                n_continuation_steps=n_cont,
            )
        return SwingBatch(
            outcomes=outcomes,
            timestep_s=self.dt,
            n_swing_steps=n_swing,
            n_flight_steps=n_flight,
            n_continuation_steps=n_cont,
        )

    def _simulate_chunk(
        self,
        t: np.ndarray,
        q: np.ndarray,
        qd: np.ndarray,
        *,
        n_swing: int,
        record_every: int,
        backend: str,
        lane: _Lane,
    ) -> tuple[list[SwingOutcome], dict[str, Any], tuple[np.ndarray, np.ndarray]]:
        L = self._layout
        B = q.shape[0]
        r = C.BALL_RADIUS_M
        ctrl, q_at_steps = self.control_sequence(t, q, qd, n_swing)
        init = self._initial_states(q[:, 0], None, lane.datas[0])
        state, sens, warns = self._rollout(
            self.model, lane.datas, init, ctrl, backend, runner=lane.runner
        )
        warnings: list[list[str]] = [list(w) for w in warns]
        bad_ctrl = np.asarray(
            ~np.all(np.isfinite(ctrl) & (np.abs(ctrl) < mujoco.mjMAXVAL), axis=(1, 2))
        )
        for b_bad in np.nonzero(bad_ctrl)[0]:
            warnings[int(b_bad)].append(
                f"servo control beyond {mujoco.mjMAXVAL:g} (MuJoCo mjWARN_BADCTRL: it zeroes it); "
                "desired velocities too large"
            )

        # ---- swing-phase read-outs -----------------------------------------------------------
        qpos_i = 1  # full-physics state = (time, qpos, qvel, act, ...)
        qvel_i = 1 + self.model.nq
        bq = qpos_i + L.ball_qpos
        bv = qvel_i + L.ball_qvel
        finite: np.ndarray = np.all(np.isfinite(state), axis=(1, 2)) & np.all(
            np.isfinite(sens), axis=(1, 2)
        )
        ball_speed = np.linalg.norm(state[:, :, bv : bv + 3], axis=2)
        joint_speed = np.abs(state[:, :, qvel_i + L.arm_qvel])
        fast: np.ndarray = (np.nanmax(ball_speed, axis=1) > MAX_PLAUSIBLE_BALL_SPEED_MPS) | (
            np.nanmax(joint_speed, axis=(1, 2)) > MAX_PLAUSIBLE_JOINT_SPEED_RADPS
        )
        sweet = np.linalg.norm(sens[:, :, L.s_sweet : L.s_sweet + 3], axis=2)
        peak_sweet = np.nanmax(sweet, axis=1)
        torque = np.abs(sens[:, :, L.s_torque : L.s_torque + 7])
        saturation = np.mean(torque >= self._torque_limit * (1 - 1e-9), axis=(1, 2))
        limit_active = sens[:, :, L.s_limit : L.s_limit + 7] != 0
        onsets = limit_active[:, 0].sum(axis=1) + (limit_active[:, 1:] & ~limit_active[:, :-1]).sum(
            axis=(1, 2)
        )
        ball_bat = sens[:, :, L.s_ball_bat] > 0
        hit: np.ndarray = np.asarray(ball_bat.any(axis=1))
        # the arm sensor matches the whole arm subtree, bat included: more matches than the bat
        # sensor means the ball touches the arm itself
        ball_arm = np.asarray((sens[:, :, L.s_ball_arm] > sens[:, :, L.s_ball_bat]).any(axis=1))
        robot_tee = np.asarray((sens[:, :, L.s_robot_tee] > 0).any(axis=1))
        robot_ground = np.asarray((sens[:, :, L.s_robot_ground] > 0).any(axis=1))
        # launch: the state after the step of the last bat-ball contact (sensordata[k] reads the
        # state before step k, state[k] is after it)
        last_contact = np.where(hit, n_swing - 1 - np.argmax(ball_bat[:, ::-1], axis=1), -1)

        # ---- landing within the swing phase, or hand over -------------------------------------
        z0 = init[:, None, bq + 2]
        z_swing = np.concatenate([z0, state[:, :, bq + 2]], axis=1)  # (B, n_swing + 1)
        k_land = _first_crossing(z_swing, r)
        times_swing = np.concatenate([[0.0], (np.arange(n_swing) + 1) * self.dt])
        pos_swing = np.concatenate([init[:, None, bq : bq + 3], state[:, :, bq : bq + 3]], axis=1)

        landing = np.full((B, 3), np.nan)
        land_time = np.full(B, np.nan)
        final_pos = pos_swing[:, -1].copy()
        end_time = np.full(B, times_swing[-1])
        ball_t: list[np.ndarray] = [np.zeros(0)] * B
        n_flight = np.zeros(B, dtype=int)
        n_cont = np.zeros(B, dtype=int)
        ball_p: list[np.ndarray] = [np.zeros((0, 3))] * B
        for b in range(B):
            if k_land[b] > 0:
                landing[b], land_time[b] = self._interpolate_landing(
                    times_swing, pos_swing[b], k_land[b]
                )
                final_pos[b] = landing[b]
                end_time[b] = land_time[b]

        last = state[:, -1]
        ball_pos = last[:, bq : bq + 3]
        ball_vel = last[:, bv : bv + 3]
        out_of_reach: np.ndarray = np.linalg.norm(ball_pos - self._shoulder, axis=1) > ARM_REACH_M
        at_rest: np.ndarray = (np.linalg.norm(ball_vel, axis=1) < 1e-3) & (
            np.linalg.norm(ball_pos - C.BALL_REST_POSITION_M, axis=1) < 0.01
        )
        valid: np.ndarray = finite & ~fast & ~np.array([_fatal(w) for w in warnings], dtype=bool)
        pending = valid & (k_land < 0) & ~at_rest
        fly = pending & out_of_reach & self.use_flight_model
        cont = pending & ~fly

        # Ball beyond the arm's reach: finish in the ball-only flight model; otherwise in the full
        # model with the servos holding their last target.
        for mask, flight, ctrl_hold, steps in (
            (fly, True, None, n_flight),
            (cont, False, ctrl[:, -1], n_cont),
        ):
            if mask.any():
                self._continue(
                    np.nonzero(mask)[0],
                    last,
                    flight=flight,
                    backend=backend,
                    lane=lane,
                    landing=landing,
                    land_time=land_time,
                    final_pos=final_pos,
                    end_time=end_time,
                    ball_t=ball_t,
                    ball_p=ball_p,
                    warnings=warnings,
                    valid=valid,
                    ctrl_hold=ctrl_hold,
                    steps=steps,
                )

        # ---- outcome records ---------------------------------------------------------------
        outcomes = []
        for b in range(B):
            w = warnings[b]
            if not finite[b]:
                w.append("non-finite state (simulation diverged)")
            elif fast[b]:
                w.append("implausibly fast ball or joint (simulation unstable)")
            if bool(ball_bat[b, 0]):
                w.append("the bat touches the ball in the initial pose")
            if hit[b] and valid[b]:
                v = state[b, last_contact[b], bv : bv + 3]
                speed = float(np.linalg.norm(v))
                angle = float(np.degrees(np.arctan2(v[2], np.hypot(v[0], v[1]))))
                direction = float(np.degrees(np.arctan2(v[1], v[0])))
                t_launch = (last_contact[b] + 1) * self.dt
                flight_time = float(land_time[b] - t_launch)
            else:
                speed = angle = direction = flight_time = math.nan
            landed = bool(np.isfinite(land_time[b]))
            dist_point = landing[b] if landed else final_pos[b]
            distance = float((dist_point - C.TEE_POSITION_M) @ C.FIELD_DIRECTION)
            outcomes.append(
                SwingOutcome(
                    valid=bool(valid[b]),
                    hit=bool(hit[b]),
                    landed=landed,
                    landing_point_m=tuple(float(x) for x in landing[b]),  # type: ignore[arg-type]
                    distance_m=distance if valid[b] else math.nan,
                    flight_time_s=flight_time,
                    launch_speed_mps=speed,
                    launch_angle_deg=angle,
                    launch_direction_deg=direction,
                    peak_sweet_spot_speed_mps=float(peak_sweet[b]),
                    torque_saturation_fraction=float(saturation[b]),
                    joint_limit_hits=int(onsets[b]),
                    tee_or_ground_contact=bool(robot_tee[b] or robot_ground[b]),
                    robot_tee_contact=bool(robot_tee[b]),
                    robot_ground_contact=bool(robot_ground[b]),
                    ball_arm_contact=bool(ball_arm[b]),
                    final_ball_position_m=tuple(float(x) for x in final_pos[b]),  # type: ignore[arg-type]
                    sim_time_s=float(end_time[b]),
                    warnings=tuple(w),
                )
            )

        rec: dict[str, Any] = {}
        if record_every > 0:
            idx = np.arange(record_every - 1, n_swing, record_every)
            rec["time_s"] = np.concatenate([[0.0], (idx + 1) * self.dt])
            qpos_all = np.concatenate(
                [
                    init[:, None, qpos_i : qpos_i + self.model.nq],
                    state[:, idx, qpos_i : qpos_i + self.model.nq],
                ],
                axis=1,
            )
            rec["qpos"] = qpos_all
            rec["q_arm"] = qpos_all[:, :, L.arm_qpos]
            q_targets = np.concatenate(
                [q_at_steps[:, :1], q_at_steps[:, np.minimum(idx + 1, n_swing - 1)]], axis=1
            )
            rec["q_des"] = q_targets
            rec["ball_t"] = ball_t
            rec["ball_p"] = ball_p
        return outcomes, rec, (n_flight, n_cont)

    @staticmethod
    def _interpolate_landing(
        times: np.ndarray, pos: np.ndarray, k: int
    ) -> tuple[np.ndarray, float]:
        """Linear interpolation of the ground touch (z = r) between samples k-1 and k."""
        z1, z2 = pos[k - 1, 2] - C.BALL_RADIUS_M, pos[k, 2] - C.BALL_RADIUS_M
        a = z1 / (z1 - z2)
        return pos[k - 1] + a * (pos[k] - pos[k - 1]), float(
            times[k - 1] + a * (times[k] - times[k - 1])
        )

    def _continue(
        self,
        idx: np.ndarray,
        last: np.ndarray,
        *,
        flight: bool,
        backend: str,
        lane: _Lane,
        landing: np.ndarray,
        land_time: np.ndarray,
        final_pos: np.ndarray,
        end_time: np.ndarray,
        ball_t: list[np.ndarray],
        ball_p: list[np.ndarray],
        warnings: list[list[str]],
        valid: np.ndarray,
        ctrl_hold: np.ndarray | None,
        steps: np.ndarray,
        chunk_s: float = 0.25,
    ) -> None:
        """Continue episodes ``idx`` from their last swing state until landing or time limit.

        ``flight=True`` uses the ball-only model, else the full model holding ``ctrl_hold``.
        Writes the results into the arrays passed in (rows ``idx``).
        """
        L = self._layout
        nq = self.model.nq
        bq, bv = 1 + L.ball_qpos, 1 + nq + L.ball_qvel
        if flight:
            model, datas = self.flight_model, lane.flight_datas
            fstate = np.zeros((len(idx), mujoco.mj_stateSize(model, _STATE_SPEC)))
            fstate[:, 0] = last[idx, 0]
            fstate[:, 1:8] = last[idx, bq : bq + 7]
            fstate[:, 8:14] = last[idx, bv : bv + 6]
            cur = fstate
            mbq = 1
        else:
            model, datas = self.model, lane.datas
            cur = last[idx].copy()
            mbq = bq
        dt = float(model.opt.timestep)
        paths_t: dict[int, list[np.ndarray]] = {int(b): [] for b in idx}
        paths_p: dict[int, list[np.ndarray]] = {int(b): [] for b in idx}
        active = np.arange(len(idx))
        while active.size:
            t_now = cur[active, 0]
            n = int(math.ceil(min(chunk_s, self.time_limit_s - float(t_now.min())) / dt - 1e-9))
            if n <= 0:
                break
            if flight:
                control = np.zeros((active.size, n, 0))
            else:
                assert ctrl_hold is not None
                control = np.repeat(ctrl_hold[idx[active], None, :], n, axis=1)
            st, _, warns = self._rollout(
                model, datas, cur[active], control, backend, runner=lane.runner
            )
            steps[idx[active]] += n
            still = []
            for a_i, a in enumerate(active):
                b = int(idx[a])
                warnings[b].extend(warns[a_i])
                if _fatal(warns[a_i]):
                    valid[b] = False
                times = np.concatenate([[cur[a, 0]], st[a_i, :, 0]])
                pos = np.concatenate([cur[a, None, mbq : mbq + 3], st[a_i, :, mbq : mbq + 3]])
                if not np.all(np.isfinite(st[a_i])):
                    valid[b] = False
                    warnings[b].append("non-finite state after the swing (simulation diverged)")
                    continue
                k = _first_crossing(pos[None, :, 2], C.BALL_RADIUS_M)[0]
                if k > 0:
                    landing[b], land_time[b] = self._interpolate_landing(times, pos, k)
                    final_pos[b], end_time[b] = landing[b], land_time[b]
                    paths_t[b].append(times[1 : k + 1])
                    paths_p[b].append(pos[1 : k + 1])
                    continue
                paths_t[b].append(times[1:])
                paths_p[b].append(pos[1:])
                final_pos[b], end_time[b] = pos[-1], times[-1]
                if times[-1] < self.time_limit_s - 1e-9:
                    still.append(a)
                cur[a] = st[a_i, -1]
            active = np.array(still, dtype=int)
        for b, pieces in paths_t.items():
            if pieces:
                ball_t[b] = np.concatenate(pieces)
                ball_p[b] = np.concatenate(paths_p[b])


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


__all__ = [
    "ARM_REACH_M",
    "SwingBatch",
    "SwingOutcome",
    "TBallSimulator",
    "default_n_threads",
    "python_rollout",
    "simulate_one",
]
