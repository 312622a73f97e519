"""Policy-gradient estimators: eNAC, its Fisher ridge and importance weights, LSTD-Q, vanilla."""

from nac_robot.estimators.enac import enac_gradient, episode_sums
from nac_robot.estimators.estimate import (
    MAX_CONDITION,
    GradientEstimate,
    RegressionSolution,
    solve_regression,
)
from nac_robot.estimators.fisher_ridge import (
    RegressionEstimate,
    enac_fisher_ridge,
    fisher_angle_deg,
)
from nac_robot.estimators.importance import (
    effective_sample_size,
    mixture_log_weights,
    normalised_weights,
)
from nac_robot.estimators.lstdq import (
    LSTDQCritic,
    angle_between,
    lstdq_gradient,
    quadratic_features,
)
from nac_robot.estimators.steps import fisher_normalised_step, fixed_step, trust_region_step
from nac_robot.estimators.vanilla import gpomdp_gradient, reinforce_gradient

__all__ = [
    "MAX_CONDITION",
    "GradientEstimate",
    "LSTDQCritic",
    "RegressionEstimate",
    "RegressionSolution",
    "angle_between",
    "effective_sample_size",
    "enac_fisher_ridge",
    "enac_gradient",
    "episode_sums",
    "fisher_angle_deg",
    "fisher_normalised_step",
    "fixed_step",
    "gpomdp_gradient",
    "lstdq_gradient",
    "mixture_log_weights",
    "normalised_weights",
    "quadratic_features",
    "reinforce_gradient",
    "solve_regression",
    "trust_region_step",
]
