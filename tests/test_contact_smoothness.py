"""The swing's outcome is a smooth function of its parameters.

A gradient learner estimates the slope of the return from nearby episodes; if the bat-ball
contact's impulse depends on where within a time step the surfaces first meet, the launch jumps
between neighbouring parameters and no estimate can follow it. The ball's contact onset is
ramped over 20 mm of penetration (assets/scene.xml, ``solimp``) for this reason. Here: along
random lines of +-0.01 rad through learned swings, the launch speed, angle and carry deviate from
a cubic fit by less than 0.5 %, 0.25 deg and 0.3 m. With the former stiff onset (``solimp`` 0.95
0.99 0.001) the same lines show 3.5-3.7 % jumps in launch speed and 2.3 m in carry.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nac_robot.primitives import DMP
from nac_robot.tball import constants as C
from nac_robot.tball.probes import LINE_OFFSETS_RAD as OFFSETS_RAD
from nac_robot.tball.probes import roughness
from nac_robot.tball.simulator import TBallSimulator

SWINGS = Path(__file__).parent / "data" / "swings"


@pytest.fixture(scope="module")
def sim() -> TBallSimulator:
    s = TBallSimulator(n_threads=2)
    yield s
    s.close()


@pytest.mark.parametrize("name,line", [("learned_seed0", 0), ("learned_seed2", 1)])
def test_launch_and_carry_are_smooth_along_a_parameter_line(sim, name, line):
    dmp = DMP.load(SWINGS / f"{name}.npz")
    theta = dmp.get_params()
    direction = np.random.default_rng(line).standard_normal(theta.size)
    r = dmp.rollout(theta[None] + OFFSETS_RAD[:, None] * direction[None], None)
    q = np.clip(r.q, C.JOINT_LOWER_RAD, C.JOINT_UPPER_RAD)
    out = sim.simulate(r.t_s, q, r.qd).outcomes
    assert all(o.valid and o.hit for o in out)
    speed = np.array([o.launch_speed_mps for o in out])
    angle = np.array([o.launch_angle_deg for o in out])
    carry = np.array([o.carry_m for o in out])
    assert speed.mean() > 15.0  # a real hit, not a tap
    assert roughness(OFFSETS_RAD, speed) < 0.005 * speed.mean(), speed
    assert roughness(OFFSETS_RAD, angle) < 0.25, angle
    assert roughness(OFFSETS_RAD, carry) < 0.3, carry
