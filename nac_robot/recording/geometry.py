"""MuJoCo geoms as rerun archetypes, and the entity path of every drawn body.

Bodies' entities follow the model: MuJoCo's '/' namespaces (mjcf attachment, e.g.
``arm/bat/bat``) become entity levels, ``world/<body>/<geom>``, as long as no drawn body's entity
is an ancestor of another's (rerun would chain their transforms, which are all world-frame here);
otherwise flat names (``world/arm_bat_bat``). Geoms of the world body go under ``world/static``.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from dataclasses import dataclass
from typing import Any, NamedTuple

import mujoco
import numpy as np
import rerun as rr

from nac_robot.errors import InvalidInputError
from nac_robot.recording.common import entity_name, entity_path, rgba_u8

DEFAULT_GEOM_GROUPS: tuple[int, ...] = (0, 1, 2)
"""Geom groups drawn, as MuJoCo's own viewer does by default (groups 3-5 are hidden there and are
where models usually put collision-only geoms)."""
_MUJOCO_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0])
"""MuJoCo's default geom rgba; a geom with a material and this rgba takes the material's colour."""


@dataclass(frozen=True)
class GeomVisual:
    entity: str
    geom_id: int
    body_id: int
    pos: np.ndarray  # (3,) in the body frame [m]
    quat_wxyz: np.ndarray  # (4,)
    archetype: rr.AsComponents | None  # None where collect_geoms was asked for entities only


class DrawnGeoms(NamedTuple):
    """What :func:`collect_geoms` found."""

    visuals: list[GeomVisual]  # every drawn geom with its entity, pose in its body and shape
    body_entities: dict[int, str]  # body id -> entity path (0: the world body's static root)
    skipped: list[str]  # geoms of a type rerun cannot draw (hfield, sdf, ...)


def material_rgba(m: mujoco.MjModel, mat: int) -> np.ndarray:
    """Material ``mat``'s colour as rerun can draw it, rgba (4,) in [0, 1]: its rgba times the mean
    colour of its RGB texture (rerun draws no MuJoCo textures; a textured ground would be white)."""
    rgba = np.array(m.mat_rgba[mat], dtype=np.float64)
    tex = int(m.mat_texid[mat, int(mujoco.mjtTextureRole.mjTEXROLE_RGB)])
    if tex >= 0 and int(m.tex_nchannel[tex]) >= 3:
        channels = int(m.tex_nchannel[tex])
        n = int(m.tex_width[tex] * m.tex_height[tex] * channels)
        adr = int(m.tex_adr[tex])
        texels = m.tex_data[adr : adr + n].reshape(-1, channels)  # (W * H, C) 0-255
        rgba[:3] *= texels[:, :3].mean(axis=0) / 255.0
    return rgba


def mesh_vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals of a triangle mesh. vertices (V, 3), faces (F, 3) -> (V, 3)."""
    v0, v1, v2 = (vertices[faces[:, k]] for k in range(3))
    face_n = np.cross(v1 - v0, v2 - v0)  # (F, 3), length = 2 * area
    normals = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(normals, faces[:, k], face_n)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return normals / np.where(length > 0.0, length, 1.0)


_GT = mujoco.mjtGeom
DRAWN_GEOM_TYPES = frozenset(
    int(t)
    for t in (
        _GT.mjGEOM_PLANE,
        _GT.mjGEOM_SPHERE,
        _GT.mjGEOM_ELLIPSOID,
        _GT.mjGEOM_BOX,
        _GT.mjGEOM_CAPSULE,
        _GT.mjGEOM_CYLINDER,
        _GT.mjGEOM_MESH,
    )
)
"""The MuJoCo geom types :func:`geom_archetype` draws."""


