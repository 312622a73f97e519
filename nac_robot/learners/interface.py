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
explore is an :class:`~nac_robot.policies.exploration.Exploration`. :class:`MeanLearner` holds
what the learners that explore around a mean share: the checks of their arguments, ``ask``, and
the state a checkpoint stores.

Plain numpy; never imports a simulator.

References:
    J. Peters, S. Schaal, "Natural Actor-Critic", Neurocomputing 71 (2008) 1180-1190:
    Table 2, Eqs. 11-12.
"""

from __future__ import annotations

from typing import Any, ClassVar, NamedTuple, Protocol, runtime_checkable

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.policies.exploration import Exploration

SEED_HIGH = 2**62
"""Noise seeds are drawn uniformly from ``[0, SEED_HIGH)`` (fits int64 and JSON exactly)."""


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


class UpdateReport(Protocol):
    """What :meth:`Learner.tell` reports: the fields of :class:`UpdateInfo`, which a learner may
    extend with its own (:class:`~nac_robot.learners.table2.Table2UpdateInfo`)."""

    @property
    def update(self) -> int: ...
    @property
    def mean_return(self) -> float: ...
    @property
    def max_return(self) -> float: ...
    @property
    def J(self) -> float: ...  # noqa: N802 (the paper's symbol)
    @property
    def gradient_norm(self) -> float: ...
    @property
    def step_norm(self) -> float: ...
    @property
    def kl_step(self) -> float: ...
    @property
    def condition_number(self) -> float: ...
    @property
    def regularised(self) -> bool: ...
    def _asdict(self) -> dict[str, Any]: ...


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

    def tell(self, proposal: Proposal, returns: np.ndarray) -> UpdateReport: ...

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
    """The report of one update from the batch's returns and the step ``dtheta`` it took.

    Args:
        update: Index of the update.
        returns: The batch's returns. # (M,)
        dtheta: The change of the mean parameters. # (n,)
        J: The estimated return before the step (default: the batch's mean return).
        gradient: The gradient estimate stepped along (None: the learner has none).
        fisher: The Fisher matrix the step's KL is measured with (None: no KL). # (n, n)
        condition_number: Of the learner's regression, if any.
        regularised: A ridge had to be added to that regression.
    """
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

    ``ask`` draws the batch with :func:`perturbation_proposal`, so every such learner asks for
    the very same rollouts under the same seed. A subclass sets :attr:`NAME`, makes its update in
    ``tell``, and lists in :meth:`_settings` what a resumed run must share with it.

    Args:
        theta0: Initial parameters. # (n,)
        exploration: How rollouts explore.
        batch_size: Rollouts per update, at least ``min_batch_size``.
        seed: Seed of the run; update ``u`` draws its noise seeds from :func:`update_rng`.
        min_batch_size: The least batch the learner's update can use.
    """

    NAME: ClassVar[str] = ""

    def __init__(
        self,
        theta0: np.ndarray,
        exploration: Exploration,
        *,
        batch_size: int,
        seed: int,
        min_batch_size: int = 2,
    ) -> None:
        theta = checked_theta0(theta0)
        if int(batch_size) != batch_size or batch_size < min_batch_size:
            raise InvalidInputError(
                f"batch_size must be an integer >= {min_batch_size}, got {batch_size}"
            )
        self.n_params = int(theta.size)
        self.batch_size = int(batch_size)
        self.exploration = exploration
        self.seed = int(seed)
        self._theta = theta.copy()
        self._update = 0

    @property
    def update(self) -> int:
        """Number of updates made so far (= index of the next one)."""
        return self._update

    def mean(self) -> np.ndarray:
        """The current mean parameters (the policy without exploration). # (n,)"""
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

    def _checked_returns(self, proposal: Proposal, returns: np.ndarray) -> np.ndarray:
        return checked_returns(proposal, returns, update=self._update, batch_size=self.batch_size)

    def _settings(self) -> dict[str, Any]:
        """The settings a checkpoint must share with this learner to be resumed by it."""
        return {"seed": self.seed, "batch_size": self.batch_size}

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


__all__ = [
    "SEED_HIGH",
    "Learner",
    "MeanLearner",
    "Proposal",
    "UpdateInfo",
    "UpdateReport",
    "check_positive",
    "check_state",
    "checked_returns",
    "checked_theta0",
    "perturbation_proposal",
    "update_info",
    "update_rng",
]
