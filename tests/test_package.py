"""Package contracts: the numerical core never imports a simulator; the public API resolves."""

from __future__ import annotations

import subprocess
import sys

import pytest

import nac_robot

# The numerical core (CONVENTIONS 2): DMPs, policies, learners, benchmark tasks, reward.
NUMERICAL_CORE = (
    "nac_robot.dmp",
    "nac_robot.gradient",
    "nac_robot.enac",
    "nac_robot.lstdq",
    "nac_robot.vanilla",
    "nac_robot.learner",
    "nac_robot.policy_gradient",
    "nac_robot.power",
    "nac_robot.cma_es",
    "nac_robot.reward",
    "nac_robot.policies.linear_gaussian",
    "nac_robot.policies.primitive",
    "nac_robot.tasks.lqr",
    "nac_robot.tasks.cartpole",
    "nac_robot.tasks.linear_quadratic",
    "nac_robot.tasks.motor_toy",
)
SIMULATOR_PACKAGES = ("mujoco", "dm_control", "mink", "rerun")


@pytest.mark.parametrize("module", NUMERICAL_CORE)
def test_numerical_core_imports_no_simulator(module: str) -> None:
    code = (
        f"import sys, {module}; "
        f"print(','.join(m for m in {SIMULATOR_PACKAGES!r} if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    ).stdout.strip()
    assert out == "", f"{module} pulls in {out}"


def test_public_api_names_resolve() -> None:
    for name in nac_robot.__all__:
        assert getattr(nac_robot, name) is not None, name
