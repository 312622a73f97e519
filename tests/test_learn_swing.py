"""learn-swing: the generic loop on a quadratic stand-in (outputs, resume, kill, errors) and,
through the CLI, on the real T-ball world (tiny budget)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import MISSING, fields, is_dataclass
from pathlib import Path

import numpy as np
import pytest
from _learn_swing_standin import D_MAX, make, make_imitation_dir, standin_config  # noqa: E402

from nac_robot.cli import main  # noqa: E402
from nac_robot.errors import CheckpointError, ConfigError  # noqa: E402
from nac_robot.learners import ENACSettings  # noqa: E402
from nac_robot.primitives import DMP  # noqa: E402
from nac_robot.recording import chunk_stats, read_recording  # noqa: E402
from nac_robot.storage import jsonable, load_checkpoint  # noqa: E402
from nac_robot.swing.config import LearnSwingConfig  # noqa: E402
from nac_robot.swing.loop import run_learning  # noqa: E402
from nac_robot.swing.records import RunSummary, Stopped  # noqa: E402

STANDIN = Path(__file__).parent / "_learn_swing_standin.py"
SWINGS = Path(__file__).parent / "data" / "swings"


def _run(cfg: LearnSwingConfig, **kw: object) -> dict:
    """The run's summary as written to summary.json (or Stopped)."""
    task, learner, fp = make(cfg)
    out = run_learning(cfg, task, learner, fingerprint=fp, **kw)  # type: ignore[arg-type]
    return jsonable(out.to_json()) if isinstance(out, RunSummary) else out  # type: ignore[return-value]


def _comparable(summary: dict) -> dict:
    s = dict(summary)
    s.pop("wall_seconds")
    s.pop("config")
    return s


def test_standin_run_writes_every_output_and_learns(tmp_path: Path) -> None:
    cfg = standin_config(tmp_path / "run")
    summary = _run(cfg, reference_distance_m=5.0)
    out = cfg.out_dir
    assert summary["updates"] == cfg.n_updates == 10
    assert summary["episodes"] == 60 and summary["evaluation_episodes"] == 11
    assert summary["initial_distance_m"] == pytest.approx(5.0)
    # closed form: the optimum is D_MAX; learning must close most of the gap
    assert summary["final_distance_m"] > 5.0 + 0.8 * (D_MAX - 5.0)
    assert summary["best_distance_m"] >= summary["final_distance_m"] - 1e-12
    assert summary["best_distance_m"] <= D_MAX
    assert set(summary["final_reward_terms"]) >= {"distance", "effort", "miss", "total"}
    assert len(summary["history"]) == 10
    for name in (
        "summary.json",
        "learning_curve.png",
        "policy_final.npz",
        "checkpoint.npz",
        "policies/initial.npz",
        "config.json",
    ):
        assert (out / name).is_file(), name
    assert len(list((out / "policies").glob("update_*.npz"))) == 10
    assert len(list((out / "updates").glob("update_*.json"))) == 10
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["final_distance_m"] == summary["final_distance_m"]
    rec = json.loads((out / "updates" / "update_0003.json").read_text())
    assert [e["episode"] for e in rec["episodes"]] == list(range(18, 24))
    for e in rec["episodes"]:  # the terms sum to the stored return
        assert sum(v for k, v in e["terms"].items() if k != "total") == pytest.approx(e["return"])
        assert e["terms"]["total"] == e["return"]
    assert (out / "learning_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_stop_and_resume_equals_uninterrupted(tmp_path: Path) -> None:
    full = _run(standin_config(tmp_path / "full"))
    cfg = standin_config(tmp_path / "resumed")
    assert _run(cfg, stop_after_updates=4) == Stopped(4)
    assert load_checkpoint(cfg.out_dir / "checkpoint.npz").meta["run"]["episodes"] == 24
    resumed = _run(cfg)
    assert _comparable(resumed) == _comparable(full)
    a = np.load(tmp_path / "full" / "policy_final.npz")["theta"]
    b = np.load(tmp_path / "resumed" / "policy_final.npz")["theta"]
    np.testing.assert_array_equal(a, b)


def test_a_larger_budget_extends_a_finished_run(tmp_path: Path) -> None:
    full = _run(standin_config(tmp_path / "full", episodes=60))
    short = standin_config(tmp_path / "ext", episodes=30)
    assert _run(short)["updates"] == 5
    extended = _run(standin_config(tmp_path / "ext", episodes=60))
    assert _comparable(extended) == _comparable(full)


def test_sigkill_mid_run_then_resume_equals_uninterrupted(tmp_path: Path) -> None:
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parent)}
    proc = subprocess.Popen([sys.executable, str(STANDIN), str(out), "60", "0.15"], env=env)
    try:
        deadline = time.monotonic() + 60
        ck = out / "checkpoint.npz"
        while time.monotonic() < deadline:
            if ck.exists():
                try:
                    if load_checkpoint(ck).meta["run"]["episodes"] >= 18:
                        break
                except CheckpointError:
                    pass
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    done = load_checkpoint(out / "checkpoint.npz").meta["run"]["episodes"]
    assert 18 <= done < 60  # killed mid-run, after >= 3 completed updates
    resumed = _run(standin_config(out))
    full = _run(standin_config(tmp_path / "full"))
    assert _comparable(resumed) == _comparable(full)


