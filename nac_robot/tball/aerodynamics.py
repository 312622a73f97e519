r"""Aerodynamics of a spinning baseball in free flight: drag, Magnus lift and spin decay.

World frame: z up, gravity ``-g`` along z. The ball is a point mass with a spin vector; the air is
at rest. With ``K = rho A / (2 m)`` (``A = pi r^2``) the equations of motion are

.. math::

    \dot{\mathbf p} = \mathbf v, \qquad
    \dot{\mathbf v} = -g\,\hat{\mathbf z} - K C_D |\mathbf v|\,\mathbf v
        + K C_L(S)\,|\mathbf v|^2\,
          \frac{\boldsymbol\omega\times\mathbf v}{|\boldsymbol\omega\times\mathbf v|}, \qquad
    \dot{\boldsymbol\omega} = -\frac{|\mathbf v|}{\tau\, v_{\mathrm{ref}}}\,\boldsymbol\omega

i.e. drag ``F_D = -1/2 rho A C_D |v| v`` and Magnus lift ``F_L = 1/2 rho A C_L |v|^2 n`` with
``n`` the unit vector along ``omega x v``: Nathan's form ([6] Eqs. 1-3).

**Spin parameter.** ``S = r |omega_perp| / |v| = r |omega x v| / |v|^2`` with ``omega_perp`` the
component of the spin perpendicular to the velocity: only that "active" spin deflects the ball,
a spin component along ``v`` (gyro spin) does not [5].

**Lift coefficient** (Sawicki, Hubbard & Stronge [1], the bilinear fit of the measured data):

.. math:: C_L = 1.5\,S \ (S \le 0.1), \qquad C_L = 0.09 + 0.6\,S \ (S > 0.1)

i.e. ``C_L = min(1.5 S, 0.09 + 0.6 S)``. Nathan [2] measured ``C_L`` for ``S = 0.09-0.60`` at
50-110 mph, not strongly speed-dependent at fixed ``S``, and compares his data with this
relation; above ``S ~ 0.6`` (a slow ball with strong spin) it is an extrapolation.

**Drag coefficient** (Nathan's batted-ball trajectory calculator [3], fitted to 2015 Statcast
batted-ball data): ``C_D = 0.3008 + 0.0292 |omega| / (1000 rpm)``, independent of speed. Sawicki
et al. [1] use a speed-dependent drag with a drag crisis; the Statcast fit, made on major-league
batted balls, needs none and adds a spin term instead. For the slowest balls here (10-25 m/s,
slower than most balls in those data) it is an extrapolation: drag-crisis curves of non-spinning
balls give a larger ``C_D`` there (up to ~0.55).

**Spin decay** (Nathan [3], after the torque model of Adair [4]): at a rate proportional to the
speed, ``omega(t) = omega_0 exp(-t |v| / (tau v_ref))`` at constant speed, ``tau = 30 s`` at
``v_ref = 100 mph``, about the spin's own axis (the torque is taken along ``-omega``).

References:
    [1] G. S. Sawicki, M. Hubbard, W. J. Stronge, "How to hit home runs: Optimum baseball bat
        swing parameters for maximum range trajectories", Am. J. Phys. 71, 1152-1162 (2003).
    [2] A. M. Nathan, "The effect of spin on the flight of a baseball", Am. J. Phys. 76, 119-124
        (2008).
    [3] A. M. Nathan, Baseball trajectory calculator (batted balls, parameters fitted to 2015
        Statcast data), baseball.physics.illinois.edu; "Going deep on goin' deep", The Hardball
        Times (2016).
    [4] A. M. Nathan, "The effect of spin-down on the flight of a baseball" (2008); R. K. Adair,
        The Physics of Baseball.
    [5] C. Young, A. M. Nathan, "Studies of the active spin ratio", Baseball Prospectus (2020).
    [6] A. M. Nathan, "Determining the 3D spin axis from TrackMan data" (2015).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.tball import constants as C

MPH_TO_MPS = 0.44704
"""One mile per hour in [m/s]."""
KRPM_TO_RADPS = 1000.0 * 2.0 * math.pi / 60.0
"""One thousand revolutions per minute in [rad/s]."""


def _squared_norms(x: np.ndarray) -> np.ndarray:
    """Squared norms of the columns of ``x`` (3, B), element by element: each ball's value is
    then bit for bit the same whatever the batch's size (a reduction's vectorised paths are not)."""
    return x[0] * x[0] + x[1] * x[1] + x[2] * x[2]


@dataclass(frozen=True)
class BaseballAero:
    """A baseball and the air it flies through; the defaults are the published model above.

    Lift: ``C_L(S) = min(lift_slope * S, lift_offset + lift_slope_high * S)``; drag:
    ``C_D = drag_coefficient_0 + drag_coefficient_per_krpm * |omega| / (1000 rpm)``; spin:
    ``d omega / dt = -|v| omega / (spin_decay_time_s * spin_decay_reference_speed_mps)``.
    """

    mass_kg: float = C.BALL_MASS_KG
    """Ball mass [kg] (regulation 5-5.25 oz)."""
    radius_m: float = C.BALL_RADIUS_M
    """Ball radius [m] (regulation 9-9.25 in circumference)."""
    air_density_kg_m3: float = C.AIR_DENSITY_KG_PER_M3
    """Air density [kg/m^3] (20 C, sea level)."""
    gravity_mps2: float = C.GRAVITY_MPS2
    """Gravitational acceleration [m/s^2], along -z."""
    lift_slope: float = 1.5
    """Slope of ``C_L(S)`` at small ``S`` [1] (Sawicki et al.)."""
    lift_offset: float = 0.09
    """Intercept of the high-``S`` line of ``C_L(S)`` [1]; ``math.inf`` makes lift linear."""
    lift_slope_high: float = 0.6
    """Slope of the high-``S`` line of ``C_L(S)`` [1]."""
    drag_coefficient_0: float = 0.3008
    """Drag coefficient of a ball without spin [3] (Nathan, Statcast fit)."""
    drag_coefficient_per_krpm: float = 0.0292
    """Increase of the drag coefficient per 1000 rpm of spin [3]."""
    spin_decay_time_s: float = 30.0
    """Spin decay time at the reference speed [s] [3]; ``math.inf`` keeps the spin constant."""
    spin_decay_reference_speed_mps: float = 100.0 * MPH_TO_MPS
    """Speed at which the spin decays with ``spin_decay_time_s`` [m/s] (100 mph) [3]."""

    def __post_init__(self) -> None:
        positive = ("mass_kg", "radius_m", "spin_decay_time_s", "spin_decay_reference_speed_mps")
        non_negative = (
            "air_density_kg_m3",
            "gravity_mps2",
            "lift_slope",
            "lift_offset",
            "lift_slope_high",
            "drag_coefficient_0",
            "drag_coefficient_per_krpm",
        )
        may_be_infinite = ("lift_offset", "spin_decay_time_s")
        for name in positive + non_negative:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InvalidInputError(f"BaseballAero.{name} must be a number, got {value!r}")
            if math.isnan(value) or (math.isinf(value) and name not in may_be_infinite):
                raise InvalidInputError(f"BaseballAero.{name} must be finite, got {value}")
            if name in positive and not value > 0:
                raise InvalidInputError(f"BaseballAero.{name} must be > 0, got {value}")
            if name in non_negative and value < 0:
                raise InvalidInputError(f"BaseballAero.{name} must be >= 0, got {value}")
        if self.lift_slope_high > self.lift_slope:
            raise InvalidInputError(
                "BaseballAero.lift_slope_high must not exceed lift_slope (C_L(S) is the minimum "
                f"of two lines through S >= 0), got {self.lift_slope_high} > {self.lift_slope}"
            )

    @classmethod
    def vacuum(cls, **overrides: float) -> BaseballAero:
        """The same ball without air forces (``C_D = C_L = 0``, constant spin): a projectile."""
        params: dict[str, float] = {
            "lift_slope": 0.0,
            "lift_offset": 0.0,
            "lift_slope_high": 0.0,
            "drag_coefficient_0": 0.0,
            "drag_coefficient_per_krpm": 0.0,
            "spin_decay_time_s": math.inf,
        }
        params.update(overrides)
        return cls(**params)

    @property
    def area_m2(self) -> float:
        """Cross-section ``pi r^2`` [m^2]."""
        return math.pi * self.radius_m**2

    @property
    def k_per_m(self) -> float:
        """``K = rho A / (2 m)`` [1/m]: aerodynamic acceleration per ``C |v|^2``."""
        return self.air_density_kg_m3 * self.area_m2 / (2.0 * self.mass_kg)

    @property
    def lift_break_spin_parameter(self) -> float:
        """Spin parameter where the two lines of ``C_L(S)`` meet (0.1 for [1]); inf if linear."""
        if self.lift_slope == self.lift_slope_high:
            return math.inf
        return self.lift_offset / (self.lift_slope - self.lift_slope_high)

    def lift_coefficient(self, spin_parameter: np.ndarray | float) -> np.ndarray:
        """``C_L(S)`` [-] for spin parameters ``S >= 0`` [-] of any shape."""
        s = _finite_array(spin_parameter, "spin_parameter")
        if np.any(s < 0):
            raise InvalidInputError("spin_parameter must be >= 0")
        with np.errstate(invalid="ignore"):  # inf * 0 when lift_offset is inf and slope 0
            high = self.lift_offset + self.lift_slope_high * s
        return np.fmin(self.lift_slope * s, high)

    def drag_coefficient(self, spin_rate_radps: np.ndarray | float) -> np.ndarray:
        """``C_D`` [-] for spin rates ``|omega| >= 0`` [rad/s] of any shape."""
        w = _finite_array(spin_rate_radps, "spin_rate_radps")
        if np.any(w < 0):
            raise InvalidInputError("spin_rate_radps must be >= 0")
        return self.drag_coefficient_0 + self.drag_coefficient_per_krpm * w / KRPM_TO_RADPS

    def spin_parameter(self, velocity_mps: np.ndarray, spin_radps: np.ndarray) -> np.ndarray:
        """``S = r |omega x v| / |v|^2`` [-], (B,), from velocities and spins (B, 3); 0 at rest."""
        v = _vectors(velocity_mps, "velocity_mps")
        w = _vectors(spin_radps, "spin_radps", len(v))
        c = np.cross(w, v)
        v2 = np.einsum("ij,ij->i", v, v)
        with np.errstate(invalid="ignore", divide="ignore"):
            s = self.radius_m * np.sqrt(np.einsum("ij,ij->i", c, c)) / v2
        return np.where(v2 > 0, s, 0.0)

    def acceleration(self, velocity_mps: np.ndarray, spin_radps: np.ndarray) -> np.ndarray:
        """Acceleration ``dv/dt`` [m/s^2], (B, 3), of balls with velocities and spins (B, 3)."""
        return self._derivative_rows(velocity_mps, spin_radps, 3)

    def spin_acceleration(self, velocity_mps: np.ndarray, spin_radps: np.ndarray) -> np.ndarray:
        """Rate of change of the spin ``d omega/dt`` [rad/s^2], (B, 3)."""
        return self._derivative_rows(velocity_mps, spin_radps, 6)

    def _derivative_rows(
        self, velocity_mps: np.ndarray, spin_radps: np.ndarray, row: int
    ) -> np.ndarray:
        v = _vectors(velocity_mps, "velocity_mps")
        w = _vectors(spin_radps, "spin_radps", len(v))
        state = np.concatenate([np.zeros_like(v), v, w], axis=1).T
        return self.derivative(state)[row : row + 3].T

    def derivative(self, state: np.ndarray) -> np.ndarray:
        """``d state / dt`` (9, B) of stacked states (9, B), rows ``x, y, z [m], vx, vy, vz [m/s],
        wx, wy, wz [rad/s]``: the integrator's right-hand side, without input checks.

        Written for few numpy operations per call (it dominates the flight cost);
        ``C_L/S = min(lift_slope, lift_slope_high + lift_offset / S)`` keeps the lift finite and
        smooth as ``omega x v -> 0``.
        """
        v = state[3:6]
        w = state[6:9]
        v2 = _squared_norms(v)
        speed = np.sqrt(v2)
        cross = w[_ROLL1] * v[_ROLL2] - w[_ROLL2] * v[_ROLL1]  # omega x v, (3, B)
        cross_norm = np.sqrt(_squared_norms(cross))
        k = self.k_per_m
        with np.errstate(invalid="ignore", divide="ignore"):
            # C_L / S; offset / S = offset v^2 / (r |omega x v|); fmin drops the NaN of 0/0.
            lift_per_s = np.fmin(
                self.lift_slope,
                self.lift_slope_high + (self.lift_offset / self.radius_m) * v2 / cross_norm,
            )
        cd = self.drag_coefficient_0 + (self.drag_coefficient_per_krpm / KRPM_TO_RADPS) * np.sqrt(
            _squared_norms(w)
        )
        acc = (-k * cd * speed) * v + (k * self.radius_m * lift_per_s) * cross
        acc[2] -= self.gravity_mps2
        spin_rate = (-1.0 / (self.spin_decay_time_s * self.spin_decay_reference_speed_mps)) * speed
        return np.concatenate([v, acc, spin_rate * w])


_ROLL1 = np.array([1, 2, 0])
_ROLL2 = np.array([2, 0, 1])


def _finite_array(value: np.ndarray | float, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be numeric, got {value!r}") from exc
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} must be finite")
    return arr


def _vectors(value: np.ndarray, name: str, rows: int | None = None) -> np.ndarray:
    arr = _finite_array(value, name)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidInputError(f"{name} must have shape (B, 3), got {arr.shape}")
    if rows is not None and len(arr) != rows:
        raise InvalidInputError(f"{name} must have {rows} rows like the velocities, got {len(arr)}")
    return arr
