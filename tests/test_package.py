"""Package contracts: the numerical core never imports a simulator; the public API resolves;
nothing outside the package reaches code by editing the import path."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import nac_robot

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(
    ".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "nac_robot").rglob("__init__.py")
)

# The numerical core (CONVENTIONS 2): primitives, policies, estimators, learners, testbeds, the
# reward and the file formats.
NUMERICAL_CORE = (
    "nac_robot",
    "nac_robot.primitives",
    "nac_robot.primitives.dmp",
    "nac_robot.primitives.fitting",
    "nac_robot.primitives.timing",
    "nac_robot.policies",
    "nac_robot.policies.exploration",
    "nac_robot.policies.linear_gaussian",
    "nac_robot.estimators",
    "nac_robot.estimators.enac",
    "nac_robot.estimators.lstdq",
    "nac_robot.estimators.steps",
    "nac_robot.estimators.vanilla",
    "nac_robot.learners",
    "nac_robot.learners.actor_critic",
    "nac_robot.learners.cma_es",
    "nac_robot.learners.enac",
    "nac_robot.learners.power",
    "nac_robot.learners.registry",
    "nac_robot.learners.vanilla",
    "nac_robot.testbeds",
    "nac_robot.testbeds.cartpole",
    "nac_robot.testbeds.linear_quadratic",
    "nac_robot.testbeds.motor_toy",
    "nac_robot.storage",
    "nac_robot.swing.reward",
    "nac_robot.swing.config",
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


@pytest.mark.parametrize("package", PACKAGES)
def test_every_package_has_a_one_line_docstring_and_a_curated_api(package: str) -> None:
    module = importlib.import_module(package)
    doc = (module.__doc__ or "").strip()
    assert doc and doc.endswith(".") and (package == "nac_robot" or "\n" not in doc), package
    assert module.__all__, package
    for name in module.__all__:
        assert getattr(module, name) is not None, f"{package}.{name}"


def test_pyproject_lists_every_package_and_maps_the_assets() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert set(config["packages"]) == {*PACKAGES, "nac_robot.assets"}
    assert config["package-dir"] == {"nac_robot.assets": "assets"}


SYS_PATH_EDIT = re.compile(
    r"\bsys\.path\s*(\.\s*(insert|append|extend|remove|pop|clear)\b|\[|\+?=)",
)


def test_no_script_or_test_edits_the_import_path() -> None:
    """Tests, experiments and benchmarks import the package, and (run as scripts, or by pytest)
    modules beside themselves; shared code lives in the package, not reached through sys.path."""
    edits = [
        f"{path.relative_to(ROOT)}:{n}"
        for folder in ("tests", "experiments", "benchmarks")
        for path in sorted((ROOT / folder).rglob("*.py"))
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if SYS_PATH_EDIT.search(line)
    ]
    assert not edits, f"sys.path edited at {edits}"
