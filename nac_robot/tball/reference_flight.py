"""An independent reference for the ball's free flight: one ball at a time, plain floats, scipy.

Written apart from ``nac_robot.tball.aerodynamics`` and ``free_flight`` on purpose, so that the
tests of the flight and the world's figures (``experiments/world_figures.py``) check the batch
integrator against something other than itself: the published relations are typed in again here
from the papers (nothing is read from ``BaseballAero``), the spin parameter comes from the
projection of the spin on the plane normal to the velocity (not from ``|omega x v|``), the lift
direction is normalised explicitly, and ``solve_ivp`` (DOP853, rtol 1e-11) with a terminal ground
event replaces the fixed-step Runge-Kutta 4 and its Hermite landing search.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from nac_robot.tball import constants as C

BALL_MASS_KG = 0.145
BALL_RADIUS_M = 0.0366
AIR_DENSITY = 1.2
GRAVITY = 9.81


def sawicki_lift(s: float) -> float:
    """Sawicki, Hubbard & Stronge (2003): C_L = 1.5 S (S <= 0.1), 0.09 + 0.6 S above."""
    return 1.5 * s if s <= 0.1 else 0.09 + 0.6 * s


def nathan_drag(spin_radps: float) -> float:
    """Nathan's batted-ball fit: C_D = 0.3008 + 0.0292 x (spin in thousands of rpm)."""
    rpm = spin_radps * 60.0 / (2.0 * math.pi)
    return 0.3008 + 0.0292 * rpm / 1000.0


@dataclass(frozen=True)
class ReferenceModel:
    """The published relations the reference flies: lift C_L(S), drag C_D(|omega| [rad/s]) and
    the spin's decay time [s] at the reference speed [m/s]."""

    lift: Callable[[float], float] = sawicki_lift
    drag: Callable[[float], float] = nathan_drag
    spin_decay_time_s: float = 30.0  # at 100 mph
    reference_speed_mps: float = 100.0 * 1609.344 / 3600.0


VACUUM = ReferenceModel(lift=lambda s: 0.0, drag=lambda w: 0.0, spin_decay_time_s=math.inf)
"""Gravity alone."""


def rhs(t: float, y: list[float], model: ReferenceModel) -> list[float]:
    """d/dt of the state (position, velocity, spin) (9,) of one ball in the air."""
    x, yy, z, vx, vy, vz, wx, wy, wz = y
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    spin = math.sqrt(wx * wx + wy * wy + wz * wz)
    area = math.pi * BALL_RADIUS_M**2
    q_over_m = 0.5 * AIR_DENSITY * area * speed * speed / BALL_MASS_KG  # (1/2 rho A v^2) / m
    ax = ay = 0.0
    az = -GRAVITY
    if speed > 0.0:
        ux, uy, uz = vx / speed, vy / speed, vz / speed
        cd = model.drag(spin)
        ax -= q_over_m * cd * ux
        ay -= q_over_m * cd * uy
        az -= q_over_m * cd * uz
        along = wx * ux + wy * uy + wz * uz
        px, py, pz = wx - along * ux, wy - along * uy, wz - along * uz  # spin normal to v
        perp = math.sqrt(px * px + py * py + pz * pz)
        if perp > 0.0:
            s = BALL_RADIUS_M * perp / speed
            nx, ny, nz = py * uz - pz * uy, pz * ux - px * uz, px * uy - py * ux
            n = math.sqrt(nx * nx + ny * ny + nz * nz)
            cl = model.lift(s)
            ax += q_over_m * cl * nx / n
            ay += q_over_m * cl * ny / n
            az += q_over_m * cl * nz / n
    decay = -speed / (model.spin_decay_time_s * model.reference_speed_mps)
    return [vx, vy, vz, ax, ay, az, decay * wx, decay * wy, decay * wz]


def _ground(t: float, y: list[float], model: ReferenceModel) -> float:
    return y[2] - BALL_RADIUS_M


_ground.terminal, _ground.direction = True, -1  # type: ignore[attr-defined]


