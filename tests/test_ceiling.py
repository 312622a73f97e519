"""The search for the task's ceiling (experiments/ceiling.py) runs on its CI budget, and its
committed ``--full`` result is present and consistent."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "experiments" / "ceiling.py"
RESULT = ROOT / "experiments" / "results" / "ceiling.json"
LEARNED_CARRY_M = 67.66
"""The farthest of learn-swing's default runs on seeds 0-4 (the README's table: 62.78-67.66 m):
the ceiling is no ceiling if a learner's final swing beats it."""
FIELDS = (
    "carry_m", "distance_m", "sweet_spot_speed_at_contact_mps", "peak_sweet_spot_speed_mps",
    "launch_speed_mps", "launch_angle_deg", "launch_direction_deg", "backspin_rpm",
    "contact_duration_s", "impact_from_barrel_end_m", "tee_strike", "tee_touch_after_contact",
    "torque_saturation_fraction", "family", "episodes", "budget", "seed", "wall_seconds",
    "command",
)  # fmt: skip


def _check_record(s: dict) -> None:
    """What every ceiling record (summary or committed result) must satisfy."""
    assert set(FIELDS) <= set(s)
    for key in FIELDS:
        if isinstance(s[key], float):
            assert math.isfinite(s[key]), key
    assert s["carry_m"] > 0.0
    assert s["distance_m"] == s["carry_m"]  # a fair ball's distance is its carry
    assert s["family"] in ("primitive", "knots")
    assert isinstance(s["tee_strike"], bool) and isinstance(s["tee_touch_after_contact"], bool)
    assert 0.0 <= s["torque_saturation_fraction"] <= 1.0
    assert 5.0 < s["sweet_spot_speed_at_contact_mps"] < 45.0
    assert 5.0 < s["launch_speed_mps"] < 60.0
    assert 0.0 < s["contact_duration_s"] < 0.005
    assert 0.0 <= s["impact_from_barrel_end_m"] < 0.84  # on the bat
    assert s["episodes"] >= 2 and s["wall_seconds"] > 0.0


def test_help():
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--help"],
        check=False, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 0
    assert all(
        opt in proc.stdout for opt in ("--full", "--seed", "--out", "--imitation", "--write-result")
    )


def test_ceiling_experiment_on_its_ci_budget(tmp_path):
    imitation = tmp_path / "imitation"
    imitation.mkdir()
    shutil.copy(ROOT / "tests" / "data" / "swings" / "imitation.npz", imitation / "primitive.npz")
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--out", str(out), "--seed", "0", "--imitation",
         str(imitation), "--n-threads", "2"],
        check=False, capture_output=True, text=True, timeout=120,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    s = json.loads((out / "summary.json").read_text())
    _check_record(s)
    # the swing re-simulated alone carries what it carried in its batch
    assert s["searched_distance_m"] == s["distance_m"]
    assert s["outcome"]["distance_m"] == s["distance_m"] and s["outcome"]["hit"]
    assert s["carry_m"] == max(r["best_carry_m"] for r in s["searches"].values())
    assert s["episodes"] == sum(r["episodes"] for r in s["searches"].values()) == 24
    assert s["budget"] == {"restarts": 1, "generations": 2, "popsize": 6} and not s["full"]
    assert "experiments/ceiling.py" in s["command"] and "--full" not in s["command"]
    assert (out / "ceiling.png").is_file()
    swing = np.load(out / "best_swing.npz")
    assert swing["q_rad"].shape == swing["qd_radps"].shape == (swing["t_s"].size, 7)
    assert str(swing["family"]) == s["family"]


def test_committed_result_is_the_full_search_and_beats_the_learners():
    if not RESULT.is_file():
        pytest.fail(f"{RESULT.relative_to(ROOT)} is missing: run experiments/ceiling.py --full "
                    "--write-result")  # fmt: skip
    s = json.loads(RESULT.read_text())
    _check_record(s)
    assert "experiments/ceiling.py --full" in s["command"]
    assert s["full"] and s["episodes"] >= 1000
    assert s["carry_m"] >= LEARNED_CARRY_M
    assert s["world_digest"]  # the world it was searched in, for a reader
