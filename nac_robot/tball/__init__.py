"""The T-ball world: a 7-DOF arm swings a bat at a baseball on a tee, simulated in MuJoCo.

* :mod:`~nac_robot.tball.constants`: asset paths, every compiled name, poses, limits.
* :mod:`~nac_robot.tball.world`: composition of ``assets/*.xml`` with ``dm_control.mjcf``.
* :mod:`~nac_robot.tball.simulator`: batch simulation (``mujoco.rollout``) -> :class:`SwingOutcome`.
* :mod:`~nac_robot.tball.scripted`: scripted minimum-jerk swings (a hit, a swing over the ball).
* :mod:`~nac_robot.tball.env`: a ``dm_env`` environment over the same world (``env.load()``;
  imported on its own, it pulls in ``dm_control.suite``).
"""

from nac_robot.tball import constants
from nac_robot.tball.simulator import SwingBatch, SwingOutcome, TBallSimulator, simulate_one
from nac_robot.tball.world import build_flight_model, build_mjcf, build_model

__all__ = [
    "SwingBatch",
    "SwingOutcome",
    "TBallSimulator",
    "build_flight_model",
    "build_mjcf",
    "build_model",
    "constants",
    "simulate_one",
]
