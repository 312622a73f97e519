"""Stochastic policies with their log-likelihood gradients, and how rollouts explore (numpy)."""

from nac_robot.policies.exploration import (
    SEED_HIGH,
    ExplorationKind,
    GaussianExploration,
    Perturbation,
    RolloutStats,
    Sigmas,
    primitive_exploration,
)
from nac_robot.policies.linear_gaussian import LinearGaussianPolicy

__all__ = [
    "SEED_HIGH",
    "ExplorationKind",
    "GaussianExploration",
    "LinearGaussianPolicy",
    "Perturbation",
    "RolloutStats",
    "Sigmas",
    "primitive_exploration",
]
