"""Reading a recording back: entities, timelines, scalars and poses, through a catalog server.

rerun 0.41 has no ``rr.dataframe``: :func:`read_recording` loads the file into a local catalog
server (``rr.server.Server``) bound to 127.0.0.1 only, and queries it through the ``catalog`` extra
(DataFusion). Several files with the same recording id are merged first (the server keeps only
the first file of a recording id).
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import rerun as rr

from nac_robot.errors import InvalidInputError
from nac_robot.recording.common import (
    LOOPBACK,
    TIMELINE_EPISODE,
    TIMELINE_SIM_TIME,
    TIMELINE_UPDATE,
)
from nac_robot.recording.parts import merge_recordings


class ScalarSeries(NamedTuple):
    """The rows of one ``Scalars`` entity, in ``sim_time`` order."""

    episode: np.ndarray  # (K,) int64; -1 where a row has no episode value
    sim_time_s: np.ndarray  # (K,) float64 [s] on the run clock; NaN where a row has none
    values: np.ndarray  # (K,) float64
    update: np.ndarray  # (K,) int64; -1 where a row has no update value


class BodyPoses(NamedTuple):
    """The logged poses of one body entity, in ``sim_time`` order (world frame)."""

    episode: np.ndarray  # (K,) int64; -1 where a row has no episode value
    sim_time_s: np.ndarray  # (K,) float64 [s]
    translation_m: np.ndarray  # (K, 3) float64
    quaternion_xyzw: np.ndarray  # (K, 4) float64, rerun's (x, y, z, w) order
    update: np.ndarray  # (K,) int64; -1 where a row has no update value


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


def read_recording(path: str | Path | Sequence[str | Path]) -> RecordingContents:
    """Read an ``.rrd`` (or a folder of them, or a list) back through a local catalog server.

    The server binds 127.0.0.1 on a free port and is shut down before returning. Several files are
    first merged (:func:`merge_recordings`) into a temporary file. A killed writer's footer-less
    file reads back with every chunk that was completely written.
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
            server = rr.server.Server(host=LOOPBACK, port=None, datasets={"recording": load})
        except Exception as exc:  # the server raises plain exceptions on unreadable files
            raise InvalidInputError(f"rerun cannot load {[str(f) for f in files]}: {exc}") from exc
        with server:
            return _query(server, tuple(files))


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
        entity = col.entity_path.lstrip("/")
        components.setdefault(entity, []).append(col.component)
        if col.is_static:
            static_entities.add(entity)
        else:
            temporal_entities.add(entity)
            temporal_columns.setdefault(entity, []).append(col.name)

    rows: dict[str, int] = {}
    episodes: dict[str, np.ndarray] = {}
    scalars: dict[str, ScalarSeries] = {}
    poses: dict[str, BodyPoses] = {}
    order_of = [t for t in (TIMELINE_SIM_TIME, TIMELINE_EPISODE, TIMELINE_UPDATE) if t in timelines]
    for entity in sorted(temporal_entities):
        # One query per entity: a query over all of them joins rows of different entities that
        # share an index value, and with them their other timelines' values.
        cols = temporal_columns[entity]
        only = dataset.filter_contents([f"/{entity}"])
        tables = (_IndexedTable(only.reader(index=t).to_arrow_table()) for t in order_of)
        table = next((t for t in tables if t.mask(cols).any()), None)  # the first with its rows
        if table is None:
            rows[entity], episodes[entity] = 0, np.empty(0, dtype=np.int64)
            continue
        order = np.flatnonzero(table.mask(cols))
        order = order[np.lexsort((table.episode[order], table.sim_time_s[order]))]
        rows[entity] = int(order.size)
        ep, sim_t, upd = table.episode[order], table.sim_time_s[order], table.update[order]
        episodes[entity] = np.unique(ep[ep >= 0])
        scalar_col = f"/{entity}:Scalars:scalars"
        if scalar_col in cols:
            values = table.first_values(scalar_col, order, 1)[:, 0]
            scalars[entity] = ScalarSeries(ep, sim_t, values, upd)
        t_col, q_col = f"/{entity}:Transform3D:translation", f"/{entity}:Transform3D:quaternion"
        if t_col in cols and q_col in cols:
            trans, quat = table.first_values(t_col, order, 3), table.first_values(q_col, order, 4)
            poses[entity] = BodyPoses(ep, sim_t, trans, quat, upd)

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

    return RecordingContents(
        paths=files,
        recording_ids=tuple(dataset.segment_ids()),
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
        self.episode, self.update = (  # (R,) each; -1 where a row has no value
            table.column(t).cast(pa.int64()).fill_null(-1).to_numpy()
            if t in names
            else np.full(n, -1, dtype=np.int64)
            for t in (TIMELINE_EPISODE, TIMELINE_UPDATE)
        )
        self.sim_time_s = np.full(n, np.nan)  # (R,) [s]
        if TIMELINE_SIM_TIME in names:
            col = table.column(TIMELINE_SIM_TIME).cast(pa.int64())  # [ns]
            ns = col.to_numpy(zero_copy_only=False).astype(np.float64)
            valid = ~col.is_null().to_numpy(zero_copy_only=False)
            self.sim_time_s = np.where(valid, ns * 1e-9, np.nan)

    def mask(self, cols: Sequence[str]) -> np.ndarray:
        """Rows where any of ``cols`` holds data. -> (R,) bool."""
        out = np.zeros(self.table.num_rows, dtype=bool)
        for c in cols:
            if c in self.table.column_names:
                null = self.table.column(c).is_null().to_numpy(zero_copy_only=False)
                out |= ~np.asarray(null, dtype=bool)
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
        for i, cell in enumerate(cells.to_pylist()):
            if cell:
                out[i] = cell[0]
        return out
