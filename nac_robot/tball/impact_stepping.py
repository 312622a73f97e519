"""Fine physics steps around bat-ball impacts, the world's time step everywhere else.

A baseball stays on a bat for about 0.7 ms (Adair, *The Physics of Baseball*, 3rd ed. 2002,
ch. 5; Nathan 2000, Am. J. Phys. 68, 979). MuJoCo's soft contact is a damped spring whose time
constant must span at least two time steps, so a contact that short needs steps of ~0.05 ms where
it happens, and the swing needs nothing finer than the world's 0.25 ms elsewhere. This module
steps an episode at the world's (coarse) step until the bat comes within :data:`NEAR_M` of the
ball, then in *fine windows* of :data:`WINDOW_STEPS` coarse steps, each divided into
:data:`IMPACT_SUBSTEPS` fine steps, until the bat is farther than :data:`NEAR_M` again.

* **Detection.** The full model carries a distance sensor between bat and ball
  (``bat_ball_distance``, :mod:`~nac_robot.tball.world`), evaluated before every step. A coarse
  chunk is cut back to the last step before the first one whose distance is below
  :data:`NEAR_M`, and the episode goes on from there in fine windows. The bat's surface moves at
  most ~11 mm per coarse step (45 m/s at its tip, the drives' top), so the contact never starts
  inside a coarse step; if one did (a detection missed), the outcome says so in its warnings.
* **Controls.** The controller runs at the coarse step: each coarse step's control is held over
  its fine steps (zero-order hold, as a digital controller at 4 kHz over a 20 kHz physics).
* **What the caller sees.** States and sensor data on the coarse grid, as if every step had been
  coarse: the state after each coarse step (after its last fine step), the sensor data before it
  (its first fine step's), except that a contact sensor reads the most contacts any of its fine
  steps saw, so that a contact shorter than a coarse step is never lost. Beside them, per
  episode, each bat-ball contact the fine steps resolved, as an :class:`Impact`.

Pure orchestration over a ``rollout`` callable (``mujoco.rollout`` or the plain ``mj_step`` loop):
no stepping of its own, so both backends stay equal bit for bit.
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from nac_robot.tball import bat_vibration
from nac_robot.tball import constants as C

IMPACT_SUBSTEPS = 5
"""Fine steps per coarse step in a fine window: 0.25 ms / 5 = 0.05 ms, so the bat-ball contact
(time constant 0.9 ms, ~0.75 ms long) spans ~15 fine steps."""
NEAR_M = 0.015
"""Bat-ball distance [m] below which the episode is stepped finely: more than a coarse step of
the bat's fastest surface point (the drives' top sweet-spot speed, 37.6 m/s, is ~45 m/s at the
barrel end: 11 mm per 0.25 ms)."""
WINDOW_STEPS = 4
"""Coarse steps (1 ms) in one fine window; windows follow each other while the bat is near."""
CHUNK_STEPS = 40
"""Coarse steps (25 ms) in one coarse chunk; a chunk in which the bat comes near is cut back, so
this is also the most work a detection wastes."""
GAP_FINE_STEPS = 2
"""Fine steps without contact that still belong to one contact (chatter), not a new one."""
STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS

VIBRATION_CONTACT_DURATION_S = 0.75e-3
"""The bat-ball contact's duration [s] for which the bat's vibration loss is derived: the scene's
contact lasts 0.75-0.85 ms at 15-60 m/s (tests/test_tball_physics.py)."""
BARREL_TABLE_M = np.round(np.arange(0.0, 0.4401, 0.02), 4)
"""Impact points [m from the barrel end] at which the vibration loss is tabulated: the barrel and
the taper (beyond, the last value holds: a ball on the handle is a jam whatever it loses)."""
BARREL_TABLE_M.flags.writeable = False

RolloutFn = Callable[
    [mujoco.MjModel, list[mujoco.MjData], np.ndarray, np.ndarray],
    tuple[np.ndarray, np.ndarray, list[tuple[str, ...]]],
]
"""``(model, datas, initial states, controls) -> (states, sensordata, warnings per episode)``."""


class Impact(NamedTuple):
    """One bat-ball contact resolved by fine steps."""

    time_s: float
    """Time of the state before its first fine step in contact [s]."""
    duration_s: float
    """From its first to past its last fine step in contact [s]."""
    from_barrel_end_m: float
    """Where on the bat: the distance along the bat's axis from the barrel end to the ball's
    centre, at the step of deepest penetration [m] (positive: towards the knob)."""
    sweet_spot_speed_mps: float
    """Speed of the bat's sweet-spot site before the contact's first fine step [m/s]."""
    restitution_factor: float
    """The bat's vibration loss applied at separation: the ball-bat separation speed was
    multiplied by it (:func:`separation_impulse`; 1: none, NaN: the contact never separated)."""
    window_rows: tuple[int, int]
    """The coarse steps ``[a, b)`` of the call that the contact's run of fine windows covers."""
    tee_touch_before_contact: bool
    """Arm or bat touched the tee in a fine step of those windows before this contact began."""
    tee_touch_from_contact: bool
    """... in a fine step of those windows from its beginning on."""
    tee_impulse_during_contact_ns: float
    """The impulse [N s] between robot and tee while the ball was on the bat: how hard a touch
    of the tee propped the bat during the hit."""


