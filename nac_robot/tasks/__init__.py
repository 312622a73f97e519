"""Benchmark tasks with closed-form answers (plain numpy, no simulator).

* :mod:`nac_robot.tasks.lqr`: the 1-D linear-quadratic regulator of Fig. 1.
* :mod:`nac_robot.tasks.cartpole`: the cart-pole of Section 4.1.
* :mod:`nac_robot.tasks.linear_quadratic`: Riccati gain, Lyapunov returns, exact gradients.
* :mod:`nac_robot.tasks.motor_toy`: the 1-DOF motor-primitive task of Fig. 4.
"""
