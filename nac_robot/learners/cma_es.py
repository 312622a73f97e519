"""CMA-ES on a flat parameter vector behind the ask/tell :class:`~nac_robot.learners.Learner`.

CMA-ES (Hansen & Ostermeier 2001; Hansen, "The CMA evolution strategy: a tutorial", 2016) is the
black-box baseline a practitioner would otherwise pick for DMP parameters (e.g. Stulp & Sigaud,
"Robot skill learning: from reinforcement learning to evolution strategies", Paladyn 2013). It
samples ``theta_m ~ N(m, sigma^2 C)`` once per episode (parameter exploration), ranks the episodes
by fitness and moves the mean to a weighted average of the best half, adapting ``sigma`` and ``C``
as it goes. The implementation is the ``cma`` package (N. Hansen's pycma); this module only adapts
it:

* :meth:`CMAES.ask` returns the population as ``Proposal.params`` (``psi`` and ``accel_noise`` are
  ``None``: CMA-ES uses no likelihood gradient), ``tell`` hands ``fitness = -return`` to the
  strategy (pycma minimises).
* Determinism: pycma draws its samples through its ``randn`` option; here that is a
  :class:`_UpdateRandn` whose generator is reset to
  :func:`~nac_robot.learners.interface.update_rng` ``(seed, u)`` before the ``ask`` of update
  ``u``, so a population depends on the seed, the update index and
  the strategy's state only, never on numpy's global random state. ``noise_seeds`` of the proposal
  are the integers drawn from that same generator (recorded, not needed for a replay: the
  population's parameters are stored in the proposal).
* :meth:`CMAES.state_dict` is a pickle of the strategy object (a ``uint8`` array, so it travels in
  a checkpoint's ``npz``). A pickle restores pycma's state exactly; it is only as portable as the
  pycma version that wrote it (the version is recorded and checked).

Plain numpy + cma; never imports a simulator.
"""

from __future__ import annotations

import pickle
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.learners.interface import (
    SEED_HIGH,
    Proposal,
    UpdateInfo,
    check_positive,
    check_state,
    checked_returns,
    checked_theta0,
    update_info,
    update_rng,
)
from nac_robot.policies.exploration import GaussianExploration


class _UpdateRandn:
    """pycma's ``randn(*shape)`` from a generator the learner resets per update (picklable)."""

    def __init__(self) -> None:
        self.rng = np.random.default_rng(0)

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


def _cma() -> Any:
    try:
        import cma  # noqa: PLC0415
    except ModuleNotFoundError as exc:  # pragma: no cover - cma is a dependency
        raise InvalidInputError(
            "the CMA-ES learner needs the 'cma' package: pip install cma"
        ) from exc
    return cma


def default_popsize(n_params: int) -> int:
    """pycma's default population size ``4 + floor(3 ln n)`` (16 for the swing's 70 weights)."""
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
        seed: seed of the run.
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
        cma = _cma()
        self.n_params = int(theta0.size)
        self.batch_size = int(popsize)
        self.sigma0 = float(sigma0)
        self.seed = int(seed)
        self.cma_version = str(cma.__version__)
        self._randn = _UpdateRandn()
        opts = dict(options or {})
        opts.update(
            {
                "popsize": self.batch_size,
                "randn": self._randn,
                "seed": self.seed % (2**32 - 1) + 1,  # unused with a custom randn; set anyway
                "verbose": -9,
                "verb_disp": 0,
                "verb_log": 0,
                "tolx": 0,  # run the whole budget: never stop on pycma's own criteria
                "tolfun": 0,
                "tolfunhist": 0,
                "tolstagnation": 10**9,
            }
        )
        self.options = {k: v for k, v in opts.items() if k != "randn"}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "seed will never be used" with a custom randn
            self._es = cma.CMAEvolutionStrategy(theta0.copy(), self.sigma0, opts)
        self._update = 0
        self._asked: list[np.ndarray] | None = None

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
        self._randn.rng = update_rng(self.seed, self._update) if rng is None else rng
        seeds = self._randn.rng.integers(0, SEED_HIGH, size=self.batch_size, dtype=np.int64)
        solutions = self._es.ask()
        self._asked = solutions
        return Proposal(
            update=self._update,
            theta=self.mean(),
            noise_seeds=seeds,
            params=np.array(solutions, dtype=float),  # (M, n)
            psi=None,
            accel_noise=None,
        )

    def tell(self, proposal: Proposal, returns: np.ndarray) -> UpdateInfo:
        """Rank the population by ``-returns`` and update mean, sigma and covariance."""
        returns = checked_returns(
            proposal, returns, update=self._update, batch_size=self.batch_size
        )
        solutions = self._asked
        if solutions is None or not np.array_equal(np.array(solutions), proposal.params):
            solutions = [np.array(p, dtype=float) for p in proposal.params]
        before = self.mean()
        self._es.tell(solutions, list(-returns))
        self._asked = None
        after = self.mean()
        axes = np.asarray(self._es.D)  # the covariance's axis lengths
        condition = float(axes.max() / axes.min()) ** 2 if np.all(axes > 0) else float("inf")
        info = update_info(self._update, returns, after - before, condition_number=condition)
        self._update += 1
        return info

    def _settings(self) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "batch_size": self.batch_size,
            "sigma0": self.sigma0,
            "cma_version": self.cma_version,
        }

    def state_dict(self) -> dict[str, Any]:
        """The pickled strategy (``es_pickle``, uint8 array), the update index and the settings."""
        blob = pickle.dumps(self._es, protocol=4)
        return {
            "learner": "CMAES",
            "update": self._update,
            "es_pickle": np.frombuffer(blob, dtype=np.uint8).copy(),
            **self._settings(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (settings, including pycma's version, must match)."""
        check_state(state, "CMAES", self._settings())
        blob = np.asarray(state["es_pickle"], dtype=np.uint8).tobytes()
        try:
            es = pickle.loads(blob)  # noqa: S301 - our own checkpoint, written by state_dict
        except Exception as exc:
            raise InvalidInputError(f"the CMA-ES state cannot be unpickled: {exc}") from exc
        self._es = es
        randn = es.opts["randn"]
        if not isinstance(randn, _UpdateRandn):
            raise InvalidInputError(
                "the CMA-ES state was not written by nac_robot.learners.cma_es.CMAES"
            )
        self._randn = randn
        sampler = getattr(es, "sm", None)
        if sampler is not None and hasattr(sampler, "randn"):
            sampler.randn = randn  # the same object after unpickling; keep it explicit
        self._update = int(state["update"])
        self._asked = None


__all__ = ["CMAES", "CMAESSettings", "default_popsize"]