def reference_flight(
    p0: Iterable[float],
    v0: Iterable[float],
    w0: Iterable[float],
    model: ReferenceModel = ReferenceModel(),
    t_max: float = 30.0,
) -> tuple[float, np.ndarray, Any]:
    """(landing time [s], landing state (9,): position, velocity, spin, and scipy's dense
    solution) of one ball launched at ``p0`` [m] with ``v0`` [m/s] and spin ``w0`` [rad/s]."""
    y0 = [*map(float, p0), *map(float, v0), *map(float, w0)]
    sol = solve_ivp(
        rhs,
        (0.0, t_max),
        y0,
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        events=_ground,
        dense_output=True,
        args=(model,),
    )
    if not sol.t_events[0].size:
        return math.nan, np.full(9, np.nan), sol
    return float(sol.t_events[0][0]), np.asarray(sol.y_events[0][0]), sol


def random_launches(
    n: int, seed: int, height_m: float = 0.8
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, 3) positions, velocities, spins over the batted-ball range the flight must cover.

    Speeds 10-40 m/s, launch angles -10..60 deg, azimuths -60..60 deg, spins 0-400 rad/s about
    uniformly random axes (backspin, topspin, sidespin and gyro components alike).
    """
    rng = np.random.default_rng(seed)
    speed = rng.uniform(10.0, 40.0, n)
    elev = np.radians(rng.uniform(-10.0, 60.0, n))
    azim = np.radians(rng.uniform(-60.0, 60.0, n))
    vel = speed[:, None] * np.stack(
        [np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)], axis=1
    )
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    spin = axis * rng.uniform(0.0, 400.0, n)[:, None]
    return np.tile([0.0, 0.0, height_m], (n, 1)), vel, spin


def launch(
    speed: float,
    elev_deg: float,
    azim_deg: float = 0.0,
    *,
    backspin: float = 0.0,
    sidespin: float = 0.0,
    height_m: float = 0.8,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One launch as (1, 3) arrays; backspin > 0 lifts, sidespin > 0 curves towards +y."""
    e, a = math.radians(elev_deg), math.radians(azim_deg)
    v = speed * np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    horizontal_left = np.array([-math.sin(a), math.cos(a), 0.0])  # +y rotated by the azimuth
    w = -backspin * horizontal_left + sidespin * np.array([0.0, 0.0, 1.0])
    return np.array([[0.0, 0.0, height_m]]), v[None, :], w[None, :]


def corner_launches() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(9, 3) positions, velocities, spins at the corners of the batted-ball range: the slowest
    and fastest launches, steep and low, strong backspin, topspin and sidespin."""
    cases = [
        launch(10.0, -10.0),
        launch(10.0, 60.0, backspin=400.0),
        launch(40.0, 60.0, backspin=400.0),
        launch(40.0, 30.0),
        launch(40.0, 25.0, backspin=-400.0),  # topspin
        launch(40.0, 20.0, 60.0, sidespin=400.0),
        launch(40.0, 20.0, -60.0, sidespin=-400.0),
        launch(35.0, 30.0, backspin=250.0),
        launch(25.0, 45.0, -30.0, backspin=150.0, sidespin=-150.0),
    ]
    p, v, w = (np.concatenate(parts) for parts in zip(*cases, strict=True))
    return p, v, w


def launch_errors(outcomes: Iterable[Any]) -> np.ndarray:
    """Every landed free (``"ode"``) flight of ``outcomes`` (``SwingOutcome``) flown again from its
    recorded launch state by the reference: per flight (n, 2), the carry's deviation from the
    distance it scores (from its carry if foul) over ``max(scored, 1 m)``, and the flight time's
    relative deviation from the reference's."""
    rows = []
    for o in outcomes:
        if o.flight_model != "ode" or not o.landed:
            continue
        t, y, _sol = reference_flight(
            o.launch_position_m, o.launch_velocity_mps, o.launch_spin_radps
        )
        carry = math.hypot(y[0] - C.TEE_POSITION_M[0], y[1] - C.TEE_POSITION_M[1])
        scored = o.distance_m if o.fair else o.carry_m
        rows.append((abs(carry - scored) / max(scored, 1.0), abs(o.flight_time_s - t) / t))
    return np.array(rows).reshape(-1, 2)
