"""Contract tests: each linear-quadratic experiment script runs on its default (CI) budget."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(script: str, out: Path, *extra: str) -> dict:
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "experiments" / script),
            "--out",
            str(out),
            "--seed",
            "0",
            *extra,
        ],
        check=False,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("script", ["cartpole.py", "lqr_landscape.py"])
def test_help(script):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / script), "--help"],
        check=False,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0
    assert "--full" in proc.stdout and "--seed" in proc.stdout and "--out" in proc.stdout


def test_cartpole_experiment(tmp_path):
    s = _run("cartpole.py", tmp_path)
    K_star = np.array(s["K_optimal"])
    np.testing.assert_allclose(K_star, s["K_paper"], rtol=0.012)
    assert s["state_order"] == ["x", "xdot", "theta", "thetadot"]
    for name in ("nac_lstdq", "enac", "vanilla"):
        learner = s["learners"][name]
        for key in ("K_final", "sigma_final", "K_optimal", "simulated_seconds"):
            assert key in learner, (name, key)
        assert len(learner["K_final"]) == 4
    nac = s["learners"]["nac_lstdq"]
    np.testing.assert_array_less(np.abs(np.array(nac["K_final"]) / K_star - 1), 0.02)
    assert nac["fraction_within_2pct"] == 1.0
    assert nac["sigma_final"] == pytest.approx(0.1, abs=1e-3)
    # paper: under 10 min; the CI budget is 2 min, so the check is that every policy got within
    # 2 % in the first half of it (the run stopped at its budget)
    assert nac["simulated_seconds"] == pytest.approx(s["budget"]["lstdq_seconds"])
    assert 60 * max(nac["minutes_to_2pct_per_policy"]) < 0.5 * nac["simulated_seconds"]
    assert min(nac["minutes_to_2pct_per_policy"]) > 0.0  # no policy starts within 2 % of K*
    enac = s["learners"]["enac"]
    np.testing.assert_array_less(np.abs(np.array(enac["K_final"]) / K_star - 1), 0.02)
    # the true vanilla gradient is still far from the optimum after the same number of updates
    assert s["learners"]["vanilla"]["fraction_within_2pct"] < 1.0
    for fig in s["figures"]:
        assert (tmp_path / fig).stat().st_size > 10_000


def test_lqr_landscape_experiment(tmp_path):
    s = _run("lqr_landscape.py", tmp_path)
    assert s["k_optimal"] == pytest.approx(-0.9076, abs=1e-3)
    assert 0 < s["max_angle_vanilla_natural_deg"] < 90
    assert s["steps_to_optimum"]["natural"] is not None
    assert (tmp_path / "landscape.png").stat().st_size > 10_000
