r"""Discrete dynamic movement primitives (DMPs) with one shared phase, in plain numpy.

A DMP turns a small parameter vector theta (basis weights, optionally goals) into a smooth
point-to-point joint trajectory; the learners only ever see theta (Peters & Schaal 2008, Section
4.2, Eq. 13: :math:`\dot q_{d} = h(q_d, z, g, \tau, \theta)`).

Equations (per degree of freedom, all DOFs share the phase :math:`x`):

.. math::

    \tau \dot x &= -\alpha_x x                                   &\text{(canonical system)}\\
    \tau \dot z &= \alpha_z\big(\beta_z (g - y) - z\big)
                   - \alpha_z\beta_z (g - y_0)\,x + \alpha_z\beta_z f(x)
                                                                  &\text{(transformation system)}\\
    \tau \dot y &= z\\
    f(x) &= \frac{\sum_i \psi_i(x) w_i}{\sum_i \psi_i(x)}\,x,\qquad
    \psi_i(x) = \exp\!\big(-h_i (x - c_i)^2\big)                   &\text{(forcing term)}

with position :math:`y` [rad], scaled velocity :math:`z = \tau\dot y` [rad], start :math:`y_0`,
goal :math:`g` [rad], duration :math:`\tau` [s] and weights :math:`w_i` [rad].

Why this goal-term variant (Pastor et al. 2009; Hoffmann, Pastor, Park & Schaal, ICRA 2009)
rather than the form of Ijspeert et al. 2013, :math:`\tau\dot z = \alpha_z(\beta_z(g-y)-z) +
f(x)(g-y_0)`:

* **start equal to goal.** The 2013 form multiplies the forcing term by :math:`g - y_0`: a
  movement that ends where it began has no shape, and fitting it divides by zero. Here the forcing
  term is not scaled, so such movements fit and run.
* **goal moved towards (or past) the start.** In the 2013 form the whole shape shrinks with
  :math:`g - y_0` and is mirrored when the sign flips. Here a new goal changes the trajectory by
  exactly :math:`(g' - g)\,s(t)`, with :math:`s(t)` the monotone unit-step response of the
  critically damped spring (no mirroring, no blow-up; tested in ``tests/test_dmp.py``).
* **linear in theta.** The trajectory is affine in :math:`(w, g)` jointly, so a quadratic cost of
  the trajectory is an exact quadratic in theta: the Fig. 4 toy task has a least-squares optimum
  (:mod:`nac_robot.testbeds.motor_toy`). The 2013 form is bilinear in :math:`w` and :math:`g`.
* The term :math:`-\alpha_z\beta_z(g-y_0)x` cancels the spring's pull at the start, so the movement
  begins with zero acceleration and decays with the phase; as :math:`x\to 0` the system converges
  to the goal whatever the weights.

The price: a new goal does not rescale the demonstrated shape (it is added to it), which is what a
joint-space swing wants.

Integration is semi-implicit (symplectic) Euler at a fixed step :math:`\Delta t`,
:math:`\dot y_{k+1} = \dot y_k + \Delta t\,\ddot y_k`, :math:`y_{k+1} = y_k + \Delta t\,\dot
y_{k+1}`, with :math:`\ddot y_k = \mu_k + \epsilon_k` (the mean from the equations above, optional
exploration noise :math:`\epsilon_k` [rad/s^2]); the phase uses its exact discrete solution
:math:`x_k = \exp(-\alpha_x k\Delta t/\tau)`.

Parameter vector (what a learner sees): ``theta = [w.ravel(), g]`` with ``w`` of shape
``(n_dofs, n_basis)`` in DOF-major order, the goals appended only when ``learn_goal`` is true.
Basis functions: :mod:`nac_robot.primitives.basis`; fitting: :mod:`nac_robot.primitives.fitting`.

References:
    A. J. Ijspeert, J. Nakanishi, H. Hoffmann, P. Pastor, S. Schaal. Dynamical movement
    primitives: learning attractor models for motor behaviors. Neural Computation 25(2), 2013.
    P. Pastor, H. Hoffmann, T. Asfour, S. Schaal. Learning and generalization of motor skills by
    learning from demonstration. ICRA 2009.
    J. Peters, S. Schaal. Natural Actor-Critic. Neurocomputing 71, 2008 (Section 4.2, Eq. 13).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from nac_robot.errors import CheckpointError, ConfigError, InvalidInputError
from nac_robot.primitives.basis import DEFAULT_ALPHA_X, basis_centres_widths
from nac_robot.primitives.files import (
    arguments_digest,
    arguments_from_json,
    arguments_to_json,
    load_arguments,
    save_arguments,
)

#: Semi-implicit Euler is accurate while the spring's time constant is resolved; we require
#: ``alpha_z * dt / tau <= MAX_ALPHA_Z_DT_OVER_TAU`` (natural frequency times dt <= 0.5 rad).
MAX_ALPHA_Z_DT_OVER_TAU = 1.0


class DMPRollout(NamedTuple):
    """Integrated trajectories of a batch of B primitives (B = 1 for a single one).

    ``qdd[:, k]`` is the acceleration applied over ``[t_k, t_k+1)`` (mean plus noise) for
    ``k < K-1``; ``qdd[:, -1]`` is the noise-free acceleration at the final state.
    """

    t_s: np.ndarray  # (K,) time [s], t_s[0] = 0
    q: np.ndarray  # (B, K, D) position [rad]
    qd: np.ndarray  # (B, K, D) velocity [rad/s]
    qdd: np.ndarray  # (B, K, D) acceleration [rad/s^2]
    phase: np.ndarray  # (K,) canonical phase x, dimensionless, x[0] = 1


def _integrate(
    drive: np.ndarray,
    y0: np.ndarray,
    kp: float | np.ndarray,
    kd: float | np.ndarray,
    dt_s: float | np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Semi-implicit Euler of ``qdd = drive - kp q - kd qd`` from rest at ``y0`` (B, D), the drive
    time-major ``(K, B, D)``: ``q, qd, qdd`` (B, K, D). The gains and the step are scalars, or
    ``(B, 1)`` columns for rows of different primitives; each row's numbers are the same either
    way (element-wise operations)."""
    q = np.empty(drive.shape)
    qd = np.empty_like(q)
    qdd = np.empty_like(q)
    y = y0.copy()
    v = np.zeros_like(y)
    for k in range(drive.shape[0]):
        q[k] = y
        qd[k] = v
        a = qdd[k] = drive[k] - kp * y - kd * v
        v = v + dt_s * a
        y = y + dt_s * v
    q, qd, qdd = (np.ascontiguousarray(x.transpose(1, 0, 2)) for x in (q, qd, qdd))
    return q, qd, qdd


