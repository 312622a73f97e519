"""The project's exception hierarchy.

Every error a user can cause (bad input file, bad config value, corrupt checkpoint) is raised as a
subclass of :class:`NacRobotError` with a message that says what was wrong and what is allowed.
The CLI turns these into a one-line message and exit code 2, never a traceback.
"""

from __future__ import annotations


class NacRobotError(Exception):
    """Base class of every error nac_robot raises on purpose."""


class InvalidInputError(NacRobotError, ValueError):
    """An argument, array or file given by the user does not meet the documented contract."""


class ConfigError(NacRobotError, ValueError):
    """A configuration value is out of its allowed range, or an option is unknown."""


class CheckpointError(NacRobotError):
    """A checkpoint is corrupt, truncated, or belongs to a different configuration."""


class SimulationError(NacRobotError):
    """The simulator could not be set up (missing asset, model does not compile)."""


class PlanError(NacRobotError, ValueError):
    """A planned movement the arm's drives cannot deliver (torque beyond their envelope)."""


class RenderError(NacRobotError):
    """No frame can be rendered (no OpenGL context, a frame larger than the model allows)."""
