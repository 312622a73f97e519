"""nac_robot: the Natural Actor-Critic (Peters & Schaal, Neurocomputing 71, 2008) for motor skills.

The numerical core exported here (:mod:`~nac_robot.primitives`, :mod:`~nac_robot.policies`,
:mod:`~nac_robot.estimators`, :mod:`~nac_robot.learners`, :mod:`~nac_robot.testbeds`) is plain
numpy and never imports a simulator; the T-ball world lives in :mod:`nac_robot.tball` (MuJoCo),
the swing application in :mod:`nac_robot.swing` (mink for the imitation) and the recordings in
:mod:`nac_robot.recording` (rerun), each imported on its own. ARCHITECTURE.md follows one swing
through them.
"""

import os

# nac_robot simulates headlessly and never renders. dm_control picks an OpenGL backend when it is
# imported and, with MUJOCO_GL unset, tries GLFW first, which warns on machines with no display;
# with MUJOCO_GL=egl it fails where libEGL is missing. Unless the user chose a backend, say "none".
os.environ.setdefault("MUJOCO_GL", "disable")
# The numerical core's linear algebra is on matrices of at most a few hundred rows, where BLAS
# threads gain nothing; on a loaded machine they spin against the simulator's lanes and each
# other. Unless the user chose a thread count, use one. (Takes effect only if numpy was not
# imported before nac_robot.)
for _blas in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_blas, "1")

from nac_robot.errors import (  # noqa: E402
    CheckpointError,
    ConfigError,
    InvalidInputError,
    NacRobotError,
    SimulationError,
)
from nac_robot.estimators import (  # noqa: E402
    GradientEstimate,
    enac_gradient,
    fisher_normalised_step,
    fixed_step,
    gpomdp_gradient,
    reinforce_gradient,
)
from nac_robot.learners import (  # noqa: E402
    EpisodicNAC,
    Learner,
    NaturalActorCritic,
    Proposal,
    UpdateInfo,
)
from nac_robot.primitives import DMP, DMPRollout  # noqa: E402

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
