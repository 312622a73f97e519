"""The ask/tell interface between a learner and the episodes it learns from, and episodic NAC.

Every episodic learner in nac_robot (episodic NAC here; REINFORCE/GPOMDP, CMA-ES, PoWER and friends
for the comparison of issue 6) is driven the same way::

    proposal = learner.ask()                  # a batch of M rollouts to run
    returns = run(proposal)                   # (M,) episode returns, from the simulator
    info = learner.tell(proposal, returns)    # one update of the parameters
    theta = learner.mean()                    # the current policy (no exploration)

A :class:`Proposal` carries everything the *runner* needs to execute the batch -- the parameter
vector of each rollout and, for per-step exploration, the acceleration noise -- and everything
needed to run one rollout again later: the update index and one integer noise seed per rollout,
from which the noise is regenerated (``nac-robot replay --episode N`` uses exactly this).

The learner never knows what a DMP is (a flat parameter vector in, returns out; CONVENTIONS 3). How
the rollouts explore is an :class:`Exploration`: :class:`GaussianParameterExploration` is generic;
the per-step exploration on a primitive's acceleration is supplied by the primitive policy
(``nac_robot.policies.primitive``) through an adapter in :mod:`nac_robot.learn_swing`.

Plain numpy; never imports a simulator.

References
----------
J. Peters, S. Schaal, "Natural Actor-Critic", Neurocomputing 71 (2008) 1180-1190:
Table 2, Eqs. 11-12.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple, Protocol, runtime_checkable

import numpy as np

from nac_robot.enac import enac_gradient
from nac_robot.errors import InvalidInputError
from nac_robot.gradient import fisher_normalised_step, fixed_step

SEED_HIGH = 2**62
"""Noise seeds are drawn uniformly from ``[0, SEED_HIGH)`` (fits int64 and JSON exactly)."""


class Perturbation(NamedTuple):
    """The exploration of one batch, as an :class:`Exploration` generates it from noise seeds."""

    params: np.ndarray  # (M, n) parameter vector each rollout runs with
    psi: np.ndarray  # (M, n) sum over the episode of grad_theta log pi (Eq. 12's regressors)
    accel_noise: np.ndarray | None  # (M, K, D) per-step acceleration noise [rad/s^2], or None


@runtime_checkable
class Exploration(Protocol):
    """How rollouts explore around the mean parameters ``theta``.

    ``perturb`` must be a pure function of ``(theta, noise_seeds)``: the same seeds give the same
    perturbation bit for bit (a rollout is replayed from its seed).
    """

    kind: str  # "per_step" or "parameter" (recorded in checkpoints and summaries)

    def perturb(self, theta: np.ndarray, noise_seeds: np.ndarray) -> Perturbation: ...


@dataclass(frozen=True)
class GaussianParameterExploration:
    """Parameter exploration: ``theta_m = theta + eps_m``, ``eps_m ~ N(0, diag(sigma^2))``.

    The perturbation is held for the whole episode, so the episode's log-likelihood gradient is
    ``grad_theta log p(theta_m | theta) = eps_m / sigma^2`` and the exact Fisher matrix of the
    search distribution is ``diag(1 / sigma^2)`` (issue 5's "parameter exploration" option).

    Attributes:
        sigma: standard deviation of the perturbation, a scalar or ``(n,)`` [parameter units].
        n_params: length of theta.
    """

    sigma: float | np.ndarray
    n_params: int
    kind: str = "parameter"

    def __post_init__(self) -> None:
        sigma = np.broadcast_to(np.asarray(self.sigma, dtype=float), (self.n_params,))
        if not (np.all(np.isfinite(sigma)) and np.all(sigma > 0)):
            raise InvalidInputError(f"exploration sigma must be finite and > 0, got {self.sigma}")

    def perturb(self, theta: np.ndarray, noise_seeds: np.ndarray) -> Perturbation:
        sigma = np.broadcast_to(np.asarray(self.sigma, dtype=float), (self.n_params,))
        eps = np.stack(
            [np.random.default_rng(int(s)).standard_normal(self.n_params) for s in noise_seeds]
        )
        eps = eps * sigma  # (M, n)
        return Perturbation(params=theta[None, :] + eps, psi=eps / sigma**2, accel_noise=None)


class Proposal(NamedTuple):
    """One batch of rollouts a learner asks to be run."""

    update: int  # index of the update (0-based) this batch is for
    theta: np.ndarray  # (n,) the mean parameters explored around
    noise_seeds: np.ndarray  # (M,) int64 seed of each rollout's exploration noise
    params: np.ndarray  # (M, n) parameters of each rollout (all == theta for per-step exploration)
    psi: np.ndarray | None  # (M, n) summed grad log pi per rollout (None for black-box learners)
    accel_noise: np.ndarray | None  # (M, K, D) per-step acceleration noise, or None


class UpdateInfo(NamedTuple):
    """What one :meth:`Learner.tell` did (stored per update in the summary's history)."""

    update: int  # index of the update just made
    mean_return: float  # mean return of the batch
    max_return: float  # best return in the batch
    J: float  # estimated expected return of the policy before the step (eNAC's constant)
    gradient_norm: float  # ||w||_2 of the (natural) gradient estimate
    step_norm: float  # ||theta_after - theta_before||_2
    kl_step: float  # 0.5 dtheta^T F dtheta with the Fisher estimate [nats] (nan if none)
    condition_number: float  # of the regression (eNAC) before regularisation
    regularised: bool  # a ridge had to be added


@runtime_checkable
class Learner(Protocol):
    """The ask/tell contract every episodic learner follows (see the module docstring).

    ``ask`` with ``rng=None`` must derive its randomness from the learner's seed and the update
    index only, so that a learner restored with :meth:`load_state_dict` asks for exactly the batch
    an uninterrupted learner would have asked for.
    """

    n_params: int
    batch_size: int

    @property
    def update(self) -> int: ...

    def ask(self, rng: np.random.Generator | None = None) -> Proposal: ...

    def tell(self, proposal: Proposal, returns: np.ndarray) -> UpdateInfo: ...

    def mean(self) -> np.ndarray: ...

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: dict[str, Any]) -> None: ...


def update_rng(seed: int, update: int) -> np.random.Generator:
    """The random generator of update ``update`` of a run with seed ``seed``.

    Derived from ``(seed, update)`` alone (``numpy.random.SeedSequence``), never from a generator's
    running state, so a resumed run draws what the uninterrupted run drew.
    """
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(update)]))


