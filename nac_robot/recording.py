"""Recording MuJoCo episodes to rerun (``.rrd``) and reading them back.

Every job of nac_robot (the imitation, learn-swing, replay) logs what it simulated through
:class:`EpisodeRecorder`, and tests and ``replay`` read it back with :func:`read_recording`.
This module imports mujoco and rerun; the numerical core (DMPs, policies, learners) never
imports it.

Entity tree
-----------
``world``                   view coordinates (MuJoCo is right-handed, z up), static
``world/<body>``            the body's pose in the world frame (``Transform3D``); static for bodies
                            welded to the world, else one row per logged frame. MuJoCo's '/'
                            namespaces stay levels: ``world/arm/upper_arm``, ``world/arm/bat/bat``
``world/<body>/<geom>``     the geom's pose in its body's frame and its shape, both static
``world/static/<geom>``     geoms of MuJoCo's world body (e.g. the ground), static
``joints/<joint>``          hinge/slide joint positions [rad] or [m] per logged frame (``Scalars``)
``metrics/<name>``          one scalar per episode (return, distance, ...); other per-episode
                            scalars may use their own root, e.g. ``reward/<term>``
``world/<path name>``       line strips from :meth:`EpisodeRecorder.log_path`, e.g. the
                            demonstrated sweet-spot path (static or per episode)

Timelines
---------
``episode``  (sequence)  the episode number; every row logged for episode ``e`` carries ``e``.
``sim_time`` (duration)  the simulated clock of the whole run: episode ``e`` occupies
                         ``[e * episode_period_s, (e + 1) * episode_period_s)``, and a frame at
                         time ``t`` [s] into the episode sits at ``e * episode_period_s + t``.
                         Playing ``sim_time`` plays the episodes one after the other; a joint plot
                         against it is not a tangle of overlapping episodes; and the learning
                         curve (``metrics/*``, logged at each episode's start) shows on both
                         timelines (rerun's viewer shows one timeline at a time).

Robustness (measured with rerun-sdk 0.41.0; see ``tests/test_recording.py``)
-------------------------------------------------------------------------------
* The recorder flushes after every ``log_*`` call, so a writer killed with SIGKILL leaves a file
  holding every completed call. Such a file has no RRD footer: ``rerun rrd verify`` fails on the
  missing footer, ``rerun rrd verify --check-footers false`` passes, ``rerun rrd stats`` and the
  catalog server read it; a chunk cut off mid-write is dropped, the ones before it are kept.
* rerun cannot append to an existing ``.rrd``: ``save`` truncates, and concatenated files are
  rejected by the catalog server ("More than one RRD manifest"). A resumed run therefore writes one
  part file per chunk of work into a folder (:class:`RecordingParts`), every part under the same
  recording id, and :func:`merge_recordings` (``rerun rrd merge``) assembles them into one file,
  atomically. The viewer also opens the parts directly (``rerun parts/*.rrd``) as one recording.

Reading back
------------
rerun 0.41 has no ``rr.dataframe``: :func:`read_recording` loads the file into a local catalog
server (``rr.server.Server``) bound to 127.0.0.1 only, and queries it through the ``catalog`` extra
(DataFusion). Several files with the same recording id are merged first (the server keeps only
the first file of a recording id).
"""

from __future__ import annotations

import math
import os
import re
import shlex
import subprocess
import sys
import tempfile
import uuid
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import NamedTuple

import mujoco
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import rerun as rr
import rerun.blueprint as rrb
import rerun_cli

from nac_robot.errors import InvalidInputError, NacRobotError

__all__ = [
    "TIMELINE_EPISODE",
    "TIMELINE_SIM_TIME",
    "BodyPoses",
    "EpisodeRecorder",
    "RecordingContents",
    "RecordingParts",
    "ScalarSeries",
    "StaticPose",
    "decimate_indices",
    "display_available",
    "merge_recordings",
    "open_viewer",
    "read_recording",
    "rerun_executable",
    "serve_instructions",
    "serve_web",
    "serve_web_command",
    "verify_recording",
]

TIMELINE_EPISODE = "episode"
TIMELINE_SIM_TIME = "sim_time"

#: Geom groups drawn, as MuJoCo's own viewer does by default (groups 3-5 are hidden there and are
#: where models usually put collision-only geoms).
DEFAULT_GEOM_GROUPS: tuple[int, ...] = (0, 1, 2)
#: MuJoCo's default geom rgba; a geom with a material and this rgba takes the material's colour.
_MUJOCO_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0])
_LOOPBACK = "127.0.0.1"
_NAME_RE = re.compile(r"[^A-Za-z0-9_.\-]")


# ------------------------------------------------------------------------------------------------
# Small helpers
# ------------------------------------------------------------------------------------------------


def decimate_indices(n_frames: int, max_frames: int | None, keep: Iterable[int] = ()) -> np.ndarray:
    """Indices of the frames to log out of ``n_frames``: at most ``max_frames`` evenly spaced ones.

    The first and last frames are always kept, and so is every index in ``keep`` (e.g. the frame of
    bat-ball contact), so the result may hold up to ``max_frames + len(keep)`` indices.

    Args:
        n_frames: number of simulated frames, >= 1.
        max_frames: the most frames to keep (>= 2), or ``None`` to keep all.
        keep: frame indices that must be kept, each in ``[0, n_frames)``.

    Returns:
        Sorted unique indices, shape ``(K,)`` int64.
    """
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


def _entity_name(name: str, fallback: str) -> str:
    """A MuJoCo name made safe as one entity-path part (no '/', spaces or quotes)."""
    clean = _NAME_RE.sub("_", name) if name else ""
    return clean or fallback


def _entity_path(name: str, fallback: str) -> str:
    """A MuJoCo name as an entity path, its '/' namespaces as levels ("arm/bat/bat" stays)."""
    parts = [_entity_name(part, "") for part in name.split("/")]
    return "/".join(p for p in parts if p) or fallback