def test_corrupt_or_foreign_checkpoint_is_an_error_not_a_restart(tmp_path: Path) -> None:
    cfg = standin_config(tmp_path / "run")
    _run(cfg, stop_after_updates=2)
    ck = cfg.out_dir / "checkpoint.npz"
    good = ck.read_bytes()
    ck.write_bytes(good[: len(good) // 2])
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        _run(cfg)
    ck.write_bytes(good)
    with pytest.raises(CheckpointError, match="different configuration"):
        _run(standin_config(tmp_path / "run", step_size=0.3))  # other settings, same folder
    assert ck.read_bytes() == good  # nothing was overwritten


def test_progress_bar_shows_update_episodes_and_distances(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _run(standin_config(tmp_path / "run", episodes=12, progress=True))
    err = capsys.readouterr().err
    assert "learn-swing" in err and "2/2" in err
    assert "episodes=12" in err and "distance_m=" in err and "best_m=" in err


def test_recording_sink_gets_every_rollout_and_the_learner_figures(tmp_path: Path) -> None:
    calls: list[tuple] = []

    class FakePart:
        def episode(self, episode: int, update: int, rollout, frames) -> None:  # noqa: ANN001
            calls.append(("episode", episode, update))
            assert frames is not None and frames[1].shape == (frames[0].size, 5)
            assert rollout.terms.total == rollout.return_

        def mean_policy(self, update: int, before: int, rollout, frames) -> None:  # noqa: ANN001
            calls.append(("mean_policy", update, before))

        def diagnostics(self, update: int, after: int, values: dict) -> None:
            calls.append(("diagnostics", update, after))
            assert {"J", "kl_step", "gradient_norm", "exploration_sigma"} <= set(values)
            assert "mean_return" not in values and "update" not in values  # shown elsewhere
            assert values["exploration_sigma"] == pytest.approx(0.3)
            assert all(np.isfinite(v) for v in values.values())

        def close(self) -> None:
            calls.append(("close",))

    class FakeSink:
        def open(self, update: int, diagnostics) -> FakePart:  # noqa: ANN001
            calls.append(("open", update, bool(diagnostics)))
            return FakePart()

        def discard_from(self, update: int) -> None:
            calls.append(("discard_from", update))

        def merge(self) -> Path:
            calls.append(("merge",))
            return tmp_path / "episodes.rrd"

    cfg = standin_config(tmp_path / "run", episodes=18)  # 3 updates of 6
    summary = _run(cfg, recording=FakeSink())
    assert sorted(c[1] for c in calls if c[0] == "episode") == list(range(18))
    assert [c[1:] for c in calls if c[0] == "episode"][:7] == [(e, e // 6) for e in range(7)]
    # each update's mean policy at the episodes before it, then the final policy's
    assert [c[1:] for c in calls if c[0] == "mean_policy"] == [(0, 0), (1, 6), (2, 12), (3, 18)]
    assert [c[1:] for c in calls if c[0] == "diagnostics"] == [(0, 6), (1, 12), (2, 18)]
    assert [c[1:] for c in calls if c[0] == "open"] == [(0, True), (1, True), (2, True), (3, False)]
    assert calls[0] == ("discard_from", 0) and calls[-1] == ("merge",)
    assert sum(c[0] == "close" for c in calls) == 4
    assert summary["recording"] == str(tmp_path / "episodes.rrd")
    final = json.loads((cfg.out_dir / "updates" / "final.json").read_text())
    assert final["update"] == 3 and final["return"] == summary["final_return"]


def test_ctrl_c_stops_after_a_checkpoint_and_the_same_run_resumes(tmp_path: Path) -> None:
    """SIGINT to a running loop (in a subprocess): it stops after the update under way, with
    that update checkpointed and the summary not yet written; run again, it ends where an
    uninterrupted run ends."""
    out = tmp_path / "interrupted"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parent)}
    proc = subprocess.Popen(
        [sys.executable, str(STANDIN), str(out), "60", "0.15"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        ck = out / "checkpoint.npz"
        while time.monotonic() < deadline and not ck.exists():
            time.sleep(0.02)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
        proc.wait(timeout=30)
    assert proc.returncode == 0, stderr  # the stand-in script returns normally when stopped
    assert "stopped: Interrupted" in stdout and "Traceback" not in stderr
    done = load_checkpoint(out / "checkpoint.npz").meta["run"]["episodes"]
    assert 6 <= done < 60 and done % 6 == 0 and not (out / "summary.json").exists()
    assert len(list((out / "updates").glob("update_*.json"))) == done // 6  # nothing half done
    resumed = _run(standin_config(out))
    full = _run(standin_config(tmp_path / "full"))
    assert _comparable(resumed) == _comparable(full)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"episodes": -1}, "episodes must be an integer >= 0"),
        ({"batch_size": 1}, "batch_size must be >= 2"),
        ({"episodes": 5, "batch_size": 10}, "at least batch_size"),
        ({"exploration": "random"}, "exploration must be"),
        ({"step_size": 0.0}, "step_size must be > 0"),
        ({"accel_sigma_radps2": float("nan")}, "accel_sigma_radps2"),
        ({"step_rule": "adam"}, "step_rule"),
        ({"seed": -3}, "seed"),
        ({"n_basis": -1}, "n_basis"),
        ({"record_max_frames": 1}, "record_max_frames"),
    ],
)
def test_bad_config_values_raise_config_error(kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        _config(**kwargs)


def _config(**kw: object) -> LearnSwingConfig:
    """A config with ``kw`` set, the learner's settings among them."""
    fields = ENACSettings.__dataclass_fields__
    learner = {k: kw.pop(k) for k in list(kw) if k in fields}
    return LearnSwingConfig(learner=ENACSettings(**learner), **kw)  # type: ignore[arg-type]


def test_config_json_roundtrip_and_unknown_key() -> None:
    cfg = _config(seed=3, batch_size=12)
    assert LearnSwingConfig.from_json(json.loads(json.dumps(cfg.to_json()))) == cfg
    with pytest.raises(ConfigError, match="unknown config keys"):
        LearnSwingConfig.from_json({"batchsize": 3})
    fp = cfg.fingerprint_values("x")
    assert "episodes" not in fp and "out_dir" not in fp and fp["seed"] == 3


# ------------------------------------------------------------------------------------------------
# The real thing, through the CLI, on a tiny budget
# ------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory: pytest.TempPathFactory) -> dict:
    root = tmp_path_factory.mktemp("learn_swing_cli")
    make_imitation_dir(root / "imitation")
    args = ["learn-swing", "--episodes", "9", "--batch-size", "3", "--seed", "1",
            "--out-dir", str(root / "run"), "--imitation-dir", str(root / "imitation"),
            "--n-threads", "2", "--no-progress"]  # fmt: skip
    assert main(args) == 0
    return {"root": root, "out": root / "run", "args": args}


def test_learning_on_the_real_swing_lengthens_the_imitation(tmp_path: Path) -> None:
    """Episodic NAC (the batch critic) in the T-ball world itself: four updates of 10 rollouts,
    from the imitation (``tests/data/swings/imitation.npz``). Every update's mean policy must
    score a higher return and fly farther than the start, the learned swing at least 1.15x as
    far; a learner that does not ascend (a flipped gradient, a broken step) cannot pass. (The
    return, not the distance, is what it ascends: a step can trade distance for a penalty
    avoided, or the reverse, so the distance is not checked at every update.)"""
    imitation = tmp_path / "imitation"
    imitation.mkdir()
    shutil.copy(SWINGS / "imitation.npz", imitation / "primitive.npz")
    out = tmp_path / "run"
    args = ["learn-swing", "--episodes", "40", "--batch-size", "10", "--seed", "0",
            "--reuse", "none", "--max-critic-batches", "1", "--ess-floor", "0",
            "--no-learn-sigma", "--out-dir", str(out), "--imitation-dir", str(imitation),
            "--no-record", "--no-progress"]  # fmt: skip
    assert main(args) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["updates"] == 4 and s["episodes"] == 40
    start = s["initial_distance_m"]
    assert start > 40.0 and s["initial_outcome"]["hit"]  # the imitated swing hits
    curve = [h["mean_policy_distance_m"] for h in s["history"]][1:] + [s["final_distance_m"]]
    returns = [h["mean_policy_return"] for h in s["history"]][1:] + [s["final_return"]]
    assert all(r > s["initial_return"] for r in returns), (s["initial_return"], returns)
    assert all(d > start for d in curve), (start, curve)
    # measured (seed 0): 43.96 m -> 47.2, 48.5, 50.9, final 52.6 m
    assert s["final_distance_m"] > 1.15 * start, (start, curve)
    assert s["final_outcome"]["hit"] and s["final_outcome"]["valid"]


def test_cli_smoke_run_writes_every_output(cli_run: dict) -> None:
    out = cli_run["out"]
    for name in ("summary.json", "learning_curve.png", "episodes.rrd", "policy_final.npz",
                 "checkpoint.npz", "config.json", "policies/initial.npz",
                 "policies/update_0000.npz", "policies/update_0001.npz",
                 "updates/update_0000.json", "updates/update_0001.json"):  # fmt: skip
        assert (out / name).is_file(), name
    s = json.loads((out / "summary.json").read_text())
    for key in ("initial_distance_m", "best_distance_m", "final_distance_m", "episodes",
                "updates", "wall_seconds", "final_reward_terms", "history"):  # fmt: skip
        assert key in s, key
    assert s["episodes"] == 9 and s["updates"] == 3 and len(s["history"]) == 3
    assert s["imitation_distance_m"] == 30.0
    terms = s["final_reward_terms"]
    assert sum(v for k, v in terms.items() if k != "total") == pytest.approx(terms["total"])
    assert terms["total"] == s["final_return"]
    # the learned policy file is a DMP the rest of the package can load and run
    final = DMP.load(out / "policy_final.npz")
    assert final.rollout().q.shape[-1] == 7
    # physics sanity of the recorded outcomes: a hit ball flies forward at a plausible speed
    fo = s["final_outcome"]
    assert fo["valid"] and fo["hit"]
    assert 5.0 < fo["launch_speed_mps"] < 60.0 and fo["distance_m"] > 5.0


def test_cli_recording_reads_back_every_rollout_and_the_curves(cli_run: dict) -> None:
    out = cli_run["out"]
    c = read_recording(out / "episodes.rrd")
    per_episode = ("curves/episode/return", "curves/episode/distance_m")
    assert {"world/ball", "world/arm/bat/bat", *per_episode} <= set(c.entity_paths)
    assert any(e.startswith("joints/") for e in c.entity_paths)
    assert "world/static/ground" in c.static_entities
    for entity in ("world/ball", "world/arm/bat/bat", "world/ball_trail", *per_episode):
        np.testing.assert_array_equal(c.episodes[entity], np.arange(9))
    # no series twice: the distance is not also a term, nothing under the old roots
    assert "curves/episode/terms/distance" not in c.entity_paths
    assert not any(e.startswith(("metrics/", "reward/")) for e in c.entity_paths)
    # the scalars are the recorded returns, episode by episode
    recorded, means = [], []
    for u in range(3):
        rec = json.loads((out / "updates" / f"update_{u:04d}.json").read_text())
        recorded += [e["return"] for e in rec["episodes"]]
        means.append(rec["mean_policy"]["outcome"]["distance_m"])
    series = c.scalars["curves/episode/return"]
    np.testing.assert_array_equal(series.values[np.argsort(series.episode)], recorded)
    np.testing.assert_array_equal(series.update[np.argsort(series.episode)], np.arange(9) // 3)
    # per update: the mean policy's distance (and the final policy's), the imitation's beside it
    final = json.loads((out / "summary.json").read_text())["final_distance_m"]
    mean = c.scalars["curves/update/mean_policy_distance_m"]
    np.testing.assert_array_equal(mean.update, [0, 1, 2, 3])
    np.testing.assert_array_equal(mean.episode, [0, 3, 6, 9])
    np.testing.assert_array_equal(mean.values, [*means, final])
    np.testing.assert_array_equal(c.scalars["curves/update/imitation_distance_m"].values, 30.0)
    for name in ("J", "kl_step", "exploration_sigma"):
        np.testing.assert_array_equal(c.scalars[f"curves/learner/{name}"].update, [0, 1, 2])
    # the mean policies' swings are on the update timeline, the explorations' on the episode one
    ball = c.poses["world/ball"]
    assert set(ball.update[ball.episode < 0].tolist()) == {0, 1, 2, 3}
    assert np.all(ball.update[ball.episode >= 0] == -1)
    # rollouts back to back on sim_time, each ending where its ball landed
    ends = [ball.sim_time_s[ball.episode == e].max() for e in range(9)]
    starts = [ball.sim_time_s[ball.episode == e].min() for e in range(9)]
    assert np.all(np.diff(starts) > 0) and np.all(np.array(starts[1:]) > np.array(ends[:-1]))
    rec0 = json.loads((out / "updates" / "update_0000.json").read_text())["episodes"][0]
    if rec0["outcome"]["landed"]:
        last = ball.translation_m[ball.episode == 0][-1]
        np.testing.assert_allclose(last, rec0["outcome"]["landing_point_m"], atol=1e-5)
        assert ends[0] - starts[0] == pytest.approx(rec0["outcome"]["sim_time_s"], abs=1e-6)
    stats = chunk_stats(out / "episodes.rrd")
    assert stats.effective <= 2 * stats.lower_bound, stats


def test_cli_rerun_of_a_finished_run_resumes_and_changes_nothing(cli_run: dict) -> None:
    out = cli_run["out"]
    before = json.loads((out / "summary.json").read_text())
    assert main(cli_run["args"]) == 0
    after = json.loads((out / "summary.json").read_text())
    assert _comparable(after) == _comparable(before)


def test_cli_bad_values_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cases = [
        (["--episodes", "-5"], "episodes must be an integer >= 0"),
        (["--batch-size", "1"], "batch_size must be >= 2"),
        (["--batch-size", "ten"], "--batch-size"),
        (["--exploration", "random"], "invalid choice"),
        (["--reward.miss", "-1"], "reward weight miss=-1.0 must be a finite number >= 0"),
    ]
    for extra, match in cases:
        rc = main(["learn-swing", "--out-dir", str(tmp_path / "x"), *extra])
        err = capsys.readouterr().err
        assert rc == 2, (extra, err)
        assert match in err and "Traceback" not in err, err
        assert len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "x").exists()  # nothing was started
    # once for real, in a subprocess: an unknown option
    proc = subprocess.run(
        [sys.executable, "-m", "nac_robot.cli", "learn-swing", "--no-such-option"],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert proc.returncode == 2 and "--no-such-option" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_cli_help_lists_every_config_field() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "nac_robot.cli", "learn-swing", "--help"],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert proc.returncode == 0
    for f in fields(LearnSwingConfig):
        default = f.default_factory() if f.default is MISSING else f.default  # type: ignore[misc]
        if not is_dataclass(default):
            assert "--" + f.name.replace("_", "-") in proc.stdout, f.name
            continue
        # a group of settings: the reward weights as --reward.<weight>, the others unprefixed
        prefix = "--reward." if f.name == "reward" else "--"
        for g in fields(default):
            assert prefix + g.name.replace("_", "-") in proc.stdout, (f.name, g.name)


def test_cli_killed_mid_run_keeps_its_recording_and_resumes_exactly(
    cli_run: dict, tmp_path: Path
) -> None:
    """SIGKILL a run of the fixture's command after its first update, run the same command
    again (with another thread count, which must not matter): it ends exactly where the
    uninterrupted fixture run ended, and its recording holds every episode once."""
    out = tmp_path / "killed"
    args = list(cli_run["args"])
    args[args.index("--out-dir") + 1] = str(out)
    args[args.index("--n-threads") + 1] = "1"
    proc = subprocess.Popen([sys.executable, "-m", "nac_robot.cli", *args])
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            ck = out / "checkpoint.npz"
            try:
                if ck.exists() and load_checkpoint(ck).meta["run"]["episodes"] >= 3:
                    break
            except CheckpointError:
                pass
            time.sleep(0.005)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL, "the run finished before it could be killed"
    done = load_checkpoint(out / "checkpoint.npz").meta["run"]["episodes"]
    assert 3 <= done < 9 and not (out / "summary.json").exists()
    # what the killed run completed is readable (the parts of one recording)
    partial = read_recording(out / "recording")
    assert partial.episode_count("curves/episode/return") >= done
    # the same command resumes and ends where the uninterrupted run ended
    assert main(args) == 0
    resumed = json.loads((out / "summary.json").read_text())
    full = json.loads((cli_run["out"] / "summary.json").read_text())
    for s in (resumed, full):
        s.pop("wall_seconds"), s.pop("config"), s.pop("recording")
    assert resumed == full
    c = read_recording(out / "episodes.rrd")  # one entry per episode, none twice
    np.testing.assert_array_equal(c.episodes["curves/episode/return"], np.arange(9))
    assert c.rows["curves/episode/return"] == 9


def test_cli_corrupt_or_mismatched_checkpoint_is_a_one_line_error(
    cli_run: dict, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "copy"
    shutil.copytree(cli_run["out"], out)
    args = list(cli_run["args"])
    args[args.index("--out-dir") + 1] = str(out)
    ck = out / "checkpoint.npz"
    good = ck.read_bytes()
    ck.write_bytes(good[:-100])  # truncated, e.g. a disk that filled up
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "checkpoint" in err and "truncated or corrupt" in err
    assert len(err.strip().splitlines()) == 1
    ck.write_bytes(good)
    other = [*args[:-1], "--seed", "9", args[-1]]  # same folder, another seed
    assert main(other) == 2
    assert "different configuration" in capsys.readouterr().err
    assert ck.read_bytes() == good


def test_cli_ctrl_c_stops_after_a_checkpoint_with_a_line_on_how_to_resume(
    cli_run: dict, tmp_path: Path
) -> None:
    out = tmp_path / "ctrl_c"
    args = list(cli_run["args"])
    args[args.index("--out-dir") + 1] = str(out)
    args[args.index("--episodes") + 1] = "300"  # far more than it gets to do
    proc = subprocess.Popen(
        [sys.executable, "-m", "nac_robot.cli", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (out / "checkpoint.npz").exists():
            time.sleep(0.02)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
        proc.wait(timeout=30)
    assert proc.returncode == 130, err
    line = err.strip().splitlines()[-1]
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert line.startswith("nac-robot learn-swing: interrupted after update ")
    assert f"checkpoint saved in {out}" in line and "resume with the same command" in line
    done = load_checkpoint(out / "checkpoint.npz").meta["run"]["episodes"]
    assert 3 <= done < 300 and not (out / "summary.json").exists()
    c = read_recording(out / "episodes.rrd")  # merged on the way out: what was done
    np.testing.assert_array_equal(c.episodes["curves/episode/return"], np.arange(done))
