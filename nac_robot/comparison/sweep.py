"""Sweeps: a grid of (learner, seed, config) jobs, cached per job, on a process pool or on Ray.

A :class:`Job` is everything that determines one run's numbers: the learner's name, the seed and a
JSON-able ``config`` (hyperparameters, episode budget, the primitive's digest, the reward weights,
...). Its key (:func:`job_key`) is a hash of exactly that, so::

    cache/<key>/job.json      the job (written when it starts)
    cache/<key>/result.json   its result (written atomically when it finishes)
    cache/<key>/error.txt     why it failed (a traceback, or "the worker process died")
    cache/<key>/work/         the worker's own files (e.g. learn-swing checkpoints)

A job whose ``result.json`` exists is never run again (its result is read back); a job that
failed or was killed is reported and runs again next time (alone, with ``only={key}``), resuming
from its last checkpoint if the worker keeps one.

Where the jobs run: by default a local ``ProcessPoolExecutor`` (``spawn``), one worker per core (or
``n_workers``); with ``ray_address="local"`` a Ray instance started here, bound to the loopback
interface only (no dashboard, no usage statistics); any other address: ``ray.init(address=...)``
on an existing cluster (its workers need nac_robot installed and, to resume, the same cache
folder). Ray is an optional extra (``pip install -e .[ray]``), imported only when asked for.

The worker is named as ``"module:function"`` (importable in a fresh process or a Ray worker); it is
called as ``function(job: dict, work_dir: str) -> dict`` and must return a JSON-able result that
depends on the job alone (wall times aside), which is what makes a Ray sweep's table equal to a
process pool's.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import importlib
import json
import multiprocessing
import os
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, NamedTuple

from nac_robot.errors import ConfigError, InvalidInputError
from nac_robot.storage import atomic_write_text, canonical_json, write_json
from nac_robot.storage.json_io import JSON

Status = Literal["done", "cached", "failed"]


@dataclass(frozen=True)
class Job:
    """One run of a sweep: a learner's name (e.g. ``"enac_step"``), a seed, and ``config``.

    ``config`` holds every other setting that changes the run's numbers, as plain JSON values;
    folders, thread counts and progress bars do not belong there.
    """

    learner: str
    seed: int
    config: Mapping[str, JSON] = field(default_factory=dict)

    def to_json(self) -> dict[str, JSON]:
        return {"learner": self.learner, "seed": int(self.seed), "config": dict(self.config)}

    @property
    def key(self) -> str:
        return job_key(self)


def job_key(job: Job) -> str:
    """``learner-s<seed>-<16 hex digits of SHA-256 of the job's canonical JSON>``."""
    try:
        text = canonical_json(job.to_json())
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"a job's config must be plain JSON values: {exc}") from exc
    return f"{job.learner}-s{int(job.seed)}-{hashlib.sha256(text.encode()).hexdigest()[:16]}"


class JobResult(NamedTuple):
    """What happened to one job of a sweep."""

    key: str
    job: Job
    status: Status  # "done" (computed now), "cached" (read back) or "failed"
    result: dict[str, JSON] | None  # the worker's result (None if failed)
    error: str | None  # why it failed (None otherwise)


class SweepReport(NamedTuple):
    """All jobs of a sweep, in the order they were given."""

    results: list[JobResult]
    wall_seconds: float  # of this call (cached jobs cost ~nothing)
    backend: str  # "process" or "ray"

    def count(self, status: Status) -> int:
        return sum(r.status == status for r in self.results)

    @property
    def failed(self) -> list[JobResult]:
        return [r for r in self.results if r.status == "failed"]


def resolve_worker(worker: str) -> Callable[[dict[str, JSON], str], dict[str, JSON]]:
    """The function named ``"module:function"``."""
    module, _, name = worker.partition(":")
    if not module or not name:
        raise ConfigError(f"worker must be named 'module:function', got {worker!r}")
    fn = getattr(importlib.import_module(module), name, None)
    if not callable(fn):
        raise ConfigError(f"{worker!r} is not a function")
    return fn  # type: ignore[no-any-return]


def execute_job(worker: str, job: dict[str, JSON], work_dir: str) -> dict[str, JSON]:
    """Run one job in the current process (what each pool process and Ray task does)."""
    Path(work_dir).mkdir(parents=True, exist_ok=True)
    return resolve_worker(worker)(job, work_dir)


