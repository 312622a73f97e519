"""Bat-ball geometry of recorded states: how close the bat came to the ball in a swing."""

from __future__ import annotations

import math

import mujoco
import numpy as np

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
    caps = [model.geom(C.BAT_PREFIX + g).id for g in ("taper", "barrel")]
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
            for g in caps:
                centre = data.geom_xpos[g]
                axis = data.geom_xmat[g].reshape(3, 3)[:, 2]  # a capsule's axis is local z
                half, radius = model.geom_size[g, 1], model.geom_size[g, 0]
                along = float(np.clip((ball - centre) @ axis, -half, half))
                gap = float(np.linalg.norm(ball - (centre + along * axis))) - radius - r_ball
                best = min(best, gap)
        out.append(max(0.0, best))
    return out
