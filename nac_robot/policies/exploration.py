r"""How rollouts explore around the mean parameters: Gaussian exploration of a motor primitive.

One class, :class:`GaussianExploration`, serves every learner that explores around a mean
(episodic NAC, REINFORCE/GPOMDP, PoWER), per step or per parameter, with fixed or learned
standard deviations. The paper's NAC "gives an update rule for the exploration" (Section 3.2):
the exploration's standard deviation can be a parameter of the policy like any other, moved by the
natural gradient. Everything below is written in one linear-Gaussian form that makes this, and the
reuse of old rollouts, exact and cheap.

**Two ways to explore.** *Per-step* exploration on the acceleration (the paper's episodic setting,
Section 4.2): the action of the primitive at step k is its acceleration
:math:`u_k = \mu(s_k;\theta) + \epsilon_k`, :math:`\epsilon_k\sim\mathcal N(0,\sigma_d^2)` per
joint d, with :math:`\mu` the DMP's transformation system (Eq. 13), affine in its parameters with
state-independent coefficients, so that :math:`\nabla_w\log\pi(u_k\mid s_k) = J_k^\top
\operatorname{diag}(\sigma^{-2})\epsilon_k` with :math:`J_k = \partial\mu/\partial w` at the
primitive's own duration. *Parameter* exploration: one perturbation per episode,
:math:`\theta_m = w + \epsilon`, and the primitive runs noise-free.

**The form.** A rollout's policy-relevant noise is :math:`a = \sum_k J_k^\top\epsilon_k` (per
step) or :math:`a = \epsilon` (parameter). Parameters are grouped (one group per joint); group
:math:`g` has its standard deviation :math:`\sigma_g = e^{\rho_g}` and :math:`N_g` noise numbers
(steps, or parameters of the group). With :math:`\Delta = w' - w` between any mean :math:`w'` and
the mean the rollout was drawn from, and :math:`c` the time-scale factor of the mean acceleration
(:math:`e^{-2 s_m}` for a rollout run :math:`e^{s_m}` times slower, 1 without a learned duration
or for parameter exploration), the rollout's noise under :math:`w'` has the squared norm per group

.. math::

    q_g(w') = S_g - 2c\,\Delta_g^\top a_g + c^2\,\Delta_g^\top G_g\,\Delta_g,\qquad
    S_g = \|\epsilon_g\|^2,

with :math:`G = \sum_k J_k^\top J_k` (per step; block-diagonal over the groups) or :math:`G = I`.
Everything the eNAC of Table 2 needs then has a closed form in :math:`(S, a, c, s_m, w)`:

.. math::

    \log\pi(\tau;\theta') &= \sum_g\big[-N_g\rho'_g - \tfrac12 q_g e^{-2\rho'_g}\big]
        - \rho'_s - \tfrac12 (s_m - s')^2 e^{-2\rho'_s} + \text{const},\\
    \psi_w &= c\,e^{-2\rho'_g}\,(a - c\,G\Delta)_g,\qquad
    \psi_{\rho_g} = q_g e^{-2\rho'_g} - N_g,\\
    \psi_s &= (s_m - s')\,e^{-2\rho'_s},\qquad
    \psi_{\rho_s} = (s_m - s')^2 e^{-2\rho'_s} - 1,

the episode sums of :math:`\nabla_\theta\log\pi` of Eq. 12 (:math:`\gamma = 1`), evaluated at any
:math:`\theta'` for a rollout drawn under another :math:`\theta`: the states the primitive visited
are recorded by the noise, and :math:`\epsilon'_k = \epsilon_k - c J_k\Delta` is the noise that
would have produced the same actions under :math:`\theta'`. The exact Fisher information of the
rollout distribution (Appendix A) is block-diagonal:

.. math::

    F_{ww} = \mathbb E[c^2]\;e^{-2\rho_g}\,G_g,\quad F_{\rho_g\rho_g} = 2N_g,\quad
    F_{ss} = e^{-2\rho_s},\quad F_{\rho_s\rho_s} = 2,

with :math:`\mathbb E[c^2] = e^{-4s + 8\sigma_s^2}` for per-step exploration with a learned
duration (ignoring the clipping to :data:`~nac_robot.primitives.timing.LOG_TIME_SCALE_BOUNDS`,
more than ten standard deviations away in practice) and 1 otherwise.

**Parameter vector.** ``theta = [w (n_w), s (if timed), rho (n_groups, if learned), rho_s (if
timed and learned)]``: the task runs the first ``n_task = n_w (+1)`` entries (the primitive's
parameters and the log time scale); the log standard deviations belong to the exploration only.

**Seeds.** Rollout ``m`` draws its noise from ``numpy.random.default_rng(noise_seeds[m])`` alone,
so any episode is regenerated from its seed (``nac-robot replay``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np

from nac_robot.errors import ConfigError, InvalidInputError
from nac_robot.primitives.dmp import DMP
from nac_robot.primitives.timing import LOG_TIME_SCALE_BOUNDS

SEED_HIGH = 2**62
"""Noise seeds are drawn uniformly from ``[0, SEED_HIGH)`` (fits int64 and JSON exactly)."""

ExplorationKind = Literal["per_step", "parameter"]


class RolloutStats(NamedTuple):
    """Sufficient statistics of M rollouts' exploration: enough to evaluate ``log pi(tau; theta')``
    and ``psi(theta')`` of each rollout for any ``theta'`` in closed form, without the noise."""

    mean_w: np.ndarray  # (M, n_w) the primitive parameters' mean each rollout was drawn around
    a: np.ndarray  # (M, n_w) sum_k J_k^T eps_k (per step) or eps (parameter) at that mean
    sq: np.ndarray  # (M, n_groups) squared noise norm per group, ||eps_g||^2
    c: np.ndarray  # (M,) time-scale factor of the mean acceleration (1 when not applicable)
    s: np.ndarray  # (M,) the log time scale the rollout ran with (0 when not timed)

    def take(self, index: np.ndarray | slice) -> RolloutStats:
        """The statistics of the rollouts ``index`` (any numpy index)."""
        return RolloutStats(*(np.asarray(x)[index] for x in self))

    @staticmethod
    def concatenate(parts: list[RolloutStats]) -> RolloutStats:
        """The rollouts of ``parts`` in order."""
        return RolloutStats(
            *(np.concatenate([getattr(p, f) for p in parts]) for f in RolloutStats._fields)
        )


class Perturbation(NamedTuple):
    """One batch drawn from a :class:`GaussianExploration`."""

    params: np.ndarray  # (M, n_task) parameters the task runs each rollout with
    psi: np.ndarray  # (M, n) sum over the episode of grad_theta log pi (Eq. 12)
    accel_noise: np.ndarray | None  # (M, N, D) per-step acceleration noise [rad/s^2], or None
    stats: RolloutStats  # the sufficient statistics of each rollout's exploration


class Sigmas(NamedTuple):
    """The exploration's standard deviations at some theta."""

    sigma: tuple[float, ...]  # per group [rad/s^2 per step; units of theta per parameter]
    duration_sigma: float | None  # of the log time scale (None: the duration is not learned)


@dataclass(frozen=True)
class ExplorationSettings:
    """How a learner explores on a primitive (the fields a user sets; :meth:`build` makes the
    :class:`GaussianExploration`). Learners' settings extend it."""

    exploration: ExplorationKind = "per_step"
    """``per_step``: Gaussian noise on the primitive's acceleration at every integration step (the
    paper's setting); ``parameter``: Gaussian noise on theta, held for the episode."""
    accel_sigma_radps2: float = 50.0
    """Standard deviation of the per-step acceleration noise [rad/s^2] (``per_step``), drawn
    independently at every 2 ms step of the primitive and every joint."""
    param_sigma: float = 0.1
    """Standard deviation of the parameter noise [units of theta, i.e. rad for DMP weights]
    (``parameter``). A DMP weight shifts its joint's path by about its own size [rad] where its
    basis function is active."""
    learn_sigma: bool = False
    """The exploration's log standard deviations (one per joint, and the duration's) are policy
    parameters, moved by the learner's gradient like any other."""
    mirrored: bool = False
    """Mirrored (antithetic) exploration: pairs of rollouts with opposite noise (even batches)."""

    def __post_init__(self) -> None:
        if self.exploration not in ("per_step", "parameter"):
            raise ConfigError(
                f"exploration must be 'per_step' or 'parameter', got {self.exploration!r}"
            )
        for name in ("accel_sigma_radps2", "param_sigma"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and not isinstance(v, bool)):
                raise ConfigError(f"{name} must be a number, got {v!r}")
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be a finite number > 0, got {v!r}")

    @property
    def sigma0(self) -> float:
        """The initial standard deviation of the chosen exploration."""
        return self.accel_sigma_radps2 if self.exploration == "per_step" else self.param_sigma

    def build(self, dmp: DMP, duration_sigma0: float | None = None) -> GaussianExploration:
        """The exploration of ``dmp`` (one sigma per joint) with these settings; the duration is
        explored too when ``duration_sigma0`` is given."""
        return primitive_exploration(
            dmp,
            self.exploration,
            self.sigma0,
            duration_sigma0=duration_sigma0,
            learn_sigma=self.learn_sigma,
            mirrored=self.mirrored,
        )


@dataclass(frozen=True)
class GaussianExploration:
    """Per-step or parameter Gaussian exploration of a primitive, with fixed or learned sigmas.

    Args:
        kind: ``"per_step"`` or ``"parameter"`` (module docstring).
        jacobian: ``(N, D, n_w)`` the mean acceleration's Jacobian at the primitive's own duration
            (:meth:`nac_robot.primitives.dmp.DMP.acceleration_jacobian`), for ``per_step``;
            ``None`` for ``parameter``.
        groups: the parameter groups that share a standard deviation, a partition of
            ``range(n_w)``; for ``per_step`` group ``d`` must hold joint ``d``'s parameters (the
            non-zero columns of ``jacobian[:, d]``). Default: per step, the joints; per
            parameter, all parameters in one group.
        sigma0: initial standard deviation per group (scalar or ``(n_groups,)``) [rad/s^2 per
            step; units of theta for parameter exploration].
        n_w: number of primitive parameters (needed for ``parameter`` without ``groups``).
        duration_sigma0: initial standard deviation of the log time scale, or ``None`` when the
            duration is not learned (then theta has no ``s``).
        learn_sigma: the log standard deviations are policy parameters (else they stay fixed).
        mirrored: antithetic draws: a seed's lowest bit is the sign and the rest seeds the
            generator, so seeds ``2k`` and ``2k + 1`` explore with opposite noise (mirrored
            sampling, Brockhoff et al. 2010); each rollout is still a draw of the policy.
    """

    kind: ExplorationKind
    jacobian: np.ndarray | None = None
    groups: tuple[tuple[int, ...], ...] | None = None
    sigma0: float | np.ndarray = 1.0
    n_w: int | None = None
    duration_sigma0: float | None = None
    learn_sigma: bool = True
    mirrored: bool = False
    _gram: np.ndarray = field(init=False, repr=False)
    _member: np.ndarray = field(init=False, repr=False)
    _counts: np.ndarray = field(init=False, repr=False)
    _sigma0: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if self.kind not in ("per_step", "parameter"):
            raise InvalidInputError(f"kind must be 'per_step' or 'parameter', got {self.kind!r}")
        if self.kind == "per_step":
            if self.jacobian is None:
                raise InvalidInputError("per-step exploration needs the acceleration Jacobian")
            jac = np.asarray(self.jacobian, dtype=float)
            if jac.ndim != 3 or not np.all(np.isfinite(jac)):
                raise InvalidInputError(
                    f"jacobian must be a finite (N, D, n_w) array, got {jac.shape}"
                )
            n_steps, n_dofs, n_w = jac.shape
            groups = self.groups
            if groups is None:
                groups = tuple(
                    tuple(int(i) for i in np.nonzero(np.any(jac[:, d] != 0, axis=0))[0])
                    for d in range(n_dofs)
                )
            if len(groups) != n_dofs:
                raise InvalidInputError(
                    f"per-step exploration has one group per joint ({n_dofs}), got {len(groups)}"
                )
            gram = np.einsum("kdi,kdj->ij", jac, jac)
            counts = np.full(n_dofs, float(n_steps))
            set_(self, "jacobian", jac)
        else:
            if self.n_w is None and self.groups is None:
                raise InvalidInputError("parameter exploration needs n_w or groups")
            n_w = int(self.n_w) if self.n_w is not None else sum(len(g) for g in self.groups or ())
            groups = self.groups if self.groups is not None else (tuple(range(n_w)),)
            gram = np.eye(n_w)
            counts = np.array([float(len(g)) for g in groups])
        flat = sorted(i for g in groups for i in g)
        if flat != list(range(n_w)) or any(len(g) == 0 for g in groups):
            raise InvalidInputError(f"groups must partition range({n_w}) into non-empty groups")
        member = np.zeros((n_w, len(groups)))
        for g, idx in enumerate(groups):
            member[list(idx), g] = 1.0
        off_block = np.abs(gram) * (1.0 - member @ member.T)
        if self.kind == "per_step" and np.any(off_block > 1e-12 * max(1.0, np.abs(gram).max())):
            raise InvalidInputError(
                "groups must hold each joint's parameters (G is not block-diagonal)"
            )
        sigma = np.broadcast_to(np.asarray(self.sigma0, dtype=float), (len(groups),)).copy()
        if not np.all(np.isfinite(sigma) & (sigma > 0)):
            raise InvalidInputError(f"sigma0 must be finite and > 0, got {self.sigma0}")
        sd0 = self.duration_sigma0
        if sd0 is not None and not (math.isfinite(sd0) and sd0 > 0):
            raise InvalidInputError(f"duration_sigma0 must be > 0 or None, got {sd0}")
        set_(self, "groups", tuple(tuple(int(i) for i in g) for g in groups))
        set_(self, "n_w", int(n_w))
        set_(self, "_gram", gram)
        set_(self, "_member", member)
        set_(self, "_counts", counts)
        set_(self, "_sigma0", sigma)

    # ------------------------------------------------------------------ layout
    @property
    def timed(self) -> bool:
        """theta holds the log time scale ``s`` (the duration is learned)."""
        return self.duration_sigma0 is not None

    @property
    def n_groups(self) -> int:
        """Number of standard deviations of the primitive's exploration."""
        return len(self.groups or ())

    @property
    def n_task(self) -> int:
        """Length of the task's parameter vector: ``n_w`` (+1 for the log time scale)."""
        assert self.n_w is not None
        return self.n_w + int(self.timed)

    @property
    def n_params(self) -> int:
        """Length of theta: the task's parameters plus the learned log standard deviations."""
        return self.n_task + (self.n_groups + int(self.timed) if self.learn_sigma else 0)

    @property
    def noise_counts(self) -> np.ndarray:
        """``(n_groups,)`` noise numbers per group, ``N_g``."""
        return self._counts.copy()

    @property
    def gram(self) -> np.ndarray:
        """``(n_w, n_w)`` ``G``: ``sum_k J_k^T J_k`` (per step) or the identity (parameter)."""
        return self._gram.copy()

    def initial_theta(self, task_theta0: np.ndarray) -> np.ndarray:
        """The full theta: the task's ``(n_task,)`` parameters and ``log sigma0`` (if learned)."""
        t = np.asarray(task_theta0, dtype=float)
        if t.shape != (self.n_task,) or not np.all(np.isfinite(t)):
            raise InvalidInputError(
                f"task theta must be a finite ({self.n_task},) vector, got shape {t.shape}"
            )
        if not self.learn_sigma:
            return t.copy()
        log_sd = [] if self.duration_sigma0 is None else [math.log(self.duration_sigma0)]
        return np.concatenate([t, np.log(self._sigma0), log_sd])

    def split(self, theta: np.ndarray) -> tuple[np.ndarray, float, np.ndarray, float]:
        """``(w (n_w,), s, sigma (n_groups,), duration sigma)`` of a full theta (s = 0 and the
        duration sigma nan when the duration is not learned)."""
        th = self.check_theta(theta)
        n_w = self.n_w
        assert n_w is not None
        w = th[:n_w]
        s = float(th[n_w]) if self.timed else 0.0
        if self.learn_sigma:
            sigma = np.exp(th[self.n_task : self.n_task + self.n_groups])
            sd = math.exp(float(th[-1])) if self.timed else math.nan
        else:
            sigma = self._sigma0.copy()
            sd = float(self.duration_sigma0) if self.timed else math.nan  # type: ignore[arg-type]
        return w, s, sigma, sd

    def task_params(self, theta: np.ndarray) -> np.ndarray:
        """``(n_task,)`` the mean the task runs (the policy without exploration)."""
        return self.check_theta(theta)[: self.n_task].copy()

    def sigmas(self, theta: np.ndarray) -> Sigmas:
        _, _, sigma, sd = self.split(theta)
        return Sigmas(tuple(float(v) for v in sigma), float(sd) if self.timed else None)

    def check_theta(self, theta: np.ndarray) -> np.ndarray:
        """``theta`` as a finite ``(n_params,)`` float vector (else :class:`InvalidInputError`)."""
        th = np.asarray(theta, dtype=float)
        if th.shape != (self.n_params,):
            raise InvalidInputError(f"theta must have shape ({self.n_params},), got {th.shape}")
        if not np.all(np.isfinite(th)):
            raise InvalidInputError("theta must be finite (got NaN or inf)")
        return th

    # ------------------------------------------------------------------ sampling
    def draw_seeds(self, rng: np.random.Generator, n_rollouts: int) -> np.ndarray:
        """``(n_rollouts,)`` int64 noise seeds from ``rng``; mirrored: pairs ``(2k, 2k + 1)``, the
        same noise with opposite signs (``n_rollouts`` must then be even)."""
        if self.mirrored:
            if n_rollouts % 2:
                raise InvalidInputError(
                    f"mirrored exploration needs an even number of rollouts, got {n_rollouts}"
                )
            base = rng.integers(0, SEED_HIGH // 2, size=n_rollouts // 2, dtype=np.int64)
            return np.repeat(2 * base, 2) + np.tile(np.array([0, 1], dtype=np.int64), base.size)
        return rng.integers(0, SEED_HIGH, size=n_rollouts, dtype=np.int64)

    def perturb(self, theta: np.ndarray, noise_seeds: np.ndarray) -> Perturbation:
        """Draw one rollout per noise seed around ``theta``, a pure function of (theta, seeds):
        rollout ``m`` draws from ``numpy.random.default_rng(noise_seeds[m])`` first the primitive's
        standard-normal noise (``(N, D)`` per step, ``(n_w,)`` per parameter), then one standard
        normal for the log time scale (if timed); each is scaled by its standard deviation."""
        _, _, sigma, sd = self.split(theta)
        assert self.n_w is not None
        seeds = np.asarray(noise_seeds)
        shift = int(self.mirrored)  # mirrored: the lowest bit is the sign, the rest the seed
        rngs = [np.random.default_rng(int(seed) >> shift) for seed in seeds]
        sign = np.where(seeds & 1, -1.0, 1.0) if self.mirrored else np.ones(seeds.shape[0])
        if self.kind == "per_step":
            assert self.jacobian is not None
            n_steps, n_dofs, _ = self.jacobian.shape
            z = np.concatenate([rng.standard_normal((1, n_steps, n_dofs)) for rng in rngs])
            eps = z * sigma * sign[:, None, None]  # (M, N, D): group d is joint d
        else:
            z = np.array([rng.standard_normal(self.n_w) for rng in rngs]).reshape(-1, self.n_w)
            eps = z * (self._member @ sigma) * sign[:, None]  # (M, n_w)
        eps_s = None
        if self.timed:
            eps_s = sd * sign * np.array([rng.standard_normal() for rng in rngs])
        return self.from_noise(theta, eps, eps_s)

    def from_noise(
        self, theta: np.ndarray, noise: np.ndarray, duration_noise: np.ndarray | None = None
    ) -> Perturbation:
        """The rollouts around ``theta`` that explore with the given noise (already scaled):
        ``(M, N, D)`` acceleration noise [rad/s^2] (per step) or ``(M, n_w)`` parameter noise, and
        ``(M,)`` noise of the log time scale (timed only)."""
        w, s, _, _ = self.split(theta)
        assert self.n_w is not None
        eps = np.asarray(noise, dtype=float)
        m = eps.shape[0]
        if self.kind == "per_step":
            assert self.jacobian is not None
            if eps.shape[1:] != self.jacobian.shape[:2]:
                raise InvalidInputError(
                    f"noise must be (M, {self.jacobian.shape[0]}, {self.jacobian.shape[1]}), "
                    f"got {eps.shape}"
                )
            a = np.einsum("kdn,mkd->mn", self.jacobian, eps)
            sq = np.sum(eps**2, axis=1)  # (M, D)
            params_w = np.broadcast_to(w, (m, self.n_w)).copy()
            accel_noise: np.ndarray | None = eps
        else:
            if eps.shape[1:] != (self.n_w,):
                raise InvalidInputError(f"noise must be (M, {self.n_w}), got {eps.shape}")
            a = eps
            sq = eps**2 @ self._member
            params_w = w + eps
            accel_noise = None
        if self.timed:
            if duration_noise is None or np.shape(duration_noise) != (m,):
                raise InvalidInputError(f"a timed exploration needs duration_noise ({m},)")
            s_m = s + np.asarray(duration_noise, dtype=float)
            c = (
                np.exp(-2.0 * np.clip(s_m, *LOG_TIME_SCALE_BOUNDS))
                if self.kind == "per_step"
                else np.ones(m)
            )
            params = np.hstack([params_w, s_m[:, None]])
        else:
            s_m = np.zeros(m)
            c = np.ones(m)
            params = params_w
        stats = RolloutStats(
            mean_w=np.broadcast_to(w, (m, self.n_w)).copy(), a=a, sq=sq, c=c, s=s_m
        )
        return Perturbation(
            params=params, psi=self.score(theta, stats), accel_noise=accel_noise, stats=stats
        )

    # ------------------------------------------------------------------ closed forms
    def _noise_norms(self, w: np.ndarray, stats: RolloutStats) -> tuple[np.ndarray, np.ndarray]:
        """``q (M, n_groups)`` and ``G Delta (M, n_w)`` of the rollouts under mean ``w``."""
        delta = w[None, :] - stats.mean_w  # (M, n_w)
        g_delta = delta @ self._gram  # (M, n_w); G is symmetric and block-diagonal
        c = stats.c[:, None]
        q = (
            stats.sq
            - 2.0 * c * ((delta * stats.a) @ self._member)
            + c**2 * ((delta * g_delta) @ self._member)
        )
        return np.maximum(q, 0.0), g_delta

    def log_prob(self, theta: np.ndarray, stats: RolloutStats) -> np.ndarray:
        """``(M,)`` ``log pi(tau_m; theta)`` of recorded rollouts, up to a constant that does not
        depend on theta (so differences between thetas are exact log importance ratios)."""
        w, s, sigma, sd = self.split(theta)
        q, _ = self._noise_norms(w, stats)
        rho = np.log(sigma)
        out = -(self._counts * rho).sum() - 0.5 * (q / sigma**2).sum(axis=1)
        if self.timed:
            out = out - math.log(sd) - 0.5 * (stats.s - s) ** 2 / sd**2
        return out

    def score(self, theta: np.ndarray, stats: RolloutStats) -> np.ndarray:
        """``(M, n)`` ``psi_m = sum_k grad_theta log pi`` of recorded rollouts at ``theta``."""
        w, s, sigma, sd = self.split(theta)
        q, g_delta = self._noise_norms(w, stats)
        inv_var_w = self._member @ (1.0 / sigma**2)  # (n_w,)
        c = stats.c[:, None]
        cols = [c * inv_var_w * (stats.a - c * g_delta)]
        if self.timed:
            cols.append(((stats.s - s) / sd**2)[:, None])
        if self.learn_sigma:
            cols.append(q / sigma**2 - self._counts)
            if self.timed:
                cols.append(((stats.s - s) ** 2 / sd**2 - 1.0)[:, None])
        return np.hstack(cols)

    def step_scores(self, theta: np.ndarray, perturbation: Perturbation) -> np.ndarray:
        """``(M, T, n)`` ``grad_theta log pi`` per step of a batch drawn at ``theta``, summing to
        its ``psi`` over ``T`` (GPOMDP's per-step credit).

        Per step (``T = N``): step ``k`` holds ``c J_k^T eps_k / sigma^2`` of the primitive's
        parameters and ``eps_k^2 / sigma^2 - 1`` of each joint's log sigma; the log time scale,
        drawn once per episode, sits at step 0. Per parameter: the whole ``psi`` at step 0
        (``T = 1``), which makes GPOMDP equal to REINFORCE.
        """
        psi = perturbation.psi
        if self.kind != "per_step" or perturbation.accel_noise is None:
            return psi[:, None, :]
        assert self.jacobian is not None and self.n_w is not None
        _, _, sigma, _ = self.split(theta)
        eps = perturbation.accel_noise  # (M, N, D)
        c = perturbation.stats.c[:, None, None]
        out = np.zeros((eps.shape[0], eps.shape[1], psi.shape[1]))
        out[:, :, : self.n_w] = c * np.einsum("kdn,mkd->mkn", self.jacobian, eps / sigma**2)
        if self.learn_sigma:
            j = self.n_task
            out[:, :, j : j + self.n_groups] = eps**2 / sigma**2 - 1.0
        if self.timed:  # the log time scale (and its log sigma) is drawn once, at step 0
            once = [self.n_w] + ([self.n_params - 1] if self.learn_sigma else [])
            out[:, 0, once] = psi[:, once]
        return out

    def fisher(self, theta: np.ndarray) -> np.ndarray:
        """``(n, n)`` exact Fisher information of the rollout distribution at ``theta``."""
        _, s, sigma, sd = self.split(theta)
        assert self.n_w is not None
        ec2 = math.exp(-4.0 * s + 8.0 * sd**2) if (self.timed and self.kind == "per_step") else 1.0
        f = np.zeros((self.n_params, self.n_params))
        inv_var_w = self._member @ (1.0 / sigma**2)
        f[: self.n_w, : self.n_w] = ec2 * self._gram * inv_var_w[:, None]
        i = self.n_w
        if self.timed:
            f[i, i] = 1.0 / sd**2
            i += 1
        if self.learn_sigma:
            j = np.arange(i, i + self.n_groups)
            f[j, j] = 2.0 * self._counts
            if self.timed:
                f[-1, -1] = 2.0
        return f


def primitive_exploration(
    dmp: DMP,
    kind: ExplorationKind,
    sigma0: float | np.ndarray,
    *,
    duration_sigma0: float | None = None,
    learn_sigma: bool = False,
    mirrored: bool = False,
) -> GaussianExploration:
    """The exploration of a :class:`~nac_robot.primitives.dmp.DMP` with one sigma per joint: group
    ``d`` holds joint ``d``'s basis weights (and its goal, with ``learn_goal``); per step, the
    Jacobian is the DMP's own at its duration."""
    n_dofs, n_basis = dmp.n_dofs, dmp.n_basis
    groups = tuple(
        tuple(range(d * n_basis, (d + 1) * n_basis))
        + ((n_dofs * n_basis + d,) if dmp.learn_goal else ())
        for d in range(n_dofs)
    )
    return GaussianExploration(
        kind=kind,
        jacobian=dmp.acceleration_jacobian() if kind == "per_step" else None,
        groups=groups,
        sigma0=sigma0,
        n_w=dmp.n_params,
        duration_sigma0=duration_sigma0,
        learn_sigma=learn_sigma,
        mirrored=mirrored,
    )
