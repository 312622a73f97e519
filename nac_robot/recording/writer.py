"""Writing MuJoCo rollouts of one model to a rerun recording (``.rrd``).

Entity tree:

``world``                   view coordinates (MuJoCo is right-handed, z up), static
``world/<body>``            the body's pose in the world frame (``Transform3D``); static for bodies
                            welded to the world, else one row per logged frame. MuJoCo's '/'
                            namespaces stay levels: ``world/arm/upper_arm``, ``world/arm/bat/bat``
``world/<body>/<geom>``     the geom's pose in its body's frame and its shape, both static
``world/static/<geom>``     geoms of MuJoCo's world body (e.g. the ground), static
``world/<body>_trail``      the path of a flying body so far, ``world/<body>_landing`` a disc
                            where it landed (:mod:`nac_robot.recording.flight`)
``joints/<joint>``          hinge/slide joint positions [rad] or [m] per logged frame (``Scalars``)
``metrics/<name>``          scalars of a rollout (return, distance, ...); a name with a '/' is
                            its own entity path, e.g. ``curves/episode/distance_m``
``world/<path name>``       line strips from :meth:`EpisodeRecorder.log_path`

Timelines: ``sim_time`` (duration), on which the rollouts follow one another, each as long as it
was simulated (to its landing, with a flight) and :attr:`RecorderOptions.gap_s` apart, so playing
it plays them at their real speed; ``episode`` (sequence), an exploration episode's number;
``update`` (sequence), the learning update of a row. Where a rollout sits is a :class:`Slot`. A
value meant for a plot carries every timeline it is to be read against (rerun plots against the
timeline selected in its time panel).

The recorder flushes after every ``log_*`` call, so a writer killed with SIGKILL leaves a file
holding every completed call (:mod:`~nac_robot.recording.parts` reads and merges such files).
"""

from __future__ import annotations

import math
import uuid
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
import rerun as rr

from nac_robot.errors import InvalidInputError, NacRobotError
from nac_robot.recording import flight as fl
from nac_robot.recording.common import (
    TIMELINE_EPISODE,
    TIMELINE_SIM_TIME,
    TIMELINE_UPDATE,
    entity_path,
    is_scalar_joint,
    rgba_u8,
    xyzw,
)
from nac_robot.recording.geometry import DEFAULT_GEOM_GROUPS, GeomVisual, collect_geoms
from nac_robot.recording.layout import Layout, blueprint, eye_from_camera

JOINTS_WINDOW_S = 2.0
"""On ``sim_time`` the joint-angle plot shows this many seconds before the time cursor [s]."""


@dataclass(frozen=True)
class RecorderOptions:
    """How an :class:`EpisodeRecorder` draws and writes (the defaults suit every job here)."""

    blueprint: bool = True
    """Send the layout (:attr:`layout`) with the file."""
    layout: Layout = field(default_factory=Layout)
    """The plots beside the 3D view, the time panel's timeline, the camera the view opens from."""
    joint_names: tuple[str, ...] | None = None
    """Hinge/slide joints logged under ``joints/<name>`` (None: every named one; ``()``: none)."""
    gap_s: float = 0.25
    """Pause [s] on ``sim_time`` after each rollout (its last frame shows that long)."""
    geom_groups: tuple[int, ...] = DEFAULT_GEOM_GROUPS
    """Geom groups to draw (0, 1, 2 like MuJoCo's viewer)."""
    plane_half_size_m: float = 5.0
    """Half side [m] used to draw an infinite MuJoCo plane."""
    flush_each: bool = True
    """Write and flush to disk after every ``log_*`` call (so a killed writer's file keeps every
    rollout). False: the poses, joint angles, scalars, trails and landing markers of every call
    go into one chunk per entity, written when the recorder flushes or closes (a batch of rollouts
    in a few chunks instead of one per rollout and entity; a writer killed before then keeps none
    of them). A path (:meth:`EpisodeRecorder.log_path`) is written at once either way."""