@dataclass(frozen=True)
class ImpactSensors:
    """Where the fine steps read the bat and the ball in sensor data and states."""

    distance: int  # bat_ball_distance (1)
    contact: int  # contact_ball_bat (1)
    robot_tee: int  # contact_robot_tee (1)
    robot_tee_force: int  # force_robot_tee, the net contact force between robot and tee (3)
    barrel_end: int  # barrel end position (3)
    bat_axis: int  # bat's long axis, grip -> barrel end, unit (3)
    sweet_spot_velocity: int  # (3)
    ball_position: int  # index of the ball's centre in a full-physics state (3)
    max_columns: np.ndarray  # columns reduced by max over fine steps (contacts found)


class ImpactStepping(NamedTuple):
    """A full model's fine-step twin and its read-outs (:func:`impact_stepping`)."""

    fine_model: mujoco.MjModel
    substeps: int
    sensors: ImpactSensors
    restitution_factor: Callable[[float], float] | None
    """r(z): the factor on the ball-bat separation speed of an impact ``z`` [m] from the barrel
    end, for the bat's vibrations (None: a rigid bat)."""
    bat_body: int
    ball_body: int
    barrel_end_site: int
    barrel_segment_m: tuple[float, float]
    """The barrel capsule's axis from its knob-side end to its tip-side end, as distances from the
    barrel end [m] (the contact normal is taken from the closest point on it)."""


def impact_stepping(
    model: mujoco.MjModel,
    substeps: int = IMPACT_SUBSTEPS,
    restitution_factor: Callable[[float], float] | None = None,
) -> ImpactStepping:
    """The fine-step twin of ``model`` (the same model, time step divided by ``substeps``) and
    where its bat-ball sensors and its ball are; ``restitution_factor`` the bat's vibration loss
    (None: rigid)."""
    fine_model = copy.copy(model)
    fine_model.opt.timestep = model.opt.timestep / substeps

    def adr(name: str) -> int:
        return int(model.sensor(name).adr[0])

    contact_type = int(mujoco.mjtSensor.mjSENS_CONTACT)
    cols = [
        int(model.sensor_adr[s])
        for s in range(model.nsensor)
        if int(model.sensor_type[s]) == contact_type and int(model.sensor_dim[s]) == 1
    ]
    sensors = ImpactSensors(
        distance=adr("bat_ball_distance"),
        contact=adr("contact_ball_bat"),
        robot_tee=adr("contact_robot_tee"),
        robot_tee_force=adr("force_robot_tee"),
        barrel_end=adr("barrel_end_position"),
        bat_axis=adr("bat_axis"),
        sweet_spot_velocity=adr("sweet_spot_linvel"),
        ball_position=1 + int(model.joint(C.BALL_JOINT).qposadr[0]),  # after the time
        max_columns=np.array(cols, dtype=int),
    )
    barrel = model.geom(C.BAT_BARREL_GEOM)
    end_x = float(model.site(C.BARREL_END_SITE).pos[0])
    half = float(barrel.size[1])
    seg = (end_x - (float(barrel.pos[0]) - half), end_x - (float(barrel.pos[0]) + half))
    return ImpactStepping(
        fine_model,
        int(substeps),
        sensors,
        restitution_factor,
        bat_body=int(model.body(C.BAT_BODY).id),
        ball_body=int(model.body(C.BALL_BODY).id),
        barrel_end_site=int(model.site(C.BARREL_END_SITE).id),
        barrel_segment_m=seg,
    )


