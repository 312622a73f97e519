r"""Imitation by supervised learning: a DMP fitted to a demonstrated path (paper Sec. 4.2).

Start and goal are the path's first and last samples, the duration is the path's. Solving the
transformation system for the forcing term gives, per sample,

.. math::

    f_{\text{target}}(x_t) = \frac{\tau^2\ddot y_t - \alpha_z(\beta_z(g-y_t)
    - \tau\dot y_t)}{\alpha_z\beta_z} + (g - y_0)x_t ,

and per DOF :math:`w = \arg\min \tfrac1T\|\Phi w - f_\text{target}\|^2 + \lambda\|w\|^2` with
:math:`\Phi = \texttt{basis}(x)` and :math:`\lambda` the relative ridge (relative to the mean
squared feature, so it does not depend on T).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.interpolate import CubicSpline

from nac_robot.errors import ConfigError, InvalidInputError
from nac_robot.primitives.basis import derivatives, phase_closed_form
from nac_robot.primitives.dmp import DMP


@dataclass(frozen=True)
class FitSettings:
    """How :func:`fit_dmp` fits a primitive; the gains are those of :class:`DMP`."""

    dt_s: float | None = None
    """Integration step of the fitted DMP [s]; None: the demonstration's sample spacing."""
    regularisation: float = 1e-6
    """Relative ridge :math:`\\lambda >= 0` of the least-squares fit of the weights."""
    alpha_z: float = 25.0
    """Spring damping gain [1]."""
    beta_z: float | None = None
    """Spring stiffness ratio [1]; None: ``alpha_z / 4`` (critically damped)."""
    alpha_x: float | None = None
    """Phase decay [1]; None: ``ln 100``."""
    learn_goal: bool = False
    """Whether the goals are part of the fitted primitive's flat parameter vector."""
    derivative_window: int | None = None
    """Samples per Savitzky-Golay window (odd) for estimated derivatives; None: about 2 %."""


