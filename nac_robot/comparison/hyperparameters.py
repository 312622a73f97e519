"""Each learner's hyperparameters on the swing, and the checks of a user's overrides.

How the defaults were tuned: ``experiments/compare_tuning.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from nac_robot.errors import ConfigError

DEFAULT_HYPERPARAMETERS: dict[str, dict[str, Any]] = {
    # learn-swing's own per-step setting (the grid below found nothing clearly better)
    "enac_step": {"batch_size": 10, "accel_sigma_radps2": 50.0, "step_size": 1.0},
    "enac_param": {"batch_size": 10, "param_sigma": 1.0, "step_size": 0.5},
    "reinforce": {
        "batch_size": 10,
        "accel_sigma_radps2": 60.0,
        "step_size": 2.0,
        "step_rule": "kl",
    },
    # GPOMDP at REINFORCE's point, so the two differ in the estimator only
    "gpomdp": {"batch_size": 10, "accel_sigma_radps2": 60.0, "step_size": 2.0, "step_rule": "kl"},
    "cma_es": {"batch_size": 15, "sigma0": 0.3},
    "power": {"batch_size": 5, "param_sigma": 1.0, "n_best": 10, "beta": 10.0},
    # episodic NAC as Table 2 writes it (Table2NAC): the critic gathers batches, reweighting
    # earlier rollouts exactly, until its estimate is determined and has converged (or 8
    # batches); then the actor steps. Learned per-joint exploration. The three Table-2 rows were
    # screened on seed 100 (experiments/ENAC_REPORT.md).
    "enac_table2": {
        "batch_size": 10,
        "exploration": "parameter",
        "sigma": 0.1,
        "learn_sigma": True,
        "step_size": 0.5,
        "angle_deg": 60.0,
        "memory": 300,
        "ess_floor": 0.0,
        "max_critic_batches": 8,
        "ridge": 0.0,
    },
    # the same critic, one step per batch on the whole reweighted memory
    "enac_table2_reuse": {
        "batch_size": 10,
        "exploration": "parameter",
        "sigma": 0.5,
        "learn_sigma": True,
        "step_size": 1.0,
        "angle_deg": 30.0,
        "memory": 300,
        "ess_floor": 0.0,
        "max_critic_batches": 1,
        "ridge": 0.0,
    },
    # one step per batch, each step halved until the reweighted memory keeps an effective sample
    # size of ess_floor under the new policy
    "enac_table2_ess": {
        "batch_size": 10,
        "exploration": "parameter",
        "sigma": 0.1,
        "learn_sigma": True,
        "step_size": 0.5,
        "angle_deg": 30.0,
        "memory": 300,
        "ess_floor": 50.0,
        "max_critic_batches": 1,
        "ridge": 0.0,
    },
}
"""Per learner, its hyperparameters on the swing (``experiments/compare_tuning.md``)."""

TABLE2_LEARNERS: tuple[str, ...] = ("enac_table2", "enac_table2_reuse", "enac_table2_ess")
"""The rows of the Table-2 episodic NAC (:class:`nac_robot.learners.Table2NAC`)."""

_MAY_BE_ZERO = frozenset({"ess_floor", "ridge"})
"""Hyperparameters that may be 0 (every other number must be > 0)."""

LEARNERS: tuple[str, ...] = tuple(DEFAULT_HYPERPARAMETERS)
"""The learners of the comparison, in table order."""


def hyperparameters(learner: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The defaults of ``learner`` with ``overrides`` applied (unknown names are a ConfigError)."""
    if learner not in DEFAULT_HYPERPARAMETERS:
        raise ConfigError(f"unknown learner {learner!r}; known: {', '.join(LEARNERS)}")
    hp = dict(DEFAULT_HYPERPARAMETERS[learner])
    for k, v in (overrides or {}).items():
        if k not in hp:
            raise ConfigError(
                f"learner {learner!r} has no hyperparameter {k!r}; it has: {', '.join(sorted(hp))}"
            )
        try:
            if isinstance(hp[k], bool):
                if str(v).lower() not in ("true", "false", "1", "0"):
                    raise ValueError(v)
                hp[k] = str(v).lower() in ("true", "1")
            else:
                hp[k] = type(hp[k])(v)
        except ValueError as exc:
            raise ConfigError(f"{learner}.{k} must be a {type(hp[k]).__name__}, got {v!r}") from exc
    if hp.get("step_rule", "kl") not in ("kl", "fixed", "natural"):
        raise ConfigError(
            f"{learner}.step_rule must be 'kl', 'fixed' or 'natural', got {hp['step_rule']!r}"
        )
    positive = [
        k
        for k, v in hp.items()
        if isinstance(v, int | float)
        and not isinstance(v, bool)
        and not (v > 0 or (k in _MAY_BE_ZERO and v == 0))
    ]
    if hp.get("exploration", "per_step") not in ("per_step", "parameter"):
        raise ConfigError(
            f"{learner}.exploration must be 'per_step' or 'parameter', got {hp['exploration']!r}"
        )
    if positive:
        raise ConfigError(f"{learner}: {', '.join(positive)} must be > 0")
    if int(hp["batch_size"]) < 2:
        raise ConfigError(f"{learner}: batch_size must be >= 2, got {hp['batch_size']}")
    return hp


__all__ = ["DEFAULT_HYPERPARAMETERS", "LEARNERS", "TABLE2_LEARNERS", "hyperparameters"]
