"""The whole comparison: its settings, the cached sweep of its jobs, and its outputs.

Outputs, under ``out_dir`` (default ``runs/compare/``): ``learning_curves.png``, ``table.md``,
``table.json``, and ``cache/<key>/`` per (learner, seed) job (:mod:`~nac_robot.comparison.sweep`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from nac_robot.comparison.hyperparameters import LEARNERS, hyperparameters
from nac_robot.comparison.jobs import WORKER, compare_jobs
from nac_robot.comparison.sweep import JobResult, SweepReport, run_sweep
from nac_robot.comparison.table import collect_curves, plot_curves, summarise, table_markdown
from nac_robot.errors import ConfigError
from nac_robot.learners import settings_to_json
from nac_robot.primitives import DMP
from nac_robot.storage import atomic_write_text, write_json
from nac_robot.storage.json_io import JSON
from nac_robot.swing.imitation import ensure_imitation, imitation_distance


@dataclass(frozen=True)
class CompareConfig:
    """Settings of one comparison (every field is a ``nac-robot compare`` option)."""

    learners: tuple[str, ...] = LEARNERS
    """The learners compared, in table order."""
    seeds: int = 5
    """Seeds per learner."""
    seed: int = 0
    """The first seed: seeds are seed..seed+seeds-1 (the hyperparameters were tuned on 100)."""
    episodes: int = 300
    """Exploration episodes per run, the same for every learner."""
    out_dir: Path = Path("runs/compare")
    """Output folder (the table, the curves, and the cache of finished jobs)."""
    imitation_dir: Path = Path("runs/imitation")
    """Folder of the imitation (its primitive.npz is the start; imitated first if missing)."""
    n_threads: int = 0
    """Parallel jobs (processes, or Ray CPUs with --ray local); 0: every core."""
    ray: str | None = None
    """Run the jobs as Ray tasks: 'local' starts Ray here (loopback only), anything else is a
    cluster address for ray.init (needs the extra: pip install -e '.[ray]')."""
    overrides: Mapping[str, Mapping[str, JSON]] = field(default_factory=dict)
    """Per learner, hyperparameters to change (``{"enac_step": {"step_size": 0.3}}``)."""
    only: tuple[str, ...] | None = None
    """Run only the jobs with these keys (as printed for a failed job)."""
    progress: bool = True
    """Report every finished job."""

    def __post_init__(self) -> None:
        # messages name the options: every field is one (nac-robot compare)
        unknown = [name for name in self.learners if name not in LEARNERS]
        if unknown or not self.learners:
            raise ConfigError(f"unknown learners {unknown}; choose from: {', '.join(LEARNERS)}")
        learners = list(self.learners)
        if len(set(learners)) != len(learners):
            raise ConfigError(f"a learner is listed twice: {learners}")
        if self.seeds < 1:
            raise ConfigError(f"--seeds must be >= 1, got {self.seeds}")
        if self.seed < 0:
            raise ConfigError(f"--seed must be >= 0, got {self.seed}")
        if self.n_threads < 0:
            raise ConfigError(f"--n-threads must be >= 0 (0: every core), got {self.n_threads}")
        for name, values in self.overrides.items():
            if name not in learners:
                raise ConfigError(f"--set for {name!r}, which is not among --learners {learners}")
            hyperparameters(name, values)  # validates names and values
        object.__setattr__(self, "out_dir", Path(self.out_dir))
        object.__setattr__(self, "imitation_dir", Path(self.imitation_dir))

    @property
    def seed_list(self) -> list[int]:
        return list(range(self.seed, self.seed + self.seeds))


class CompareResult(NamedTuple):
    """What :func:`run_compare` produced."""

    table: dict[str, JSON] | None  # table.json (None if no job has a result)
    report: SweepReport  # every job's status
    paths: dict[str, str]  # the files written


def run_compare(
    config: CompareConfig, *, on_result: Callable[[JobResult], None] | None = None
) -> CompareResult:
    """Run (or complete) the comparison sweep and write its outputs; returns table and report."""
    out_dir = config.out_dir
    dmp = DMP.load(ensure_imitation(config.imitation_dir, progress=config.progress))
    jobs = compare_jobs(
        dmp,
        learners=config.learners,
        seeds=config.seed_list,
        episodes=config.episodes,
        overrides=config.overrides,
    )
    report = run_sweep(
        jobs,
        WORKER,
        out_dir / "cache",
        n_workers=config.n_threads or None,
        ray_address=config.ray,
        only=config.only,
        on_result=on_result,
    )
    ok = [r.result for r in report.results if r.result is not None]
    reference = imitation_distance(config.imitation_dir)
    if not ok:
        return CompareResult(None, report, {})
    curves = collect_curves(ok)
    table = summarise(curves, reference_distance_m=reference)
    table["jobs"] = {
        "total": len(report.results),
        "computed": report.count("done"),
        "cached": report.count("cached"),
        "failed": [{"key": r.key, "error": r.error} for r in report.failed],
    }
    table["hyperparameters"] = {
        name: settings_to_json(hyperparameters(name, config.overrides.get(name)))
        for name in config.learners
    }
    table["wall_seconds_this_call"] = report.wall_seconds  # ~0 when every job was cached
    table["backend"] = report.backend
    write_json(out_dir / "table.json", table, indent=1)
    atomic_write_text(out_dir / "table.md", table_markdown(table))
    plot_curves(out_dir / "learning_curves.png", curves, reference)
    paths = {"table_json": "table.json", "table_md": "table.md", "plot": "learning_curves.png"}
    return CompareResult(table, report, {k: str(out_dir / v) for k, v in paths.items()})