def rollout_together(
    dmps: Sequence[DMP], accel_noise: Sequence[np.ndarray | None] | None = None
) -> list[DMPRollout]:
    """Each of ``dmps`` with its own parameters (:meth:`DMP.rollout` with no arguments but its
    noise ``accel_noise[i]`` (N_i, D) or None), integrated in shared loops: primitives with the
    same number of steps and DOFs (e.g. one primitive at several time scales,
    :func:`~nac_robot.primitives.timing.timed_primitive`) step as rows of one batch, each with
    its own step and gains. Bit for bit the rollouts one by one, in a loop of about a B-th of
    their Python work."""
    noises = [None] * len(dmps) if accel_noise is None else list(accel_noise)
    if len(noises) != len(dmps):
        raise InvalidInputError(f"{len(dmps)} primitives but {len(noises)} noise arrays")
    prepared = [d._prepared(None, n) for d, n in zip(dmps, noises, strict=True)]
    out: dict[int, DMPRollout] = {}
    groups: dict[tuple[int, ...], list[int]] = {}  # drive's shape (K, 1, D) -> primitives
    for i, (_, _, drive, y0, _, _) in enumerate(prepared):
        if y0.shape[0] != 1:
            raise InvalidInputError(
                f"rollout_together integrates one rollout per primitive: accel_noise[{i}] must "
                f"have shape (N, D), got {np.asarray(noises[i]).shape}"
            )
        groups.setdefault(drive.shape, []).append(i)
    for rows in groups.values():
        drive = np.concatenate([prepared[i][2] for i in rows], axis=1)  # (K, B, D)
        y0 = np.concatenate([prepared[i][3] for i in rows])
        kp, kd, dt = (
            np.array([[prepared[i][4]] for i in rows]),
            np.array([[prepared[i][5]] for i in rows]),
            np.array([[dmps[i].dt_s] for i in rows]),
        )
        q, qd, qdd = _integrate(drive, y0, kp, kd, dt)
        for b, i in enumerate(rows):
            t_s, phase = prepared[i][0], prepared[i][1]
            out[i] = DMPRollout(t_s, q[b : b + 1], qd[b : b + 1], qdd[b : b + 1], phase)
    return [out[i] for i in range(len(dmps))]


