"""The ask/tell interface between a learner and the episodes it learns from.

Every episodic learner (:mod:`~nac_robot.learners.enac`, :mod:`~nac_robot.learners.vanilla`,
:mod:`~nac_robot.learners.cma_es`, :mod:`~nac_robot.learners.power`) is driven the same way::

    proposal = learner.ask()                  # a batch of M rollouts to run
    returns = run(proposal)                   # (M,) episode returns, from the simulator
    info = learner.tell(proposal, returns)    # one update of the parameters
    theta = learner.mean()                    # the current policy (no exploration)

A :class:`Proposal` carries everything the *runner* needs to execute the batch -- the parameter
vector of each rollout and, for per-step exploration, the acceleration noise -- and everything
needed to run one rollout again later: the update index and one integer noise seed per rollout,
from which the noise is regenerated (``nac-robot replay --episode N`` uses exactly this).

The learner never knows what a DMP is (a flat parameter vector in, returns out). How the rollouts
explore is a :class:`~nac_robot.policies.exploration.GaussianExploration`. :class:`MeanLearner`
holds what the learners that explore around a mean share: the checks of their arguments, ``ask``,
the exploration's metric, and the state a checkpoint stores. Every learner reports the same
:class:`UpdateInfo`, so the loop and the records never ask which learner they hold.

References:
    J. Peters, S. Schaal, "Natural Actor-Critic", Neurocomputing 71 (2008) 1180-1190:
    Table 2, Eqs. 11-12.
"""

from __future__ import annotations

from typing import Any, ClassVar, NamedTuple, Protocol

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.policies.exploration import GaussianExploration, Perturbation


class Proposal(NamedTuple):
    """One batch of rollouts a learner asks to be run."""

    update: int  # index of the update (0-based) this batch is for
    theta: np.ndarray  # (n,) the mean parameters explored around
    noise_seeds: np.ndarray  # (M,) int64 seed of each rollout's exploration noise
    params: np.ndarray  # (M, n) parameters of each rollout (all == theta for per-step exploration)
    psi: np.ndarray | None  # (M, n) summed grad log pi per rollout (None for black-box learners)
    accel_noise: np.ndarray | None  # (M, K, D) per-step acceleration noise, or None


class CriticInfo(NamedTuple):
    """What the critic of the episodic NAC (Table 2) and its actor did in one update."""

    stepped: bool  # the actor stepped after this batch
    actor_steps: int  # actor steps so far (after this one)
    critic_batches: int  # batches gathered for the next estimate (0 right after a step)
    ess: float  # effective sample size of the memory under the policy it estimated at
    memory_size: int  # rollouts in the memory
    critic_angle_deg: float  # Fisher angle to the previous estimate at the same theta (nan: none)
    ess_after_step: float  # ESS of the memory under the new theta (nan: no step)
    effective_dof: float  # directions the weighted data determine (<= n)
    ridge: float  # the Fisher ridge's lambda used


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
    critic: CriticInfo | None = None  # the critic's figures (None: the learner has no critic)


class Learner(Protocol):
    """The ask/tell contract every episodic learner follows (see the module docstring): ``ask``
    with ``rng=None`` derives its randomness from the learner's seed and the update index only, so
    that a learner restored with :meth:`load_state_dict` asks for exactly the batch an
    uninterrupted learner would have asked for."""

    n_params: int  # length of theta (the task's parameters, and learned log sigmas)
    batch_size: int

    @property
    def exploration(self) -> GaussianExploration | None:
        """How its rollouts explore (None: a black-box learner with its own sampling)."""
        ...

    @property
    def update(self) -> int: ...
    def ask(self, rng: np.random.Generator | None = None) -> Proposal: ...
    def tell(self, proposal: Proposal, returns: np.ndarray) -> UpdateInfo: ...
    def state_dict(self) -> dict[str, Any]: ...
    def load_state_dict(self, state: dict[str, Any]) -> None: ...

    @property
    def theta(self) -> np.ndarray:
        """``(n_params,)`` the full policy parameters (``mean()`` and any log sigmas)."""

    def mean(self) -> np.ndarray:
        """The policy without exploration, as the task runs it."""

    def step_metric(self, theta: np.ndarray) -> np.ndarray | None:
        """``(n, n)`` the exact Fisher matrix at the full ``theta``, in which the angle between
        successive steps is measured (None: the learner has no such metric)."""


