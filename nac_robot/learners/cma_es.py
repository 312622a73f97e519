"""CMA-ES on a flat parameter vector behind the ask/tell :class:`~nac_robot.learners.Learner`.

CMA-ES (Hansen & Ostermeier 2001; Hansen, "The CMA evolution strategy: a tutorial", 2016) is the
black-box baseline a practitioner would otherwise pick for DMP parameters (e.g. Stulp & Sigaud,
"Robot skill learning: from reinforcement learning to evolution strategies", Paladyn 2013). It
samples ``theta_m ~ N(m, sigma^2 C)`` once per episode (parameter exploration), ranks the episodes
by fitness and moves the mean to a weighted average of the best half, adapting ``sigma`` and ``C``
as it goes. The implementation is the ``cma`` package (N. Hansen's pycma); this module adapts it:

* :meth:`CMAES.ask` returns the population as ``Proposal.params`` (``psi`` and ``accel_noise`` are
  ``None``: CMA-ES uses no likelihood gradient); ``tell`` hands ``fitness = -return`` to pycma,
  which minimises.
* pycma draws its samples through its ``randn`` option, here a :class:`_UpdateRandn` whose
  generator is reset to :func:`~nac_robot.learners.interface.update_rng` ``(seed, u)`` before the
  ``ask`` of update ``u``: a population depends on the seed, the update index and the strategy's
  state only, never on numpy's global random state. The proposal's ``noise_seeds`` are drawn from
  that same generator (recorded, not needed for a replay: the proposal stores the parameters).
* :meth:`CMAES.state_dict` is data only: the initial mean and every generation told so far (its
  solutions and fitness values, plain float arrays in a checkpoint's ``npz``; one population per
  update, 15 x 106 floats for the comparison's swing). Loading builds a fresh strategy from the
  constructor's arguments and replays those generations, each ``ask`` from the same generator and
  each ``tell`` of the stored arrays, which leaves pycma in the run's state bit for bit, under the
  pycma version that wrote the state and a learner built with the same arguments (version, seed,
  population, ``sigma0`` and ``theta0`` are checked). Nothing is unpickled, so a run folder
  cannot make the learner run code.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import cma
import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.learners.interface import (
    Proposal,
    UpdateInfo,
    check_positive,
    check_state,
    checked_returns,
    checked_theta0,
    update_info,
    update_rng,
)
from nac_robot.policies.exploration import SEED_HIGH, GaussianExploration


class _UpdateRandn:
    """pycma's ``randn(*shape)`` from a generator the learner resets per update."""

    def __init__(self) -> None:
        self.rng = np.random.default_rng(0)

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


def default_popsize(n_params: int) -> int:
    """pycma's default population size ``4 + floor(3 ln n)`` (17 for the swing's 105 weights)."""
    return 4 + int(3 * np.log(n_params))


@dataclass(frozen=True)
class CMAESSettings:
    """Settings of :class:`CMAES` (values are checked where it is built)."""

    batch_size: int = 15
    """Population size lambda (>= 2)."""
    sigma0: float = 0.3
    """Initial step size [units of theta]."""


