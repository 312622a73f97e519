r"""Batch integration of free baseball flights until each ball lands or a time limit.

Integrator: classical fixed-step Runge-Kutta 4 over the whole batch at once, on stacked (9, B)
states (``BaseballAero.derivative``). The right-hand side is smooth (except the kink of
``C_L(S)`` at ``S = 0.1``) and far from stiff (the fastest rate, drag ``K C_D |v|``, is below
0.5 /s), so a fixed step of a few centiseconds is accurate at a few hundred right-hand-side
evaluations per batch.

Landing. The ground is the plane z = 0 and a ball lands when its centre reaches z = r (the ball
touches the ground) while it is not rising, i.e. at the first time ``t >= 0`` with

.. math:: g(t) = \max(z(t) - r,\ v_z(t)) \le 0 .

For a ball in the air (``z > r``) that is the downward crossing of ``z = r``. A ball that starts
at or below ``z = r`` and is not rising (rolling, resting or sunk into the ground) has landed at
``t = 0`` where it is; one that rises (bouncing off the ground) lands when it comes back down to
``z = r``, or at the top of its rise if that stays below ``z = r``. Within the step where ``g``
changes sign, the state is the cubic Hermite interpolant of the two end states and their
derivatives (fourth-order accurate, like the step), and the landing time is its root of
``z = r`` (or of ``v_z = 0``), found by safeguarded Newton iterations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.tball.aerodynamics import BaseballAero

DEFAULT_TIME_STEP_S = 0.05
"""Integration step [s]: a landing error well below 1 cm against a fine reference, with a margin
for the kink of C_L; the cost per ball scales with 1 / step."""
_MAX_ROOT_ITERATIONS = 60


@dataclass(frozen=True)
class FlightResult:
    """Each ball's state where its flight ended: landing or time limit (B balls, T samples)."""

    landed: np.ndarray
    """(B,) bool: the ball reached the ground within the time limit."""
    time_s: np.ndarray
    """(B,) time at the end of the flight [s]: the landing time, else the time limit."""
    position_m: np.ndarray
    """(B, 3) ball centre at the end [m]; on ``z = r`` for a ball that landed in flight."""
    velocity_mps: np.ndarray
    """(B, 3) velocity at the end [m/s]."""
    spin_radps: np.ndarray
    """(B, 3) angular velocity at the end [rad/s]."""
    path_time_s: np.ndarray | None = None
    """(T,) times of the recorded samples [s], every ``record_every`` steps from 0 and the end of
    the integration; None if no path was asked for."""
    path_position_m: np.ndarray | None = None
    """(T, B, 3) ball centres at ``path_time_s`` [m]; from its landing on, its landing point."""
    path_velocity_mps: np.ndarray | None = None
    """(T, B, 3) ball velocities at ``path_time_s`` [m/s]; from its landing on, the landing's."""

    @property
    def landing_position_m(self) -> np.ndarray:
        """(B, 3) landing point [m]; NaN for a ball that did not land."""
        return np.where(self.landed[:, None], self.position_m, np.nan)

    @property
    def flight_time_s(self) -> np.ndarray:
        """(B,) time from the start to the landing [s]; NaN for a ball that did not land."""
        return np.where(self.landed, self.time_s, np.nan)

    @property
    def landing_spin_radps(self) -> np.ndarray:
        """(B, 3) angular velocity at the landing [rad/s]; NaN for a ball that did not land."""
        return np.where(self.landed[:, None], self.spin_radps, np.nan)