class Slot(NamedTuple):
    """Where a rollout (or a value) sits on the timelines."""

    start_s: float  # its t = 0 on sim_time [s]
    episode: int | None  # its value on the episode timeline (None: it has none)
    update: int | None  # its value on the update timeline (None: it has none)

    def indexes(self, time_s: np.ndarray) -> list[rr.TimeColumn]:
        """Index columns of rows at ``time_s`` (K,) [s] into the slot."""
        k = time_s.size
        cols = [rr.TimeColumn(TIMELINE_SIM_TIME, duration=self.start_s + time_s)]
        for name, value in ((TIMELINE_EPISODE, self.episode), (TIMELINE_UPDATE, self.update)):
            if value is not None:
                cols.append(rr.TimeColumn(name, sequence=np.full(k, value, dtype=np.int64)))
        return cols


def _poses(payloads: list[tuple[np.ndarray, ...]]) -> rr.ComponentColumnList:
    translation, quaternion = (np.concatenate(x) for x in zip(*payloads, strict=True))
    return rr.Transform3D.columns(translation=translation, quaternion=quaternion)


def _scalars(payloads: list[tuple[np.ndarray, ...]]) -> rr.ComponentColumnList:
    return rr.Scalars.columns(scalars=np.concatenate([p[0] for p in payloads]))


def _trails(payloads: list[tuple[list[fl.Strip]]]) -> rr.ComponentColumnList:
    return fl.trail_columns([row for p in payloads for row in p[0]])


def _markers(payloads: list[tuple[list[fl.Marker]]]) -> rr.ComponentColumnList:
    return fl.marker_columns([row for p in payloads for row in p[0]])


class _Rows:
    """Rows of one entity on one set of timelines, gathered until the recorder writes them as
    one chunk (:meth:`EpisodeRecorder.flush`): each :meth:`add` brings rows at some times into a
    slot and their payload, which ``build`` turns into the columns of all of them (poses,
    scalars, trails or landing markers)."""

    def __init__(self, build: Callable[[list], rr.ComponentColumnList]) -> None:
        self.build = build
        self.sim_time_s: list[np.ndarray] = []
        self.episode: list[np.ndarray] = []
        self.update: list[np.ndarray] = []
        self.payloads: list[tuple] = []

    def add(self, slot: Slot, time_s: np.ndarray, payload: tuple) -> None:
        k = time_s.size
        self.sim_time_s.append(slot.start_s + time_s)
        if slot.episode is not None:
            self.episode.append(np.full(k, slot.episode, dtype=np.int64))
        if slot.update is not None:
            self.update.append(np.full(k, slot.update, dtype=np.int64))
        self.payloads.append(payload)

    def indexes(self) -> list[rr.TimeColumn]:
        cols = [rr.TimeColumn(TIMELINE_SIM_TIME, duration=np.concatenate(self.sim_time_s))]
        for name, seq in ((TIMELINE_EPISODE, self.episode), (TIMELINE_UPDATE, self.update)):
            if seq:
                cols.append(rr.TimeColumn(name, sequence=np.concatenate(seq)))
        return cols

    def columns(self) -> rr.ComponentColumnList:
        return self.build(self.payloads)


def decimate_indices(n_frames: int, max_frames: int | None, keep: Iterable[int] = ()) -> np.ndarray:
    """Sorted unique indices ``(K,)`` int64 of the frames to log out of ``n_frames`` (>= 1): at
    most ``max_frames`` (>= 2; None: all) evenly spaced ones, the first and last always, plus every
    index in ``keep`` (e.g. the bat-ball contact frame), so up to ``max_frames + len(keep)``."""
    if n_frames < 1:
        raise InvalidInputError(f"an episode needs at least 1 frame, got {n_frames}")
    keep_arr = np.asarray(list(keep), dtype=np.int64)
    if keep_arr.size and (keep_arr.min() < 0 or keep_arr.max() >= n_frames):
        raise InvalidInputError(
            f"keep_frames must lie in [0, {n_frames}), got {keep_arr.min()}..{keep_arr.max()}"
        )
    if max_frames is None or max_frames >= n_frames:
        return np.arange(n_frames, dtype=np.int64)
    if max_frames < 2:
        raise InvalidInputError(f"max_frames must be >= 2 (first and last frame), got {max_frames}")
    idx = np.round(np.linspace(0, n_frames - 1, max_frames)).astype(np.int64)
    return np.unique(np.concatenate([idx, keep_arr]))


