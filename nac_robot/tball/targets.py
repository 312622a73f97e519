"""The servo targets of a batch of swings: their checks, and the control at every physics step.

Servo law. Each joint's drive is a MuJoCo position actuator, force ``kp (u - q) - kv qdot``
[N m] within the drive's envelope (:mod:`~nac_robot.tball.drives`). Feeding the control
``u = q_des + (kv / kp) qd_des + tau_ff / kp`` makes it exactly the computed-torque tracking law
``kp (q_des - q) + kv (qd_des - qdot) + tau_ff`` (:mod:`~nac_robot.tball.inverse_dynamics`; with
``tau_ff = 0`` the plain PD law): desired velocities and the feed-forward torque enter without a
second actuator, and the implicit integrator still treats the ``kv`` damping implicitly (stable at
high gains).
"""

from __future__ import annotations

import mujoco
import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.tball import constants as C


def checked_targets(
    t_s: np.ndarray,
    q_des_rad: np.ndarray,
    qd_des_radps: np.ndarray | None,
    *,
    post_swing_s: float,
    time_limit_s: float,
    qdd_des_radps2: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Check and convert a batch's targets; raise :class:`InvalidInputError` saying what is wrong.

    Args:
        t_s: Strictly increasing time grid [s], ``t_s[0] >= 0``. # (T,)
        q_des_rad: Desired joint angles [rad] within the joint limits. # (B, T, 7) or (T, 7)
        qd_des_radps: Desired joint velocities [rad/s], or None for ``np.gradient(q, t)``.
        qdd_des_radps2: Desired joint accelerations [rad/s^2], or None for
            ``np.gradient(qd, t)``.
        post_swing_s: How long the last target is held after the grid [s].
        time_limit_s: The episode's time limit [s]; the swing must end before it.

    Returns float64 copies ``t (T,)``, ``q``, ``qd``, ``qdd`` (each (B, T, 7)).
    """
    t = np.asarray(t_s, dtype=float)
    q = np.asarray(q_des_rad, dtype=float)
    if t.ndim != 1 or t.shape[0] < 2:
        raise InvalidInputError(
            f"time grid t must be 1-D with at least 2 samples, got shape {t.shape}"
        )
    if q.ndim == 2:
        q = q[None]
    if q.ndim != 3 or q.shape[1:] != (t.shape[0], C.N_ARM_JOINTS):
        raise InvalidInputError(
            f"joint targets q must have shape (B, T, 7) or (T, 7) with T = len(t) = "
            f"{t.shape[0]}, got {np.shape(q_des_rad)}"
        )
    if q.shape[0] == 0:
        raise InvalidInputError("the batch is empty (B = 0)")
    if not np.all(np.isfinite(t)):
        raise InvalidInputError("time grid t contains NaN or inf")
    if not np.all(np.diff(t) > 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise InvalidInputError(
            f"time grid t must be strictly increasing; t[{k + 1}] = {t[k + 1]} <= t[{k}] = {t[k]}"
        )
    if t[0] < 0:
        raise InvalidInputError(f"time grid must start at t >= 0 s, got t[0] = {t[0]}")
    if t[-1] + post_swing_s >= time_limit_s:
        raise InvalidInputError(
            f"the swing lasts until t = {t[-1]:.3f} s; with post_swing_s it must end "
            f"before the time limit {time_limit_s} s"
        )
    if not np.all(np.isfinite(q)):
        raise InvalidInputError("joint targets q contain NaN or inf")
    lo, hi = C.JOINT_LOWER_RAD, C.JOINT_UPPER_RAD
    bad = (q < lo - 1e-9) | (q > hi + 1e-9)
    if bad.any():
        b, k, j = (int(x[0]) for x in np.nonzero(bad))
        raise InvalidInputError(
            f"joint target outside its limits: episode {b}, sample {k}, joint "
            f"{C.ARM_JOINTS[j]} = {q[b, k, j]:.4f} rad, allowed [{lo[j]}, {hi[j]}] rad"
        )
    qd = _derivative(qd_des_radps, q, t, "velocities qd")
    qdd = _derivative(qdd_des_radps2, qd, t, "accelerations qdd")
    return t, q, qd, qdd


def _derivative(given: np.ndarray | None, of: np.ndarray, t: np.ndarray, name: str) -> np.ndarray:
    """``given`` checked against the shape of ``of`` (B, T, 7), or ``np.gradient(of, t)``."""
    if given is None:
        return np.gradient(of, t, axis=1)
    out = np.asarray(given, dtype=float)
    if out.ndim == 2:
        out = out[None]
    if out.shape != of.shape:
        raise InvalidInputError(
            f"desired {name} must have the shape of q {of.shape}, got {np.shape(given)}"
        )
    if not np.all(np.isfinite(out)):
        raise InvalidInputError(f"desired {name} contain NaN or inf")
    return out


def control_warnings(ctrl: np.ndarray) -> list[list[str]]:
    """Per episode, a warning if any of its controls (B, n, nu) is beyond ``mujoco.mjMAXVAL`` or
    not finite (MuJoCo would zero it), else none."""
    bad = ~np.all(np.isfinite(ctrl) & (np.abs(ctrl) < mujoco.mjMAXVAL), axis=(1, 2))
    msg = (
        f"servo control beyond {mujoco.mjMAXVAL:g} (MuJoCo mjWARN_BADCTRL: it zeroes it); "
        "desired velocities too large"
    )
    return [[msg] if b else [] for b in bad]


def servo_controls(
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    t_steps: np.ndarray,
    kv_over_kp: np.ndarray,
    *,
    ff_over_kp: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The servo controls (B, n, 7) at the physics steps ``t_steps`` (n,) [s], and the desired
    angles (B, n, 7) [rad] there, from targets ``q`` [rad], ``qd`` [rad/s] (B, T, 7) on the grid
    ``t`` (T,) [s], each servo's ``kv / kp`` (7,) [s] and the feed-forward torques over ``kp``
    ``ff_over_kp`` (B, T, 7) [rad] (None: none, the PD law).

    Step k applies ``u = q_des(t_k) + (kv/kp) qd_des(t_k) + tau_ff(t_k)/kp``, the targets linearly
    interpolated on the grid; before ``t[0]`` the first and after ``t[-1]`` the last target is
    held with zero desired velocity and feed-forward.
    """
    i, w = interp_weights(t, t_steps)
    w = w[None, :, None]
    q_k = (1 - w) * q[:, i] + w * q[:, i + 1]
    inside = ((t_steps >= t[0]) & (t_steps <= t[-1]))[None, :, None]
    u = q_k + kv_over_kp * np.where(inside, (1 - w) * qd[:, i] + w * qd[:, i + 1], 0.0)
    if ff_over_kp is not None:
        u += np.where(inside, (1 - w) * ff_over_kp[:, i] + w * ff_over_kp[:, i + 1], 0.0)
    return u, q_k


def interp_weights(t_grid: np.ndarray, t_query: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices i and weights w such that f(t_query) = (1 - w) f[i] + w f[i + 1] (clamped)."""
    i = np.clip(np.searchsorted(t_grid, t_query, side="right") - 1, 0, len(t_grid) - 2)
    return i, np.clip((t_query - t_grid[i]) / (t_grid[i + 1] - t_grid[i]), 0.0, 1.0)