def _xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo quaternion(s) (w, x, y, z) -> rerun order (x, y, z, w). Shape (..., 4)."""
    return np.asarray(quat_wxyz, dtype=np.float64)[..., [1, 2, 3, 0]]


def _rgba_u8(rgba: np.ndarray) -> np.ndarray:
    return np.clip(np.round(np.asarray(rgba) * 255.0), 0, 255).astype(np.uint8)


def _mesh_vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals of a triangle mesh. vertices (V, 3), faces (F, 3) -> (V, 3)."""
    v0, v1, v2 = (vertices[faces[:, k]] for k in range(3))
    face_n = np.cross(v1 - v0, v2 - v0)  # (F, 3), length = 2 * area
    normals = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(normals, faces[:, k], face_n)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return normals / np.where(length > 0.0, length, 1.0)


def rerun_executable() -> Path:
    """The ``rerun`` command-line binary shipped with rerun-sdk (``rerun_cli`` package)."""
    exe = Path(rerun_cli.__file__).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
    if sys.platform == "darwin":
        app = Path(rerun_cli.__file__).parent / "Rerun.app" / "Contents" / "MacOS" / "Rerun"
        if app.exists():
            return app
    if not exe.exists():
        raise NacRobotError(f"the rerun binary is missing at {exe}; reinstall rerun-sdk==0.41.0")
    return exe


def _run_rerun_cli(args: Sequence[str], *, timeout_s: float = 300.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(rerun_executable()), *args],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )


# ------------------------------------------------------------------------------------------------
# Writing
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _GeomVisual:
    entity: str
    geom_id: int
    body_id: int
    pos: np.ndarray  # (3,) in the body frame [m]
    quat_wxyz: np.ndarray  # (4,)
    archetype: rr.AsComponents


