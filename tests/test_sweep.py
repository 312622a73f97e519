"""Sweeps: cached per job key, failed and killed jobs reported and re-run alone, the comparison
through the CLI (plot + tables, a second run recomputes nothing), and the same table on Ray."""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import pytest

from nac_robot.cli import main
from nac_robot.comparison import sweep
from nac_robot.comparison.jobs import compare_jobs
from nac_robot.comparison.sweep import Job, job_key, run_sweep
from nac_robot.errors import ConfigError, InvalidInputError
from nac_robot.primitives import DMP
from nac_robot.tball import constants as C
from nac_robot.tball import world

WORKER = f"{__name__}:toy_worker"
CALLS_FILE = "calls.txt"


def toy_worker(job: dict, work_dir: str) -> dict:
    """A job that counts its own runs (in the cache folder) and can fail or die on request."""
    cfg = job["config"]
    calls = Path(cfg["calls_dir"]) / CALLS_FILE
    with calls.open("a") as f:
        f.write(f"{job['learner']}-{job['seed']}\n")
    if cfg.get("fail"):
        raise ValueError(f"job {job['learner']} fails on purpose")
    if cfg.get("die"):
        os._exit(9)  # as if killed: no exception, no result
    x = float(cfg["x"])
    return {"value": x * x + job["seed"], "work_dir_exists": Path(work_dir).is_dir()}


def _jobs(tmp: Path, **flags) -> list[Job]:
    return [
        Job(learner=name, seed=seed, config={"x": x, "calls_dir": str(tmp), **flags.get(name, {})})
        for name, x in (("a", 2.0), ("b", 3.0))
        for seed in (0, 1)
    ]


def _calls(tmp: Path) -> list[str]:
    path = tmp / CALLS_FILE
    return path.read_text().split() if path.exists() else []


def test_job_key_is_a_hash_of_the_whole_job():
    a = Job("enac_step", 0, {"episodes": 300, "hyperparameters": {"step_size": 0.5}})
    same = Job("enac_step", 0, {"hyperparameters": {"step_size": 0.5}, "episodes": 300})
    assert job_key(a) == job_key(same)  # key order does not matter
    assert job_key(a).startswith("enac_step-s0-")
    for other in (
        Job("enac_step", 1, dict(a.config)),
        Job("power", 0, dict(a.config)),
        Job("enac_step", 0, {"episodes": 300, "hyperparameters": {"step_size": 0.25}}),
    ):
        assert job_key(other) != job_key(a)
    with pytest.raises(InvalidInputError, match="plain JSON"):
        job_key(Job("x", 0, {"bad": float("nan")}))


def test_sweep_caches_finished_jobs_and_reruns_only_failed_ones(tmp_path):
    jobs = _jobs(tmp_path, b={"fail": True})
    first = run_sweep(jobs, WORKER, tmp_path / "cache", n_workers=2)
    assert [r.status for r in first.results] == ["done", "done", "failed", "failed"]
    assert "fails on purpose" in first.failed[0].error
    assert (tmp_path / "cache" / first.failed[0].key / "error.txt").is_file()
    assert first.results[1].result == {"value": 5.0, "work_dir_exists": True}
    assert sorted(_calls(tmp_path)) == ["a-0", "a-1", "b-0", "b-1"]

    again = run_sweep(jobs, WORKER, tmp_path / "cache", n_workers=2)  # nothing new finishes
    assert [r.status for r in again.results] == ["cached", "cached", "failed", "failed"]
    assert sorted(_calls(tmp_path)) == ["a-0", "a-1", "b-0", "b-0", "b-1", "b-1"]

    # The failure fixed in the job itself gives new keys; a transient failure is re-run alone:
    fixed = _jobs(tmp_path)
    only = run_sweep(fixed, WORKER, tmp_path / "cache", n_workers=1, only=[fixed[2].key])
    assert [r.status for r in only.results] == ["cached", "cached", "done", "failed"]
    assert only.results[3].error == "not run (not in --only)"
    assert _calls(tmp_path).count("b-0") == 3 and _calls(tmp_path).count("a-0") == 1
    with pytest.raises(InvalidInputError, match="unknown job keys"):
        run_sweep(fixed, WORKER, tmp_path / "cache", only=["nope"])
    with pytest.raises(InvalidInputError, match="same job twice"):
        run_sweep([fixed[0], fixed[0]], WORKER, tmp_path / "cache")


def test_a_killed_worker_is_reported_and_its_job_runs_again(tmp_path):
    jobs = [Job("a", 0, {"x": 1.0, "calls_dir": str(tmp_path), "die": True})]
    report = run_sweep(jobs, WORKER, tmp_path / "cache", n_workers=1)
    assert report.results[0].status == "failed"
    assert "died" in report.results[0].error
    assert not (tmp_path / "cache" / jobs[0].key / "result.json").exists()


# ------------------------------------------------------------------ the comparison, via the CLI
TINY = [
    "compare",
    "--learners", "enac_step", "power",
    "--seeds", "2",
    "--episodes", "4",
    "--set", "enac_step.batch_size=2",
    "--set", "power.batch_size=2",
    "--n-threads", "2",
    "--no-progress",
]  # fmt: skip


@pytest.fixture(scope="module")
def imitation(tmp_path_factory) -> Path:
    """A real imitation folder (the comparison starts from it): `nac-robot imitate`."""
    out = tmp_path_factory.mktemp("imitation")
    assert main(["imitate", "--out-dir", str(out), "--no-progress"]) == 0
    return out


