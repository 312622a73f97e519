"""Bat-ball geometry of recorded states: how close the bat came to the ball in a swing."""

from __future__ import annotations

import math

import mujoco

from nac_robot.tball import constants as C
from nac_robot.tball.outcome import SwingBatch


def closest_approach(
    model: mujoco.MjModel, batch: SwingBatch, stride: int = 1
) -> list[float | None]:
    """Per episode, the closest distance [m] between the ball's surface and the bat's barrel and
    taper capsules (0 for a hit, None for an invalid episode), over every ``stride``-th of the
    batch's recorded swing-phase states (one every ``record_every`` physics steps; the bat moves
    ~2 cm per millisecond at 20 m/s)."""
    data = mujoco.MjData(model)
    ball_adr = int(model.jnt_qposadr[model.joint(C.BALL_JOINT).id])
    r_ball = float(model.geom(C.BALL_GEOM).size[0])
    # (id, half length [m], radius [m]) of the capsules; the loop below runs per recorded state,
    # so it works on Python floats and views (bit for bit numpy's clip and norm)
    caps = [
        (i, float(model.geom_size[i, 1]), float(model.geom_size[i, 0]))
        for i in (model.geom(C.BAT_PREFIX + g).id for g in ("taper", "barrel"))
    ]
    out: list[float | None] = []
    for b, o in enumerate(batch.outcomes):
        if not o.valid:
            out.append(None)
            continue
        if o.hit:
            out.append(0.0)
            continue
        best = math.inf
        for qpos in batch.qpos[b][::stride]:
            data.qpos[:] = qpos
            mujoco.mj_kinematics(model, data)
            ball = qpos[ball_adr : ball_adr + 3]
            for g, half, radius in caps:
                centre = data.geom_xpos[g]
                axis = data.geom_xmat[g, 2::3]  # a capsule's axis is its local z: xmat's column
                along = min(max(float((ball - centre) @ axis), -half), half)
                d = ball - (centre + along * axis)
                best = min(best, math.sqrt(float(d.dot(d))) - radius - r_ball)  # = np.linalg.norm
        out.append(max(0.0, best))
    return out