def collect_geoms(
    m: mujoco.MjModel,
    body_filter: Collection[str] | Callable[[str], bool] | None,
    groups: set[int],
    plane_half_size_m: float,
    *,
    archetypes: bool = True,
) -> DrawnGeoms:
    """The geoms to draw and the entity of each body (see the module docstring).

    ``body_filter`` names the bodies to draw, or is ``name -> bool`` (None: every body);
    ``groups`` are the geom groups drawn; an infinite plane is drawn ``plane_half_size_m`` [m] wide
    on each side. ``archetypes=False`` gives the same geoms and entities without building their
    shapes (``archetype`` None): for a recording that logs poses only.
    """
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

    skipped: list[str] = []
    # Drawn geoms first (group, alpha, a type rerun can draw), then names for their bodies.
    drawn: list[tuple[int, rr.AsComponents | None]] = []
    for g in range(m.ngeom):
        body = int(m.geom_bodyid[g])
        if not keep_body(m.body(body).name) or int(m.geom_group[g]) not in groups:
            continue
        rgba = np.array(m.geom_rgba[g], dtype=np.float64)
        mat = int(m.geom_matid[g])
        if mat >= 0 and np.allclose(rgba, _MUJOCO_DEFAULT_RGBA):
            # the texture's mean colour (a pass over its texels) only matters to a drawn shape
            rgba = material_rgba(m, mat) if archetypes else np.array(m.mat_rgba[mat], float)
        if rgba[3] <= 0.0:
            continue
        if int(m.geom_type[g]) not in DRAWN_GEOM_TYPES:
            skipped.append(m.geom(g).name or f"geom_{g}")
            continue
        archetype = geom_archetype(m, g, rgba_u8(rgba), plane_half_size_m) if archetypes else None
        drawn.append((g, archetype))

    bodies = sorted({int(m.geom_bodyid[g]) for g, _ in drawn} - {0})
    nested = {b: f"world/{entity_path(m.body(b).name, f'body_{b}')}" for b in bodies}
    paths = sorted(nested.values())
    clash = len(set(paths)) < len(paths) or any(
        q.startswith(p + "/") for p in paths for q in paths if p != q
    )
    body_entities = {
        b: f"world/{entity_name(m.body(b).name, f'body_{b}')}" if clash else nested[b]
        for b in bodies
    }
    if clash and len(set(body_entities.values())) < len(bodies):
        body_entities.update({b: f"world/body_{b}" for b in bodies})
    static_root = "world/static"
    while any(e == static_root or e.startswith(static_root + "/") for e in paths):
        static_root += "_"
    body_entities[0] = static_root

    used: set[str] = set()
    visuals = []
    for g, archetype in drawn:
        body = int(m.geom_bodyid[g])
        leaf = entity_name(m.geom(g).name.split("/")[-1], f"geom_{g}")
        entity, k = f"{body_entities[body]}/{leaf}", 1
        while entity in used:
            k += 1
            entity = f"{body_entities[body]}/{leaf}_{k}"
        used.add(entity)
        pos = np.array(m.geom_pos[g], dtype=np.float64)
        quat_wxyz = np.array(m.geom_quat[g], dtype=np.float64)
        visuals.append(GeomVisual(entity, g, body, pos, quat_wxyz, archetype))
    return DrawnGeoms(visuals, body_entities, skipped)


def geom_archetype(
    m: mujoco.MjModel, g: int, color: np.ndarray, plane_half_size_m: float
) -> rr.AsComponents | None:
    """The rerun archetype drawing MuJoCo geom ``g`` in its own frame (MuJoCo: half sizes)."""
    if int(m.geom_type[g]) not in DRAWN_GEOM_TYPES:
        return None  # hfield, sdf, flex, ...: not drawn
    size = np.array(m.geom_size[g], dtype=np.float64)
    gt = mujoco.mjtGeom
    # Solid: rerun's default draws capsules as wireframes.
    style: dict[str, Any] = {"colors": [color], "fill_mode": rr.components.FillMode.Solid}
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
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], **style)
    if kind == gt.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size[:3]], **style)
    if kind == gt.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size[:3]], **style)
    length, radius = [2.0 * size[1]], [size[0]]  # MuJoCo: centred on the local z axis
    if kind == gt.mjGEOM_CAPSULE:  # rerun: starts at `translations`
        shift = [[0.0, 0.0, -size[1]]]
        return rr.Capsules3D(lengths=length, radii=radius, translations=shift, **style)
    if kind == gt.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=length, radii=radius, centers=[[0.0, 0.0, 0.0]], **style)
    if kind == gt.mjGEOM_MESH:
        mesh = int(m.geom_dataid[g])
        v0, nv = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
        f0, nf = int(m.mesh_faceadr[mesh]), int(m.mesh_facenum[mesh])
        vertices = np.array(m.mesh_vert[v0 : v0 + nv], dtype=np.float64)  # (V, 3) mesh frame
        faces = np.array(m.mesh_face[f0 : f0 + nf], dtype=np.int64)  # (F, 3)
        return rr.Mesh3D(
            vertex_positions=vertices,
            triangle_indices=faces.astype(np.uint32),
            vertex_normals=mesh_vertex_normals(vertices, faces),
            albedo_factor=color,
        )
    return None  # hfield, sdf, flex, ...: not drawn
