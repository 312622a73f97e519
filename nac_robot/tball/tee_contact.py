"""When the robot touched the tee: a strike (before or during ball contact) or a later touch.

A pure function over the per-step contact read-outs of a batch of swings, from any source:

* **tee strike**: arm or bat touched the tee at a step no later than the last bat-ball contact
  (the launch), while the ball was still on the tee or on the bat; for a swing that never
  touches the ball, any touch of the tee. Such a touch can change the ball's flight (the tee
  slows the bat, or shoves the ball), so a fair reward must not pay for it.
* **tee touch after launch**: arm or bat touched the tee after the ball had left the bat for the
  last time: the follow-through clipping the tee, which cannot change the flight.

Both can hold in one episode.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nac_robot.errors import InvalidInputError


class TeeContact(NamedTuple):
    """Per-episode classification of the robot's touches of the tee, each (B,) bool."""

    strike: np.ndarray
    """Touched the tee before or during ball contact (or at all, for a swing that misses)."""
    touch_after_launch: np.ndarray
    """Touched the tee after the last bat-ball contact."""


def classify_tee_contact(ball_bat: np.ndarray, robot_tee: np.ndarray) -> TeeContact:
    """Classify the robot's tee touches of B episodes (module docstring) from the bat-ball
    contacts ``ball_bat`` (B, N) and the arm-or-bat-tee contacts ``robot_tee`` (B, N) at each of
    the N steps of the swing (a count or a bool; > 0 means in contact)."""
    bb = np.asarray(ball_bat)
    rt = np.asarray(robot_tee)
    if bb.ndim != 2 or bb.shape != rt.shape:
        raise InvalidInputError(
            f"ball_bat and robot_tee must be (B, N) arrays of one shape, got {bb.shape} and "
            f"{rt.shape}"
        )
    for name, a in (("ball_bat", bb), ("robot_tee", rt)):
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            raise InvalidInputError(f"{name} contains NaN or inf")
    in_contact = bb > 0
    touching = rt > 0
    n = bb.shape[1]
    # last bat-ball contact step; for a miss every step counts as "before launch"
    k_launch = np.where(
        in_contact.any(axis=1), n - 1 - np.argmax(in_contact[:, ::-1], axis=1), n - 1
    )
    before = np.arange(n)[None, :] <= k_launch[:, None]
    return TeeContact(
        strike=np.asarray((touching & before).any(axis=1)),
        touch_after_launch=np.asarray((touching & ~before).any(axis=1)),
    )
