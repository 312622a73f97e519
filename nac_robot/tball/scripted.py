"""Scripted swings: minimum-jerk joint paths that hit the ball on the tee, or pass over it.

A swing is a minimum-jerk joint path from a cocked ready pose through a point near the contact
pose (the midpoint of the path, where the speed peaks) to the mirrored follow-through. The offsets
``aim`` compensate the servo lag and the centrifugal lift of a fast swing so that the bat meets
the ball (found by a small search over the sweet spot's path in the simulator). They are the
scripted swings of the tests and the benchmark, and a starting point for users' own trajectories
(``nac-robot swing``).
"""

from __future__ import annotations

import numpy as np

from nac_robot.tball import constants as C

READY = np.array(C.READY_POSE_RAD)
READY[3] = 0.15  # elbow, so that the mirrored follow-through stays inside the elbow's range
READY.flags.writeable = False

# (shoulder_pitch, wrist_pitch, elbow, wrist_yaw) offsets [rad] from CONTACT_POSE_RAD
HIT_AIM = (0.1, 0.2, 0.0, 0.0)
# the same swing lifted by 0.2 rad at the shoulder: the bat's axis passes 0.24 m right above the
# ball's centre (0.17 m above its top)
ABOVE_AIM = (-0.1, 0.2, 0.0, 0.0)


def min_jerk_swing(
    duration_s: float = 0.3, aim: tuple[float, float, float, float] = HIT_AIM, n: int = 61
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``t (n,)`` [s], ``q (n, 7)`` [rad], ``qd (n, 7)`` [rad/s] of a scripted swing."""
    mid = np.array(C.CONTACT_POSE_RAD)
    mid[[1, 5, 3, 6]] += aim
    follow = np.clip(READY + 2 * (mid - READY), C.JOINT_LOWER_RAD, C.JOINT_UPPER_RAD)
    t = np.linspace(0.0, duration_s, n)
    s = t / duration_s
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s
    return t, READY + np.outer(pos, follow - READY), np.outer(vel, follow - READY)


def hold_pose(pose: np.ndarray, duration_s: float, n: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """A trajectory that holds ``pose`` (7,) for ``duration_s`` [s]: ``t (n,)``, ``q (n, 7)``."""
    t = np.linspace(0.0, duration_s, n)
    return t, np.repeat(np.asarray(pose, dtype=float)[None], n, axis=0)


__all__ = ["ABOVE_AIM", "HIT_AIM", "READY", "hold_pose", "min_jerk_swing"]
