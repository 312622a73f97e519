"""The comparison's rows: each a learner of the registry with its settings on the swing.

How the settings were tuned: ``experiments/compare_tuning.md``. A row's settings are the
learner's own dataclass (:mod:`nac_robot.learners.registry`), so a name and its check exist once.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from nac_robot.errors import ConfigError
from nac_robot.learners import LearnerSettings, make_settings

_BATCH_CRITIC = {"learn_sigma": False, "reuse": "none", "max_critic_batches": 1, "ess_floor": 0.0}
"""Episodic NAC's batch critic: fixed exploration, each fresh batch regressed alone, then a step."""

ROWS: dict[str, tuple[str, dict[str, Any]]] = {
    # learn-swing's own episodic NAC, every setting its default (ENACSettings): per-step
    # exploration with learned sigmas, the reweighted memory, a KL-sized step per batch
    "enac": ("enac", {}),
    # learn-swing's per-step exploration with the batch critic
    "enac_step": (
        "enac",
        {**_BATCH_CRITIC, "exploration": "per_step", "accel_sigma_radps2": 50.0, "step_size": 1.0},
    ),
    "enac_param": (
        "enac",
        {**_BATCH_CRITIC, "exploration": "parameter", "param_sigma": 1.0, "step_size": 0.5},
    ),
    "reinforce": ("vanilla", {"estimator": "reinforce", "accel_sigma_radps2": 60.0}),
    # GPOMDP at REINFORCE's point, so the two differ in the estimator only
    "gpomdp": ("vanilla", {"estimator": "gpomdp", "accel_sigma_radps2": 60.0}),
    "cma_es": ("cma_es", {"batch_size": 15, "sigma0": 0.3}),
    "power": ("power", {"batch_size": 5, "param_sigma": 1.0, "n_best": 10, "beta": 10.0}),
    # episodic NAC as Table 2 writes it: the critic gathers batches, reweighting earlier rollouts
    # exactly, until its estimate is determined and has converged (or 8 batches); then the actor
    # steps. Learned per-joint exploration. The three Table-2 rows were screened on seed 100
    # (experiments/ENAC_REPORT.md).
    "enac_table2": (
        "enac",
        {
            "exploration": "parameter",
            "param_sigma": 0.1,
            "step_size": 0.5,
            "angle_deg": 60.0,
            "ess_floor": 0.0,
            "max_critic_batches": 8,
        },
    ),
    # the same critic, one step per batch on the whole reweighted memory
    "enac_table2_reuse": (
        "enac",
        {"exploration": "parameter", "param_sigma": 0.5, "step_size": 1.0, "ess_floor": 0.0},
    ),
    # one step per batch, each step halved until the reweighted memory keeps an effective sample
    # size of ess_floor under the new policy
    "enac_table2_ess": (
        "enac",
        {"exploration": "parameter", "param_sigma": 0.1, "step_size": 0.5, "ess_floor": 50.0},
    ),
}
"""Per row, the learner (a registry name) and the settings that differ from its defaults."""

LEARNERS: tuple[str, ...] = tuple(ROWS)
"""The rows of the comparison, in table order."""


def hyperparameters(row: str, overrides: Mapping[str, Any] | None = None) -> LearnerSettings:
    """The settings of ``row`` with ``overrides`` applied (bad names or values: ConfigError)."""
    if row not in ROWS:
        raise ConfigError(f"unknown learner {row!r}; known: {', '.join(LEARNERS)}")
    learner, values = ROWS[row]
    return make_settings(learner, {**values, **(overrides or {})}, label=row)
