"""Stochastic policies with their log-likelihood gradients, and how rollouts explore (numpy)."""

from nac_robot.policies.exploration import (
    Exploration,
    ExplorationPolicy,
    GaussianParameterExploration,
    Perturbation,
    PrimitiveExploration,
)
from nac_robot.policies.learned_exploration import (
    LearnedGaussianExploration,
    RolloutStats,
    primitive_exploration,
)
from nac_robot.policies.linear_gaussian import LinearGaussianPolicy
from nac_robot.policies.primitive import (
    ParameterExplorationPolicy,
    PrimitiveRollouts,
    StepExplorationPolicy,
)

__all__ = [
    "Exploration",
    "ExplorationPolicy",
    "GaussianParameterExploration",
    "LearnedGaussianExploration",
    "LinearGaussianPolicy",
    "ParameterExplorationPolicy",
    "Perturbation",
    "PrimitiveExploration",
    "PrimitiveRollouts",
    "RolloutStats",
    "StepExplorationPolicy",
    "primitive_exploration",
]
