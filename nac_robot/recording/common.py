"""What the recording modules share: the timelines, MuJoCo names as entity paths, rerun's binary."""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
import rerun_cli

from nac_robot.errors import NacRobotError

TIMELINE_EPISODE = "episode"
"""Sequence timeline: the episode number of every row."""
TIMELINE_SIM_TIME = "sim_time"
"""Duration timeline: the run's simulated clock (see :mod:`nac_robot.recording.writer`)."""
TIMELINE_UPDATE = "update"
"""Sequence timeline: the learning update a row belongs to."""
LOOPBACK = "127.0.0.1"
"""Every server a recording tool starts binds this interface only."""
_NAME_RE = re.compile(r"[^A-Za-z0-9_.\-]")


def entity_name(name: str, fallback: str) -> str:
    """A MuJoCo name made safe as one entity-path part (no '/', spaces or quotes)."""
    return (_NAME_RE.sub("_", name) if name else "") or fallback


def entity_path(name: str, fallback: str) -> str:
    """A MuJoCo name as an entity path, its '/' namespaces as levels ("arm/bat/bat" stays)."""
    parts = [entity_name(part, "") for part in name.split("/")]
    return "/".join(p for p in parts if p) or fallback


def xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo quaternion(s) (w, x, y, z) -> rerun order (x, y, z, w). Shape (..., 4)."""
    return np.asarray(quat_wxyz, dtype=np.float64)[..., [1, 2, 3, 0]]


def rgba_u8(rgba: np.ndarray) -> np.ndarray:
    """Colour(s) in [0, 1] as 8-bit channels."""
    return np.clip(np.round(np.asarray(rgba) * 255.0), 0, 255).astype(np.uint8)


def is_scalar_joint(model: mujoco.MjModel, j: int) -> bool:
    """Whether joint ``j`` has one coordinate (hinge or slide), logged as a scalar series."""
    kind = int(model.jnt_type[j])
    return kind in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def rerun_executable() -> Path:
    """The ``rerun`` command-line binary shipped with rerun-sdk (``rerun_cli`` package)."""
    here = Path(rerun_cli.__file__).parent
    exe = here / ("rerun.exe" if sys.platform == "win32" else "rerun")
    if sys.platform == "darwin":
        app = here / "Rerun.app" / "Contents" / "MacOS" / "Rerun"
        if app.exists():
            return app
    if not exe.exists():
        raise NacRobotError(f"the rerun binary is missing at {exe}; reinstall rerun-sdk==0.41.0")
    return exe


def run_rerun_cli(args: Sequence[str], *, timeout_s: float = 300.0) -> subprocess.CompletedProcess:
    """Run ``rerun ARGS...`` (the binary), capturing its output as text."""
    command = [str(rerun_executable()), *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout_s, check=False)
