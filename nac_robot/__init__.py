"""nac_robot: the Natural Actor-Critic (Peters & Schaal, Neurocomputing 71, 2008) for motor skills.

The numerical core exported here (:mod:`~nac_robot.primitives`, :mod:`~nac_robot.policies`,
:mod:`~nac_robot.estimators`, :mod:`~nac_robot.learners`, :mod:`~nac_robot.testbeds`) is plain
numpy and never imports a simulator; the T-ball world lives in :mod:`nac_robot.tball` (MuJoCo),
the swing application in :mod:`nac_robot.swing` (mink for the imitation) and the recordings in
:mod:`nac_robot.recording` (rerun), each imported on its own. ARCHITECTURE.md follows one swing
through them.
"""

from nac_robot.errors import (
    CheckpointError,
    ConfigError,
    InvalidInputError,
    NacRobotError,
    SimulationError,
)
from nac_robot.estimators import (
    GradientEstimate,
    enac_gradient,
    fisher_normalised_step,
    fixed_step,
    gpomdp_gradient,
    reinforce_gradient,
)
from nac_robot.learners import EpisodicNAC, Learner, NaturalActorCritic, Proposal, UpdateInfo
from nac_robot.primitives import DMP, DMPRollout

__version__ = "0.1.0"

__all__ = [
    "DMP",
    "CheckpointError",
    "ConfigError",
    "DMPRollout",
    "EpisodicNAC",
    "GradientEstimate",
    "InvalidInputError",
    "Learner",
    "NacRobotError",
    "NaturalActorCritic",
    "Proposal",
    "SimulationError",
    "UpdateInfo",
    "__version__",
    "enac_gradient",
    "fisher_normalised_step",
    "fixed_step",
    "gpomdp_gradient",
    "reinforce_gradient",
]
