"""nac_robot: the Natural Actor-Critic (Peters & Schaal, Neurocomputing 71, 2008) for motor skills.

The numerical core (movement primitives, policies, learners, benchmark tasks) is plain numpy and
never imports a simulator; the T-ball world lives in :mod:`nac_robot.tball`.
"""

from nac_robot.errors import (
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
