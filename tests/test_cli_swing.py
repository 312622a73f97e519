"""``nac-robot swing TRAJ.npz [--json OUT]``: the outcome of a good file, and a one-line error with
exit code 2 (no traceback) for each kind of bad input."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from nac_robot.cli import main
from nac_robot.tball import constants as C
from nac_robot.tball.scripted import HIT_AIM, SCRIPTED_TRACKING, min_jerk_swing


@pytest.fixture(scope="module")
def swing_arrays():
    return min_jerk_swing(0.3, HIT_AIM)


def _save(path, **arrays):
    np.savez(path, **arrays)
    return str(path)


def test_swing_prints_the_outcome_and_writes_json(tmp_path, swing_arrays, capsys):
    t, q, qd = swing_arrays
    traj = _save(tmp_path / "swing.npz", t=t, q=q, qd=qd)
    out = tmp_path / "sub" / "outcome.json"
    pd = ["--tracking", SCRIPTED_TRACKING]  # the PD law the scripted swing was aimed for
    assert main(["swing", traj, "--json", str(out), *pd]) == 0
    printed = capsys.readouterr().out
    assert "distance_m" in printed and "launch_speed_mps" in printed
    outcome = json.loads(out.read_text())
    assert outcome["hit"] and outcome["valid"] and outcome["distance_m"] > 5.0
    # without qd: the simulator differentiates q; the ball still flies forward
    traj2 = _save(tmp_path / "noqd.npz", t=t, q=q)
    assert main(["swing", traj2, "--json", str(out), *pd]) == 0
    assert json.loads(out.read_text())["distance_m"] > 5.0
    # the default, computed torque, tracks the same targets differently
    assert main(["swing", traj, "--json", str(out)]) == 0
    assert json.loads(out.read_text())["distance_m"] != outcome["distance_m"]


def _bad_cases(tmp_path, t, q):
    q_out = q.copy()
    q_out[5, 3] = C.JOINT_UPPER_RAD[3] + 0.5
    q_nan = q.copy()
    q_nan[3, 2] = np.nan
    t_flat = t.copy()
    t_flat[10] = t_flat[9]
    (tmp_path / "garbage.npz").write_bytes(b"this is not a zip archive")
    np.save(tmp_path / "single.npy", q)
    return {
        "missing file": (str(tmp_path / "nope.npz"), "does not exist"),
        "not an npz": (str(tmp_path / "garbage.npz"), "not a readable .npz"),
        "a .npy": (str(tmp_path / "single.npy"), "single .npy array"),
        "missing q": (_save(tmp_path / "noq.npz", t=t), "no array 'q'"),
        "missing t": (_save(tmp_path / "not.npz", q=q), "no array 't'"),
        "q wrong shape": (_save(tmp_path / "s1.npz", t=t, q=q[:, :6]), r"shape \(T, 7\)"),
        "q wrong length": (_save(tmp_path / "s2.npz", t=t, q=q[:-1]), r"shape \(T, 7\)"),
        "t 2-D": (_save(tmp_path / "s3.npz", t=t[:, None], q=q), r"shape \(T,\)"),
        "qd wrong shape": (_save(tmp_path / "s4.npz", t=t, q=q, qd=q[:, :3]), "qd"),
        "NaN in q": (_save(tmp_path / "nan.npz", t=t, q=q_nan), "NaN"),
        "non-increasing t": (_save(tmp_path / "t.npz", t=t_flat, q=q), "strictly increasing"),
        "outside limits": (_save(tmp_path / "lim.npz", t=t, q=q_out), "outside its limits"),
        "strings": (_save(tmp_path / "str.npz", t=np.array(["a", "b"]), q=q[:2]), "real numbers"),
    }


def test_each_bad_input_gives_one_line_and_exit_code_2(tmp_path, swing_arrays, capsys):
    t, q, _ = swing_arrays
    for name, (path, match) in _bad_cases(tmp_path, t, q).items():
        assert main(["swing", path]) == 2, name
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, (name, err)
        assert err.startswith("nac-robot swing: error:"), (name, err)
        assert re.search(match, err), (name, err)


def test_usage_errors_are_one_line_too(capsys):
    assert main(["swing"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "TRAJ.npz" in err


def test_swing_cli_as_a_subprocess(tmp_path, swing_arrays):
    t, q, _ = swing_arrays
    q_bad = q.copy()
    q_bad[0, 0] = 10.0
    bad = _save(tmp_path / "bad.npz", t=t, q=q_bad)
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}  # headless, whatever GL
    cmd = [sys.executable, "-m", "nac_robot.cli", "swing", bad]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120, check=False)
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert (
        lines == [lines[-1]]
        and "outside its limits" in lines[-1]
        and "arm/shoulder_yaw" in lines[-1]
    )
    assert proc.stdout == ""
