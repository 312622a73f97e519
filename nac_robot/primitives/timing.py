"""A primitive's speed as one parameter: the log time scale ``s`` of a learned duration.

Duration and integration step of a DMP are both multiplied by ``k = exp(s)``: with the spring's
``k_p ~ tau^-2`` and ``k_d ~ tau^-1`` the discrete system then visits exactly the same positions,
``k`` times slower (velocities / k, accelerations / k^2). The shape of the movement is kept, its
speed becomes one more entry of theta.
"""

from __future__ import annotations

import math

import numpy as np

from nac_robot.primitives.dmp import DMP

LOG_TIME_SCALE_BOUNDS = (math.log(0.3), math.log(3.0))
"""A learned time scale ``exp(s)`` is clipped to [0.3, 3] when a rollout is run (the parameter
itself is not clipped)."""


def timed_primitive(dmp: DMP, theta: np.ndarray) -> DMP:
    """``dmp`` with parameters ``theta[:-1]`` and log time scale ``s = theta[-1]`` (n_params + 1,).

    The result has duration ``tau_0 exp(s)`` and step ``dt exp(s)``, ``tau_0`` the duration of
    ``dmp``, with ``s`` clipped to :data:`LOG_TIME_SCALE_BOUNDS`.
    """
    k = math.exp(float(np.clip(theta[-1], *LOG_TIME_SCALE_BOUNDS)))
    return dmp.replace(duration_s=dmp.duration_s * k, dt_s=dmp.dt_s * k).with_params(theta[:-1])
