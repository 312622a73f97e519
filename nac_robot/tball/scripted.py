"""Scripted swings: minimum-jerk joint paths that hit the ball on the tee, or pass over it.

A swing is a minimum-jerk joint path from a cocked ready pose through a point near the contact
pose (the midpoint of the path, where the speed peaks) to the mirrored follow-through. The offsets
``aim`` compensate the servo lag and the centrifugal lift of a fast swing so that the bat meets
the ball (found by a small search over the sweet spot's path in the simulator).

They are probes of the world (its contact, tee, flight), aimed for the drives' PD law alone:
simulate them with ``TBallSimulator(tracking=SCRIPTED_TRACKING)``. At 0.3 s a swing asks far more
than the drives give (a fifth of its (step, joint) pairs saturate), so no feed-forward could make
the arm follow it; under computed torque the same targets meet the ball elsewhere.
"""

from __future__ import annotations

import numpy as np

from nac_robot.tball import constants as C

SCRIPTED_TRACKING = "pd"
"""How the drives track the scripted swings: the PD law they were aimed for (module docstring)."""

READY = np.array(C.READY_POSE_RAD)
READY[3] = 0.15  # elbow, so that the mirrored follow-through stays inside the elbow's range
READY.flags.writeable = False

# (shoulder_pitch, wrist_pitch, elbow, wrist_yaw) offsets [rad] from CONTACT_POSE_RAD
HIT_AIM = (0.1, 0.2, 0.0, 0.0)
# the same swing lifted by 0.2 rad at the shoulder: the bat's axis passes 0.24 m right above the
# ball's centre (0.17 m above its top)
ABOVE_AIM = (-0.1, 0.2, 0.0, 0.0)
# the bat's face turned by the wrist: the ball leaves at about -39 deg, near the foul line
TURNED_FACE_AIM = (0.1, 0.4, 0.0, 0.8)
# (duration [s], aim) of low swings whose barrel passes through the tee post during impact: a
# larger shoulder pitch than the level hit's (0.06, 0.2) lowers the swing into the post
LOW_SWINGS = tuple(
    (d, (sp, wp, 0.0, 0.0))
    for d in (0.3, 0.35, 0.4)
    for sp in (0.12, 0.14, 0.16, 0.18)
    for wp in (0.1, 0.2, 0.3)
)


def _min_jerk(duration_s: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` times [s] over ``duration_s``, the minimum-jerk profile 0 -> 1 and its rate [1/s]."""
    t = np.linspace(0.0, duration_s, n)
    s = t / duration_s
    return t, 10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s


def min_jerk_swing(
    duration_s: float = 0.3, aim: tuple[float, float, float, float] = HIT_AIM, n: int = 61
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``t (n,)`` [s], ``q (n, 7)`` [rad], ``qd (n, 7)`` [rad/s] of a scripted swing."""
    mid = np.array(C.CONTACT_POSE_RAD)
    mid[[1, 5, 3, 6]] += aim
    follow = np.clip(READY + 2 * (mid - READY), C.JOINT_LOWER_RAD, C.JOINT_UPPER_RAD)
    t, pos, vel = _min_jerk(duration_s, n)
    return t, READY + np.outer(pos, follow - READY), np.outer(vel, follow - READY)


def yaw_swing(
    back_rad: float, ahead_rad: float, duration_s: float, n: int = 81
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A min-jerk sweep of the shoulder yaw about the contact pose, from ``back_rad`` behind the
    ball to ``ahead_rad`` past it: ``t (n,)`` [s], ``q (n, 7)`` [rad], ``qd (n, 7)`` [rad/s]."""
    q0 = np.array(C.CONTACT_POSE_RAD)
    q1 = q0.copy()
    q0[0] -= back_rad
    q1[0] += ahead_rad
    t, pos, vel = _min_jerk(duration_s, n)
    return t, q0 + np.outer(pos, q1 - q0), np.outer(vel, q1 - q0)


def varied_swings() -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Scripted swings of many kinds, each ``(t, q, qd)``: a scatter of hits about
    :data:`HIT_AIM`, low and high aims, slow and fast sweeps, one with the bat's face turned and
    two yaw sweeps that
    meet the ball while still speeding up (a second bat contact)."""
    rng = np.random.default_rng(7)
    aims = [
        tuple(np.asarray(HIT_AIM) + rng.normal(0.0, [0.03, 0.05, 0.03, 0.05])) for _ in range(20)
    ]
    aims += [TURNED_FACE_AIM, (0.06, 0.2, 0.0, 0.0), (0.14, 0.3, 0.0, 0.0), (0.1, 0.2, 0.0, 0.5)]
    out = [min_jerk_swing(0.3, a) for a in aims]  # type: ignore[arg-type]
    out += [min_jerk_swing(0.4, a) for a in aims[20:]]  # type: ignore[arg-type]
    return out + [yaw_swing(0.2, 1.0, 0.5, n=61), yaw_swing(0.3, 2.0, 0.3, n=61)]


def low_swing_batches() -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The :data:`LOW_SWINGS` as batches ``(t (T,), q (B, T, 7), qd (B, T, 7))``, one a duration."""
    out = []
    for d in sorted({s[0] for s in LOW_SWINGS}):
        swings = [min_jerk_swing(d, aim) for dd, aim in LOW_SWINGS if dd == d]
        q, qd = (np.stack([s[i] for s in swings]) for i in (1, 2))
        out.append((swings[0][0], q, qd))
    return out


def hold_pose(pose: np.ndarray, duration_s: float, n: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """A trajectory that holds ``pose`` (7,) for ``duration_s`` [s]: ``t (n,)``, ``q (n, 7)``."""
    t = np.linspace(0.0, duration_s, n)
    return t, np.repeat(np.asarray(pose, dtype=float)[None], n, axis=0)