class CMAES:
    """CMA-ES as an ask/tell learner (fitness ``-return``).

    Args:
        theta0: ``(n,)`` initial mean (the imitated primitive's parameters).
        sigma0: initial step size [units of theta], > 0: the population starts as
            ``N(theta0, sigma0^2 I)``.
        batch_size: population size ``lambda >= 2`` (default :func:`default_popsize`).
        options: further pycma options (e.g. ``{"CMA_diagonal": True}``); ``seed``, ``randn``,
            ``popsize`` and ``verbose`` are set here.
    """

    def __init__(
        self,
        theta0: np.ndarray,
        sigma0: float,
        *,
        batch_size: int | None = None,
        seed: int = 0,
        options: dict[str, Any] | None = None,
    ) -> None:
        theta0 = checked_theta0(theta0, min_size=2, why=" (pycma's limit)")
        check_positive("sigma0", sigma0)
        popsize = default_popsize(theta0.size) if batch_size is None else batch_size
        if int(popsize) != popsize or popsize < 2:
            raise InvalidInputError(
                f"batch_size (population) must be an integer >= 2, got {popsize}"
            )
        self.n_params = int(theta0.size)
        self.batch_size = int(popsize)
        self.sigma0 = float(sigma0)
        self.seed = int(seed)
        self.cma_version = str(cma.__version__)
        self._theta0 = theta0.copy()
        self.options = {
            **(options or {}),
            "popsize": self.batch_size,
            "seed": self.seed % (2**32 - 1) + 1,  # unused with a custom randn; set anyway
            "verbose": -9,
            "verb_disp": 0,
            "verb_log": 0,
            "tolx": 0,  # run the whole budget: never stop on pycma's own criteria
            "tolfun": 0,
            "tolfunhist": 0,
            "tolstagnation": 10**9,
        }
        self._randn, self._es = self._new_strategy()
        self._update = 0
        self._asked: list[np.ndarray] | None = None
        self._told: list[tuple[np.ndarray, np.ndarray]] = []  # (M, n) solutions, (M,) fitness
        self._own_rng = False  # an ask drew from a caller's generator: not replayable

    def _new_strategy(self) -> tuple[_UpdateRandn, Any]:
        """A fresh pycma strategy at ``theta0`` and ``sigma0``, drawing from its own randn."""
        randn = _UpdateRandn()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "seed will never be used" with a custom randn
            es = cma.CMAEvolutionStrategy(
                self._theta0.copy(), self.sigma0, {**self.options, "randn": randn}
            )
        return randn, es

    exploration: GaussianExploration | None = None  # CMA-ES samples its own population

    @property
    def theta(self) -> np.ndarray:
        """The distribution's mean (CMA-ES's step size and covariance are its own state)."""
        return self.mean()

    def step_metric(self, theta: np.ndarray) -> None:
        """None: CMA-ES has no exact Fisher metric of its steps."""
        return None

    @property
    def update(self) -> int:
        """Number of generations told so far (= index of the next one)."""
        return self._update

    @property
    def sigma(self) -> float:
        """The strategy's current overall step size."""
        return float(self._es.sigma)

    def mean(self) -> np.ndarray:
        """``(n,)`` the distribution mean (the policy without exploration)."""
        return np.array(self._es.mean, dtype=float)

    def ask(self, rng: np.random.Generator | None = None) -> Proposal:
        """The next population, a pure function of ``(seed, update)`` and the strategy state."""
        self._own_rng |= rng is not None
        seeds, solutions = self._ask(update_rng(self.seed, self._update) if rng is None else rng)
        return Proposal(
            update=self._update,
            theta=self.mean(),
            noise_seeds=seeds,
            params=np.array(solutions, dtype=float),  # (M, n)
            psi=None,
            accel_noise=None,
        )

    def tell(self, proposal: Proposal, returns: np.ndarray) -> UpdateInfo:
        """Rank the population by ``-returns`` and update mean, sigma and covariance; pycma tells
        each generation once, after its ``ask``: ``proposal`` is the one this learner's last
        :meth:`ask` returned (its parameters may have been changed since)."""
        returns = checked_returns(
            proposal, returns, update=self._update, batch_size=self.batch_size
        )
        if self._asked is None:
            raise InvalidInputError("CMA-ES tells the generation it asked for: call ask first")
        before = self.mean()
        self._tell(np.array(proposal.params, dtype=float), -returns)
        after = self.mean()
        axes = np.asarray(self._es.D)  # the covariance's axis lengths
        condition = float(axes.max() / axes.min()) ** 2 if np.all(axes > 0) else float("inf")
        info = update_info(self._update, returns, after - before, condition_number=condition)
        self._update += 1
        return info

    def _ask(self, rng: np.random.Generator) -> tuple[np.ndarray, list[np.ndarray]]:
        """The noise seeds and pycma's population, both drawn from ``rng``."""
        self._randn.rng = rng
        seeds = rng.integers(0, SEED_HIGH, size=self.batch_size, dtype=np.int64)
        self._asked = self._es.ask()
        return seeds, self._asked

    def _tell(self, params: np.ndarray, fitness: np.ndarray) -> None:
        """Tell pycma the asked generation (its solutions if ``params`` are them); keep it."""
        solutions = self._asked
        if solutions is None or not np.array_equal(np.array(solutions), params):
            solutions = [np.array(p, dtype=float) for p in params]
        self._es.tell(solutions, list(fitness))
        self._told.append((params.copy(), np.array(fitness, dtype=float)))
        self._asked = None

    def _settings(self) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "batch_size": self.batch_size,
            "sigma0": self.sigma0,
            "cma_version": self.cma_version,
        }

    def state_dict(self) -> dict[str, Any]:
        """The learner as plain arrays: the initial mean ``theta0`` (n,), every generation told
        (``told_params`` (U, M, n), ``told_fitness`` (U, M)), the update index U and the
        settings; InvalidInputError if an ``ask`` drew from a caller's generator (no replay)."""
        if self._own_rng:
            raise InvalidInputError(
                "this CMA-ES run was asked with a caller's generator; its state cannot be replayed"
            )
        m, n = self.batch_size, self.n_params
        return {
            "learner": "CMAES",
            "update": self._update,
            "theta0": self._theta0.copy(),
            "told_params": np.array([p for p, _ in self._told]).reshape(-1, m, n),
            "told_fitness": np.array([f for _, f in self._told]).reshape(-1, m),
            **self._settings(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` by replaying its generations on a fresh strategy
        (InvalidInputError: other settings or pycma version, another initial mean, arrays of the
        wrong shape, or a state that holds a pickle, which is never loaded)."""
        if "es_pickle" in state:
            raise InvalidInputError(
                "this CMA-ES state holds a pickled strategy, which is never loaded (unpickling "
                "can run code); start the run over"
            )
        check_state(state, "CMAES", self._settings())
        u = int(state["update"])
        m, n = self.batch_size, self.n_params
        theta0 = np.asarray(state["theta0"], dtype=float)
        if theta0.shape != (n,) or not np.array_equal(theta0, self._theta0):
            raise InvalidInputError("the CMA-ES state starts from another initial mean theta0")
        params = np.asarray(state["told_params"], dtype=float)
        fitness = np.asarray(state["told_fitness"], dtype=float)
        if params.shape != (u, m, n) or fitness.shape != (u, m):
            raise InvalidInputError(
                f"the CMA-ES state of {u} updates must hold told_params ({u}, {m}, {n}) and "
                f"told_fitness ({u}, {m}); got {params.shape} and {fitness.shape}"
            )
        self._randn, self._es = self._new_strategy()
        self._asked, self._told = None, []
        for k in range(u):
            self._ask(update_rng(self.seed, k))
            self._tell(params[k], fitness[k])
        self._update = u