def integrate_flight(
    position_m: np.ndarray,
    velocity_mps: np.ndarray,
    spin_radps: np.ndarray,
    *,
    model: BaseballAero | None = None,
    time_limit_s: float = 15.0,
    time_step_s: float = DEFAULT_TIME_STEP_S,
    record_every: int | None = None,
) -> FlightResult:
    """Integrates the free flights of a batch of balls until each lands or the time limit.

    Args:
        position_m, velocity_mps, spin_radps: (B, 3) ball centres [m] (world frame, z up, ground
            at z = 0), velocities [m/s] and angular velocities [rad/s] (backspin of a ball
            flying along +x is along -y) at t = 0.
        model: ball and air; ``BaseballAero()`` (the published model) if None.
        time_limit_s: the flights end at this time [s] if the ball has not landed; > 0.
        time_step_s: Runge-Kutta 4 step [s]; > 0 (the last step ends at the time limit).
        record_every: record the ball centres and velocities every this many steps (and at the
            end) into the result's ``path_*`` fields; None records nothing.

    Raises :class:`InvalidInputError` for arrays not (B, 3) with one B, non-finite values, or a
    time limit, step or recording interval out of range.
    """
    model = BaseballAero() if model is None else model
    if not isinstance(model, BaseballAero):
        raise InvalidInputError(f"model must be a BaseballAero, got {type(model).__name__}")
    p0 = _batch(position_m, "position_m")
    v0 = _batch(velocity_mps, "velocity_mps", len(p0))
    w0 = _batch(spin_radps, "spin_radps", len(p0))
    time_limit = _positive(time_limit_s, "time_limit_s")
    step = _positive(time_step_s, "time_step_s")
    if record_every is not None and (
        isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1
    ):
        raise InvalidInputError(f"record_every must be None or an int >= 1, got {record_every!r}")

    r = model.radius_m
    y = np.concatenate([p0, v0, w0], axis=1).T.copy()  # (9, B)
    end_state = y.copy()
    end_time = np.full(y.shape[1], time_limit)
    landed = _has_landed(y, r)
    end_time[landed] = 0.0
    active = ~landed

    crossings: list[tuple] = []  # per step with landings: (indices, t, h, y0, f0, y1, f1)
    path_t: list[float] = [0.0]
    path_p: list[np.ndarray] = [y[0:6].copy()]
    f0 = model.derivative(y) if active.any() else y
    t, n_step = 0.0, 0
    while active.any() and time_limit - t > 1e-12 * time_limit:
        h = min(step, time_limit - t)
        k2 = model.derivative(y + (0.5 * h) * f0)
        k3 = model.derivative(y + (0.5 * h) * k2)
        k4 = model.derivative(y + h * k3)
        y1 = y + (h / 6.0) * (f0 + 2.0 * (k2 + k3) + k4)
        f1 = model.derivative(y1)
        new = active & _has_landed(y1, r)
        if new.any():
            idx = np.flatnonzero(new)
            crossings.append((idx, t, h, y[:, idx], f0[:, idx], y1[:, idx], f1[:, idx]))
            active = active & ~new
        y, f0, t = y1, f1, t + h
        n_step += 1
        if record_every is not None and n_step % record_every == 0:
            path_t.append(t)
            path_p.append(y[0:6].copy())
    end_state[:, active] = y[:, active]
    if crossings:
        idx, t_land, y_land = _locate_landings(crossings, r)
        end_state[:, idx] = y_land
        end_time[idx] = t_land
        landed[idx] = True

    path_time = path_pos = path_vel = None
    if record_every is not None:
        if path_t[-1] != t:
            path_t.append(t)
            path_p.append(y[0:6].copy())
        path_time = np.asarray(path_t)
        path_all = np.stack(path_p).transpose(0, 2, 1).copy()  # (T, B, 6)
        after = landed[None, :] & (path_time[:, None] >= end_time[None, :])
        path_all[after] = np.broadcast_to(end_state[0:6].T, path_all.shape)[after]
        path_pos, path_vel = path_all[..., 0:3].copy(), path_all[..., 3:6].copy()
    return FlightResult(
        landed=landed,
        time_s=end_time,
        position_m=end_state[0:3].T.copy(),
        velocity_mps=end_state[3:6].T.copy(),
        spin_radps=end_state[6:9].T.copy(),
        path_time_s=path_time,
        path_position_m=path_pos,
        path_velocity_mps=path_vel,
    )


