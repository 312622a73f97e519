"""The one-dimensional linear-quadratic regulator of Fig. 1 (vanilla vs natural gradient landscape).

The paper shows the return landscape of "a simple problem as 1d linear-quadratic regulation" over
the
controller gain ``k`` and the exploration ``s`` of ``u ~ N(k x, s^2)`` but gives no constants (they
come from its reference [21]).  We use the textbook integrator::

    x_{t+1} = x_t + u_t,      r_t = -(x_t^2 + 0.1 u_t^2),      gamma = 0.9,      x_0 ~ N(0, 1),

which has the Riccati gain ``k* = -0.9076`` (:func:`lqr_task`'s ``riccati_gain()``) and is
stabilised
for ``-2.054 < k < 0.054`` (``|1 + k| < 1/sqrt(gamma)``).  These constants are our choice, not the
paper's; the qualitative picture of Fig. 1 (vanilla gradients dominated by the exploration axis and
vanishing near the stability border, natural gradients pointing at the optimum) does not depend on
them.
"""

from __future__ import annotations

import numpy as np

from nac_robot.tasks.linear_quadratic import LinearQuadraticTask

#: Constants of our 1-D LQR (see module docstring).
A_1D = 1.0
B_1D = 1.0
Q_1D = 1.0
R_1D = 0.1
GAMMA_1D = 0.9
X0_STD_1D = 1.0


def lqr_task(
    *,
    a: float = A_1D,
    b: float = B_1D,
    q: float = Q_1D,
    r: float = R_1D,
    gamma: float = GAMMA_1D,
    x0_std: float = X0_STD_1D,
) -> LinearQuadraticTask:
    """The 1-D LQR ``x' = a x + b u``, ``r = -(q x^2 + r u^2)``, ``x0 ~ N(0, x0_std^2)``."""
    return LinearQuadraticTask(
        A=np.array([[a]]),
        B=np.array([b]),
        Q=np.array([[q]]),
        R=r,
        gamma=gamma,
        x0_mean=np.zeros(1),
        x0_cov=np.array([[x0_std**2]]),
    )


__all__ = ["A_1D", "B_1D", "GAMMA_1D", "Q_1D", "R_1D", "X0_STD_1D", "lqr_task"]
