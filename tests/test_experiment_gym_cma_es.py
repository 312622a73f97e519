"""experiments/gym_cma_es.py on a smoke budget: pycma through the vector environment."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("gymnasium")
ROOT = Path(__file__).resolve().parents[1]


def test_cma_es_through_gymnasium_runs_and_reports(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "gym_cma_es.py"), "--seeds", "0",
         "--episodes", "8", "--popsize", "4", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    run = summary["runs"][0]
    assert run["episodes"] == 8 and run["generations"] == 2
    # two generations barely move the mean: its swing is still the imitation's hit
    assert 35.0 < run["mean_distance_m"] < 60.0 and run["mean_fair"]
    assert summary["comparison_cma_es_m"] == {"mean": 59.07, "std": 2.39}


def test_bad_budgets_are_refused(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "gym_cma_es.py"), "--episodes", "3",
         "--popsize", "4", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert proc.returncode == 2 and "--episodes >= --popsize" in proc.stderr
