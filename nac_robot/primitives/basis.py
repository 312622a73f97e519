r"""The DMP's phase and basis functions, and derivatives of a sampled path (plain numpy/scipy).

Basis centres :math:`c_i = \exp(-\alpha_x\, i/(n-1))` are equally spaced in time over
:math:`[0, \tau]`; widths :math:`h_i = 4\ln 2/(c_{i}-c_{i+1})^2` make neighbours cross at half
height.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import savgol_filter

from nac_robot.errors import InvalidInputError

DEFAULT_ALPHA_X = math.log(100.0)
"""Phase decay of a DMP by default: alpha_x = ln(100), so the phase reaches 0.01 at ``t = tau``."""


def phase_closed_form(t_s: np.ndarray, duration_s: float, alpha_x: float) -> np.ndarray:
    """Phase :math:`x(t) = \\exp(-\\alpha_x t/\\tau)` (K,) at times ``t_s`` (K,) [s].

    The solution of the canonical system :math:`\\tau\\dot x = -\\alpha_x x`, :math:`x(0) = 1`.
    """
    return np.exp(-alpha_x * np.asarray(t_s, dtype=float) / duration_s)


def basis_centres_widths(n_basis: int, alpha_x: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``c`` (n_basis,), equally spaced in time, and widths ``h`` (n_basis,)."""
    if n_basis == 1:
        return np.array([math.exp(-0.5 * alpha_x)]), np.array([1.0])
    c = np.exp(-alpha_x * np.linspace(0.0, 1.0, n_basis))
    d = np.abs(np.diff(c))
    d = np.append(d, d[-1])
    h = 4.0 * math.log(2.0) / d**2
    return c, h


def derivatives(
    t_s: np.ndarray, q: np.ndarray, window: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration of a uniformly sampled trajectory (Savitzky-Golay derivatives).

    ``t_s``: (T,) uniform time [s]; ``q``: (T, D) [rad]. Returns ``qd`` (T, D) [rad/s] and ``qdd``
    (T, D) [rad/s^2]. A cubic is fitted by least squares in a sliding window of ``window`` samples
    (odd, default about 2% of the samples, at least 7) and differentiated: exact for cubics, robust
    to measurement noise, and well defined at the ends (the end windows are fitted, not padded).
    """
    n = q.shape[0]
    dt = float(t_s[1] - t_s[0])
    if window is None:
        window = max(7, int(round(0.02 * n)) | 1)
    if window % 2 == 0 or window < 5:
        raise InvalidInputError(f"derivative window must be odd and >= 5 samples, got {window}")
    window = min(window, n if n % 2 == 1 else n - 1)
    if window < 5:
        raise InvalidInputError(f"a demonstration needs at least 5 samples, got {n}")
    qd = savgol_filter(q, window, 3, deriv=1, delta=dt, axis=0, mode="interp")
    qdd = savgol_filter(q, window, 3, deriv=2, delta=dt, axis=0, mode="interp")
    return qd, qdd