def _transform(pos: np.ndarray, quat_wxyz: np.ndarray) -> rr.Transform3D:
    """A pose: ``pos`` (3,) [m], ``quat_wxyz`` (4,) in MuJoCo's order."""
    return rr.Transform3D(translation=pos, quaternion=rr.Quaternion(xyzw=xyzw(quat_wxyz)))


def _sequence_value(name: str, value: int | None) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise InvalidInputError(f"{name} must be an integer >= 0, got {value!r}")
    return int(value)


class EpisodeRecorder:
    """Writes rollouts of one MuJoCo model to an ``.rrd`` file.

    Static geometry is logged once, body poses per logged frame, scalars per rollout or per
    update (the module docstring has the entity tree). A context manager, or call :meth:`close`.

    Args:
        path: the ``.rrd`` file to write (created or truncated, with its parent folders).
        recording_id: files written with the same id open as one recording (default: a fresh one).
        sim_time_start_s: where the first rollout starts on ``sim_time`` [s] (a later part of a
            recording continues where the one before ended).
        body_filter: the bodies to draw, as names or ``name -> bool`` (default: every body that
            has a drawn geom).
        write_static: write the geometry, fixed bodies' poses, series names and the blueprint
            (:class:`~nac_robot.recording.parts.RecordingParts` writes them into its first part).
    """

    def __init__(
        self,
        path: str | Path,
        model: mujoco.MjModel,
        *,
        application_id: str = "nac_robot",
        recording_id: str | None = None,
        sim_time_start_s: float = 0.0,
        body_filter: Collection[str] | Callable[[str], bool] | None = None,
        write_static: bool = True,
        options: RecorderOptions | None = None,
    ) -> None:
        opts = options if options is not None else RecorderOptions()
        if not (math.isfinite(sim_time_start_s) and sim_time_start_s >= 0.0):
            raise InvalidInputError(f"sim_time_start_s must be >= 0 [s], got {sim_time_start_s}")
        if not (math.isfinite(opts.gap_s) and opts.gap_s > 0.0):
            raise InvalidInputError(f"gap_s must be > 0 [s], got {opts.gap_s}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.model = model
        self.options = opts
        self.recording_id = recording_id or uuid.uuid4().hex
        self.flush_each = opts.flush_each
        self._clock_s = float(sim_time_start_s)
        self._data = mujoco.MjData(model)
        self._closed = False
        # (entity, has an episode, has an update) -> rows not yet written (flush_each False)
        self._rows: dict[tuple[str, bool, bool], _Rows] = {}

        drawn = collect_geoms(
            model,
            body_filter,
            set(opts.geom_groups),
            opts.plane_half_size_m,
            archetypes=write_static,  # a part without the static geometry needs its entities only
        )
        self.body_entities: dict[int, str] = drawn.body_entities  # body id -> entity path
        self.skipped_geoms: list[str] = drawn.skipped  # geoms of a type rerun cannot draw
        self.geom_entities: dict[int, str] = {g.geom_id: g.entity for g in drawn.visuals}
        drawn_bodies = sorted({g.body_id for g in drawn.visuals if g.body_id != 0})
        self.moving_bodies = [b for b in drawn_bodies if self._is_moving(b)]
        self.static_bodies = [b for b in drawn_bodies if not self._is_moving(b)]
        self.joints = self._joints(opts.joint_names)  # (name, qpos address) of logged joints
        camera = opts.layout.view_camera
        self.eye = None if camera is None else eye_from_camera(model, camera)

        self._rec = rr.RecordingStream(application_id, recording_id=self.recording_id)
        layout = None
        if opts.blueprint and write_static:
            layout = blueprint(opts.layout, self.eye, joints_window_s=JOINTS_WINDOW_S)
        self._rec.save(self.path, default_blueprint=layout)
        if write_static:
            self._log_static(drawn.visuals)
        self.flush()

    @property
    def clock_s(self) -> float:
        """Where the next rollout starts on ``sim_time`` [s]."""
        return self._clock_s

    def _is_moving(self, body_id: int) -> bool:
        """A body moves unless it is welded to the world (and is not a mocap body)."""
        m = self.model
        return bool(m.body_weldid[body_id] != 0 or m.body_mocapid[body_id] >= 0)

    def _joints(self, names: Sequence[str] | None) -> list[tuple[str, int]]:
        m = self.model
        allowed = [
            m.joint(j).name for j in range(m.njnt) if is_scalar_joint(m, j) and m.joint(j).name
        ]
        out = []
        for name in allowed if names is None else names:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0 or not is_scalar_joint(m, j):
                raise InvalidInputError(
                    f"joint_names: {name!r} is not a hinge or slide joint of the model; "
                    f"allowed: {allowed}"
                )
            out.append((name, int(m.jnt_qposadr[j])))
        return out

    def _log_static(self, geoms: list[GeomVisual]) -> None:
        rec = self._rec
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for g in geoms:
            assert g.archetype is not None  # collected with archetypes: write_static
            rec.log(g.entity, _transform(g.pos, g.quat_wxyz), static=True)
            rec.log(g.entity, g.archetype, static=True)
        # Bodies welded to the world: one static pose, from the reference configuration.
        d = self._data
        d.qpos[:] = self.model.qpos0
        mujoco.mj_kinematics(self.model, d)
        for b in self.static_bodies:
            rec.log(self.body_entities[b], _transform(d.xpos[b], d.xquat[b]), static=True)
        for name, _ in self.joints:
            rec.log(f"joints/{entity_path(name, name)}", rr.SeriesLines(names=name), static=True)
        for series in self.options.layout.series():
            rec.log(series.entity, series.style(), static=True)

    def _check_open(self) -> None:
        if self._closed:
            raise NacRobotError(f"the recorder of {self.path} is closed")

    def slot(self, episode: int | None = None, update: int | None = None) -> Slot:
        """A place at the clock, reserving no time: an undrawn rollout's scalars, or an update's."""
        self._check_open()
        return Slot(
            self._clock_s, _sequence_value("episode", episode), _sequence_value("update", update)
        )

    def _checked_frames(
        self, time_s: np.ndarray, qpos: np.ndarray, what: str
    ) -> tuple[np.ndarray, np.ndarray]:
        m = self.model
        time_s = np.asarray(time_s, dtype=np.float64)
        qpos = np.asarray(qpos, dtype=np.float64)
        if time_s.ndim != 1 or time_s.size == 0:
            raise InvalidInputError(f"time_s must have shape (N,) with N >= 1, got {time_s.shape}")
        if qpos.shape != (time_s.size, m.nq):
            raise InvalidInputError(
                f"qpos must have shape (N, nq) = ({time_s.size}, {m.nq}), got {qpos.shape}"
            )
        if not (np.all(np.isfinite(time_s)) and np.all(np.isfinite(qpos))):
            raise InvalidInputError(f"{what}: time_s and qpos must be finite (no NaN)")
        if np.any(np.diff(time_s) <= 0.0):
            bad = int(np.argmax(np.diff(time_s) <= 0.0)) + 1
            raise InvalidInputError(f"{what}: time_s must increase; row {bad} does not")
        if time_s[0] < 0.0:
            raise InvalidInputError(f"{what}: time_s must start at >= 0 s, got {time_s[0]}")
        return time_s, qpos

    def log_episode(
        self,
        episode: int | None,
        time_s: np.ndarray,
        qpos: np.ndarray,
        *,
        update: int | None = None,
        max_frames: int | None = None,
        keep_frames: Iterable[int] = (),
        flight: fl.Flight | None = None,
    ) -> Slot:
        """Log one simulated rollout: the pose of every moving drawn body and the joint angles;
        returns where it sits (for its scalars: :meth:`log_scalars`).

        The rollout starts at :attr:`clock_s` on ``sim_time``, which then moves on by its duration
        and :attr:`RecorderOptions.gap_s`. Frames are decimated (:func:`decimate_indices`, or with
        a flight :func:`~nac_robot.recording.flight.flight_frames`), each kept one goes through
        ``mj_kinematics``, and each entity gets one ``send_columns`` call (without
        :attr:`RecorderOptions.flush_each`, one for all the rollouts before the next flush).

        Args:
            episode: the ``episode`` timeline value (None: not an exploration episode).
            time_s: time of each frame since the rollout's start [s] ``(N,)``, increasing from >= 0.
            qpos: joint positions per frame ``(N, nq)``.
            update: the ``update`` timeline value (None: none).
            max_frames: log about this many frames (plus ``keep_frames`` and, with a flight, its
                contact frames); None logs all.
            keep_frames: frame indices always logged (without a flight).
            flight: a flying body drawn with its trail and landing marker; the rollout's recording
                ends where it lands.
        """
        slot = self.slot(episode, update)  # checks that the recorder is open
        what = f"episode {episode}" if episode is not None else f"rollout of update {update}"
        time_s, qpos = self._checked_frames(time_s, qpos, what)
        start = None
        if flight is None:
            idx = decimate_indices(time_s.size, max_frames, keep_frames)
        else:
            adr = fl.free_body_adr(self.model, flight.body)
            start = fl.departure(qpos[:, adr : adr + 3])
            if flight.landing_m is not None and start is not None:
                landing = np.asarray(flight.landing_m, dtype=np.float64)
                time_s, qpos = fl.cut_at_landing(time_s, qpos, adr, landing, start)
            idx = fl.flight_frames(time_s, qpos, adr, max_frames, start)
        t = time_s[idx]
        self._log_bodies(qpos[idx], slot, t)
        for name, adr in self.joints:
            self._add_rows(
                f"joints/{entity_path(name, name)}", slot, t, (qpos[idx, adr],), _scalars
            )
        if flight is not None:
            kept_start = None if start is None else int(np.searchsorted(idx, start))
            self._log_flight(flight, slot, t, qpos[idx], kept_start)
        self._clock_s = slot.start_s + float(time_s[-1]) + self.options.gap_s
        if self.flush_each:
            self.flush()
        return slot

    def _log_bodies(self, frames: np.ndarray, slot: Slot, t: np.ndarray) -> None:
        """The world pose of every moving body at each of ``frames`` (K, nq), at times ``t``
        (K,) [s] into ``slot``."""
        m, d = self.model, self._data
        k = frames.shape[0]
        xpos = np.empty((k, len(self.moving_bodies), 3))  # (K, B, 3) world frame [m]
        xquat = np.empty((k, len(self.moving_bodies), 4))  # (K, B, 4) w, x, y, z
        for row in range(k):
            d.qpos[:] = frames[row]
            mujoco.mj_kinematics(m, d)
            xpos[row] = d.xpos[self.moving_bodies]
            xquat[row] = d.xquat[self.moving_bodies]
        for col, b in enumerate(self.moving_bodies):
            pose = (xpos[:, col], xyzw(xquat[:, col]))
            self._add_rows(self.body_entities[b], slot, t, pose, _poses)

    def _add_rows(
        self,
        entity: str,
        slot: Slot,
        t: np.ndarray,
        payload: tuple,
        build: Callable[[list], rr.ComponentColumnList],
    ) -> None:
        """Rows at times ``t`` (K,) [s] into ``slot`` of ``entity``, written with the entity's
        other rows at the next flush, as ``build`` makes columns of their payloads."""
        key = (entity, slot.episode is not None, slot.update is not None)
        self._rows.setdefault(key, _Rows(build)).add(slot, t, payload)

    def _write_rows(self) -> None:
        """One ``send_columns`` call per entity and set of timelines for the rows gathered."""
        rows, self._rows = self._rows, {}
        for (entity, _, _), r in rows.items():
            self._rec.send_columns(entity, indexes=r.indexes(), columns=r.columns())

    def _log_flight(
        self, flight: fl.Flight, slot: Slot, t: np.ndarray, frames: np.ndarray, start: int | None
    ) -> None:
        """The trail of ``flight.body`` at the kept frames and its landing marker."""
        b = int(self.model.body(flight.body).id)
        entity = self.body_entities.get(b, f"world/{flight.body}")
        adr = fl.free_body_adr(self.model, flight.body)
        rows, trail = fl.trail_rows(frames[:, adr : adr + 3], start)
        self._add_rows(f"{entity}_trail", slot, t[rows], (trail,), _trails)
        landing = None
        if flight.landing_m is not None and start is not None:
            landing = np.asarray(flight.landing_m, dtype=np.float64)
        at = np.array([t[0], t[-1]]) if landing is not None else t[:1]
        self._add_rows(
            f"{entity}_landing", slot, at, (fl.marker_rows(landing, flight.label),), _markers
        )

    def log_scalars(self, at: Slot, values: Mapping[str, float]) -> None:
        """Log one value per name at a slot's start, e.g. ``{"return": -1.2, "distance_m": 3.4}``.

        A name without '/' goes under ``metrics/`` (``"return"`` -> ``metrics/return``); a name
        with '/' is used as the entity path.
        """
        self._check_open()
        checked = {name: float(v) for name, v in values.items()}
        for name, value in checked.items():
            if not math.isfinite(value):
                raise InvalidInputError(f"{name!r} is {value}, not finite (at {at})")
        for name, value in checked.items():
            entity = name if "/" in name else f"metrics/{name}"
            self._add_rows(entity, at, np.zeros(1), (np.array([value]),), _scalars)
        if self.flush_each:
            self.flush()

    def log_path(
        self,
        entity: str,
        points_m: np.ndarray,
        *,
        at: Slot | None = None,
        color: Sequence[float] | None = None,
        radius_m: float = 0.004,
    ) -> None:
        """Log a 3D polyline through ``points_m`` (P, 3) [m], world frame, e.g. the demonstrated
        sweet-spot path, at ``entity`` (drawn in the 3D view when under ``world/``), at a slot
        (None: static), coloured rgba (or rgb) in [0, 1]."""
        self._check_open()
        pts = np.asarray(points_m, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
            raise InvalidInputError(
                f"points_m must be finite with shape (P, 3), P >= 2; got shape {pts.shape}"
            )
        colors = None if color is None else [rgba_u8(np.asarray(color, dtype=np.float64))]
        if at is None:
            strips = rr.LineStrips3D([pts], colors=colors, radii=[radius_m])
            self._rec.log(entity, strips, static=True)
        else:
            columns = rr.LineStrips3D.columns(strips=[pts], colors=colors, radii=[radius_m])
            self._rec.send_columns(entity, indexes=at.indexes(np.zeros(1)), columns=columns)
        if self.flush_each:
            self.flush()

    def flush(self) -> None:
        """Write the rows gathered and block until everything logged so far is in the file."""
        self._write_rows()
        self._rec.flush()

    def close(self) -> None:
        """Flush, write the RRD footer and close the file. Idempotent."""
        if self._closed:
            return
        self.flush()
        self._rec.disconnect()
        self._closed = True

    def __enter__(self) -> EpisodeRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
