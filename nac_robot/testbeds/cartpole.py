"""The cart-pole of Section 4.1, integrated faithfully, with the paper's constants and reset rule.

Equations of motion as printed in the paper, with ``phi`` the pole angle from upright::

    m l xdd cos(phi) + m l^2 phidd - m g l sin(phi) = 0
    (m + mc) xdd + m l phidd cos(phi) - m l phid^2 sin(phi) = F

``l = 0.75 m``, ``m = 0.15 kg``, ``mc = 1.0 kg``, ``g = 9.81 m/s^2``. Sampled at ``h = 1/60 s``: the
force ``u = F`` [N] is held constant over each sample (zero-order hold) and the equations are
integrated with classical Runge-Kutta (RK4, :data:`SUBSTEPS` sub-steps per sample).

**Sign convention.** With the equations exactly as printed and the policy mean ``u = K x``, the
Riccati gain of the linearised system is ``[5.77, 11.22, +82.24, +21.34]``; the paper reports ``K ~
[5.71, 11.3, -82.1, -21.6]``. The magnitudes agree (within 1.2 %, see
:mod:`nac_robot.testbeds.linear_quadratic` for the discretisation and discount) and the theta-gains
have the opposite sign, so the paper's state measures the angle the other way. We adopt the paper's
convention: the state is ``x = [x, xdot, theta, thetadot]`` with ``theta = -phi`` (positive when the
pole leans towards -x), i.e. the integrated equations are::

    xdd    = (F + m g sin(theta) cos(theta) - m l thetad^2 sin(theta)) / (mc + m sin(theta)^2)
    thetadd = (g sin(theta) + xdd cos(theta)) / l

Reward ``r = -(x^T Q x + R u^2)``, ``Q = diag(1.25, 1, 12, 0.25)``, ``R = 0.01``. If the pole leaves
``|theta| <= pi/6 rad`` or the cart ``|x| <= 1.5 m``, the state is reset to a fresh draw from the
start-state distribution (:meth:`CartPole.step_with_reset`). We read the reset as a restart of data
collection: the objective is the discounted return of the dynamics from the start-state
distribution, and the transition that left the region is kept with the state it actually reached
(otherwise, with negative rewards, failing would be rewarded by the teleport to a calm state). The
paper does not give the start-state distribution; ours is Gaussian with std ``[0.02 m, 0.02 m/s,
0.01 rad, 0.01 rad/s]`` (:data:`START_STD`), redrawn until inside the admissible region.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.testbeds.linear_quadratic import LinearQuadraticTask, zoh_discretise

POLE_LENGTH = 0.75  # l [m]
POLE_MASS = 0.15  # m [kg]
CART_MASS = 1.0  # mc [kg]
GRAVITY = 9.81  # g [m/s^2]
DT = 1.0 / 60.0  # sample time h [s]
Q_DIAG = (1.25, 1.0, 12.0, 0.25)
R_COST = 0.01
GAMMA = 0.99  # discount that reproduces the paper's K (see linear_quadratic)
THETA_LIMIT = np.pi / 6  # [rad]
X_LIMIT = 1.5  # [m]
START_STD = (0.02, 0.02, 0.01, 0.01)  # [m, m/s, rad, rad/s]
SUBSTEPS = 4  # RK4 sub-steps per sample
#: The paper's reported optimum (Section 4.1), state order [x, xdot, theta, thetadot].
PAPER_K = (5.71, 11.3, -82.1, -21.6)


@dataclass(frozen=True)
class CartPole:
    """Cart-pole dynamics, reward and reset rule, batched over the leading axes of (..., 4)."""

    l: float = POLE_LENGTH
    m: float = POLE_MASS
    mc: float = CART_MASS
    g: float = GRAVITY
    dt: float = DT
    gamma: float = GAMMA
    substeps: int = SUBSTEPS
    theta_limit: float = THETA_LIMIT
    x_limit: float = X_LIMIT
    start_std: tuple[float, float, float, float] = START_STD

    def __post_init__(self) -> None:
        for name in ("l", "m", "mc", "g", "dt", "theta_limit", "x_limit"):
            if not getattr(self, name) > 0:
                raise InvalidInputError(f"cart-pole {name} must be > 0, got {getattr(self, name)}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise InvalidInputError(f"substeps must be a positive integer, got {self.substeps}")

    @property
    def Q(self) -> np.ndarray:
        return np.diag(Q_DIAG)

    @property
    def R(self) -> float:
        return R_COST

    def derivatives(self, state: np.ndarray, force: np.ndarray) -> np.ndarray:
        """``d/dt [x, xd, theta, thetad]`` (..., 4) for force (...) [N]."""
        x_d, th, th_d = state[..., 1], state[..., 2], state[..., 3]
        s, c = np.sin(th), np.cos(th)
        x_dd = (force + self.m * self.g * s * c - self.m * self.l * th_d**2 * s) / (
            self.mc + self.m * s**2
        )
        th_dd = (self.g * s + x_dd * c) / self.l
        return np.stack([x_d, x_dd, th_d, th_dd], axis=-1)

    def step(self, state: np.ndarray, force: np.ndarray) -> np.ndarray:
        """One sample ``h``: RK4 with the force held constant (zero-order hold)."""
        state = np.asarray(state, dtype=float)
        force = np.asarray(force, dtype=float)
        if state.shape[-1:] != (4,) or force.shape != state.shape[:-1]:
            raise InvalidInputError(
                f"state must be (..., 4) and force (...); got {state.shape} and {force.shape}"
            )
        h = self.dt / self.substeps
        y = state
        for _ in range(self.substeps):
            k1 = self.derivatives(y, force)
            k2 = self.derivatives(y + 0.5 * h * k1, force)
            k3 = self.derivatives(y + 0.5 * h * k2, force)
            k4 = self.derivatives(y + h * k3, force)
            y = y + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        return y

    def energy(self, state: np.ndarray) -> np.ndarray:
        """Total mechanical energy [J] (kinetic + potential, pole as point mass), (...)."""
        x_d, th, th_d = state[..., 1], state[..., 2], state[..., 3]
        # pole tip: p = (x - l sin(theta), l cos(theta)) in the paper's sign convention
        vx = x_d - self.l * np.cos(th) * th_d
        vy = -self.l * np.sin(th) * th_d
        return (
            0.5 * self.mc * x_d**2
            + 0.5 * self.m * (vx**2 + vy**2)
            + self.m * self.g * self.l * np.cos(th)
        )

    def reward(self, state: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``r = -(x^T Q x + R u^2)``, (...)."""
        q = np.asarray(Q_DIAG)
        return -(np.sum(q * state**2, axis=-1) + R_COST * np.asarray(u) ** 2)

    def out_of_bounds(self, state: np.ndarray) -> np.ndarray:
        """``True`` where ``|theta| > pi/6`` or ``|x| > 1.5 m``, (...)."""
        return (np.abs(state[..., 2]) > self.theta_limit) | (np.abs(state[..., 0]) > self.x_limit)

    def sample_start(self, rng: np.random.Generator, shape: tuple[int, ...] | int) -> np.ndarray:
        """Start states (*shape, 4): Gaussian with std :data:`START_STD`, inside the region."""
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        std = np.asarray(self.start_std)
        x = rng.standard_normal((*shape, 4)) * std
        bad = self.out_of_bounds(x)
        while np.any(bad):
            x[bad] = rng.standard_normal((int(bad.sum()), 4)) * std
            bad = self.out_of_bounds(x)
        return x

    def step_with_reset(
        self,
        state: np.ndarray,
        u: np.ndarray,
        rng: np.random.Generator,
        force_reset: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One sample with the Section 4.1 reset rule.

        Returns ``(reward (...), reached (..., 4), next_state (..., 4), reset (...) bool)``:
        ``reached`` is the integrated state at ``t + h``; where it leaves the admissible region (or
        ``force_reset`` is set, e.g. an episode time limit) ``next_state`` is a fresh start state
        and ``reset`` is ``True``.  A learner uses ``(state, u, reward, reached)`` as the
        transition: the reset is a restart of data collection, not part of the dynamics.
        """
        r = self.reward(state, u)
        reached = self.step(state, u)
        reset = self.out_of_bounds(reached) | ~np.all(np.isfinite(reached), axis=-1)
        if force_reset is not None:
            reset = reset | np.asarray(force_reset, dtype=bool)
        nxt = reached
        if np.any(reset):
            nxt = reached.copy()
            nxt[reset] = self.sample_start(rng, int(reset.sum()))
        return r, reached, nxt, reset

    def linear_continuous(self) -> tuple[np.ndarray, np.ndarray]:
        """``Ac`` (4, 4), ``Bc`` (4,) of the dynamics linearised about upright rest."""
        m, mc, g, l = self.m, self.mc, self.g, self.l
        Ac = np.array(
            [[0, 1, 0, 0], [0, 0, m * g / mc, 0], [0, 0, 0, 1], [0, 0, g * (1 + m / mc) / l, 0]],
            dtype=float,
        )
        Bc = np.array([0.0, 1.0 / mc, 0.0, 1.0 / (mc * l)])
        return Ac, Bc

    def linearised(self) -> LinearQuadraticTask:
        """The linearised, ZOH-discretised, discounted LQ task (same Q, R, gamma, start moments)."""
        A, B = zoh_discretise(*self.linear_continuous(), self.dt)
        x0_cov = np.diag(np.asarray(self.start_std) ** 2)
        return LinearQuadraticTask(A, B, self.Q, self.R, self.gamma, np.zeros(4), x0_cov)

    def riccati_gain(self) -> np.ndarray:
        """Optimal gain ``K*`` (4,) of the linearised task, state order [x, xd, theta, thetad]."""
        return self.linearised().riccati_gain()
