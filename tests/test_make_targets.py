"""Contract: every make target the README names exists, and `make bench` runs on a tiny budget."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_make_target_named_in_the_readme_exists() -> None:
    readme = (ROOT / "README.md").read_text()
    makefile = (ROOT / "Makefile").read_text()
    named = set(re.findall(r"`make ([a-z-]+)`", readme)) | {"learn-swing", "test"}
    defined = set(re.findall(r"^([a-z][a-z-]*):", makefile, flags=re.MULTILINE))
    missing = named - defined
    assert not missing, f"README names make targets the Makefile lacks: {sorted(missing)}"
    assert {"test", "check", "bench", "imitate", "learn-swing", "replay", "reproduce"} <= defined


def test_ci_runs_make_test() -> None:
    assert "make test" in (ROOT / ".ci" / "run").read_text()


def test_bench_runs_on_a_tiny_batch(tmp_path: Path) -> None:
    out = tmp_path / "tball.json"
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "bench_tball.py"),
            "--episodes",
            "4",
            "--repeats",
            "1",
            "--out",
            str(out),
            "--learn-swing-updates",
            "2",
            "--gym-batch",
            "3",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "new (ode) / old (mujoco) flight" in proc.stdout and "load" in proc.stdout
    figures = json.loads(out.read_text())
    assert figures["episodes"] == 4
    assert figures["python_loop_outcomes_identical"] is True
    rates = figures["episodes_per_s"]["wall"]
    assert {"ode_2thread", "mujoco_2thread", "ode_1thread", "mujoco_1thread"} <= set(rates)
    assert all(v > 0 for v in rates.values())
    assert figures["ode_over_mujoco"]["2thread_wall"] > 0
    assert figures["ode_landing_error_vs_fine_reference_m"]["max"] < 0.01
    assert all(len(v) >= 1 for v in figures["load_average_at_timings"].values())
    assert figures["raw_full_model_cores_together_steps_per_s"] > 0
    assert 0.0 < figures["ode_2thread_of_cores_together"] <= 1.5
    step = figures["full_model_step"]  # MuJoCo's timers: the stages add up to at most the step
    us = step["us_per_step"]
    assert us["step"] > 0 and us["position"] + us["velocity"] + us["constraint"] <= us["step"]
    assert step["contacts"] > 0  # the ball sits on the tee
    job = figures["learn_swing"]
    assert job["updates"] == 2 and job["recording_cost"] > 0
    assert job["same_final_distance"] is True  # the recording changes nothing the job computes
    for run in (job["recording_on"], job["recording_off"]):
        # 2 updates of 11 episodes, each at least the swing phase's steps, and a share in (0, 1]
        assert run["full_model_steps"] >= 22 * 3000 and 0.0 < run["share_of_limit"] <= 1.0
        assert 0.0 < run["share_of_cores_together"] <= 1.0
    gym = figures["gym_vector"]
    assert gym["batch"] == 3 and gym["returns_identical"] is True and gym["speedup"] > 0
