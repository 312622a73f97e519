"""The learn-swing profile (benchmarks/profile_learn_swing.py, ``make profile``) runs on a tiny
budget and accounts for the job's wall time phase by phase."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_profile_accounts_for_every_phase_of_the_wall_time(tmp_path):
    out = tmp_path / "profile.json"
    env = {**os.environ, "MUJOCO_GL": "disable"}
    subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "profile_learn_swing.py"), "--updates", "2",
         "--out", str(out)],
        check=True, cwd=tmp_path, env=env, capture_output=True, timeout=300,
    )  # fmt: skip
    r = json.loads(out.read_text())
    phases = r["phases_s"]
    assert set(phases) == {"targets", "simulate", "learner", "checkpoint", "records",
                           "recording", "plots", "other"}  # fmt: skip
    assert all(v >= 0.0 for v in phases.values())
    # the timed phases never add up to more than the wall time (they do not nest)
    assert sum(phases.values()) == pytest.approx(r["wall_s"], rel=1e-6)
    assert phases["other"] < 0.5 * r["wall_s"]
    for k in ("simulate", "learner", "recording", "targets"):
        assert phases[k] > 0.0, k
    assert r["simulate_lanes_s"]["rollout_full"] > 0.0
    assert r["simulate_lanes_s"]["rollout_fine"] > 0.0  # the hits' impacts


def test_profile_rejects_a_budget_too_small():
    p = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "profile_learn_swing.py"), "--updates", "1"],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert p.returncode == 2 and "--updates must be >= 2" in p.stderr
