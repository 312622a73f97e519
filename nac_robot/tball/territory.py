"""Fair territory of the T-ball field: where a landing counts, and how far it carried.

The foul lines run from the tee at +-:data:`FOUL_LINE_DEG` (45 deg, a baseball field's right
angle) from the field direction +x (the ground plane's azimuth, measured from +x towards +y). A
ball is fair when it lands between them or on one of them (the foul lines are in fair territory,
as in baseball): with ``(dx, dy)`` the landing point relative to the tee and its azimuth
``atan2(dy, dx)``, ``fair`` is ``|azimuth| <= FOUL_LINE_DEG``. ``atan2`` of two equal magnitudes
is exactly +-45 deg in floating point, so a landing with ``dx == |dy|`` is on a 45 deg line and
fair. Its carry is the horizontal distance ``hypot(dx, dy)`` from the tee.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nac_robot.errors import InvalidInputError

FOUL_LINE_DEG = 45.0
"""Azimuth of the foul lines from the field direction +x [deg], on either side."""


class Territory(NamedTuple):
    """Where a batch of balls landed relative to the tee and the foul lines; shapes (B,)."""

    fair: np.ndarray
    """bool: landed in fair territory (foul lines included); False for a ball that did not land."""
    carry_m: np.ndarray
    """Horizontal distance from the tee to the landing point [m]; NaN if it did not land."""
    azimuth_deg: np.ndarray
    """Landing direction from +x towards +y, in (-180, 180] [deg]; NaN if it did not land."""


def fair_territory(
    landing_position_m: np.ndarray, tee_position_m: np.ndarray | None = None
) -> Territory:
    """Classifies landing points as fair or foul and measures their carry from the tee.

    Args:
        landing_position_m: (B, 3) or (B, 2) landing points [m] (only x, y are used); a row of
            NaN marks a ball that did not land (``FlightResult.landing_position_m``).
        tee_position_m: (3,) or (2,) tee position [m], the vertex of the foul lines; the world
            origin if None.
    """
    try:
        pts = np.asarray(landing_position_m, dtype=float)
        tee = np.zeros(2) if tee_position_m is None else np.asarray(tee_position_m, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError("landing_position_m and tee_position_m must be numeric") from exc
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise InvalidInputError(
            f"landing_position_m must have shape (B, 3) or (B, 2), got {pts.shape}"
        )
    if tee.shape not in ((2,), (3,)) or not np.all(np.isfinite(tee)):
        raise InvalidInputError(f"tee_position_m must be a finite (3,) or (2,) vector, got {tee}")
    nan = np.isnan(pts)
    missing = np.all(nan, axis=1)
    if np.any(nan.any(axis=1) & ~missing) or np.any(np.isinf(pts)):
        raise InvalidInputError(
            "landing_position_m rows must be finite, or all NaN for a ball that did not land"
        )
    dx, dy = pts[:, 0] - tee[0], pts[:, 1] - tee[1]
    azimuth = np.degrees(np.arctan2(dy, dx))
    fair = ~missing & (np.abs(azimuth) <= FOUL_LINE_DEG)
    return Territory(fair=fair, carry_m=np.hypot(dx, dy), azimuth_deg=azimuth)