class EpisodeRecorder:
    """Writes MuJoCo episodes of one model to an ``.rrd`` file.

    Static geometry is logged once (every drawn geom, grouped by body as ``world/<body>/<geom>``),
    body poses per logged frame on the ``episode`` (sequence) and ``sim_time`` (duration)
    timelines, scalars per episode under ``metrics/``. See the module docstring for the entity tree
    and the timelines. Use as a context manager, or call :meth:`close`.

    Args:
        path: the ``.rrd`` file to write (created or truncated; parent folders are created).
        model: the compiled MuJoCo model the episodes are simulated with.
        application_id: rerun application id (the viewer groups recordings by it).
        recording_id: rerun recording id; files written with the same id open as one recording.
            Default: a fresh random id.
        blueprint: send the default layout (3D view of ``world``, ``metrics/*`` and ``joints/*``
            plots) with the file.
        body_filter: which bodies to draw: a collection of body names, or a callable
            ``name -> bool``. Default: every body that has a drawn geom.
        geom_groups: geom groups to draw (default 0, 1, 2 like MuJoCo's viewer).
        episode_period_s: length [s] of one episode's slot on the ``sim_time`` timeline; every
            episode must be shorter. Must be the same for every part of one recording.
        plane_half_size_m: half side [m] used to draw an infinite MuJoCo plane.
        flush_each: flush to disk after every ``log_*`` call (what makes a killed writer's file keep
            every completed episode).
        write_static: write the static data (geometry, fixed bodies' poses, joint series names)
            and the blueprint. :class:`RecordingParts` writes them into the first part only, so a
            merged recording holds them once.
    """

    def __init__(
        self,
        path: str | Path,
        model: mujoco.MjModel,
        *,
        application_id: str = "nac_robot",
        recording_id: str | None = None,
        blueprint: bool = True,
        body_filter: Collection[str] | Callable[[str], bool] | None = None,
        geom_groups: Iterable[int] = DEFAULT_GEOM_GROUPS,
        episode_period_s: float = 5.0,
        plane_half_size_m: float = 5.0,
        flush_each: bool = True,
        write_static: bool = True,
    ) -> None:
        if not (math.isfinite(episode_period_s) and episode_period_s > 0.0):
            raise InvalidInputError(f"episode_period_s must be > 0 [s], got {episode_period_s}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.model = model
        self.episode_period_s = float(episode_period_s)
        self.recording_id = recording_id or uuid.uuid4().hex
        self.flush_each = flush_each
        self._data = mujoco.MjData(model)
        self._mocap_pos0 = self._data.mocap_pos.copy()  # (nmocap, 3) the model's mocap poses
        self._mocap_quat0 = self._data.mocap_quat.copy()  # (nmocap, 4)
        self._closed = False

        self.body_entities: dict[int, str] = {}  # body id -> entity path, for drawn bodies
        self.skipped_geoms: list[str] = []  # geoms of a type rerun cannot draw (hfield, sdf, ...)
        geoms = self._collect_geoms(body_filter, set(geom_groups), plane_half_size_m)
        self.geom_entities: dict[int, str] = {g.geom_id: g.entity for g in geoms}  # geom id -> path
        drawn_bodies = sorted({g.body_id for g in geoms if g.body_id != 0})
        self.moving_bodies = [b for b in drawn_bodies if self._is_moving(b)]
        self.static_bodies = [b for b in drawn_bodies if not self._is_moving(b)]
        self.scalar_joints = self._scalar_joint_names()

        self._rec = rr.RecordingStream(application_id, recording_id=self.recording_id)
        layout = self._blueprint() if blueprint and write_static else None
        self._rec.save(self.path, default_blueprint=layout)
        if write_static:
            self._log_static(geoms)
        self.flush()

    # --- model inspection ------------------------------------------------------------------------

    def _is_moving(self, body_id: int) -> bool:
        """A body moves unless it is welded to the world (and is not a mocap body)."""
        m = self.model
        return bool(m.body_weldid[body_id] != 0 or m.body_mocapid[body_id] >= 0)

    def _scalar_joint_names(self) -> list[str]:
        m = self.model
        return [
            m.joint(j).name for j in range(m.njnt) if _is_scalar_joint(m, j) and m.joint(j).name
        ]

    def _collect_geoms(
        self,
        body_filter: Collection[str] | Callable[[str], bool] | None,
        groups: set[int],
        plane_half_size_m: float,
    ) -> list[_GeomVisual]:
        m = self.model
        if body_filter is None:
            keep_body: Callable[[str], bool] = lambda _name: True  # noqa: E731
        elif callable(body_filter):
            keep_body = body_filter
        else:
            names = set(body_filter)
            unknown = names - {m.body(b).name for b in range(m.nbody)}
            if unknown:
                raise InvalidInputError(
                    f"body_filter names bodies the model does not have: {sorted(unknown)}"
                )
            keep_body = names.__contains__

        # Drawn geoms first (group, alpha, a type rerun can draw), then names for their bodies.
        drawn: list[tuple[int, np.ndarray, rr.AsComponents]] = []
        for g in range(m.ngeom):
            body = int(m.geom_bodyid[g])
            if not keep_body(m.body(body).name) or int(m.geom_group[g]) not in groups:
                continue
            rgba = np.array(m.geom_rgba[g], dtype=np.float64)
            if m.geom_matid[g] >= 0 and np.allclose(rgba, _MUJOCO_DEFAULT_RGBA):
                rgba = np.array(m.mat_rgba[m.geom_matid[g]], dtype=np.float64)
            if rgba[3] <= 0.0:
                continue
            archetype = self._geom_archetype(g, _rgba_u8(rgba), plane_half_size_m)
            if archetype is None:
                self.skipped_geoms.append(m.geom(g).name or f"geom_{g}")
                continue
            drawn.append((g, rgba, archetype))

        # Body entities: MuJoCo's '/' namespaces (mjcf attachment, e.g. "arm/bat/bat") become entity
        # levels, as long as no drawn body's entity is an ancestor of another's (rerun would chain
        # their transforms, which are all world-frame here); otherwise flat names ("arm_bat_bat").
        bodies = sorted({int(m.geom_bodyid[g]) for g, _, _ in drawn} - {0})
        nested = {b: f"world/{_entity_path(m.body(b).name, f'body_{b}')}" for b in bodies}
        paths = sorted(nested.values())
        clash = len(set(paths)) < len(paths) or any(
            q.startswith(p + "/") for p in paths for q in paths if p != q
        )
        for b in bodies:
            name = _entity_name(m.body(b).name, f"body_{b}")
            self.body_entities[b] = f"world/{name}" if clash else nested[b]
        if clash and len(set(self.body_entities.values())) < len(bodies):
            self.body_entities.update({b: f"world/body_{b}" for b in bodies})
        static_root = "world/static"
        while any(e == static_root or e.startswith(static_root + "/") for e in paths):
            static_root += "_"
        self.body_entities[0] = static_root

        used: set[str] = set()
        visuals = []
        for g, _rgba, archetype in drawn:
            body = int(m.geom_bodyid[g])
            leaf = _entity_name(m.geom(g).name.split("/")[-1], f"geom_{g}")
            entity, k = f"{self.body_entities[body]}/{leaf}", 1
            while entity in used:
                k += 1
                entity = f"{self.body_entities[body]}/{leaf}_{k}"
            used.add(entity)
            visuals.append(
                _GeomVisual(
                    entity=entity,
                    geom_id=g,
                    body_id=body,
                    pos=np.array(m.geom_pos[g], dtype=np.float64),
                    quat_wxyz=np.array(m.geom_quat[g], dtype=np.float64),
                    archetype=archetype,
                )
            )
        return visuals

    def _geom_archetype(
        self, g: int, color: np.ndarray, plane_half_size_m: float
    ) -> rr.AsComponents | None:
        """The rerun archetype drawing MuJoCo geom ``g`` in its own frame (MuJoCo: half sizes)."""
        m = self.model
        size = np.array(m.geom_size[g], dtype=np.float64)
        gt = mujoco.mjtGeom
        solid = rr.components.FillMode.Solid
        kind = int(m.geom_type[g])
        if kind == gt.mjGEOM_PLANE:
            hx = size[0] if size[0] > 0 else plane_half_size_m
            hy = size[1] if size[1] > 0 else plane_half_size_m
            vertices = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]], float)
            return rr.Mesh3D(
                vertex_positions=vertices,
                triangle_indices=[[0, 1, 2], [0, 2, 3]],
                vertex_normals=np.tile([0.0, 0.0, 1.0], (4, 1)),
                albedo_factor=color,
            )
        if kind == gt.mjGEOM_SPHERE:
            return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode=solid)
        if kind == gt.mjGEOM_ELLIPSOID:
            return rr.Ellipsoids3D(half_sizes=[size[:3]], colors=[color], fill_mode=solid)
        if kind == gt.mjGEOM_BOX:
            return rr.Boxes3D(half_sizes=[size[:3]], colors=[color], fill_mode=solid)
        if kind == gt.mjGEOM_CAPSULE:
            # MuJoCo: centred, along local z, half-length size[1]; rerun: starts at `translation`.
            return rr.Capsules3D(
                lengths=[2.0 * size[1]],
                radii=[size[0]],
                translations=[[0.0, 0.0, -size[1]]],
                colors=[color],
            )
        if kind == gt.mjGEOM_CYLINDER:
            return rr.Cylinders3D(
                lengths=[2.0 * size[1]],
                radii=[size[0]],
                centers=[[0.0, 0.0, 0.0]],
                colors=[color],
                fill_mode=solid,
            )
        if kind == gt.mjGEOM_MESH:
            mesh = int(m.geom_dataid[g])
            v0, nv = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
            f0, nf = int(m.mesh_faceadr[mesh]), int(m.mesh_facenum[mesh])
            vertices = np.array(m.mesh_vert[v0 : v0 + nv], dtype=np.float64)  # (V, 3) mesh frame
            faces = np.array(m.mesh_face[f0 : f0 + nf], dtype=np.int64)  # (F, 3)
            return rr.Mesh3D(
                vertex_positions=vertices,
                triangle_indices=faces.astype(np.uint32),
                vertex_normals=_mesh_vertex_normals(vertices, faces),
                albedo_factor=color,
            )
        return None  # hfield, sdf, flex, ...: not drawn

    # --- layout and static data ------------------------------------------------------------------

    def _blueprint(self) -> rrb.Blueprint:
        period = self.episode_period_s
        joints_window = rrb.VisibleTimeRange(
            TIMELINE_SIM_TIME,
            start=rrb.TimeRangeBoundary.cursor_relative(seconds=-period),
            end=rrb.TimeRangeBoundary.cursor_relative(seconds=0.0),
        )
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial3DView(origin="world", name="world"),
                rrb.Vertical(
                    # metrics/*, and any other per-episode scalars (e.g. reward/<term>)
                    rrb.TimeSeriesView(
                        origin="/",
                        contents=["+ /**", "- /world/**", "- /joints/**"],
                        name="per episode",
                    ),
                    rrb.TimeSeriesView(
                        origin="joints", name="joint angles [rad]", time_ranges=[joints_window]
                    ),
                ),
                column_shares=[3, 2],
            ),
            rrb.TimePanel(timeline=TIMELINE_SIM_TIME),
        )

    def _log_static(self, geoms: list[_GeomVisual]) -> None:
        rec = self._rec
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for g in geoms:
            rec.log(
                g.entity,
                rr.Transform3D(
                    translation=g.pos, quaternion=rr.Quaternion(xyzw=_xyzw(g.quat_wxyz))
                ),
                static=True,
            )
            rec.log(g.entity, g.archetype, static=True)
        # Bodies welded to the world: one static pose, from the reference configuration.
        d = self._data
        d.qpos[:] = self.model.qpos0
        mujoco.mj_kinematics(self.model, d)
        for b in self.static_bodies:
            rec.log(
                self.body_entities[b],
                rr.Transform3D(
                    translation=d.xpos[b], quaternion=rr.Quaternion(xyzw=_xyzw(d.xquat[b]))
                ),
                static=True,
            )
        for name in self.scalar_joints:
            rec.log(f"joints/{_entity_path(name, name)}", rr.SeriesLines(names=name), static=True)

    # --- per-episode data ------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise NacRobotError(f"the recorder of {self.path} is closed")

    def _check_episode(self, episode: int) -> int:
        if isinstance(episode, bool) or not isinstance(episode, int | np.integer) or episode < 0:
            raise InvalidInputError(f"episode must be an integer >= 0, got {episode!r}")
        return int(episode)

    def log_episode(
        self,
        episode: int,
        time_s: np.ndarray,
        qpos: np.ndarray,
        *,
        joint_names: Sequence[str] | None = None,
        max_frames: int | None = None,
        keep_frames: Iterable[int] = (),
        mocap_pos: np.ndarray | None = None,
        mocap_quat: np.ndarray | None = None,
    ) -> int:
        """Log one simulated episode: the pose of every moving drawn body and the joint angles.

        Frames are first decimated (:func:`decimate_indices`), then each kept frame goes through
        ``mj_kinematics``; each body entity gets one ``send_columns`` call for the whole episode.

        Args:
            episode: episode number (>= 0), the ``episode`` timeline value.
            time_s: time of each frame since the episode's start [s], shape ``(N,)``, strictly
                increasing, in ``[0, episode_period_s)``.
            qpos: joint positions per frame, shape ``(N, nq)``.
            joint_names: hinge/slide joints logged under ``joints/<name>`` (default: every named
                hinge and slide joint of the model; ``[]`` for none).
            max_frames: log at most this many evenly spaced frames (plus ``keep_frames``);
                ``None`` logs all.
            keep_frames: frame indices always logged (e.g. bat-ball contact).
            mocap_pos, mocap_quat: mocap body poses per frame, shapes ``(N, nmocap, 3)`` and
                ``(N, nmocap, 4)`` (w, x, y, z); default: the model's.

        Returns:
            The number of frames logged.
        """
        self._check_open()
        episode = self._check_episode(episode)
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
            raise InvalidInputError(f"episode {episode}: time_s and qpos must be finite (no NaN)")
        if np.any(np.diff(time_s) <= 0.0):
            bad = int(np.argmax(np.diff(time_s) <= 0.0)) + 1
            raise InvalidInputError(f"episode {episode}: time_s must increase; row {bad} does not")
        if time_s[0] < 0.0 or time_s[-1] >= self.episode_period_s:
            raise InvalidInputError(
                f"episode {episode}: time_s spans [{time_s[0]:.3f}, {time_s[-1]:.3f}] s but must "
                f"lie in [0, episode_period_s={self.episode_period_s}) s; pass a longer "
                "episode_period_s to EpisodeRecorder"
            )
        names = self.scalar_joints if joint_names is None else list(joint_names)
        joint_adr = []
        for name in names:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0 or not _is_scalar_joint(m, j):
                raise InvalidInputError(
                    f"joint_names: {name!r} is not a hinge or slide joint of the model; "
                    f"allowed: {self.scalar_joints}"
                )
            joint_adr.append(int(m.jnt_qposadr[j]))

        idx = decimate_indices(time_s.size, max_frames, keep_frames)
        k = idx.size
        d = self._data
        xpos = np.empty((k, len(self.moving_bodies), 3))  # (K, B, 3) world frame [m]
        xquat = np.empty((k, len(self.moving_bodies), 4))  # (K, B, 4) w, x, y, z
        for row, i in enumerate(idx):
            d.qpos[:] = qpos[i]
            d.mocap_pos[:] = self._mocap_pos0 if mocap_pos is None else mocap_pos[i]
            d.mocap_quat[:] = self._mocap_quat0 if mocap_quat is None else mocap_quat[i]
            mujoco.mj_kinematics(m, d)
            xpos[row] = d.xpos[self.moving_bodies]
            xquat[row] = d.xquat[self.moving_bodies]

        indexes = [
            rr.TimeColumn(TIMELINE_EPISODE, sequence=np.full(k, episode, dtype=np.int64)),
            rr.TimeColumn(
                TIMELINE_SIM_TIME, duration=episode * self.episode_period_s + time_s[idx]
            ),
        ]
        for col, b in enumerate(self.moving_bodies):
            self._rec.send_columns(
                self.body_entities[b],
                indexes=indexes,
                columns=rr.Transform3D.columns(
                    translation=xpos[:, col], quaternion=_xyzw(xquat[:, col])
                ),
            )
        for name, adr in zip(names, joint_adr, strict=True):
            self._rec.send_columns(
                f"joints/{_entity_path(name, name)}",
                indexes=indexes,
                columns=rr.Scalars.columns(scalars=qpos[idx, adr]),
            )
        if self.flush_each:
            self.flush()
        return int(k)

    def log_scalars(self, episode: int, values: Mapping[str, float]) -> None:
        """Log one value per name for an episode, e.g. ``{"return": -1.2, "distance_m": 3.4}``.

        A name without '/' goes under ``metrics/`` (``"return"`` -> ``metrics/return``); a name
        with '/' is used as the entity path. Each value sits at ``episode`` on the ``episode``
        timeline and at the episode's start on ``sim_time``.
        """
        self._check_open()
        episode = self._check_episode(episode)
        indexes = [
            rr.TimeColumn(TIMELINE_EPISODE, sequence=[episode]),
            rr.TimeColumn(TIMELINE_SIM_TIME, duration=[episode * self.episode_period_s]),
        ]
        checked = {name: float(v) for name, v in values.items()}
        for name, value in checked.items():
            if not math.isfinite(value):
                raise InvalidInputError(f"episode {episode}: {name!r} is {value}, not finite")
        for name, value in checked.items():
            entity = name if "/" in name else f"metrics/{name}"
            column = rr.Scalars.columns(scalars=[value])
            self._rec.send_columns(entity, indexes=indexes, columns=column)
        if self.flush_each:
            self.flush()

    def log_path(
        self,
        entity: str,
        points_m: np.ndarray,
        *,
        static: bool = True,
        episode: int | None = None,
        color: Sequence[float] | None = None,
        radius_m: float = 0.004,
    ) -> None:
        """Log a 3D polyline, e.g. the demonstrated sweet-spot path.

        Args:
            entity: entity path, e.g. ``"world/demonstration"`` (drawn in the 3D view when under
                ``world/``).
            points_m: points in the world frame [m], shape ``(P, 3)``.
            static: log once for the whole recording; else at ``episode`` (required then).
            color: rgba (or rgb) in [0, 1].
            radius_m: line radius [m].
        """
        self._check_open()
        pts = np.asarray(points_m, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
            raise InvalidInputError(
                f"points_m must be finite with shape (P, 3), P >= 2; got shape {pts.shape}"
            )
        colors = None if color is None else [_rgba_u8(np.asarray(color, dtype=np.float64))]
        strips = rr.LineStrips3D([pts], colors=colors, radii=[radius_m])
        if static:
            self._rec.log(entity, strips, static=True)
        else:
            if episode is None:
                raise InvalidInputError("log_path(static=False) needs the episode it belongs to")
            episode = self._check_episode(episode)
            self._rec.set_time(TIMELINE_EPISODE, sequence=episode)
            self._rec.set_time(TIMELINE_SIM_TIME, duration=episode * self.episode_period_s)
            self._rec.log(entity, strips)
            self._rec.reset_time()
        if self.flush_each:
            self.flush()

    def flush(self) -> None:
        """Block until everything logged so far is written to the file."""
        self._rec.flush()

    def close(self) -> None:
        """Flush, write the RRD footer and close the file. Idempotent."""
        if self._closed:
            return
        self._rec.flush()
        self._rec.disconnect()
        self._closed = True

    def __enter__(self) -> EpisodeRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class RecordingParts:
    """One recording kept as numbered part files in a folder, for runs that may be killed.

    Each part (e.g. one learning update's episodes) is its own ``.rrd`` with the static geometry
    and blueprint, all parts under one recording id (kept in ``recording_id.txt`` so a resumed
    process reuses it). Re-opening part ``i`` truncates it, so an update that was cut off by a kill
    and is re-run on resume is logged exactly once; :meth:`discard_from` drops parts past the
    resume point. :meth:`merge` writes the completed parts into one ``.rrd`` atomically.

    Args:
        directory: folder of the part files (created).
        application_id: rerun application id of every part.
    """

    PATTERN = "part_{index:05d}.rrd"

    def __init__(self, directory: str | Path, *, application_id: str = "nac_robot") -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.application_id = application_id
        id_file = self.directory / "recording_id.txt"
        if id_file.exists():
            self.recording_id = id_file.read_text().strip()
            if not re.fullmatch(r"[0-9a-f]{32}", self.recording_id):
                raise InvalidInputError(
                    f"{id_file} holds {self.recording_id!r}, not a 32-hex-digit recording id; "
                    "delete the folder to start a new recording"
                )
        else:
            self.recording_id = uuid.uuid4().hex
            tmp = id_file.with_suffix(".tmp")
            tmp.write_text(self.recording_id + "\n")
            os.replace(tmp, id_file)

    def part_path(self, index: int) -> Path:
        """Path of part ``index`` (>= 0)."""
        if index < 0:
            raise InvalidInputError(f"part index must be >= 0, got {index}")
        return self.directory / self.PATTERN.format(index=index)

    def open(self, index: int, model: mujoco.MjModel, **recorder_kwargs: object) -> EpisodeRecorder:
        """An :class:`EpisodeRecorder` writing part ``index`` (truncated if it exists).

        The static geometry and the blueprint go into a part only when no part with a lower index
        exists (normally part 0), so the merged recording holds them once; open the parts together
        (or merged), not one later part alone.
        """
        reserved = {"recording_id", "application_id", "write_static"} & set(recorder_kwargs)
        if reserved:
            raise InvalidInputError(f"RecordingParts sets {sorted(reserved)} itself")
        path = self.part_path(index)
        path.unlink(missing_ok=True)  # a part cut off by a kill is rewritten from scratch
        first = not any(i < index for i in self.indices())
        return EpisodeRecorder(
            path,
            model,
            application_id=self.application_id,
            recording_id=self.recording_id,
            write_static=first,
            **recorder_kwargs,  # type: ignore[arg-type]
        )

    def indices(self) -> list[int]:
        """Indices of the part files present, ascending."""
        found = []
        for p in self.directory.glob("part_*.rrd"):
            m = re.fullmatch(r"part_(\d+)\.rrd", p.name)
            if m:
                found.append(int(m.group(1)))
        return sorted(found)

    def paths(self) -> list[Path]:
        """The part files present, in index order."""
        return [self.part_path(i) for i in self.indices()]

    def discard_from(self, index: int) -> None:
        """Delete every part with index >= ``index`` (resume from before that part)."""
        for i in self.indices():
            if i >= index:
                self.part_path(i).unlink()

    def merge(self, out_path: str | Path) -> Path:
        """Merge all parts into ``out_path`` (atomically replaced). See :func:`merge_recordings`."""
        return merge_recordings(self.paths(), out_path)


def merge_recordings(paths: Sequence[str | Path], out_path: str | Path) -> Path:
    """Merge ``.rrd`` files into one with ``rerun rrd merge``, written to a temporary file in the
    same folder and renamed over ``out_path``, so readers never see a half-written file.

    Files without a footer (from a killed writer) are read as far as they are intact
    (``--continue-on-error``); the output has a footer.
    """
    sources = [Path(p) for p in paths]
    if not sources:
        raise InvalidInputError("merge_recordings needs at least one .rrd file")
    for p in sources:
        if not p.is_file():
            raise InvalidInputError(f"recording {p} does not exist")
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{uuid.uuid4().hex[:8]}.tmp")  # same folder: atomic rename
    try:
        proc = _run_rerun_cli(
            ["rrd", "merge", "--continue-on-error", *map(str, sources), "-o", str(tmp)]
        )
        if proc.returncode != 0:
            names = [str(p) for p in sources]
            raise InvalidInputError(f"rerun rrd merge failed on {names}: {proc.stderr[-500:]}")
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


def verify_recording(path: str | Path, *, require_footer: bool = True) -> None:
    """Run ``rerun rrd verify`` on a file; raise :class:`InvalidInputError` with its message if the
    file cannot be loaded. ``require_footer=False`` accepts a killed writer's footer-less file."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInputError(f"recording {p} does not exist")
    args = ["rrd", "verify", str(p)]
    if not require_footer:
        args[2:2] = ["--check-footers", "false"]
    proc = _run_rerun_cli(args)
    if proc.returncode != 0:
        raise InvalidInputError(f"recording {p} does not verify: {proc.stderr.strip()[-500:]}")


# ------------------------------------------------------------------------------------------------
# Reading back (catalog server on 127.0.0.1)
# ------------------------------------------------------------------------------------------------


class ScalarSeries(NamedTuple):
    """The rows of one ``Scalars`` entity, in ``sim_time`` order."""

    episode: np.ndarray  # (K,) int64; -1 where a row has no episode value
    sim_time_s: np.ndarray  # (K,) float64 [s] on the run clock; NaN where a row has none
    values: np.ndarray  # (K,) float64


class BodyPoses(NamedTuple):
    """The logged poses of one body entity, in ``sim_time`` order (world frame)."""

    episode: np.ndarray  # (K,) int64
    sim_time_s: np.ndarray  # (K,) float64 [s]
    translation_m: np.ndarray  # (K, 3) float64
    quaternion_xyzw: np.ndarray  # (K, 4) float64, rerun's (x, y, z, w) order


class StaticPose(NamedTuple):
    """A static ``Transform3D``: a geom's pose in its body frame, or a fixed body's in the world."""

    translation_m: np.ndarray  # (3,) float64
    quaternion_xyzw: np.ndarray  # (4,) float64, rerun's (x, y, z, w) order


@dataclass(frozen=True)
class RecordingContents:
    """What a recording holds, as read back through the catalog server.

    Entity paths are written without the leading '/', as they were logged (``"world/ball"``).
    """

    paths: tuple[Path, ...]
    recording_ids: tuple[str, ...]
    timelines: tuple[str, ...]
    entity_paths: tuple[str, ...]  # every entity holding data (recording properties left out)
    static_entities: frozenset[str]  # entities with static data
    temporal_entities: frozenset[str]  # entities with data on a timeline
    rows: Mapping[str, int]  # temporal entity -> rows (distinct sim_time, else episode values)
    episodes: Mapping[str, np.ndarray]  # temporal entity -> sorted distinct episode values
    scalars: Mapping[str, ScalarSeries] = field(default_factory=dict)
    poses: Mapping[str, BodyPoses] = field(default_factory=dict)
    static_poses: Mapping[str, StaticPose] = field(default_factory=dict)
    components: Mapping[str, tuple[str, ...]] = field(default_factory=dict)  # entity -> components

    def episode_count(self, entity: str) -> int:
        """Number of distinct episodes an entity has data for (0 if none or absent)."""
        return int(self.episodes.get(entity, np.empty(0)).size)


def _is_scalar_joint(model: mujoco.MjModel, j: int) -> bool:
    kind = int(model.jnt_type[j])
    return kind in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def _strip(entity_path: str) -> str:
    return entity_path.lstrip("/")


def read_recording(path: str | Path | Sequence[str | Path]) -> RecordingContents:
    """Read an ``.rrd`` (or a folder of them, or a list) back through a local catalog server.

    The server (``rr.server.Server``) binds 127.0.0.1 on a free port and is shut down before
    returning. Several files are first merged (:func:`merge_recordings`) into a temporary file,
    because the server keeps only the first file of each recording id. A killed writer's
    footer-less file reads back with every chunk that was completely written.

    Returns:
        Entity paths, static/temporal entities, per temporal entity the number of rows and the
        distinct ``episode`` values, every ``Scalars`` entity as a :class:`ScalarSeries` and every
        ``Transform3D`` entity with temporal data as :class:`BodyPoses`.
    """
    if isinstance(path, str | Path):
        p = Path(path)
        files = sorted(p.glob("*.rrd")) if p.is_dir() else [p]
    else:
        files = [Path(x) for x in path]
    if not files:
        raise InvalidInputError(f"no .rrd file found in {path}")
    for f in files:
        if not f.is_file():
            raise InvalidInputError(f"recording {f} does not exist")
    with tempfile.TemporaryDirectory(prefix="nac_robot_rrd_") as tmp:
        load = files if len(files) == 1 else [merge_recordings(files, Path(tmp) / "merged.rrd")]
        try:
            server = rr.server.Server(host=_LOOPBACK, port=None, datasets={"recording": load})
        except Exception as exc:  # the server raises plain exceptions on unreadable files
            raise InvalidInputError(f"rerun cannot load {[str(f) for f in files]}: {exc}") from exc
        with server:
            contents = _query(server, tuple(files))
    return contents


def _query(server: rr.server.Server, files: tuple[Path, ...]) -> RecordingContents:
    dataset = server.client().get_dataset("recording")
    schema = dataset.schema()
    timelines = tuple(c.name for c in schema.index_columns())
    static_entities: set[str] = set()
    temporal_entities: set[str] = set()
    components: dict[str, list[str]] = {}
    temporal_columns: dict[str, list[str]] = {}  # entity -> temporal column names
    for col in schema.component_columns():
        if col.is_property or col.entity_path.startswith("/__properties"):
            continue
        entity = _strip(col.entity_path)
        components.setdefault(entity, []).append(col.component)
        if col.is_static:
            static_entities.add(entity)
        else:
            temporal_entities.add(entity)
            temporal_columns.setdefault(entity, []).append(col.name)

    tables = {}
    for timeline in (TIMELINE_SIM_TIME, TIMELINE_EPISODE):
        if timeline in timelines:
            tables[timeline] = dataset.reader(index=timeline).to_arrow_table()

    rows: dict[str, int] = {}
    episodes: dict[str, np.ndarray] = {}
    scalars: dict[str, ScalarSeries] = {}
    poses: dict[str, BodyPoses] = {}
    indexed = {name: _IndexedTable(table) for name, table in tables.items()}
    for entity in sorted(temporal_entities):
        cols = temporal_columns[entity]
        candidates = [indexed[t] for t in (TIMELINE_SIM_TIME, TIMELINE_EPISODE) if t in indexed]
        table = next((t for t in candidates if t.mask(cols).any()), None)
        if table is None:
            rows[entity], episodes[entity] = 0, np.empty(0, dtype=np.int64)
            continue
        mask = table.mask(cols)
        order = np.flatnonzero(mask)
        order = order[np.lexsort((table.episode[order], table.sim_time_s[order]))]
        rows[entity] = int(order.size)
        ep, sim_t = table.episode[order], table.sim_time_s[order]
        episodes[entity] = np.unique(ep[ep >= 0])
        scalar_col = f"/{entity}:Scalars:scalars"
        if scalar_col in cols:
            scalars[entity] = ScalarSeries(
                ep, sim_t, table.first_values(scalar_col, order, 1)[:, 0]
            )
        t_col, q_col = f"/{entity}:Transform3D:translation", f"/{entity}:Transform3D:quaternion"
        if t_col in cols and q_col in cols:
            poses[entity] = BodyPoses(
                ep,
                sim_t,
                table.first_values(t_col, order, 3),
                table.first_values(q_col, order, 4),
            )

    static_poses: dict[str, StaticPose] = {}
    if static_entities:
        static = _IndexedTable(dataset.reader(index=None).to_arrow_table())
        row = np.array([0])
        for entity in sorted(static_entities):
            t_col, q_col = f"/{entity}:Transform3D:translation", f"/{entity}:Transform3D:quaternion"
            if t_col in static.table.column_names and static.table.num_rows:
                translation = static.first_values(t_col, row, 3)[0]
                quaternion = np.array([0.0, 0.0, 0.0, 1.0])
                if q_col in static.table.column_names:
                    quaternion = static.first_values(q_col, row, 4)[0]
                static_poses[entity] = StaticPose(translation, quaternion)

    segment_ids = tuple(dataset.segment_ids())
    return RecordingContents(
        paths=files,
        recording_ids=segment_ids,
        timelines=timelines,
        entity_paths=tuple(sorted(components)),
        static_entities=frozenset(static_entities),
        temporal_entities=frozenset(temporal_entities),
        rows=rows,
        episodes=episodes,
        scalars=scalars,
        poses=poses,
        static_poses=static_poses,
        components={k: tuple(v) for k, v in components.items()},
    )


class _IndexedTable:
    """A dataframe read on one timeline, with its index columns as numpy arrays."""

    def __init__(self, table: pa.Table) -> None:
        self.table = table
        names = set(table.column_names)
        n = table.num_rows
        self.episode = np.full(n, -1, dtype=np.int64)  # (R,)
        self.sim_time_s = np.full(n, np.nan)  # (R,) [s]
        if TIMELINE_EPISODE in names:
            col = table.column(TIMELINE_EPISODE).cast(pa.int64())
            self.episode = col.fill_null(-1).to_numpy()
        if TIMELINE_SIM_TIME in names:
            col = table.column(TIMELINE_SIM_TIME).cast(pa.int64())  # [ns]
            ns = col.to_numpy(zero_copy_only=False).astype(np.float64)
            valid = ~col.is_null().to_numpy(zero_copy_only=False)
            self.sim_time_s = np.where(valid, ns * 1e-9, np.nan)
        self._masks: dict[str, np.ndarray] = {}

    def _column_mask(self, col: str) -> np.ndarray:
        if col not in self._masks:
            if col in self.table.column_names:
                null = self.table.column(col).is_null().to_numpy(zero_copy_only=False)
                self._masks[col] = ~np.asarray(null, dtype=bool)
            else:
                self._masks[col] = np.zeros(self.table.num_rows, dtype=bool)
        return self._masks[col]

    def mask(self, cols: Sequence[str]) -> np.ndarray:
        """Rows where any of ``cols`` holds data. -> (R,) bool."""
        out = np.zeros(self.table.num_rows, dtype=bool)
        for c in cols:
            out |= self._column_mask(c)
        return out

    def first_values(self, col: str, rows: np.ndarray, width: int) -> np.ndarray:
        """First instance of each cell of a list column at ``rows``, as (K, width) float64 (NaN
        where the cell is empty or null)."""
        cells = self.table.column(col).take(pa.array(rows, type=pa.int64())).combine_chunks()
        lengths = pc.list_value_length(cells).fill_null(0).to_numpy(zero_copy_only=False)
        if np.all(lengths >= 1):  # the usual case: one instance per cell; vectorised
            first = pc.list_element(cells, 0)
            if width == 1 and first.null_count == 0:
                return first.to_numpy(zero_copy_only=False).astype(np.float64).reshape(-1, 1)
            if width > 1 and first.null_count == 0 and first.flatten().null_count == 0:
                flat = first.flatten().to_numpy(zero_copy_only=False)
                return flat.astype(np.float64).reshape(-1, width)
        out = np.full((len(cells), width), np.nan)
        cells = cells.to_pylist()
        for i, cell in enumerate(cells):
            if cell:
                out[i] = cell[0]
        return out


# ------------------------------------------------------------------------------------------------
# Viewing
# ------------------------------------------------------------------------------------------------


def display_available() -> bool:
    """Whether a native window can be opened (macOS/Windows, or X11/Wayland on Linux)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _rerun_command_name() -> str:
    """``rerun`` as the user would type it: the venv's console script if there is one."""
    script = Path(sys.executable).parent / "rerun"
    return str(script) if script.exists() else str(rerun_executable())


def serve_web_command(
    path: str | Path, *, web_port: int = 9090, grpc_port: int = 9876
) -> list[str]:
    """The command serving a recording with rerun's bundled web viewer, bound to 127.0.0.1 only
    (``0`` for a port lets the OS choose; rerun then prints the ports it took)."""
    return [
        _rerun_command_name(),
        "--serve-web",
        "--bind",
        _LOOPBACK,
        "--web-viewer-port",
        str(web_port),
        "--port",
        str(grpc_port),
        str(Path(path).resolve()),
    ]


def serve_instructions(path: str | Path, *, web_port: int = 9090, grpc_port: int = 9876) -> str:
    """How to look at a recording from a machine without a display, in a browser.

    rerun's bundled web viewer is served on this machine's loopback interface only; from your
    own computer an SSH tunnel forwards both ports (web page and gRPC data).
    """
    cmd = shlex.join(serve_web_command(path, web_port=web_port, grpc_port=grpc_port))
    url = f"http://localhost:{web_port}/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A{grpc_port}%2Fproxy"
    return (
        "No display here: serve the recording to a browser with rerun's web viewer.\n"
        f"  1. On this machine:  {cmd}\n"
        f"  2. On your computer: ssh -N -L {web_port}:localhost:{web_port} "
        f"-L {grpc_port}:localhost:{grpc_port} USER@THIS_HOST\n"
        f"  3. Open {url}\n"
        f"  Or copy the file to a computer with a display and run: rerun {Path(path).name}"
    )


def serve_web(path: str | Path, *, web_port: int = 9090, grpc_port: int = 9876) -> int:
    """Serve a recording with rerun's web viewer on 127.0.0.1 until interrupted (Ctrl-C).

    Returns the viewer's exit code (0 after Ctrl-C).
    """
    p = Path(path)
    if not p.is_file():
        raise InvalidInputError(f"recording {p} does not exist")
    url = f"http://localhost:{web_port}/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A{grpc_port}%2Fproxy"
    print(
        f"Serving {p} on 127.0.0.1 (Ctrl-C stops). Open {url}\n"
        f"From another computer: ssh -N -L {web_port}:localhost:{web_port} "
        f"-L {grpc_port}:localhost:{grpc_port} USER@THIS_HOST, then open the same address.",
        flush=True,
    )
    try:
        return subprocess.call(serve_web_command(p, web_port=web_port, grpc_port=grpc_port))
    except KeyboardInterrupt:
        return 0


def open_viewer(path: str | Path) -> int:
    """Open a recording in the native rerun viewer if there is a display, else print how to serve
    it to a browser (:func:`serve_instructions`). Returns the exit code (0 when only printing)."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInputError(f"recording {p} does not exist; run `make learn-swing` first")
    if not display_available():
        print(serve_instructions(p))
        return 0
    # The native viewer also starts a gRPC server (port 9876 unless taken): keep it on loopback.
    cmd = [str(rerun_executable()), "--bind", _LOOPBACK, str(p)]
    return subprocess.call(cmd)