@pytest.fixture(scope="module")
def pool_run(imitation, tmp_path_factory) -> tuple[list[str], Path]:
    """The tiny comparison on the process pool, run once: its CLI arguments and output folder."""
    out = tmp_path_factory.mktemp("compare")
    args = [*TINY, "--out-dir", str(out), "--imitation-dir", str(imitation)]
    assert main(args) == 0
    return args, out


def _rows_without_timing(table: dict) -> list[dict]:
    return [{k: v for k, v in r.items() if not k.startswith("wall_")} for r in table["rows"]]


def test_tiny_comparison_through_the_cli_writes_plot_and_tables_and_is_cached(
    imitation, pool_run, capsys
):
    args, out = pool_run
    for name in ("learning_curves.png", "table.md", "table.json"):
        assert (out / name).stat().st_size > 0
    table = json.loads((out / "table.json").read_text())
    assert table["jobs"]["computed"] == 4 and table["jobs"]["cached"] == 0
    assert [r["learner"] for r in table["rows"]] == ["enac_step", "power"]
    imitated = json.loads((imitation / "summary.json").read_text())["distance_m"]
    for row in table["rows"]:
        assert row["seeds"] == [0, 1] and row["episodes"] == 4
        # every run starts from the imitated primitive: the first curve point is its swing
        assert row["initial_distance_m"] == pytest.approx(imitated, abs=1e-9)
        assert row["final_distance_mean_m"] >= 0
    assert table["best_distance_m"] >= imitated - 1e-9
    assert "| enac_step |" in (out / "table.md").read_text()
    capsys.readouterr()

    assert main(args) == 0  # again: every job is read back from the cache
    assert "(0 computed, 4 cached, 0 failed)" in capsys.readouterr().out
    again = json.loads((out / "table.json").read_text())
    assert again["rows"] == table["rows"]


def test_same_table_on_ray_local_as_on_the_process_pool(imitation, pool_run, tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is optional (pip install -e '.[ray]')")
    import psutil  # noqa: PLC0415 (a dependency of Ray)

    pool_out, ray_out = pool_run[1], tmp_path / "ray"
    base = [*TINY, "--imitation-dir", str(imitation)]

    # Start Ray exactly as `--ray local` does, check that it listens on loopback only, then let
    # the CLI use it (it leaves a Ray it did not start running).
    sweep._ray_init(sweep._import_ray("local"), "local", 2)
    try:
        me = psutil.Process()
        pids = {me.pid} | {p.pid for p in me.children(recursive=True)}
        listening = [
            c.laddr.ip
            for c in psutil.net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN and c.pid in pids
        ]
        assert listening, "found none of Ray's servers"
        assert all(ip in ("127.0.0.1", "::1", "::ffff:127.0.0.1") for ip in listening), listening
        assert main([*base, "--out-dir", str(ray_out), "--ray", "local"]) == 0
    finally:
        ray.shutdown()
    pool = json.loads((pool_out / "table.json").read_text())
    on_ray = json.loads((ray_out / "table.json").read_text())
    assert on_ray["backend"] == "ray" and pool["backend"] == "process"
    assert _rows_without_timing(on_ray) == _rows_without_timing(pool)
    assert on_ray["best_distance_m"] == pool["best_distance_m"]


def test_bad_compare_options_are_one_line_errors(imitation, tmp_path, capsys):
    base = ["compare", "--imitation-dir", str(imitation), "--out-dir", str(tmp_path)]
    base.append("--no-progress")
    for extra, match in (
        (["--learners", "enac_step", "nope"], "unknown learners"),
        (["--seeds", "0"], "--seeds must be >= 1"),
        (["--learners", "power", "--set", "power.sigma=1"], "has no setting 'sigma'"),
        (["--learners", "power", "--set", "enac_step.step_size=1"], "not among --learners"),
        (["--learners", "power", "--set", "power"], "LEARNER.NAME=VALUE"),
        (["--learners", "power", "--set", "power.beta=abc"], "power.beta must be a number"),
        (["--learners", "power", "--set", "power.beta=-1"], "beta must be a finite number > 0"),
        (
            ["--learners", "reinforce", "--set", "reinforce.step_rule=big"],
            "reinforce.step_rule must be one of kl, fixed, natural",
        ),
        (["--learners", "power", "--episodes", "3"], "at least power's batch size"),
    ):
        assert main([*base, *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert match in err and len(err.splitlines()) == 1, err


def test_ray_absent_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now fails as if not installed
    monkeypatch.setenv("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "1")
    with pytest.raises(ConfigError, match=r"--ray needs the optional Ray extra: pip install"):
        sweep._import_ray("local")


def test_a_changed_world_gets_new_job_keys(tmp_path, monkeypatch):
    """The comparison's jobs carry the world's digest: edit one byte of an asset (or of the
    simulator's source) and no old result is read back."""
    dmp = DMP.load(Path(__file__).parent / "data" / "swings" / "imitation.npz")

    def keys():
        return [j.key for j in compare_jobs(dmp, learners=["power"], seeds=[0, 1], episodes=20)]

    before = keys()
    assert before == keys()  # deterministic
    scene = tmp_path / "scene.xml"
    shutil.copy(C.SCENE_XML, scene)
    scene.write_text(scene.read_text().replace('solref="0.0025 0.25"', 'solref="0.0026 0.25"', 1))
    monkeypatch.setattr(C, "SCENE_XML", scene)
    digest = world.world_digest()
    after = keys()
    assert all(a != b for a, b in zip(before, after, strict=True))
    assert all(j.config["world"] == digest for j in compare_jobs(
        dmp, learners=["power"], seeds=[0], episodes=20))  # fmt: skip
