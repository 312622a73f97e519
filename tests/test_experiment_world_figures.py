"""Contract test: experiments/world_figures.py (the README's world figures) as a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "experiments" / "world_figures.py"


@pytest.mark.slow
def test_world_figures_runs_and_reports_every_figure(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--out", str(tmp_path)],
        check=False,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert set(s) >= {"ball_at_rest", "tee", "tee_fairness", "exit_speed", "contact",
                      "mujoco_ballistics", "aerodynamics", "launches_and_flights"}  # fmt: skip
    assert s["ball_at_rest"]["drift_m"] < 1e-4
    assert s["tee_fairness"]["carry_with_over_without_tee"]["max"] <= 1.01
    for k in ("10mps", "20mps", "27mps", "35mps"):  # exit / sweet-spot speed of a square hit
        hit = s["exit_speed"][k]
        assert 1.1 <= hit["ratio_wood_bat"] < hit["ratio_rigid_bat"] <= 1.35  # vibrations cost
        two_body = hit["expected_rigid_(1+e)m/(m+m_ball)"]
        assert hit["ratio_rigid_bat"] == pytest.approx(two_body, rel=0.03)
    contact = s["contact"]
    assert contact["restitution_phase_spread_max"] < 0.02
    lines = contact["parameter_lines"]
    for name in ("learned_seed0", "learned_seed2"):
        assert lines[f"ramped_{name}"]["speed_roughness_pct"] < 0.5
        assert lines[f"stiff_{name}"]["speed_roughness_pct"] > 1.0
    assert s["aerodynamics"]["rk4_0.05s"]["max_landing_error_m"] < 0.01
    flights = s["launches_and_flights"]
    assert flights["scripted_reintegrated_worst_relative_error"] < 0.01
    assert flights["primitive_swings_reintegrated_worst_relative_error"] < 0.01
