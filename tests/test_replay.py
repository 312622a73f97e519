"""nac-robot replay: an episode re-simulated from its stored theta and noise seed, an update's mean
policy and the final policy reproduce the recorded outcomes bit for bit; the replay's recording is
named and can be served; without a rollout the recording is opened, or serving is explained where
the native viewer cannot start; ports are chosen or picked free."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from _learn_swing_standin import make_imitation_dir  # noqa: E402

from nac_robot.cli import main  # noqa: E402
from nac_robot.errors import InvalidInputError  # noqa: E402
from nac_robot.primitives import DMP  # noqa: E402
from nac_robot.recording import read_recording, viewer  # noqa: E402
from nac_robot.recording.server import port_is_free, resolve_port  # noqa: E402
from nac_robot.swing.replay import replay_episode, replay_final, replay_update  # noqa: E402


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("replay")
    make_imitation_dir(root / "imitation")
    out = root / "run"
    assert main(["learn-swing", "--episodes", "4", "--batch-size", "2", "--seed", "5",
                 "--out-dir", str(out), "--imitation-dir", str(root / "imitation"),
                 "--n-threads", "2", "--no-progress"]) == 0  # fmt: skip
    return out


@pytest.mark.parametrize("episode", [0, 3])
def test_replay_reproduces_the_logged_outcome_exactly(run_dir: Path, episode: int) -> None:
    res = replay_episode(run_dir, episode)
    rec = json.loads((run_dir / "updates" / f"update_{episode // 2:04d}.json").read_text())
    stored = next(e for e in rec["episodes"] if e["episode"] == episode)
    assert res.identical and res.differences == []
    assert res.outcome == stored["outcome"]  # JSON floats: equal means bit-identical
    assert res.return_ == stored["return"]
    assert res.recording == run_dir / f"replay_episode_{episode}.rrd" and res.recording.is_file()


def test_replay_of_an_updates_mean_policy_and_of_the_final_policy_is_exact(run_dir: Path) -> None:
    res = replay_update(run_dir, 1)
    rec = json.loads((run_dir / "updates" / "update_0001.json").read_text())
    assert res.identical, res.differences
    assert res.outcome == rec["mean_policy"]["outcome"] and res.episode is None
    assert res.recording == run_dir / "replay_update_1.rrd"
    c = read_recording(res.recording)
    assert set(c.poses["world/ball"].update.tolist()) == {1}  # on the update timeline
    final = replay_final(run_dir, record=False)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert final.identical, final.differences
    assert final.outcome == summary["final_outcome"] and final.update == 2
    with pytest.raises(InvalidInputError, match="update 7 is not in"):
        replay_update(run_dir, 7)


def test_replay_of_an_explorative_episode_differs_from_its_neighbour(run_dir: Path) -> None:
    # the noise seed matters: two episodes of one update ran the same theta with different noise
    a, b = replay_episode(run_dir, 2, record=False), replay_episode(run_dir, 3, record=False)
    assert a.outcome["distance_m"] != b.outcome["distance_m"]


def test_replay_full_rate_recording_reads_back(run_dir: Path) -> None:
    res = replay_episode(run_dir, 1)
    c = read_recording(res.recording)
    assert c.episode_count("world/ball") == 1
    rows = c.rows["world/ball"]
    dt = 0.002  # physics step of the world is <= 2 ms: a full-rate swing phase has many frames
    assert rows > 0.5 / dt


def test_replay_cli_reports_identical_where_the_file_is_and_errors(
    run_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", "--out-dir", str(run_dir), "--episode", "1"]) == 0
    out = capsys.readouterr().out
    assert "identical to the recorded outcome" in out and "distance_m" in out
    assert f"full-rate recording: {run_dir / 'replay_episode_1.rrd'}" in out
    assert "open it: rerun " in out and "--episode 1 --serve" in out
    assert main(["replay", "--out-dir", str(run_dir), "--final"]) == 0
    out = capsys.readouterr().out
    assert "replay of the final policy (after 2 updates)" in out
    assert "identical to the recorded outcome" in out and "replay_final.rrd" in out
    assert main(["replay", "--out-dir", str(run_dir), "--episode", "99"]) == 2
    assert "episode 99 is not in" in capsys.readouterr().err
    with pytest.raises(InvalidInputError, match="episode must be an integer >= 0"):
        replay_episode(run_dir, -1)


def test_replay_without_episode_and_without_display_explains_serving(
    run_dir: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["replay", "--out-dir", str(run_dir)]) == 0
    out = capsys.readouterr().out
    assert "--serve-web" in out and "episodes.rrd" in out
    assert main(["replay", "--out-dir", str(run_dir.parent / "nope")]) == 2


def test_a_display_without_x_server_falls_back_to_serving(run_dir: Path) -> None:
    """DISPLAY names no X server: no winit error, the serve instructions, exit 0."""
    env = {**os.environ, "DISPLAY": ":97"}
    env.pop("WAYLAND_DISPLAY", None)
    proc = subprocess.run(
        [sys.executable, "-m", "nac_robot.cli", "replay", "--out-dir", str(run_dir)],
        capture_output=True, text=True, timeout=120, env=env, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "No X server answers at DISPLAY=:97" in proc.stdout and "--serve-web" in proc.stdout
    assert "winit" not in proc.stdout + proc.stderr and "Traceback" not in proc.stderr


def test_a_native_viewer_that_fails_to_start_falls_back_to_serving(
    run_dir: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # the display looks usable, but the viewer exits at once (here: no X server after all)
    monkeypatch.setattr(viewer, "display_problem", lambda: None)
    monkeypatch.setenv("DISPLAY", ":97")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert viewer.open_viewer(run_dir / "episodes.rrd") == 0
    out = capsys.readouterr().out
    assert "The native viewer could not start" in out and "--serve-web" in out


def test_a_port_that_is_taken_is_a_one_line_error_or_replaced_by_a_free_one(
    run_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert not port_is_free(port)
        rc = main(["replay", "--out-dir", str(run_dir), "--serve", "--web-port", str(port)])
        err = capsys.readouterr().err
        assert rc == 2 and f"port {port} on 127.0.0.1 is in use" in err
        assert len(err.strip().splitlines()) == 1 and "Address already in use" not in err
        picked, was_picked = resolve_port(None, port, "--web-port")  # the default is taken
        assert picked != port and was_picked and port_is_free(picked)


def test_a_replayed_episode_is_served_until_ctrl_c(run_dir: Path) -> None:
    """`replay --episode N --serve` on free ports: the page answers; Ctrl-C stops the server."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "nac_robot.cli", "replay", "--out-dir", str(run_dir),
         "--episode", "0", "--serve", "--web-port", "0", "--grpc-port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    url = None
    try:
        deadline = time.monotonic() + 120
        while url is None and time.monotonic() < deadline:
            line = proc.stdout.readline()  # type: ignore[union-attr]
            if not line:
                break
            if line.startswith("Serving") and "replay_episode_0.rrd" in line:
                url = line.split("Open ", 1)[1].strip()
        assert url is not None, proc.stderr.read()  # type: ignore[union-attr]
        with urllib.request.urlopen(url.replace("localhost", "127.0.0.1"), timeout=10) as page:
            assert page.status == 200
        web_port = int(url.split(":")[2].split("/")[0])
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
        assert port_is_free(web_port)  # the server went with it
    finally:
        proc.kill()
        proc.wait(timeout=30)