def perturbation_proposal(
    exploration: Exploration,
    theta: np.ndarray,
    *,
    seed: int,
    update: int,
    batch_size: int,
    rng: np.random.Generator | None = None,
) -> Proposal:
    """The batch a perturbation-based learner asks for at update ``update``.

    ``batch_size`` noise seeds are drawn from ``rng`` (default: :func:`update_rng` of ``(seed,
    update)``), and ``exploration`` turns them into the rollouts' parameters, scores ``psi`` and
    per-step noise. Shared by every learner that explores around a mean (eNAC, REINFORCE/GPOMDP,
    PoWER), so they all ask for the very same rollouts under the same seed.
    """
    rng = update_rng(seed, update) if rng is None else rng
    seeds = rng.integers(0, SEED_HIGH, size=batch_size, dtype=np.int64)
    pert = exploration.perturb(theta, seeds)
    return Proposal(
        update=update,
        theta=theta.copy(),
        noise_seeds=seeds,
        params=pert.params,
        psi=pert.psi,
        accel_noise=pert.accel_noise,
    )


def checked_returns(
    proposal: Proposal, returns: np.ndarray, *, update: int, batch_size: int
) -> np.ndarray:
    """``returns`` as a float array ``(batch_size,)``, after checking that ``proposal`` is the one
    asked for at ``update`` and that every return is finite (:class:`InvalidInputError` if not)."""
    if proposal.update != update:
        raise InvalidInputError(
            f"proposal is for update {proposal.update}, but the learner is at update "
            f"{update}: tell() each proposal once, in order"
        )
    returns = np.asarray(returns, dtype=float)
    if returns.shape != (batch_size,) or not np.all(np.isfinite(returns)):
        raise InvalidInputError(
            f"returns must be {batch_size} finite numbers, got shape {returns.shape}"
        )
    return returns


