"""The search for the arm's top sweet-spot speed (experiments/arm_limits.py) runs on its CI
budget."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _exploration_swings import exploration_targets
from _learn_swing_standin import make_imitation_dir

from nac_robot.tball import constants as C
from nac_robot.tball.simulator import TBallSimulator

ROOT = Path(__file__).resolve().parents[1]


def test_help():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "arm_limits.py"), "--help"],
        check=False, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 0
    assert all(opt in proc.stdout for opt in ("--full", "--seed", "--out", "--imitation"))


def test_arm_limits_experiment_on_its_ci_budget(tmp_path):
    make_imitation_dir(tmp_path / "imitation")
    proc = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "arm_limits.py"), "--out",
         str(tmp_path / "out"), "--seed", "0", "--imitation", str(tmp_path / "imitation")],
        check=False, capture_output=True, text=True, timeout=300,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert set(s["searches"]) == {"peak_primitive", "peak_knots", "contact_primitive",
                                  "contact_knots"}  # fmt: skip
    peaks = [s["searches"][k]["best_mps"] for k in ("peak_primitive", "peak_knots")]
    assert s["top_sweet_spot_speed_mps"] == max(peaks)
    assert 10.0 < s["top_sweet_spot_speed_mps"] < 60.0
    where = s["where_top"]
    # the re-simulated top is the searched one, and its time lies within the swing phase
    assert where["peak_sweet_spot_speed_mps"] == pytest.approx(s["top_sweet_spot_speed_mps"])
    assert 0.0 < where["time_of_peak_s"] <= where["swing_duration_s"] + 0.1
    assert s["episodes"] == sum(r["episodes"] for r in s["searches"].values())
    assert (tmp_path / "out" / "arm_limits.png").is_file()
    swings = np.load(tmp_path / "out" / "best_swings.npz")
    assert swings["peak_knots_q_rad"].shape[1] == 7


def test_exploration_episodes_never_beat_the_top_sweet_spot_speed():
    """The learners' exploration (learn-swing and the comparison): per-step noise of 50 rad/s^2
    on the primitive's acceleration and parameter noise of 1 rad on its weights (PoWER's, the
    largest), the time scale explored by 0.1, from the imitation and a learned swing, sped up
    to 1/2 and to learn-swing's fastest 0.3 of their duration. None of them may pass the
    searched top (C.TOP_SWEET_SPOT_SPEED_MPS) by more than 1 %."""
    # episodes end just after the swing phase: the peak speed is a swing-phase read-out
    sim = TBallSimulator(time_limit_s=1.6)  # > the longest swing, 0.9 s x exp(4.5 x 0.1)
    peaks = []
    try:
        for t, q, qd in exploration_targets(sim, (1.0, 0.5, 0.3), per_batch=6):
            out = sim.simulate(t, q, qd).outcomes
            assert all(o.valid for o in out)
            peaks += [o.peak_sweet_spot_speed_mps for o in out]
    finally:
        sim.close()
    peaks = np.array(peaks)
    assert peaks.max() <= 1.01 * C.TOP_SWEET_SPOT_SPEED_MPS, peaks.max()
    assert peaks.max() > 20.0  # the batch does swing fast (the imitation itself peaks ~13 m/s)
