"""The wheel: built from a copy of the sources, it holds the MJCF assets, and a non-editable
install of it (no repository on the path) composes the world and simulates a swing."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SWING = """
import json, pathlib, sys
import nac_robot
from nac_robot.tball import TBallSimulator, constants
from nac_robot.tball.scripted import SCRIPTED_TRACKING, min_jerk_swing

t, q, qd = min_jerk_swing()
with TBallSimulator(n_threads=1, tracking=SCRIPTED_TRACKING) as sim:
    o = sim.simulate(t, q, qd).outcomes[0]
print(json.dumps({"package": nac_robot.__file__, "scene": str(constants.SCENE_XML),
                  "hit": o.hit, "distance_m": o.distance_m}))
"""


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``pip wheel`` of a copy of what a clone holds (offline: no index, no build isolation)."""
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for folder in ("nac_robot", "assets"):
        shutil.copytree(ROOT / folder, src / folder, ignore=ignore)
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-index",
         "--no-build-isolation", "--wheel-dir", str(out), str(src)],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (built,) = out.glob("nac_robot-*.whl")
    return built


def test_the_wheel_holds_every_asset_and_every_package(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for xml in sorted(p.name for p in (ROOT / "assets").glob("*.xml")):
        assert f"nac_robot/assets/{xml}" in names, xml
    for init in sorted((ROOT / "nac_robot").rglob("__init__.py")):
        assert init.relative_to(ROOT).as_posix() in names, init


def test_an_installed_wheel_simulates_a_swing(wheel: Path, tmp_path: Path) -> None:
    site = tmp_path / "site"
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "--target",
         str(site), str(wheel)],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    run = subprocess.run(
        [sys.executable, "-c", SWING],
        cwd=tmp_path,  # not the repository: only the installed copy can be imported
        env={"PYTHONPATH": str(site), "MUJOCO_GL": "disable", "PATH": "/usr/bin:/bin"},
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    got = json.loads(run.stdout.strip().splitlines()[-1])
    assert Path(got["package"]).is_relative_to(site)
    assert Path(got["scene"]).is_relative_to(site) and Path(got["scene"]).is_file()
    assert got["hit"] and got["distance_m"] > 5.0  # the scripted hit flies, from the wheel's world