class EpisodicNAC:
    """Episodic Natural Actor-Critic (Table 2): eNAC gradient, then a KL-bounded step.

    Each update runs ``batch_size`` rollouts with the current mean ``theta``, regresses their
    returns on ``[psi_m, 1]`` (Eq. 12, :func:`nac_robot.enac.enac_gradient`) to get the natural
    gradient ``w`` and the value ``J`` of the start state, and moves ``theta`` along ``w``:

    * ``step_rule="kl"`` (default): ``dtheta = sqrt(2 kl / (w^T F w)) w``
      (:func:`nac_robot.gradient.fisher_normalised_step`): to second order the step has a KL
      divergence of ``step_size`` nats between the old and the new rollout distributions.
      ``F`` is the Fisher matrix the regression implies (the sample covariance of ``psi``).
      Bounding the step in the policy's own metric makes it independent of the scale of the
      return and of the parameterisation (Theorem 1's covariance), which is what lets one
      ``step_size`` work from the first update (large return differences) to the last.
    * ``step_rule="fixed"``: ``dtheta = step_size * w`` (the paper's Table 2 actor update).

    With ``n`` parameters, the regression of Eq. 12 has ``n + 1`` unknowns and is determined only
    for ``batch_size >= n + 1`` rollouts. Smaller batches are allowed (``ridge`` regularises the
    regression, :func:`nac_robot.gradient.solve_regression`): the estimate is then the minimum-norm
    natural gradient within the span of the batch's ``psi``, a random-subspace ascent direction,
    which with a KL-bounded step still improves the return on average (tested on a 30-parameter
    quadratic with 8 rollouts per update). On the T-ball swing (71 parameters, 300 episodes) this
    is what works: 30 updates of 10 rollouts beat 4 updates of 72; see
    :mod:`nac_robot.learn_swing` for the measurements. Reusing older rollouts would need
    importance weights (their ``psi`` belong to older policies) and is not done.

    Args:
        theta0: ``(n,)`` initial parameters (the imitated primitive's).
        exploration: how rollouts explore (:class:`Exploration`).
        batch_size: rollouts per update, ``M >= 2``.
        step_size: KL bound [nats] for ``step_rule="kl"``, learning rate for ``"fixed"``; > 0.
        step_rule: ``"kl"`` or ``"fixed"``.
        ridge: relative ridge of the eNAC regression, >= 0.
        seed: seed of the run; update ``u`` draws its noise seeds from :func:`update_rng`.
        fisher: ``(n, n)`` the exact Fisher information of the exploration distribution, or a
            function ``theta -> (n, n)``, if known (it is for Gaussian exploration of a DMP:
            ``nac_robot.policies.primitive``). The KL-bounded step then measures its length with
            it; without it, with the sample covariance of ``psi`` that eNAC returns.
    """

    def __init__(
        self,
        theta0: np.ndarray,
        exploration: Exploration,
        *,
        batch_size: int,
        step_size: float,
        step_rule: Literal["kl", "fixed"] = "kl",
        ridge: float = 1e-6,
        seed: int = 0,
        fisher: np.ndarray | Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        theta0 = np.asarray(theta0, dtype=float)
        if theta0.ndim != 1 or theta0.size == 0 or not np.all(np.isfinite(theta0)):
            raise InvalidInputError(
                f"theta0 must be a finite (n,) vector, got shape {theta0.shape}"
            )
        if int(batch_size) != batch_size or batch_size < 2:
            raise InvalidInputError(f"batch_size must be an integer >= 2, got {batch_size}")
        if not (np.isfinite(step_size) and step_size > 0):
            raise InvalidInputError(f"step_size must be a finite number > 0, got {step_size}")
        if step_rule not in ("kl", "fixed"):
            raise InvalidInputError(f"step_rule must be 'kl' or 'fixed', got {step_rule!r}")
        if not (np.isfinite(ridge) and ridge >= 0):
            raise InvalidInputError(f"ridge must be a finite number >= 0, got {ridge}")
        self.fisher = fisher
        if fisher is not None:
            self._fisher_at(theta0)  # check it once
        self.n_params = int(theta0.size)
        self.batch_size = int(batch_size)
        self.exploration = exploration
        self.step_size = float(step_size)
        self.step_rule = step_rule
        self.ridge = float(ridge)
        self.seed = int(seed)
        self._theta = theta0.copy()
        self._update = 0

    @property
    def update(self) -> int:
        """Number of updates made so far (= index of the next one)."""
        return self._update

    def mean(self) -> np.ndarray:
        """``(n,)`` the current mean parameters (the policy without exploration)."""
        return self._theta.copy()

    def ask(self, rng: np.random.Generator | None = None) -> Proposal:
        """The next batch: ``batch_size`` noise seeds and the rollouts they define."""
        return perturbation_proposal(
            self.exploration,
            self._theta,
            seed=self.seed,
            update=self._update,
            batch_size=self.batch_size,
            rng=rng,
        )

    def tell(self, proposal: Proposal, returns: np.ndarray) -> UpdateInfo:
        """One eNAC update from the returns of ``proposal``'s rollouts (Table 2, Eq. 12)."""
        returns = checked_returns(
            proposal, returns, update=self._update, batch_size=self.batch_size
        )
        assert proposal.psi is not None
        est = enac_gradient(proposal.psi, returns, ridge=self.ridge)
        if self.fisher is not None:
            fisher = self._fisher_at(proposal.theta)
        elif est.fisher is not None:
            fisher = est.fisher
        else:
            fisher = proposal.psi.T @ proposal.psi / len(returns)
        if self.step_rule == "kl":
            dtheta = fisher_normalised_step(est.w, fisher, self.step_size)
        else:
            dtheta = fixed_step(est.w, self.step_size)
        self._theta = self._theta + dtheta
        info = UpdateInfo(
            update=self._update,
            mean_return=float(np.mean(returns)),
            max_return=float(np.max(returns)),
            J=float(est.J),
            gradient_norm=float(np.linalg.norm(est.w)),
            step_norm=float(np.linalg.norm(dtheta)),
            kl_step=float(0.5 * dtheta @ fisher @ dtheta),
            condition_number=float(est.condition_number),
            regularised=bool(est.regularised),
        )
        self._update += 1
        return info

    def _fisher_at(self, theta: np.ndarray) -> np.ndarray:
        assert self.fisher is not None
        f = self.fisher(theta) if callable(self.fisher) else self.fisher
        f = np.asarray(f, dtype=float)
        n = theta.size
        if f.shape != (n, n) or not np.all(np.isfinite(f)):
            raise InvalidInputError(f"fisher must be a finite ({n}, {n}) matrix, got {f.shape}")
        return f

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly: the mean, the update index, and the settings."""
        return {
            "learner": "EpisodicNAC",
            "theta": self._theta.copy(),
            "update": self._update,
            "seed": self.seed,
            "batch_size": self.batch_size,
            "step_size": self.step_size,
            "step_rule": self.step_rule,
            "ridge": self.ridge,
            "exploration": self.exploration.kind,
            "exact_fisher": self.fisher is not None,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`; the settings must match (else InvalidInputError)."""
        if state.get("learner") != "EpisodicNAC":
            raise InvalidInputError(
                f"state is for learner {state.get('learner')!r}, not EpisodicNAC"
            )
        mine = self.state_dict()
        keys = (
            "seed",
            "batch_size",
            "step_size",
            "step_rule",
            "ridge",
            "exploration",
            "exact_fisher",
        )
        for key in keys:
            if state.get(key) != mine[key]:
                raise InvalidInputError(
                    f"state has {key}={state.get(key)!r} but this learner has {key}={mine[key]!r}"
                )
        theta = np.asarray(state["theta"], dtype=float)
        if theta.shape != (self.n_params,) or not np.all(np.isfinite(theta)):
            raise InvalidInputError(
                f"state theta must be a finite ({self.n_params},) vector, got shape {theta.shape}"
            )
        update = int(state["update"])
        if update < 0:
            raise InvalidInputError(f"state update must be >= 0, got {update}")
        self._theta = theta.copy()
        self._update = update


__all__ = [
    "SEED_HIGH",
    "EpisodicNAC",
    "Exploration",
    "GaussianParameterExploration",
    "Learner",
    "Perturbation",
    "Proposal",
    "UpdateInfo",
    "update_rng",
]