def _as_dof_vector(value: object, n_dofs: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n_dofs, float(arr))
    if arr.shape != (n_dofs,):
        raise InvalidInputError(f"{name} must have shape ({n_dofs},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} must be finite, got {arr}")
    return arr


@dataclass(frozen=True, eq=False)
class DMP:
    """A multi-DOF discrete DMP with one shared phase (see the module docstring for the equations).

    Values are immutable: :meth:`with_params` returns a new primitive.

    Args:
        n_dofs: number of degrees of freedom D; n_basis: Gaussian basis functions per DOF.
        duration_s: movement duration :math:`\\tau` [s]; dt_s: integration step [s].
        alpha_z: spring damping gain [1].
        beta_z: spring stiffness ratio [1]; default ``alpha_z / 4`` (critically damped).
        alpha_x: phase decay [1]; default ``ln 100`` so that :math:`x(\\tau) = 0.01`.
        start, goal: (D,) start :math:`y_0` and goal :math:`g` [rad]; default zeros.
        weights: (D, n_basis) forcing weights [rad]; default zeros.
        learn_goal: whether the goals are part of the flat parameter vector.
    """

    n_dofs: int
    n_basis: int
    duration_s: float
    dt_s: float
    alpha_z: float = 25.0
    beta_z: float | None = None
    alpha_x: float | None = None
    start: np.ndarray | None = field(default=None, repr=False)
    goal: np.ndarray | None = field(default=None, repr=False)
    weights: np.ndarray | None = field(default=None, repr=False)
    learn_goal: bool = False

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("n_dofs", "n_basis"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ConfigError(f"{name} must be a positive integer, got {value}")
            set_(self, name, int(value))
        for name in ("duration_s", "dt_s", "alpha_z"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive finite number, got {value}")
            set_(self, name, float(value))
        set_(self, "beta_z", float(self.alpha_z / 4.0 if self.beta_z is None else self.beta_z))
        set_(self, "alpha_x", float(DEFAULT_ALPHA_X if self.alpha_x is None else self.alpha_x))
        set_(self, "learn_goal", bool(self.learn_goal))
        assert self.beta_z is not None and self.alpha_x is not None
        if not (np.isfinite(self.beta_z) and self.beta_z > 0):
            raise ConfigError(f"beta_z must be positive, got {self.beta_z}")
        if not (np.isfinite(self.alpha_x) and self.alpha_x > 0):
            raise ConfigError(f"alpha_x must be positive, got {self.alpha_x}")
        self._check_step(self.duration_s)
        d = self.n_dofs
        set_(self, "start", _as_dof_vector(0.0 if self.start is None else self.start, d, "start"))
        set_(self, "goal", _as_dof_vector(0.0 if self.goal is None else self.goal, d, "goal"))
        w = np.zeros((d, self.n_basis)) if self.weights is None else np.array(self.weights, float)
        if w.shape != (d, self.n_basis):
            raise InvalidInputError(f"weights must have shape ({d}, {self.n_basis}), got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise InvalidInputError("weights must be finite")
        set_(self, "weights", w)
        for name in ("start", "goal", "weights"):
            getattr(self, name).setflags(write=False)

    @property
    def n_params(self) -> int:
        """Length of the flat parameter vector: ``D * n_basis`` (+ ``D`` with ``learn_goal``)."""
        return self.n_dofs * self.n_basis + (self.n_dofs if self.learn_goal else 0)

    def get_params(self) -> np.ndarray:
        """The flat parameter vector theta, (n_params,): ``[w.ravel(), g if learn_goal]``."""
        assert self.weights is not None and self.goal is not None
        goal = [self.goal] if self.learn_goal else []
        return np.concatenate([self.weights.ravel(), *goal])

    def with_params(self, theta: np.ndarray) -> DMP:
        """A copy with weights (and goals, with ``learn_goal``) taken from ``theta`` (n_params,)."""
        w, g = self.unpack_params(np.asarray(theta, dtype=float))
        return self.replace(weights=w[0], goal=g[0])

    def arguments(self) -> dict[str, Any]:
        """The constructor arguments that make this primitive again (in field order)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def replace(self, **changes: object) -> DMP:
        """A copy with some constructor arguments changed (e.g. ``goal=``, ``duration_s=``)."""
        kwargs = self.arguments()
        if unknown := set(changes) - set(kwargs):
            raise InvalidInputError(
                f"unknown DMP fields {sorted(unknown)}; allowed: {sorted(kwargs)}"
            )
        kwargs.update(changes)
        return DMP(**kwargs)

    def unpack_params(self, params: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Split params (n_params,) or (B, n_params) into weights (B, D, n_basis), goals (B, D)."""
        assert self.weights is not None and self.goal is not None
        if params is None:
            return self.weights[None].copy(), self.goal[None].copy()
        p = self._as_rows(params, "params", self.n_params)
        nw = self.n_dofs * self.n_basis
        w = p[:, :nw].reshape(-1, self.n_dofs, self.n_basis)
        if self.learn_goal:
            g = p[:, nw:].copy()
        else:
            g = np.broadcast_to(self.goal, (p.shape[0], self.n_dofs)).copy()
        return w, g

    def _check_step(self, duration_s: float) -> None:
        assert self.alpha_z is not None
        ratio = self.alpha_z * self.dt_s / duration_s
        if ratio > MAX_ALPHA_Z_DT_OVER_TAU:
            raise ConfigError(
                f"dt_s={self.dt_s:g} s is too coarse for duration {duration_s:g} s: "
                f"alpha_z*dt/tau = {ratio:.3g} must be <= {MAX_ALPHA_Z_DT_OVER_TAU:g} "
                f"(use dt_s <= {MAX_ALPHA_Z_DT_OVER_TAU * duration_s / self.alpha_z:.3g} s)"
            )

    def n_steps(self, duration_s: float | None = None, horizon_s: float | None = None) -> int:
        """Number of integration steps N for a horizon (default the duration); K = N + 1 samples."""
        horizon = self.duration_s if duration_s is None else duration_s
        horizon = horizon if horizon_s is None else horizon_s
        n = int(round(horizon / self.dt_s))
        if n < 1:
            raise ConfigError(
                f"horizon {horizon:g} s is shorter than one step dt_s={self.dt_s:g} s"
            )
        return n

    def basis(self, phase: np.ndarray) -> np.ndarray:
        """Normalised, phase-gated features :math:`\\phi_i(x) = x\\,\\psi_i(x)/\\sum_j\\psi_j(x)`.

        ``phase``: (K,) dimensionless; returns (K, n_basis), so that ``f(x) = basis(x) @ w``.
        """
        assert self.alpha_x is not None
        c, h = basis_centres_widths(self.n_basis, self.alpha_x)
        x = np.asarray(phase, dtype=float)[:, None]
        # log-sum-exp normalisation: exact, and no 0/0 where every Gaussian underflows.
        logpsi = -h * (x - c) ** 2
        logpsi -= logpsi.max(axis=1, keepdims=True)
        psi = np.exp(logpsi)
        return x * psi / psi.sum(axis=1, keepdims=True)

    def _gains(self, duration_s: float) -> tuple[float, float]:
        """Stiffness ``alpha_z*beta_z/tau^2`` [1/s^2] and damping ``alpha_z/tau`` [1/s]."""
        assert self.beta_z is not None
        return self.alpha_z * self.beta_z / duration_s**2, self.alpha_z / duration_s

    def mean_acceleration(
        self,
        params: np.ndarray | None,
        q: np.ndarray,
        qd: np.ndarray,
        phase: float | np.ndarray,
        *,
        start: np.ndarray | None = None,
        goal: np.ndarray | None = None,
        duration_s: float | None = None,
    ) -> np.ndarray:
        """Noise-free acceleration :math:`\\mu = \\ddot y` of the transformation system [rad/s^2].

        :math:`\\mu = k_p(g - y) - k_d\\dot y + k_p\\big(f(x) - (g - y_0)x\\big)` with
        :math:`k_p = \\alpha_z\\beta_z/\\tau^2`, :math:`k_d = \\alpha_z/\\tau`.

        ``params``: (n,) or (B, n) or None; ``q``, ``qd``: (B, D) or broadcastable [rad, rad/s];
        ``phase``: scalar or (B,); returns (B, D). This is the policy mean of
        :mod:`nac_robot.policies.exploration`.
        """
        tau = self.duration_s if duration_s is None else float(duration_s)
        w, g, y0 = self._resolve(params, start, goal)
        kp, kd = self._gains(tau)
        x = np.atleast_1d(np.asarray(phase, dtype=float))
        f = np.sum(w * self.basis(x)[:, None, :], axis=-1)  # (B, D), broadcast over B
        return kp * (g - q) - kd * qd + kp * (f - (g - y0) * x[:, None])

    def _resolve(
        self,
        params: np.ndarray | None,
        start: np.ndarray | None,
        goal: np.ndarray | None,
        other_batch: int = 1,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Weights (B, D, nb), goals (B, D), starts (B, D), broadcast to one batch size B.

        B is the largest leading size among params, start, goal and ``other_batch`` (the noise);
        each of them must have that size or 1.
        """
        w, g = self.unpack_params(params)
        assert self.start is not None
        y0 = self._as_rows(self.start if start is None else start, "start")
        sizes = {"params": w.shape[0], "start": y0.shape[0], "noise": other_batch}
        if goal is not None:
            if self.learn_goal:
                raise InvalidInputError(
                    "goal is part of the learned parameters (learn_goal=True); set it in params"
                )
            g = self._as_rows(goal, "goal")
            sizes["goal"] = g.shape[0]
        batch = max(sizes.values())
        if any(v not in (1, batch) for v in sizes.values()):
            raise InvalidInputError(
                f"batch sizes must be equal or 1, got {sizes} (leading dimension of each)"
            )
        return (
            np.broadcast_to(w, (batch, *w.shape[1:])),
            np.broadcast_to(g, (batch, self.n_dofs)),
            np.broadcast_to(y0, (batch, self.n_dofs)),
        )

    def _as_rows(self, value: np.ndarray, name: str, width: int | None = None) -> np.ndarray:
        """A (W,) or (B, W) array as (B, W), validated; W defaults to the number of DOFs."""
        width = self.n_dofs if width is None else width
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 1:
            arr = arr[None]
        if arr.ndim != 2 or arr.shape[1] != width:
            raise InvalidInputError(
                f"{name} must have shape ({width},) or (B, {width}), got {np.shape(value)}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidInputError(f"{name} must be finite (got NaN or inf)")
        return arr

    def rollout(
        self,
        params: np.ndarray | None = None,
        accel_noise: np.ndarray | None = None,
        *,
        start: np.ndarray | None = None,
        goal: np.ndarray | None = None,
        duration_s: float | None = None,
        horizon_s: float | None = None,
    ) -> DMPRollout:
        """Integrate a batch of primitives from rest at ``start``; (B, K, D) arrays, K = N + 1.

        Args:
            params: (n_params,) or (B, n_params) flat parameters; None uses this DMP's own.
            accel_noise: (B, N, D) or (N, D) acceleration noise [rad/s^2] added to the mean at
                steps 0..N-1 (N = :meth:`n_steps`); the batch is broadcast against ``params``.
            start, goal: (D,) or (B, D) [rad]; default this DMP's (a goal is not allowed with
                ``learn_goal``, where it is in ``params``).
            duration_s: movement duration :math:`\\tau` [s] (temporal scaling).
            horizon_s: how long to integrate [s]; default the duration.

        Rows of a batch are integrated independently: the batch equals one-by-one integration.
        """
        t_s, phase, drive, y0, kp, kd = self._prepared(
            params, accel_noise, start=start, goal=goal, duration_s=duration_s, horizon_s=horizon_s
        )
        q, qd, qdd = _integrate(drive, y0, kp, kd, self.dt_s)
        return DMPRollout(t_s=t_s, q=q, qd=qd, qdd=qdd, phase=phase)

    def _prepared(
        self,
        params: np.ndarray | None,
        accel_noise: np.ndarray | None,
        *,
        start: np.ndarray | None = None,
        goal: np.ndarray | None = None,
        duration_s: float | None = None,
        horizon_s: float | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]:
        """What :meth:`rollout` integrates (its arguments checked): time grid ``(K,)`` [s], phase
        ``(K,)``, the state-free acceleration with the noise added, time-major ``(K, B, D)``
        [rad/s^2], the start ``(B, D)`` [rad] and the gains (stiffness [1/s^2], damping [1/s])."""
        tau = self.duration_s if duration_s is None else float(duration_s)
        if not (np.isfinite(tau) and tau > 0):
            raise ConfigError(f"duration_s must be positive, got {duration_s}")
        self._check_step(tau)
        n = self.n_steps(tau, horizon_s)
        noise = None
        if accel_noise is not None:
            noise = np.asarray(accel_noise, dtype=float)
            if noise.ndim == 2:
                noise = noise[None]
            if noise.ndim != 3 or noise.shape[1:] != (n, self.n_dofs):
                raise InvalidInputError(
                    f"accel_noise must have shape (B, {n}, {self.n_dofs}) for {n} steps, got "
                    f"{np.shape(accel_noise)}"
                )
            if not np.all(np.isfinite(noise)):
                raise InvalidInputError("accel_noise must be finite")
        w, g, y0 = self._resolve(params, start, goal, 1 if noise is None else noise.shape[0])
        batch = w.shape[0]
        if noise is not None and noise.shape[0] != batch:
            noise = np.broadcast_to(noise, (batch, n, self.n_dofs))
        t_s, phase, drive = self._drive(w, g, y0, tau, n)
        kp, kd = self._gains(tau)
        if noise is not None:
            drive[:n] += noise.transpose(1, 0, 2)
        return t_s, phase, drive, y0, kp, kd

    def _drive(
        self, w: np.ndarray, g: np.ndarray, y0: np.ndarray, tau: float, n: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Time grid ``(K,)`` [s], phase ``(K,)`` and everything of the acceleration that does not
        depend on the state, time-major ``(K, B, D)`` [rad/s^2]: the spring's goal pull, the
        forcing term and the start-cancelling goal term, for K = n + 1 samples."""
        assert self.alpha_x is not None
        t_s = np.arange(n + 1) * self.dt_s
        phase = np.exp(-self.alpha_x * t_s / tau)
        kp, _ = self._gains(tau)
        drive = kp * (
            g[None]
            + np.einsum("bdn,kn->kbd", w, self.basis(phase))
            - (g - y0)[None] * phase[:, None, None]
        )
        return t_s, phase, drive

    def stepper(self, params: np.ndarray | None = None) -> DMPStepper:
        """One primitive (``params`` (n_params,), None: this DMP's own) integrated one step at a
        time, each step's acceleration noise chosen then (:class:`DMPStepper`)."""
        tau = self.duration_s
        n = self.n_steps(tau)
        if params is not None and np.ndim(params) != 1:
            raise InvalidInputError(
                f"a stepper integrates one primitive: params must have shape ({self.n_params},), "
                f"got {np.shape(params)}"
            )
        w, g, y0 = self._resolve(params, None, None)
        t_s, phase, drive = self._drive(w, g, y0, tau, n)
        kp, kd = self._gains(tau)
        return DMPStepper(t_s, phase, drive[:, 0], kp=kp, kd=kd, dt_s=self.dt_s, start=y0[0].copy())

    def acceleration_jacobian(self, duration_s: float | None = None) -> np.ndarray:
        """:math:`\\partial\\mu_k/\\partial\\theta` at a fixed state, (N, D, n_params).

        The mean acceleration is affine in theta with state-independent coefficients:
        :math:`\\partial\\mu_{k,d}/\\partial w_{d,i} = k_p\\phi_i(x_k)` and, with ``learn_goal``,
        :math:`\\partial\\mu_{k,d}/\\partial g_d = k_p(1 - x_k)`. This is what grad log pi of the
        per-step Gaussian exploration needs.
        """
        tau = self.duration_s if duration_s is None else float(duration_s)
        n = self.n_steps(tau)
        assert self.alpha_x is not None
        phase = np.exp(-self.alpha_x * np.arange(n) * self.dt_s / tau)
        kp, _ = self._gains(tau)
        phi = self.basis(phase)  # (N, nb)
        jac = np.zeros((n, self.n_dofs, self.n_params))
        nb = self.n_basis
        for d in range(self.n_dofs):
            jac[:, d, d * nb : (d + 1) * nb] = kp * phi
            if self.learn_goal:
                jac[:, d, self.n_dofs * nb + d] = kp * (1.0 - phase)
        return jac

    def save(self, path: str | Path) -> Path:
        """Write the primitive to an ``.npz`` file (config and arrays); returns the path."""
        return save_arguments(path, self.arguments())

    @classmethod
    def load(cls, path: str | Path) -> DMP:
        """Read a primitive written by :meth:`save`; raises CheckpointError if the file is bad."""
        arguments = load_arguments(path)
        try:
            return cls(**arguments)
        except (InvalidInputError, ConfigError) as exc:
            raise CheckpointError(f"DMP file {path} is inconsistent: {exc}") from exc

    def to_json(self) -> dict[str, Any]:
        """The primitive as plain JSON values (floats round-trip through ``json`` exactly)."""
        return arguments_to_json(self.arguments())

    @classmethod
    def from_json(cls, values: Mapping[str, Any]) -> DMP:
        """Inverse of :meth:`to_json`."""
        return cls(**arguments_from_json(values))

    def digest(self) -> str:
        """SHA-256 of the primitive's configuration and arrays (not of its file)."""
        return arguments_digest(self.arguments())


class DMPStepper:
    """A primitive integrated one step at a time, as :meth:`DMP.rollout` integrates it: after
    ``k`` calls of :meth:`step` with noises ``e_0 .. e_{k-1}`` (D,) [rad/s^2] the state
    ``q, qd`` is row ``k`` of ``rollout(params, [e_0 .. e_{N-1}])`` bit for bit, whatever the
    later noises (the integration is causal). For step-based learners and environments, where
    each step's exploration is chosen after seeing the state.
    """

    def __init__(
        self,
        t_s: np.ndarray,
        phase: np.ndarray,
        drive: np.ndarray,
        *,
        kp: float,
        kd: float,
        dt_s: float,
        start: np.ndarray,
    ) -> None:
        self.t_s, self.phase = t_s, phase  # (K,) [s], (K,)
        self._drive = drive  # (K, D) [rad/s^2]
        self._kp, self._kd, self.dt_s = kp, kd, dt_s
        self.n_steps = int(t_s.size - 1)
        self.k = 0
        self.q = start[None].copy()  # (1, D) [rad]
        self.qd = np.zeros_like(self.q)  # (1, D) [rad/s]

    @property
    def done(self) -> bool:
        """Whether every one of the N steps has been taken."""
        return self.k >= self.n_steps

    def mean_acceleration(self) -> np.ndarray:
        """The noise-free acceleration at the current state (D,) [rad/s^2] (the last sample's
        once done, ``rollout().qdd[:, -1]``)."""
        return (self._drive[self.k] - self._kp * self.q - self._kd * self.qd)[0]

    def step(self, noise: np.ndarray | None = None) -> np.ndarray:
        """Apply the mean acceleration plus ``noise`` (D,) [rad/s^2] over ``[t_k, t_k+1)`` and
        return that acceleration (D,) (``rollout().qdd[:, k]``)."""
        if self.done:
            raise InvalidInputError(f"the primitive has ended: all {self.n_steps} steps taken")
        drive = self._drive[self.k]
        if noise is not None:
            e = np.asarray(noise, dtype=float)
            if e.shape != drive.shape or not np.all(np.isfinite(e)):
                raise InvalidInputError(
                    f"noise must be {drive.shape[0]} finite accelerations [rad/s^2], got "
                    f"shape {e.shape}"
                )
            drive = drive + e
        a = drive - self._kp * self.q - self._kd * self.qd
        self.qd = self.qd + self.dt_s * a
        self.q = self.q + self.dt_s * self.qd
        self.k += 1
        return a[0]