def interpolate_path(
    time_s: np.ndarray,
    path_time_s: np.ndarray,
    path_position_m: np.ndarray,
    path_velocity_mps: np.ndarray,
) -> np.ndarray:
    """One ball's positions (K, 3) [m] at ``time_s`` (K,) [s] between the samples of its path:
    times ``path_time_s`` (T,) [s], increasing, positions (T, 3) [m], velocities (T, 3) [m/s].

    Cubic Hermite interpolation of the positions with the velocities as slopes (fourth-order
    accurate, like the integration); times outside the path give its first or last sample.
    """
    t = np.clip(np.asarray(time_s, dtype=float), path_time_s[0], path_time_s[-1])
    if path_time_s.size == 1:
        return np.repeat(path_position_m[:1], t.size, axis=0)
    i = np.clip(np.searchsorted(path_time_s, t, side="right") - 1, 0, path_time_s.size - 2)
    h = path_time_s[i + 1] - path_time_s[i]
    s = ((t - path_time_s[i]) / h)[None, :]
    p0, p1 = path_position_m[i].T, path_position_m[i + 1].T
    d0, d1 = (h * path_velocity_mps[i].T), (h * path_velocity_mps[i + 1].T)
    return _hermite_state(s, p0, d0, p1, d1).T  # type: ignore[no-any-return]


def _has_landed(y: np.ndarray, r: float) -> np.ndarray:
    """(B,) bool: ``max(z - r, v_z) <= 0`` (centre at or below z = r and not rising)."""
    return (y[2] <= r) & (y[5] <= 0.0)


def _locate_landings(crossings: list, r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Landing time and state of each ball that landed, from the step it landed in: the root in
    ``s = (t - t0) / h`` of that step's cubic Hermite interpolant (module docstring); batched."""
    idx = np.concatenate([c[0] for c in crossings])
    t0 = np.concatenate([np.full(len(c[0]), c[1]) for c in crossings])
    h = np.concatenate([np.full(len(c[0]), c[2]) for c in crossings])
    y0, f0, y1, f1 = (np.concatenate([c[k] for c in crossings], axis=1) for k in (3, 4, 5, 6))
    d0, d1 = h * f0, h * f1
    above = y0[2] > r
    # The scalar whose root is the landing: z - r (above) or v_z (rising from below).
    row = np.where(above, 2, 5)
    cols = np.arange(len(idx))
    g0 = y0[row, cols] - np.where(above, r, 0.0)
    g1 = y1[row, cols] - np.where(above, r, 0.0)
    gd0, gd1 = d0[row, cols], d1[row, cols]
    lo = np.zeros(len(idx))  # g(lo) > 0
    hi = np.ones(len(idx))  # g(hi) <= 0
    s = np.clip(g0 / np.where(g0 - g1 > 0, g0 - g1, 1.0), 0.0, 1.0)
    # each ball stops iterating when its own step is below 1e-14, so that its landing does not
    # depend on which other balls share the batch
    done = np.zeros(len(idx), dtype=bool)
    for _ in range(_MAX_ROOT_ITERATIONS):
        g = _hermite_state(s, g0, gd0, g1, gd1)
        s2 = s * s
        dg = (6 * s2 - 6 * s) * (g0 - g1) + (3 * s2 - 4 * s + 1) * gd0 + (3 * s2 - 2 * s) * gd1
        positive = g > 0
        lo = np.where(positive, s, lo)
        hi = np.where(positive, hi, s)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = s - g / dg
        inside = (newton >= lo) & (newton <= hi) & np.isfinite(newton)
        s_next = np.where(inside, newton, 0.5 * (lo + hi))
        now = ~done & (np.abs(s_next - s) < 1e-14)
        s = np.where(done, s, s_next)
        done |= now
        if done.all():
            break
    y_land = _hermite_state(s, y0, d0, y1, d1)
    y_land[2] = np.where(above, r, y_land[2])
    y_land[5] = np.where(above, y_land[5], np.minimum(y_land[5], 0.0))
    return idx, t0 + s * h, y_land


def _hermite_state(s, y0, d0, y1, d1):
    s2 = s * s
    s3 = s2 * s
    return (
        (2 * s3 - 3 * s2 + 1) * y0
        + (s3 - 2 * s2 + s) * d0
        + (3 * s2 - 2 * s3) * y1
        + (s3 - s2) * d1
    )


def _batch(value: np.ndarray, name: str, rows: int | None = None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a numeric (B, 3) array") from exc
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidInputError(f"{name} must have shape (B, 3), got {arr.shape}")
    if rows is not None and len(arr) != rows:
        raise InvalidInputError(f"{name} has {len(arr)} rows, position_m has {rows}")
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
        raise InvalidInputError(f"{name} must be finite; rows {bad[:5].tolist()} are not")
    return arr


def _positive(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidInputError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise InvalidInputError(f"{name} must be finite and > 0, got {value}")
    return value
