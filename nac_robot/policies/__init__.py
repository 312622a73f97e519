"""Stochastic policies with their log-likelihood gradients (plain numpy).

* :mod:`nac_robot.policies.linear_gaussian`: u ~ N(K x, s^2) of Section 4.1.
* :mod:`nac_robot.policies.primitive`: a motor primitive with Gaussian exploration (Section 3).
"""
