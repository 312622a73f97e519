"""Contract test: experiments/motor_primitive_toy.py on its default (CI) budget, as a subprocess."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "experiments" / "motor_primitive_toy.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args],
        check=False,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)},
    )


def test_help_names_every_option():
    proc = _run("--help")
    assert proc.returncode == 0, proc.stderr
    for option in ("--seed", "--out", "--full"):
        assert option in proc.stdout


@pytest.fixture(scope="module")
def summary(tmp_path_factory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("toy")
    proc = _run("--seed", "3", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "summary.json").read_text()), out


def test_writes_summary_and_figures(summary):
    data, out = summary
    assert data["seeds"] == [3, 4]
    for name in data["figures"]:
        assert (out / name).stat().st_size > 10_000  # a real plot, not an empty canvas
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert data["initial_expected_cost"] == pytest.approx(1000.0 + data["noise_cost"])
    assert data["unconstrained_optimal_cost"] < data["optimal_cost_noise_free"]


def test_enac_beats_gpomdp_by_orders_of_magnitude(summary):
    data, _ = summary
    enac, gpomdp = data["learners"]["enac"], data["learners"]["gpomdp"]
    j_star = data["optimal_expected_cost"]
    # eNAC: within 2% of the optimum in well under 1000 episodes, for every seed
    assert all(e is not None and e < 1000 for e in enac["episodes_to_reach"]["2%"])
    assert max(enac["final_expected_cost"]) < 1.02 * j_star
    # GPOMDP: 20x the episodes and still not within 2%; it needed >10x eNAC's episodes for 10%
    assert all(e is None for e in gpomdp["episodes_to_reach"]["2%"])
    ten = gpomdp["episodes_to_reach"]["10%"]
    for g, e in zip(ten, enac["episodes_to_reach"]["10%"], strict=True):
        assert g is None or g > 10 * e
    assert min(gpomdp["final_expected_cost"]) < 0.2 * data["initial_expected_cost"]
