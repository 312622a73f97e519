"""The T-ball swing as Gymnasium environments (the ``gym`` extra); importing registers them."""

from __future__ import annotations

import gymnasium

from nac_robot.gym.primitive import TBallPrimitiveEnv, TBallPrimitiveVectorEnv
from nac_robot.gym.swing import TBallSwingEnv

NAMESPACE = "nac_robot"
SWING_ID = f"{NAMESPACE}/TBallSwing-v0"
"""Step-based (:class:`~nac_robot.gym.swing.TBallSwingEnv`): one step per 2 ms step of the
imitated primitive, the action an acceleration correction per joint."""
PRIMITIVE_ID = f"{NAMESPACE}/TBallPrimitive-v0"
"""Episodic (:class:`~nac_robot.gym.primitive.TBallPrimitiveEnv`): one step per swing, the action
the primitive's parameters; ``gymnasium.make_vec(PRIMITIVE_ID, num_envs=N,
vectorization_mode="vector_entry_point")`` simulates N swings at once
(:class:`~nac_robot.gym.primitive.TBallPrimitiveVectorEnv`)."""


def register_envs() -> None:
    """Register the two environments with Gymnasium (again: no effect); importing this package
    calls it.

    Gymnasium up to 0.29 also registered a package's environments from its ``gymnasium.envs``
    entry points when ``gymnasium`` was imported; 1.0 removed that plugin system, the
    ``module:id`` form replacing it. So with the Gymnasium this package needs (>= 1.0),
    ``gymnasium.make("nac_robot.gym:nac_robot/TBallSwing-v0")`` imports this package and makes
    the environment in one call, nothing imported first.
    """
    if SWING_ID not in gymnasium.registry:
        gymnasium.register(id=SWING_ID, entry_point="nac_robot.gym.swing:TBallSwingEnv")
    if PRIMITIVE_ID not in gymnasium.registry:
        gymnasium.register(
            id=PRIMITIVE_ID,
            entry_point="nac_robot.gym.primitive:TBallPrimitiveEnv",
            vector_entry_point="nac_robot.gym.primitive:TBallPrimitiveVectorEnv",
        )


register_envs()

__all__ = [
    "NAMESPACE",
    "PRIMITIVE_ID",
    "SWING_ID",
    "TBallPrimitiveEnv",
    "TBallPrimitiveVectorEnv",
    "TBallSwingEnv",
    "register_envs",
]
