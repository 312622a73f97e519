"""The launch of a hit ball, and its free flight from there by the aerodynamics ODE.

**Launch.** The ball leaves the swing when nothing but the air can act on it any more: the
launch is the state right after the last physics step in which the ball touched the robot (bat,
arm or the arm's pedestal) or the tee, before its first ground contact. From its position,
velocity and spin (world frame) :func:`fly_from_launch` integrates the published baseball
aerodynamics (:func:`~nac_robot.tball.free_flight.integrate_flight`) to the first ground touch.

Contact read-outs follow MuJoCo's order: the sensor data of step ``k`` are computed from the
state *before* step ``k``, so a contact sensed at step ``k`` acts during it and the state after
step ``k`` (the launch state, for the last sensed touch) is its result. Pure numpy over per-step
arrays, so that any source of them (the swing phase, a continuation, a test) gives one launch.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.tball.free_flight import integrate_flight

BALL_STATE_SIZE = 13
"""A ball state row as in MuJoCo's free joint: position (3) [m], quaternion w, x, y, z (4), linear
velocity (3) [m/s, world frame], angular velocity (3) [rad/s, the ball's body frame]."""
SECOND_CONTACT_GAP_S = 0.001
"""Bat-ball contacts at least this long [s] after the previous one ended are a new contact (a gap
of a step or two within one impact is the contact chattering)."""


class Launch(NamedTuple):
    """The launch of each ball of a batch of B (NaN rows and step -1 where there is none)."""

    step: np.ndarray  # (B,) the step after which the ball was launched, -1 if it never was
    time_s: np.ndarray  # (B,) time of the launch state [s]
    position_m: np.ndarray  # (B, 3) ball centre [m]
    velocity_mps: np.ndarray  # (B, 3) ball velocity [m/s]
    spin_radps: np.ndarray  # (B, 3) ball angular velocity in the world frame [rad/s]


def world_spin(quat_wxyz: np.ndarray, body_spin_radps: np.ndarray) -> np.ndarray:
    """Angular velocities (..., 3) [rad/s] rotated from the body frame into the world frame,
    ``R(q) omega_body``, by unit quaternions (w, x, y, z) (..., 4): MuJoCo's free joint holds the
    angular velocity in the body's own frame."""
    q = np.asarray(quat_wxyz, dtype=float)
    v = np.asarray(body_spin_radps, dtype=float)
    w, u = q[..., :1], q[..., 1:]
    # v' = v + 2 w (u x v) + 2 u x (u x v)
    uv = np.cross(u, v)
    return v + 2.0 * w * uv + 2.0 * np.cross(u, uv)


def first_true(a: np.ndarray) -> np.ndarray:
    """Per row of ``a`` (B, N): the index of its first True, N if none. # (B,)"""
    a = np.asarray(a, dtype=bool)
    return np.where(a.any(axis=1), np.argmax(a, axis=1), a.shape[1])


def last_touch_step(touch: np.ndarray, ground: np.ndarray) -> np.ndarray:
    """Per ball (B,) the last step ``k`` with ``touch[k]`` (the ball touches the robot or the tee)
    and no ``ground`` contact up to ``k``, -1 if none; ``touch`` and ``ground`` are (B, N)."""
    touch = np.asarray(touch, dtype=bool)
    ground = np.asarray(ground, dtype=bool)
    if touch.ndim != 2 or touch.shape != ground.shape:
        raise InvalidInputError(
            f"touch and ground must be (B, N) arrays of one shape, got {touch.shape} and "
            f"{ground.shape}"
        )
    n = touch.shape[1]
    before_ground = np.arange(n)[None, :] < first_true(ground)[:, None]
    valid = touch & before_ground
    return np.where(valid.any(axis=1), n - 1 - np.argmax(valid[:, ::-1], axis=1), -1)


def contact_onsets(contact: np.ndarray, min_gap_steps: int) -> np.ndarray:
    """How many separate contacts (B,) each row of ``contact`` (B, N) holds: onsets at least
    ``min_gap_steps`` (>= 1) free steps after the previous contact ended, and the first."""
    c = np.asarray(contact, dtype=bool)
    if c.ndim != 2:
        raise InvalidInputError(f"contact must be a (B, N) array, got shape {c.shape}")
    if min_gap_steps < 1:
        raise InvalidInputError(f"min_gap_steps must be >= 1, got {min_gap_steps}")
    counts = np.zeros(c.shape[0], dtype=int)
    for b in range(c.shape[0]):
        k = np.flatnonzero(c[b])
        if k.size:
            # a new contact starts where the gap to the previous contact step is long enough
            counts[b] = 1 + int(np.sum(np.diff(k) > min_gap_steps))
    return counts


def launch_from_track(
    time_s: np.ndarray, ball: np.ndarray, touch: np.ndarray, ground: np.ndarray
) -> Launch:
    """The launches of B balls from their tracks of N steps (the fields of
    :class:`~nac_robot.tball.continuation.Track`, each with a leading batch axis)."""
    k = last_touch_step(touch, ground)
    rows = np.arange(k.shape[0])
    has = k >= 0
    kk = np.where(has, k, 0)
    state = np.where(has[:, None], ball[rows, kk], np.nan)  # (B, 13)
    return Launch(
        step=k,
        time_s=np.where(has, time_s[rows, kk], np.nan),
        position_m=state[:, 0:3],
        velocity_mps=state[:, 7:10],
        spin_radps=world_spin(state[:, 3:7], state[:, 10:13]),
    )


class FreeFlights(NamedTuple):
    """The free flights of E balls from their launches; times are the episode's [s]."""

    landed: np.ndarray  # (E,) the ball touched the ground before the episode's time limit
    end_time_s: np.ndarray  # (E,) its landing time, else the time limit [s]
    position_m: np.ndarray  # (E, 3) the ball centre then [m] (the landing point if landed)
    spin_radps: np.ndarray  # (E, 3) its angular velocity then, world frame [rad/s]
    # per ball, its path from the launch to the end, every integration step and the end itself
    # (empty unless recorded): times [s] (M,), ball centres [m] (M, 3), velocities [m/s] (M, 3)
    path_time_s: list[np.ndarray]
    path_position_m: list[np.ndarray]
    path_velocity_mps: list[np.ndarray]


def fly_from_launch(
    launch: Launch, idx: np.ndarray, *, time_limit_s: float, record: bool
) -> FreeFlights:
    """Integrate the free flights of balls ``idx`` (E,), each launched before the episode's
    ``time_limit_s`` [s], to their first ground touch or that limit (a ball launched later has
    less of it left); ``record`` keeps each path, every integration step."""
    t0 = launch.time_s[idx]
    if np.any(~np.isfinite(t0)) or np.any(t0 >= time_limit_s):
        raise InvalidInputError("every ball to fly needs a launch before the time limit")
    args = (launch.position_m[idx], launch.velocity_mps[idx], launch.spin_radps[idx])
    every = 1 if record else None
    horizon = time_limit_s - t0
    # the batch in lock-step up to the earliest launch's limit (each flight is independent of
    # the batch); the few that get beyond their own limit again on their own
    longest = float(horizon.max()) if horizon.size else 1.0
    first = integrate_flight(*args, time_limit_s=longest, record_every=every)
    flights = [(first, np.arange(t0.size))]
    for i in np.flatnonzero(first.time_s > horizon):
        one = tuple(a[i : i + 1] for a in args)
        again = integrate_flight(*one, time_limit_s=float(horizon[i]), record_every=every)
        flights.append((again, np.array([i])))
    out = FreeFlights(
        landed=np.zeros(t0.size, dtype=bool),
        end_time_s=np.zeros(t0.size),
        position_m=np.zeros((t0.size, 3)),
        spin_radps=np.zeros((t0.size, 3)),
        path_time_s=[np.zeros(0)] * t0.size,
        path_position_m=[np.zeros((0, 3))] * t0.size,
        path_velocity_mps=[np.zeros((0, 3))] * t0.size,
    )
    for res, rows in flights:  # later entries overwrite the rows they redo
        out.landed[rows] = res.landed
        out.end_time_s[rows] = t0[rows] + res.time_s
        out.position_m[rows] = res.position_m
        out.spin_radps[rows] = res.spin_radps
        if record:
            pt, pp, pv = res.path_time_s, res.path_position_m, res.path_velocity_mps
            assert pt is not None and pp is not None and pv is not None
            for j, i in enumerate(rows):
                keep = pt < res.time_s[j]  # up to the end, then the end itself
                out.path_time_s[i] = t0[i] + np.append(pt[keep], res.time_s[j])
                out.path_position_m[i] = np.vstack([pp[keep, j], res.position_m[j]])
                out.path_velocity_mps[i] = np.vstack([pv[keep, j], res.velocity_mps[j]])
    return out
