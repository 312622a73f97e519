"""A projectile in a recorded rollout (the ball): where the rollout's recording ends, which frames
are kept, and the trail and landing marker the viewer draws.

A rollout with a :class:`Flight` is recorded

* up to where the body lands (the frame at the landing time puts it on the landing point), so a
  ball is never seen bouncing on after the point its distance was measured at;
* with the frame before the body first moves and the one after (the contact, for a ball struck
  off a tee) always kept, however few frames are kept;
* with its frames spread evenly in time over two stretches: while the rest of the model moves
  (the swing) and after it holds still (the flight), :data:`SWING_SHARE` of them on the first;
* with a trail: at each kept frame from the contact on (at most :data:`TRAIL_MAX_ROWS` of them),
  the line through the body's positions so far; and a flat disc on the landing point from the
  landing on (both empty at the rollout's start, so the previous rollout's trail and marker are
  gone).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import rerun as rr

from nac_robot.errors import InvalidInputError

TRAIL_RGB: tuple[int, int, int] = (255, 199, 41)
"""The trail's colour (sRGB): a yellow seen against sky and grass."""
MARKER_RGB: tuple[int, int, int] = (230, 41, 41)
"""The landing marker's colour (sRGB)."""
SWING_SHARE = 0.6
"""Share of a rollout's kept frames spent while the rest of the model moves (the swing is short
and fast, the flight long and slow)."""
MOVE_TOLERANCE_M = 1e-3
"""How far [m] the body must be from its first position to count as moved (struck)."""
TRAIL_RADIUS_M = 0.012
TRAIL_MAX_ROWS = 60
"""The most rows of a trail after its start, and points per row (see :func:`trail_columns`)."""
MARKER_RADIUS_M = 0.3
MARKER_THICKNESS_M = 0.004


@dataclass(frozen=True)
class Flight:
    """A body of the model with a free joint that flies (e.g. the ball), as a rollout's recording
    draws it: ``landing_m`` is where its centre came down, world frame [m], and where the
    recording ends (None: it did not land), ``label`` the text beside the landing marker."""

    body: str
    landing_m: tuple[float, float, float] | None = None
    label: str | None = None


def free_body_adr(model: mujoco.MjModel, body: str) -> int:
    """The index in ``qpos`` of the position of ``body``'s free joint (:class:`InvalidInputError`
    where there is no such body or it has no free joint)."""
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if b < 0:
        raise InvalidInputError(f"flight: the model has no body {body!r}")
    j = int(model.body_jntadr[b])
    if j < 0 or int(model.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_FREE):
        raise InvalidInputError(f"flight: body {body!r} has no free joint")
    return int(model.jnt_qposadr[j])


def departure(path_m: np.ndarray) -> int | None:
    """The first frame at which the body is more than :data:`MOVE_TOLERANCE_M` from its first
    position (None: it never moves). path_m: (N, 3) [m]."""
    moved = np.flatnonzero(np.linalg.norm(path_m - path_m[0], axis=1) > MOVE_TOLERANCE_M)
    return int(moved[0]) if moved.size else None


def cut_at_landing(
    time_s: np.ndarray, qpos: np.ndarray, adr: int, landing_m: np.ndarray, after: int
) -> tuple[np.ndarray, np.ndarray]:
    """The times ``(K,)`` and frames ``(K, nq)`` up to the landing, out of ``time_s`` (N,) [s] and
    ``qpos`` (N, nq): those before the first frame after ``after`` (the frame the body started
    moving at) whose centre height is at or below that of ``landing_m`` (3,) [m], then one at the
    landing time, interpolated in height, with the body on the landing point. Unchanged if no frame
    comes down that far. ``adr`` is the index of the body's position in ``qpos``."""
    z, z_land = qpos[:, adr + 2], float(landing_m[2])
    down = np.flatnonzero(z[after:] <= z_land + 1e-9)
    if not down.size:
        return time_s, qpos
    k = after + int(down[0])
    if k == 0:
        return time_s[:1], qpos[:1]
    drop = z[k - 1] - z[k]
    frac = 1.0 if drop <= 0.0 else float(np.clip((z[k - 1] - z_land) / drop, 0.0, 1.0))
    t_land = float(time_s[k - 1] + frac * (time_s[k] - time_s[k - 1]))
    last = qpos[k - 1].copy()
    last[adr : adr + 3] = landing_m
    if t_land <= time_s[k - 1]:  # landed at frame k - 1 itself
        return time_s[:k], np.concatenate([qpos[: k - 1], last[None]])
    return np.append(time_s[:k], t_land), np.concatenate([qpos[:k], last[None]])


def _even_in_time(time_s: np.ndarray, lo: int, hi: int, n: int) -> np.ndarray:
    """Indices in ``[lo, hi]`` of the frames nearest ``n`` even times ``time_s[lo]..time_s[hi]``."""
    if n <= 0 or hi < lo:
        return np.zeros(0, dtype=np.int64)
    targets = np.linspace(time_s[lo], time_s[hi], max(n, 2) if hi > lo else 1)
    seg = time_s[lo : hi + 1]
    right = np.clip(np.searchsorted(seg, targets), 1, max(seg.size - 1, 1))
    left = right - 1
    nearest = np.where(np.abs(seg[left] - targets) <= np.abs(seg[right] - targets), left, right)
    return lo + np.unique(np.clip(nearest, 0, seg.size - 1)).astype(np.int64)