def _checked_path(t_s: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``t (T,)`` and ``q (T, D)`` as float arrays; InvalidInputError naming a bad sample."""
    t = np.asarray(t_s, dtype=float)
    y = np.asarray(q, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if t.ndim != 1 or y.ndim != 2 or y.shape[0] != t.shape[0]:
        raise InvalidInputError(
            f"t_s must be (T,) and q (T, D) with the same T, got {t.shape} and {np.shape(q)}"
        )
    if t.shape[0] < 5:
        raise InvalidInputError(f"a demonstration needs at least 5 samples, got {t.shape[0]}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        bad = int(np.argmax(~(np.isfinite(t) & np.all(np.isfinite(y), axis=1))))
        raise InvalidInputError(f"demonstration has a NaN or inf value at sample {bad}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0)) + 1
        raise InvalidInputError(f"t_s must be strictly increasing; sample {bad} is not")
    return t, y


def fit_dmp(
    t_s: np.ndarray,
    q: np.ndarray,
    n_basis: int,
    *,
    qd: np.ndarray | None = None,
    qdd: np.ndarray | None = None,
    settings: FitSettings | None = None,
) -> DMP:
    """Fit a DMP to a demonstration by regularised least squares on the forcing term.

    Start and goal of the fitted primitive are the path's ends, its duration the path's.

    Args:
        t_s: (T,) strictly increasing time [s]; resampled (cubic spline) to a uniform grid if its
            spacing varies by more than 0.1 %.
        q: (T, D) or (T,) positions [rad].
        qd: (T, D) velocities [rad/s] if known; otherwise Savitzky-Golay derivatives of ``q``
            (:func:`~nac_robot.primitives.basis.derivatives`).
        qdd: (T, D) accelerations [rad/s^2] if known, likewise.
        settings: step, ridge, gains and derivative window (defaults: :class:`FitSettings`).
    """
    s = settings if settings is not None else FitSettings()
    t, y = _checked_path(t_s, q)
    steps = np.diff(t)
    if s.regularisation < 0 or not np.isfinite(s.regularisation):
        raise ConfigError(f"regularisation must be >= 0, got {s.regularisation}")
    t = t - t[0]
    tau = float(t[-1])
    mean_step = tau / (t.shape[0] - 1)
    uniform = np.max(np.abs(steps - mean_step)) <= 1e-3 * mean_step
    yd = None if qd is None else np.asarray(qd, dtype=float).reshape(y.shape)
    ydd = None if qdd is None else np.asarray(qdd, dtype=float).reshape(y.shape)
    if not uniform:
        t_u = np.linspace(0.0, tau, t.shape[0])
        y = CubicSpline(t, y, axis=0)(t_u)
        yd = None if yd is None else CubicSpline(t, yd, axis=0)(t_u)
        ydd = None if ydd is None else CubicSpline(t, ydd, axis=0)(t_u)
        t = t_u
    if yd is None or ydd is None:
        sg_qd, sg_qdd = derivatives(t, y, s.derivative_window)
        yd = sg_qd if yd is None else yd
        ydd = sg_qdd if ydd is None else ydd
    assert yd is not None and ydd is not None
    dmp = DMP(
        n_dofs=y.shape[1],
        n_basis=n_basis,
        duration_s=tau,
        dt_s=mean_step if s.dt_s is None else s.dt_s,
        alpha_z=s.alpha_z,
        beta_z=s.beta_z,
        alpha_x=s.alpha_x,
        start=y[0],
        goal=y[-1],
        learn_goal=s.learn_goal,
    )
    assert dmp.beta_z is not None and dmp.alpha_x is not None
    kp = dmp.alpha_z * dmp.beta_z
    x = phase_closed_form(t, tau, dmp.alpha_x)
    g, y0 = y[-1], y[0]
    f_target = (tau**2 * ydd - dmp.alpha_z * (dmp.beta_z * (g - y) - tau * yd)) / kp
    f_target = f_target + (g - y0) * x[:, None]  # (T, D)
    phi = dmp.basis(x)  # (T, nb)
    gram = phi.T @ phi / t.shape[0]
    lam = s.regularisation * max(float(np.trace(gram)) / n_basis, 1e-300)
    w = np.linalg.solve(gram + lam * np.eye(n_basis), phi.T @ f_target / t.shape[0]).T
    return dmp.replace(weights=w)


class PrimitiveFit(NamedTuple):
    """A DMP fitted to joint paths (the swing's: its IK paths), its rollout and the fit error."""

    dmp: DMP  # the fitted primitive (D DOFs, one shared phase)
    t_s: np.ndarray  # (K,) rollout times [s], from 0 in steps of dmp.dt_s
    q_rad: np.ndarray  # (K, D) rollout joint angles [rad]
    qd_radps: np.ndarray  # (K, D) rollout joint velocities [rad/s]
    rmse_rad: np.ndarray  # (D,) RMS of (rollout - path) per joint over the rollout times [rad]
    motion_range_rad: np.ndarray  # (D,) range (max - min) of each joint along the path [rad]


def fit_primitive(
    t_s: np.ndarray,
    q_rad: np.ndarray,
    n_basis: int,
    *,
    dt_s: float = 0.002,
    regularisation: float = 1e-6,
) -> PrimitiveFit:
    """Fit joint paths ``q_rad`` (T, D) [rad] at times ``t_s`` (T,) [s] into one DMP (Eq. 13).

    The supervised first step of imitation learning (Sec. 4.2), by :func:`fit_dmp` with
    integration step ``dt_s`` [s]; the rollout is compared with the path linearly interpolated to
    the rollout's times.
    """
    t = np.asarray(t_s, dtype=float) - float(t_s[0])
    q = np.asarray(q_rad, dtype=float)
    dmp = fit_dmp(t, q, n_basis, settings=FitSettings(dt_s=dt_s, regularisation=regularisation))
    r = dmp.rollout()
    q_ref = np.stack([np.interp(r.t_s, t, q[:, j]) for j in range(q.shape[1])], axis=1)
    rmse = np.sqrt(np.mean((r.q[0] - q_ref) ** 2, axis=0))
    return PrimitiveFit(dmp, r.t_s, r.q[0], r.qd[0], rmse, np.ptp(q, axis=0))
