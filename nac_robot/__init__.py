"""nac_robot: the Natural Actor-Critic (Peters & Schaal, Neurocomputing 71, 2008) for motor skills.

The numerical core (movement primitives, policies, learners, benchmark tasks) is plain numpy and
never imports a simulator; the T-ball world lives in :mod:`nac_robot.tball`.
"""

import os

# nac_robot simulates headlessly and never renders. dm_control picks an OpenGL backend when it is
# imported and, with MUJOCO_GL unset, tries GLFW first, which warns on machines with no display;
# with MUJOCO_GL=egl it fails where libEGL is missing. Unless the user chose a backend, say "none".
os.environ.setdefault("MUJOCO_GL", "disable")

from nac_robot.errors import (  # noqa: E402
    CheckpointError,
    ConfigError,
    InvalidInputError,
    NacRobotError,
    SimulationError,
)

__version__ = "0.1.0"

__all__ = [
    "CheckpointError",
    "ConfigError",
    "InvalidInputError",
    "NacRobotError",
    "SimulationError",
    "__version__",
]