def _control_rows(
    control: np.ndarray, idx: np.ndarray, start: np.ndarray, n_rows: int
) -> np.ndarray:
    """Rows ``start[i] .. start[i] + n_rows`` of the controls (E, n, nu) of episodes ``idx``
    (I,), the last row repeated past the end: (I, n_rows, nu)."""
    n = control.shape[1]
    k = np.minimum(start[:, None] + np.arange(n_rows)[None, :], n - 1)
    return control[idx[:, None], k]


def step_with_impacts(
    rollout: RolloutFn,
    model: mujoco.MjModel,
    datas: list[mujoco.MjData],
    fine_datas: list[mujoco.MjData],
    *,
    stepping: ImpactStepping,
    init: np.ndarray,
    control: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, list[tuple[str, ...]], list[list[Impact]]]:
    """Step episodes from full-physics states ``init`` (E, nstate) under coarse controls
    ``control`` (E, n, nu) (module docstring): their states (E, n, nstate) after each coarse step,
    sensor data (E, n, nsensordata) before it, MuJoCo warnings per episode, and the impacts."""
    n_ep, n, _ = control.shape
    sub = stepping.substeps
    sn = stepping.sensors
    states = np.empty((n_ep, n, init.shape[1]))
    sens = np.empty((n_ep, n, model.nsensordata))
    warns: list[list[str]] = [[] for _ in range(n_ep)]
    # per episode, each fine window: (its first coarse row, states, sensor data of its fine steps)
    fine_log: list[list[tuple[int, np.ndarray, np.ndarray]]] = [[] for _ in range(n_ep)]
    cursor = np.zeros(n_ep, dtype=int)
    cur = np.array(init, dtype=float, copy=True)
    fine_next = np.zeros(n_ep, dtype=bool)
    in_contact = np.zeros(n_ep, dtype=bool)  # a bat-ball contact not yet separated
    factors: list[list[tuple[float, float]]] = [[] for _ in range(n_ep)]  # (time, r) applied

    def add_warnings(idx: np.ndarray, w: list[tuple[str, ...]]) -> None:
        for i, e in enumerate(idx):
            for msg in w[i]:
                if msg not in warns[e]:
                    warns[e].append(msg)

    while np.any(cursor < n):
        todo = cursor < n
        coarse = np.flatnonzero(todo & ~fine_next)
        if coarse.size:
            rows = int(min(CHUNK_STEPS, np.max(n - cursor[coarse])))
            st, sd, w = rollout(
                model, datas, cur[coarse], _control_rows(control, coarse, cursor[coarse], rows)
            )
            add_warnings(coarse, w)
            for i, e in enumerate(coarse):
                keep = min(rows, n - int(cursor[e]))
                near = np.flatnonzero(sd[i, :keep, sn.distance] < NEAR_M)
                if near.size:
                    keep = int(near[0])
                    fine_next[e] = True
                if keep:
                    c = int(cursor[e])
                    states[e, c : c + keep] = st[i, :keep]
                    sens[e, c : c + keep] = sd[i, :keep]
                    cur[e] = st[i, keep - 1]
                    cursor[e] += keep
        fine = np.flatnonzero((cursor < n) & fine_next)
        if fine.size:
            rows = int(min(WINDOW_STEPS, np.max(n - cursor[fine])))
            ctrl = np.repeat(_control_rows(control, fine, cursor[fine], rows), sub, axis=1)
            st, sd, w = rollout(stepping.fine_model, fine_datas, cur[fine], ctrl)
            add_warnings(fine, w)
            standing: list[int | None] = [None] * fine.size
            if stepping.restitution_factor is not None:
                for i, e in enumerate(fine):
                    standing[i] = _apply_vibration_loss(
                        rollout, model, fine_datas, stepping, i=i, e=int(e), st=st, sd=sd,
                        ctrl=ctrl, cur=cur, in_contact=in_contact, factors=factors,
                        states=states, cursor=cursor,
                    )  # fmt: skip
            # coarse rows: the state after each coarse step's last fine step, the sensor data
            # before its first, contact sensors the most any of its fine steps saw
            st_c = st[:, sub - 1 :: sub]
            sd_c = sd[:, ::sub].copy()
            cols = sn.max_columns
            if cols.size:
                sd_c[:, :, cols] = sd[:, :, cols].reshape(fine.size, rows, sub, cols.size).max(2)
            for i, e in enumerate(fine):
                keep = min(rows, n - int(cursor[e]), standing[i] or rows)
                c = int(cursor[e])
                states[e, c : c + keep] = st_c[i, :keep]
                sens[e, c : c + keep] = sd_c[i, :keep]
                cur[e] = st_c[i, keep - 1]
                cursor[e] += keep
                fine_log[e].append((c, st[i, : keep * sub], sd[i, : keep * sub]))
                fine_next[e] = bool(sd[i, keep * sub - 1, sn.distance] < NEAR_M)
    dt_fine = float(stepping.fine_model.opt.timestep)
    impacts = [_impacts(fine_log[e], factors[e], sn, dt_fine, sub) for e in range(n_ep)]
    for e in np.flatnonzero(_unresolved_contacts(sens, fine_log, sn, sub)):
        warns[e].append("a bat-ball contact began within a coarse step (not resolved finely)")
    return states, sens, [tuple(w) for w in warns], impacts