def update_rng(seed: int, update: int) -> np.random.Generator:
    """The random generator of update ``update`` of a run with seed ``seed``: derived from
    ``(seed, update)`` alone (``numpy.random.SeedSequence``), never from a generator's running
    state, so a resumed run draws what the uninterrupted run drew."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(update)]))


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


def update_info(
    update: int,
    returns: np.ndarray,
    dtheta: np.ndarray,
    *,
    J: float | None = None,
    gradient: np.ndarray | None = None,
    fisher: np.ndarray | None = None,
    condition_number: float = float("nan"),
    regularised: bool = False,
) -> UpdateInfo:
    """The report of update ``update`` from the batch's returns ``(M,)`` and the step ``dtheta``
    ``(n,)`` it took: ``J`` the estimated return before the step (default: the mean return),
    ``gradient`` the estimate stepped along and ``fisher`` ``(n, n)`` the matrix the step's KL is
    measured with (None: the learner has none), ``condition_number`` of the learner's regression
    and ``regularised`` whether a ridge had to be added to it."""
    return UpdateInfo(
        update=update,
        mean_return=float(np.mean(returns)),
        max_return=float(np.max(returns)),
        J=float(np.mean(returns)) if J is None else float(J),
        gradient_norm=float("nan") if gradient is None else float(np.linalg.norm(gradient)),
        step_norm=float(np.linalg.norm(dtheta)),
        kl_step=float("nan") if fisher is None else float(0.5 * dtheta @ fisher @ dtheta),
        condition_number=float(condition_number),
        regularised=bool(regularised),
    )


def checked_theta0(theta0: np.ndarray, min_size: int = 1, why: str = "") -> np.ndarray:
    """``theta0`` as a finite float vector of at least ``min_size`` entries (else an error)."""
    theta = np.asarray(theta0, dtype=float)
    if theta.ndim != 1 or theta.size < max(min_size, 1) or not np.all(np.isfinite(theta)):
        at_least = f" with n >= {min_size}{why}" if min_size > 1 else ""
        raise InvalidInputError(
            f"theta0 must be a finite (n,) vector{at_least}, got shape {theta.shape}"
        )
    return theta


def check_positive(name: str, value: float) -> None:
    """A finite number > 0 (a step size, a learning rate), else :class:`InvalidInputError`."""
    if not (np.isfinite(value) and value > 0):
        raise InvalidInputError(f"{name} must be a finite number > 0, got {value}")


def check_state(state: dict[str, Any], learner: str, settings: dict[str, Any]) -> None:
    """A checkpointed ``state`` is one of ``learner`` with exactly these ``settings``."""
    if state.get("learner") != learner:
        raise InvalidInputError(f"state is for learner {state.get('learner')!r}, not {learner}")
    for key, mine in settings.items():
        if state.get(key) != mine:
            raise InvalidInputError(
                f"state has {key}={state.get(key)!r} but this learner has {key}={mine!r}"
            )


class MeanLearner:
    """What the learners that explore around a mean ``theta`` share (eNAC, vanilla, PoWER).

    ``ask`` draws ``batch_size`` noise seeds from :func:`update_rng` of ``(seed, update)`` and the
    exploration turns them into the batch, so every such learner asks for the very same rollouts
    under the same seed. theta is the exploration's full parameter vector: the task's parameters
    and, where the exploration learns them, its log standard deviations. A subclass sets
    :attr:`NAME`, makes its update in ``tell``, and lists in :meth:`_settings` what a resumed run
    must share with it.

    Args:
        task_theta0: ``(n_task,)`` initial parameters of the task (the primitive's, and its log
            time scale if the exploration is timed).
        batch_size: Rollouts per update, at least ``min_batch_size`` (the least batch the
            learner's update can use).
    """

    NAME: ClassVar[str] = ""

    def __init__(
        self,
        task_theta0: np.ndarray,
        exploration: GaussianExploration,
        *,
        batch_size: int,
        seed: int,
        min_batch_size: int = 2,
    ) -> None:
        if not isinstance(exploration, GaussianExploration):
            raise InvalidInputError(
                f"exploration must be a GaussianExploration, got {type(exploration).__name__}"
            )
        if int(batch_size) != batch_size or batch_size < min_batch_size:
            raise InvalidInputError(
                f"batch_size must be an integer >= {min_batch_size}, got {batch_size}"
            )
        if exploration.mirrored and batch_size % 2:
            raise InvalidInputError(
                f"mirrored exploration needs an even batch_size, got {batch_size}"
            )
        self.exploration = exploration
        self._theta = exploration.initial_theta(checked_theta0(task_theta0))
        self.n_params = int(self._theta.size)
        self.batch_size = int(batch_size)
        self.seed = int(seed)
        self._update = 0
        self._pending: tuple[int, np.ndarray, Perturbation] | None = None

    @property
    def update(self) -> int:
        """Number of updates made so far (= index of the next one)."""
        return self._update

    @property
    def theta(self) -> np.ndarray:
        """The full policy parameters (the task's and any learned log sigmas). # (n,)"""
        return self._theta.copy()

    def mean(self) -> np.ndarray:
        """The current mean parameters (the policy without exploration). # (n_task,)"""
        return self.exploration.task_params(self._theta)

    def step_metric(self, theta: np.ndarray) -> np.ndarray:
        """The exploration's exact Fisher matrix at ``theta``. # (n, n)"""
        return self.exploration.fisher(theta)

    def ask(self, rng: np.random.Generator | None = None) -> Proposal:
        """The next batch: ``batch_size`` noise seeds and the rollouts they define."""
        rng = update_rng(self.seed, self._update) if rng is None else rng
        seeds = self.exploration.draw_seeds(rng, self.batch_size)
        pert = self.exploration.perturb(self._theta, seeds)
        self._pending = (self._update, seeds.copy(), pert)
        return Proposal(
            update=self._update,
            theta=self.mean(),
            noise_seeds=seeds,
            params=pert.params,
            psi=pert.psi,
            accel_noise=pert.accel_noise,
        )

    def _perturbation(self, proposal: Proposal) -> Perturbation:
        """The exploration of ``proposal``'s batch (as :meth:`ask` drew it, or drawn again from
        its seeds at the current theta)."""
        if self._pending is not None:
            update, seeds, pert = self._pending
            if update == proposal.update and np.array_equal(seeds, proposal.noise_seeds):
                return pert
        return self.exploration.perturb(self._theta, proposal.noise_seeds)

    def _checked_returns(self, proposal: Proposal, returns: np.ndarray) -> np.ndarray:
        return checked_returns(proposal, returns, update=self._update, batch_size=self.batch_size)

    def _settings(self) -> dict[str, Any]:
        """The settings a checkpoint must share with this learner to be resumed by it."""
        ex = self.exploration
        return {
            "seed": self.seed,
            "batch_size": self.batch_size,
            "n_params": self.n_params,
            "exploration": ex.kind,
            "learn_sigma": ex.learn_sigma,
        }

    def _extra_state(self) -> dict[str, Any]:
        """State beyond the mean and the update index (e.g. a memory of rollouts)."""
        return {}

    def _load_extra_state(self, state: dict[str, Any]) -> None:
        """Restore :meth:`_extra_state` (checked; called before the mean is replaced)."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly: the mean, the update index, the settings."""
        return {
            "learner": self.NAME,
            "theta": self._theta.copy(),
            "update": self._update,
            **self._extra_state(),
            **self._settings(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`; the settings must match (else InvalidInputError)."""
        check_state(state, self.NAME, self._settings())
        theta = np.asarray(state["theta"], dtype=float)
        if theta.shape != (self.n_params,) or not np.all(np.isfinite(theta)):
            raise InvalidInputError(
                f"state theta must be a finite ({self.n_params},) vector, got shape {theta.shape}"
            )
        update = int(state["update"])
        if update < 0:
            raise InvalidInputError(f"state update must be >= 0, got {update}")
        self._load_extra_state(state)
        self._theta = theta.copy()
        self._update = update
        self._pending = None