def flight_frames(
    time_s: np.ndarray, qpos: np.ndarray, adr: int, max_frames: int | None, start: int | None
) -> np.ndarray:
    """Sorted unique indices (K,) of the frames a rollout with a flight keeps (see the module
    docstring) out of ``time_s`` (N,) [s] and ``qpos`` (N, nq): about ``max_frames`` (plus the
    contact frames and the last; None: all). ``adr`` is the index of the flying body's position in
    ``qpos``, ``start`` the frame it starts moving at (None: it never does)."""
    n = time_s.size
    if max_frames is None or max_frames >= n:
        return np.arange(n, dtype=np.int64)
    others = np.ones(qpos.shape[1], dtype=bool)
    others[adr : adr + 7] = False  # the free joint: position and quaternion
    changes = np.flatnonzero(np.any(qpos[1:, others] != qpos[:-1, others], axis=1))
    still = int(changes[-1]) + 1 if changes.size else 0  # the rest holds still from here on
    n_swing = int(round(SWING_SHARE * max_frames)) if still < n - 1 else max_frames
    keep = [_even_in_time(time_s, 0, still, n_swing)]
    keep.append(_even_in_time(time_s, still, n - 1, max_frames - n_swing))
    keep.append(np.array([0, n - 1], dtype=np.int64))
    if start is not None:
        keep.append(np.array([max(start - 1, 0), start], dtype=np.int64))
    return np.unique(np.concatenate(keep))


Strip = np.ndarray | None
"""One row of a trail: the line (P, 3) [m] it shows, or None for an empty row."""
Marker = tuple[np.ndarray, str | None] | None
"""One row of a landing marker: its disc's centre (3,) [m] and label, or None for no marker."""


def trail_rows(
    path_m: np.ndarray, start: int | None, max_rows: int = TRAIL_MAX_ROWS
) -> tuple[np.ndarray, list[Strip]]:
    """The trail's rows for kept frames with the body at ``path_m`` (K, 3) [m].

    Row 0 (the rollout's start) is empty, and so is every row before the frame ``start`` the
    body starts moving at; from there on a row holds the line from the frame before ``start`` to
    the row's frame. At most ``max_rows`` rows after the start are kept (evenly spaced, the last
    always), and each line runs through at most ``max_rows`` of the frames (plus the row's own),
    so a full-rate rollout stores ``max_rows**2`` points, not the square of its frames. Returns the
    kept frames' indices into ``path_m`` (one per row) and the rows (:func:`trail_columns`).
    """
    k = path_m.shape[0]
    if start is None:
        return np.zeros(1, dtype=np.int64), [None]
    first = max(start - 1, 0)
    rows = np.unique(np.round(np.linspace(start, k - 1, min(max_rows, k - start))).astype(int))
    points = np.unique(np.round(np.linspace(first, k - 1, min(max_rows, k - first))).astype(int))
    strips: list[Strip] = [None, *(path_m[np.append(points[points < r], r)] for r in rows)]
    return np.concatenate([[0], rows]).astype(np.int64), strips


def trail_columns(rows: list[Strip]) -> rr.ComponentColumnList:
    """The columns of trail rows (:func:`trail_rows`, of one rollout or of many in turn)."""
    strips = [r for r in rows if r is not None]
    n = len(strips)
    columns = rr.LineStrips3D.columns(
        strips=strips, colors=[TRAIL_RGB] * n, radii=[TRAIL_RADIUS_M] * n
    )
    return columns.partition([0 if r is None else 1 for r in rows])


def marker_rows(landing_m: np.ndarray | None, label: str | None) -> list[Marker]:
    """A landing marker's rows: none at the rollout's start, then (``landing_m`` not None) a flat
    disc with ``label`` on the ground under ``landing_m`` [m] (raised by half its thickness so as
    not to z-fight it)."""
    if landing_m is None:
        return [None]
    centre = np.array([landing_m[0], landing_m[1], MARKER_THICKNESS_M / 2.0])
    return [None, (centre, label)]


def marker_columns(rows: list[Marker]) -> rr.ComponentColumnList:
    """The columns of landing-marker rows (:func:`marker_rows`, of one rollout or of many in
    turn); a marker without a label shows none."""
    discs = [r for r in rows if r is not None]
    n = len(discs)
    fields: dict[str, object] = {}
    if any(label is not None for _, label in discs):
        fields = {
            "labels": [label or "" for _, label in discs],
            "show_labels": [label is not None for _, label in discs],
        }
    return rr.Cylinders3D.columns(
        lengths=[MARKER_THICKNESS_M] * n,
        radii=[MARKER_RADIUS_M] * n,
        centers=[c for c, _ in discs],
        colors=[MARKER_RGB] * n,
        fill_mode=[rr.components.FillMode.Solid] * n,
        **fields,  # type: ignore[arg-type]
    ).partition([0 if r is None else 1 for r in rows])