def test_replay_of_a_parameter_exploration_run_is_exact_too(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "param"
    assert main(["learn-swing", "--episodes", "2", "--batch-size", "2", "--seed", "3",
                 "--exploration", "parameter", "--param-sigma", "0.05", "--no-record",
                 "--out-dir", str(out), "--imitation-dir", str(run_dir.parent / "imitation"),
                 "--n-threads", "2", "--no-progress"]) == 0  # fmt: skip
    res = replay_episode(out, 1, record=False)
    assert res.identical, res.differences
    a = replay_episode(out, 0, record=False)
    assert a.outcome["distance_m"] != res.outcome["distance_m"]  # the perturbations differ


def test_replay_of_a_learned_duration_run_is_exact_too(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "timed"
    assert main(["learn-swing", "--episodes", "2", "--batch-size", "2", "--seed", "4",
                 "--learn-duration", "--duration-sigma", "0.1", "--no-record",
                 "--out-dir", str(out), "--imitation-dir", str(run_dir.parent / "imitation"),
                 "--n-threads", "2", "--no-progress"]) == 0  # fmt: skip
    res = replay_episode(out, 1, record=False)
    assert res.identical, res.differences
    # the stored policy carries its learned duration
    theta = json.loads((out / "updates" / "update_0000.json").read_text())["theta"]
    assert theta[-1] == 0.0  # the first update explores around the imitation's duration
    final = DMP.load(out / "policy_final.npz")
    initial = DMP.load(out / "policies" / "initial.npz")
    assert final.duration_s != initial.duration_s
    assert final.duration_s / final.dt_s == pytest.approx(initial.duration_s / initial.dt_s)
