"""nac_robot: the Natural Actor-Critic (Peters & Schaal, Neurocomputing 71, 2008) for motor skills.

The numerical core exported here (movement primitives, gradient estimators, learners) is plain
numpy and never imports a simulator; the T-ball world lives in :mod:`nac_robot.tball` (MuJoCo),
the imitation in :mod:`nac_robot.imitation` (mink) and the recordings in
:mod:`nac_robot.recording` (rerun), each imported on its own.
"""

import os

# nac_robot simulates headlessly and never renders. dm_control picks an OpenGL backend when it is
# imported and, with MUJOCO_GL unset, tries GLFW first, which warns on machines with no display;
# with MUJOCO_GL=egl it fails where libEGL is missing. Unless the user chose a backend, say "none".
os.environ.setdefault("MUJOCO_GL", "disable")

from nac_robot.dmp import DMP, DMPRollout  # noqa: E402
from nac_robot.enac import enac_gradient  # noqa: E402
from nac_robot.errors import (  # noqa: E402
    CheckpointError,
    ConfigError,
    InvalidInputError,
    NacRobotError,
    SimulationError,
)
from nac_robot.gradient import (  # noqa: E402
    GradientEstimate,
    fisher_normalised_step,
    fixed_step,
)
from nac_robot.learner import EpisodicNAC, Learner, Proposal, UpdateInfo  # noqa: E402
from nac_robot.lstdq import NaturalActorCritic  # noqa: E402
from nac_robot.vanilla import gpomdp_gradient, reinforce_gradient  # noqa: E402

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