def _unresolved_contacts(
    sens: np.ndarray,
    fine_log: list[list[tuple[int, np.ndarray, np.ndarray]]],
    sn: ImpactSensors,
    substeps: int,
) -> np.ndarray:
    """Per episode (E,): a bat-ball contact in a coarse row that no fine window covers."""
    finely = np.zeros(sens.shape[:2], dtype=bool)
    for e, log in enumerate(fine_log):
        for c, st, _sd in log:
            finely[e, c : c + st.shape[0] // substeps] = True
    return np.asarray(((sens[:, :, sn.contact] > 0) & ~finely).any(axis=1))


def _impacts(
    log: list[tuple[int, np.ndarray, np.ndarray]],
    factors: list[tuple[float, float]],
    sn: ImpactSensors,
    dt_fine: float,
    substeps: int,
) -> list[Impact]:
    """The bat-ball contacts in one episode's fine windows (first coarse row, states after and
    sensor data before each fine step) and the vibration losses applied at their separations
    ``(time [s], factor)``."""
    if not log:
        return []
    st = np.concatenate([s for _, s, _ in log])
    sd = np.concatenate([d for _, _, d in log])
    # each fine step's coarse row, and the run of contiguous windows (segment) it belongs to
    row = np.concatenate([c + np.arange(len(s)) // substeps for c, s, _ in log])
    first_rows = np.array([c for c, _, _ in log])
    n_rows = np.array([len(s) // substeps for _, s, _ in log])
    new_segment = np.concatenate([[True], first_rows[1:] != first_rows[:-1] + n_rows[:-1]])
    segment = np.repeat(np.cumsum(new_segment) - 1, [len(s) for _, s, _ in log])
    tee = sd[:, sn.robot_tee] > 0
    in_contact = sd[:, sn.contact] > 0
    k = np.flatnonzero(in_contact)
    if k.size == 0:
        return []
    # contiguous in time: fine windows of one approach follow each other; a jump in time between
    # logged steps (a coarse stretch in between) also separates contacts
    t_before = st[:, 0] - dt_fine
    breaks = np.flatnonzero(
        (np.diff(k) > GAP_FINE_STEPS + 1)
        | (np.diff(t_before[k]) > (GAP_FINE_STEPS + 1.5) * dt_fine)
    )
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [k.size - 1]])
    out = []
    for a, b in zip(starts, ends, strict=True):
        run = k[a : b + 1]
        deepest = run[int(np.argmin(sd[run, sn.distance]))]
        ball = st[deepest - 1, sn.ball_position : sn.ball_position + 3] if deepest > 0 else None
        end = sd[deepest, sn.barrel_end : sn.barrel_end + 3]
        axis = sd[deepest, sn.bat_axis : sn.bat_axis + 3]
        if ball is None:  # the first logged step: its state before is not logged; use after
            ball = st[deepest, sn.ball_position : sn.ball_position + 3]
        v = sd[run[0], sn.sweet_spot_velocity : sn.sweet_spot_velocity + 3]
        t_end = float(t_before[run[-1]] + dt_fine)
        in_segment = np.flatnonzero(segment == segment[run[0]])
        before = in_segment[in_segment < run[0]]
        after = in_segment[in_segment >= run[0]]
        force = sd[run[0] : run[-1] + 1, sn.robot_tee_force : sn.robot_tee_force + 3]
        applied = [r for t, r in factors if t_end - 0.5 * dt_fine <= t <= t_end + 4 * dt_fine]
        factor = applied[0] if applied else (1.0 if not factors else math.nan)
        out.append(
            Impact(
                time_s=float(t_before[run[0]]),
                duration_s=float((run[-1] - run[0] + 1) * dt_fine),
                from_barrel_end_m=float(np.dot(end - ball, axis)),
                sweet_spot_speed_mps=float(np.linalg.norm(v)),
                restitution_factor=factor,
                window_rows=(int(row[in_segment[0]]), int(row[in_segment[-1]]) + 1),
                tee_touch_before_contact=bool(tee[before].any()),
                tee_touch_from_contact=bool(tee[after].any()),
                tee_impulse_during_contact_ns=float(np.linalg.norm(force, axis=1).sum() * dt_fine),
            )
        )
    return out


def _apply_vibration_loss(
    rollout: RolloutFn,
    model: mujoco.MjModel,
    fine_datas: list[mujoco.MjData],
    stepping: ImpactStepping,
    *,
    i: int,
    e: int,
    st: np.ndarray,
    sd: np.ndarray,
    ctrl: np.ndarray,
    cur: np.ndarray,
    in_contact: np.ndarray,
    factors: list[list[tuple[float, float]]],
    states: np.ndarray,
    cursor: np.ndarray,
) -> int | None:
    """In fine window row ``i`` (episode ``e``), at the end of its first bat-ball contact to end
    (the first fine step without contact after one with), apply the bat's vibration loss
    (:func:`separation_impulse`) to the state after the contact's last step and step again from
    it to the end of that coarse step, in place in ``st`` and ``sd`` (states after, sensor data
    before each fine step of the window; a contact that ended with the previous window corrects
    that window's last state, ``cur[e]`` and ``states[e, cursor[e] - 1]``). Returns how many of
    the window's coarse steps stand (the rest, stepped from the state before the loss, are
    stepped again by the next window), None if no contact ended."""
    sn = stepping.sensors
    sub = stepping.substeps
    touching = sd[i, :, sn.contact] > 0
    # a contact not yet ended: from the previous window, or from a step of this one
    pending = np.logical_or.accumulate(np.concatenate([[in_contact[e]], touching[:-1]]))
    sep = np.flatnonzero(pending & ~touching)
    if sep.size == 0:
        in_contact[e] = bool(pending[-1] | touching[-1])
        return None
    j = int(sep[0])
    state = st[i, j - 1] if j > 0 else cur[e]
    fixed, _z, r = separation_impulse(model, fine_datas[0], stepping, state)
    factors[e].append((float(state[0]), r))
    end = (j // sub + 1) * sub  # the end of the coarse step in which the contact ended
    st_new, sd_new, _w = rollout(
        stepping.fine_model, fine_datas, fixed[None], ctrl[i : i + 1, j:end]
    )
    st[i, j:end] = st_new[0]
    sd[i, j:end] = sd_new[0]
    # the loss belongs to the contact's last step: the state after it is the corrected one
    if j > 0:
        st[i, j - 1] = fixed
    else:
        cur[e] = fixed
        states[e, cursor[e] - 1] = fixed
    in_contact[e] = False
    return end // sub


def separation_impulse(
    model: mujoco.MjModel, d: mujoco.MjData, stepping: ImpactStepping, state: np.ndarray
) -> tuple[np.ndarray, float, float]:
    """The bat's vibration loss applied to a full-physics state just after the ball has left
    the bat: ``(state after, z [m] from the barrel end, r)``.

    A rigid bat returns the ball with the separation speed its contact gives; a wooden bat takes
    part of the collision's energy into its bending modes, so the ball leaves slower, by a factor
    ``r(z)`` that depends on where it hit (``stepping.restitution_factor``,
    :mod:`~nac_robot.tball.bat_vibration`). Here the separation speed along the contact normal
    ``n`` (from the barrel's axis to the ball's centre), ``u = n . (v_ball - v_bat(p))`` at the
    bat's surface point ``p``, becomes ``r u`` by an impulse ``lambda`` along ``n`` between ball
    and bat: ``u' = u + lambda n^T J M^-1 J^T n`` with ``J`` the Jacobian of ``v_ball - v_bat(p)``
    and ``M`` the whole model's mass matrix (arm, bat, ball). Momentum is conserved; the energy
    removed is the vibrations'. A ball not separating (``u <= 0``) is left as it is (r = 1).
    """
    r_of_z = stepping.restitution_factor
    mujoco.mj_setState(model, d, state, STATE_SPEC)
    mujoco.mj_forward(model, d)
    ball = d.xpos[stepping.ball_body].copy()
    end = d.site_xpos[stepping.barrel_end_site].copy()
    axis = d.site_xmat[stepping.barrel_end_site].reshape(3, 3)[:, 0].copy()
    z = float(np.dot(end - ball, axis))
    lo, hi = stepping.barrel_segment_m[1], stepping.barrel_segment_m[0]
    closest = end - float(np.clip(z, lo, hi)) * axis
    normal = ball - closest
    normal /= np.linalg.norm(normal)
    point = ball - C.BALL_RADIUS_M * normal
    jac_ball = np.zeros((3, model.nv))
    jac_bat = np.zeros((3, model.nv))
    mujoco.mj_jac(model, d, jac_ball, None, ball, stepping.ball_body)
    mujoco.mj_jac(model, d, jac_bat, None, point, stepping.bat_body)
    j_rel = normal @ (jac_ball - jac_bat)  # (nv,)
    u = float(j_rel @ d.qvel)
    r = float(r_of_z(z)) if r_of_z is not None else 1.0
    if u <= 0.0 or r >= 1.0:
        return np.array(state, copy=True), z, 1.0
    m_inv_j = np.zeros(model.nv)
    mujoco.mj_solveM(model, d, m_inv_j[None], j_rel[None])
    lam = -(1.0 - r) * u / float(j_rel @ m_inv_j)
    d.qvel[:] += lam * m_inv_j
    out = np.empty_like(state)
    mujoco.mj_getState(model, d, out, STATE_SPEC)
    return out, z, r


@functools.cache
def wood_bat_restitution() -> Callable[[float], float]:
    """The vibration loss ``r(z)`` of the scene's wood bat (:mod:`~nac_robot.tball.bat_vibration`:
    a free Timoshenko beam of a wood-bat profile, its first 8 bending modes, a ball contact of
    :data:`VIBRATION_CONTACT_DURATION_S`), tabulated at :data:`BARREL_TABLE_M` and interpolated
    linearly; clipped to [0, 1]. Computed once per process (~0.5 s)."""
    ball = bat_vibration.BallModel(contact_duration_s=VIBRATION_CONTACT_DURATION_S)
    bat = bat_vibration.wood_bat()
    z = np.asarray(BARREL_TABLE_M)
    r = np.array([bat_vibration.collide(bat, float(zi), 30.0, ball=ball).cor for zi in z])
    r = np.clip(r / ball.cor_rigid, 0.0, 1.0)

    def factor(z_m: float) -> float:
        return float(np.interp(z_m, z, r))

    return factor


class ModelStepper:
    """:func:`step_with_impacts` of one ``model`` on the calling thread through
    ``mujoco.rollout``, with the wood bat's vibration loss (``bat_vibration``): the simulator's
    stepping for a probe, a test or an environment that sets up its own states and steps them
    chunk by chunk (MuJoCo's warnings are not attributed here). Its own ``MjData`` of the model
    and of the fine-step twin: one stepper per thread."""

    def __init__(self, model: mujoco.MjModel, *, bat_vibration: bool = True) -> None:
        self.model = model
        self.stepping = impact_stepping(
            model, restitution_factor=wood_bat_restitution() if bat_vibration else None
        )
        self._datas = [mujoco.MjData(model)]
        self._fine = [mujoco.MjData(self.stepping.fine_model)]

    @staticmethod
    def _run(
        m: mujoco.MjModel, datas: list[mujoco.MjData], x0: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, list[tuple[str, ...]]]:
        warm = np.zeros((x0.shape[0], m.nv))
        st, sd = mj_rollout.rollout(m, datas[0], x0, u, initial_warmstart=warm)
        return st, sd, [()] * x0.shape[0]

    def __call__(
        self, init: np.ndarray, control: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, list[tuple[str, ...]], list[list[Impact]]]:
        """States, sensor data, warnings and impacts of episodes from full-physics states
        ``init`` (E, nstate) under controls ``control`` (E, n, nu)."""
        return step_with_impacts(
            self._run, self.model, self._datas, self._fine, stepping=self.stepping, init=init,
            control=control,
        )  # fmt: skip


def step_model(
    model: mujoco.MjModel, init: np.ndarray, control: np.ndarray, *, bat_vibration: bool = True
) -> tuple[np.ndarray, np.ndarray, list[tuple[str, ...]], list[list[Impact]]]:
    """:func:`step_with_impacts` of ``model`` from full-physics states ``init`` (E, nstate) under
    controls ``control`` (E, n, nu), on the calling thread through ``mujoco.rollout``
    (:class:`ModelStepper`)."""
    return ModelStepper(model, bat_vibration=bat_vibration)(init, control)