def _read_cached(job_dir: Path, job: Job) -> dict[str, JSON] | None:
    try:
        stored = json.loads((job_dir / "result.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None  # absent or torn: run it (again)
    if stored.get("job") != job.to_json():
        return None  # a hash collision or a hand-edited file: never trust it
    return stored.get("result")


def _import_ray(address: str) -> Any:
    if address == "local":
        # Ray resolves 127.0.0.1 to the machine's outward IP unless "clusters" are disabled; with
        # this set (inherited by the raylet and workers it starts), every Ray server binds to the
        # loopback interface.
        os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # never phone home
    try:
        import ray  # noqa: PLC0415 (ray is an optional extra, imported only for --ray)
    except ModuleNotFoundError as exc:
        raise ConfigError(
            "--ray needs the optional Ray extra: pip install -e '.[ray]' "
            "(or: pip install 'ray>=2.9')"
        ) from exc
    if address == "local":
        from ray._private import ray_constants  # noqa: PLC0415 (optional extra, as above)

        ray_constants.ENABLE_RAY_CLUSTER = False  # if ray was imported before the variable was set
    return ray


def _ray_init(ray: Any, address: str, n_workers: int) -> bool:
    """Connect to (or start) Ray; True if this call started it (and so must shut it down)."""
    if ray.is_initialized():
        return False
    common = {"log_to_driver": False, "configure_logging": False, "include_dashboard": False}
    if address == "local":
        ray.init(num_cpus=n_workers, _node_ip_address="127.0.0.1", **common)
    else:
        ray.init(address=address, **common)
    return True


def run_sweep(
    jobs: Sequence[Job],
    worker: str,
    cache_dir: Path,
    *,
    n_workers: int | None = None,
    ray_address: str | None = None,
    only: Iterable[str] | None = None,
    on_result: Callable[[JobResult], None] | None = None,
) -> SweepReport:
    """Run every job not finished yet; return all jobs' results (cached ones read back).

    Args:
        jobs: the grid (the same job twice is an InvalidInputError).
        worker: ``"module:function"`` that runs one job (module docstring).
        n_workers: processes (or Ray CPUs for ``"local"``); default ``os.cpu_count()``.
        ray_address: None (process pool), ``"local"`` or a Ray cluster address.
        only: run only the jobs with these keys (the others come from the cache, or fail "not run").
        on_result: called in the driver as each job finishes (progress).
    """
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    keys = [job.key for job in jobs]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise InvalidInputError(f"a sweep holds the same job twice: {dup}")
    wanted = None if only is None else set(only)
    if wanted is not None and not wanted <= set(keys):
        raise InvalidInputError(
            f"unknown job keys {sorted(wanted - set(keys))}; this sweep's keys: {sorted(keys)}"
        )
    n_workers = int(n_workers or os.cpu_count() or 1)
    if n_workers < 1:
        raise ConfigError(f"n_workers must be >= 1, got {n_workers}")
    t0 = time.perf_counter()

    results: dict[str, JobResult] = {}
    tasks: list[_Task] = []
    for key, job in zip(keys, jobs, strict=True):
        cached = _read_cached(cache_dir / key, job)
        if cached is not None:
            results[key] = JobResult(key, job, "cached", cached, None)
        elif wanted is not None and key not in wanted:
            results[key] = JobResult(key, job, "failed", None, "not run (not in --only)")
        else:
            (cache_dir / key).mkdir(parents=True, exist_ok=True)
            write_json(cache_dir / key / "job.json", job.to_json())
            tasks.append((key, job, str(cache_dir / key / "work")))

    def finish(key: str, job: Job, result: dict[str, JSON] | None, error: str | None) -> None:
        job_dir = cache_dir / key
        if error is None:
            assert result is not None
            write_json(job_dir / "result.json", {"job": job.to_json(), "result": result})
            (job_dir / "error.txt").unlink(missing_ok=True)
            jr = JobResult(key, job, "done", result, None)
        else:
            atomic_write_text(job_dir / "error.txt", error + "\n")
            jr = JobResult(key, job, "failed", None, error.strip().splitlines()[-1])
        results[key] = jr
        if on_result is not None:
            on_result(jr)

    backend = "process" if ray_address is None else "ray"
    if tasks and ray_address is None:
        _run_pool(tasks, worker, n_workers, finish)
    elif tasks:
        _run_ray(tasks, worker, n_workers, str(ray_address), finish)
    return SweepReport([results[k] for k in keys], time.perf_counter() - t0, backend)


_Task = tuple[str, Job, str]  # key, job, work folder
_Finish = Callable[[str, Job, dict[str, JSON] | None, str | None], None]


def _run_pool(tasks: list[_Task], worker: str, n_workers: int, finish: _Finish) -> None:
    ctx = multiprocessing.get_context("spawn")  # no forked copies of threads or simulator state
    with cf.ProcessPoolExecutor(max_workers=min(n_workers, len(tasks)), mp_context=ctx) as pool:
        futures = {
            pool.submit(execute_job, worker, job.to_json(), work): (key, job)
            for key, job, work in tasks
        }
        for fut in cf.as_completed(futures):
            key, job = futures[fut]
            try:
                finish(key, job, fut.result(), None)
            except cf.process.BrokenProcessPool:
                finish(key, job, None, "the worker process died (killed?) before the job finished")
            except Exception:  # noqa: BLE001 - a failed job is reported, the sweep goes on
                finish(key, job, None, traceback.format_exc())


def _run_ray(
    tasks: list[_Task], worker: str, n_workers: int, address: str, finish: _Finish
) -> None:
    ray = _import_ray(address)
    started = _ray_init(ray, address, n_workers)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(execute_job)
        pending = {task.remote(worker, job.to_json(), work): (key, job) for key, job, work in tasks}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                key, job = pending.pop(ref)
                try:
                    finish(key, job, ray.get(ref), None)
                except Exception as exc:  # noqa: BLE001 - RayTaskError, WorkerCrashedError, ...
                    finish(key, job, None, f"{type(exc).__name__}: {exc}")
    finally:
        if started:
            ray.shutdown()


def forget(cache_dir: Path, keys: Iterable[str]) -> list[str]:
    """Delete the cached results of ``keys`` (so they run again); returns the keys removed."""
    removed = []
    for key in keys:
        path = Path(cache_dir) / key / "result.json"
        if path.exists():
            path.unlink()
            removed.append(key)
    return removed
