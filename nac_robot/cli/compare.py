"""``nac-robot compare``: the learners side by side on the swing, as a cached sweep.

Every field of :class:`nac_robot.comparison.CompareConfig` is an option. Writes
``learning_curves.png``, ``table.md`` and ``table.json`` under ``--out-dir`` (default
``runs/compare/``) and caches every (learner, seed) job under ``--out-dir/cache/``: running the
command again recomputes nothing that finished, a failed or killed job is reported (exit code 1)
and runs again -- alone with ``--only KEY`` -- next time.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Annotated, Any

import tyro

from nac_robot.cli import options
from nac_robot.comparison import CompareConfig, JobResult, run_compare
from nac_robot.errors import ConfigError
from nac_robot.storage.json_io import JSON


@dataclass(frozen=True)
class CompareArgs(CompareConfig):
    """The options of ``nac-robot compare``: the comparison's settings, the hyperparameter
    overrides written as ``--set LEARNER.NAME=VALUE``."""

    overrides: tyro.conf.Suppress[Mapping[str, Mapping[str, JSON]]] = field(default_factory=dict)
    set: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """A hyperparameter to set, LEARNER.NAME=VALUE (--set enac_step.step_size=0.3); repeatable."""

    def config(self) -> CompareConfig:
        """The comparison's settings, the overrides parsed (and checked) from ``set``."""
        values: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(CompareConfig)}
        values["overrides"] = parse_overrides(self.set)
        return CompareConfig(**values)


def parse(argv: Sequence[str], prog: str = "nac-robot compare") -> CompareConfig:
    """The validated :class:`~nac_robot.comparison.CompareConfig` of the arguments."""
    return options.parse(CompareArgs, argv, prog=prog, description=__doc__).config()


def parse_overrides(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    """``["enac_step.step_size=0.3"]`` -> ``{"enac_step": {"step_size": "0.3"}}``."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        name, eq, value = item.partition("=")
        learner, dot, param = name.partition(".")
        if not eq or not dot or not learner or not param or not value:
            raise ConfigError(
                f"--set takes LEARNER.NAME=VALUE (e.g. enac_step.step_size=0.3), got {item!r}"
            )
        out.setdefault(learner, {})[param] = value
    return out


def run(config: CompareConfig) -> int:
    """Run (or complete) the comparison of ``config`` and print its table; returns the exit code."""

    def on_result(r: JobResult) -> None:
        if not config.progress:
            return
        if r.status == "failed":
            print(f"  FAILED {r.key}: {r.error}", file=sys.stderr, flush=True)
        else:
            res = r.result or {}
            print(
                f"  done   {r.key}: final {res['final_distance_m']:.2f} m "
                f"({res['episodes']} episodes, {res['wall_seconds']:.0f} s)",
                flush=True,
            )

    out = run_compare(config, on_result=on_result)
    report = out.report
    print(
        f"compare: {len(report.results)} jobs ({report.count('done')} computed, "
        f"{report.count('cached')} cached, {len(report.failed)} failed) in "
        f"{report.wall_seconds:.1f} s on {report.backend}"
    )
    if out.paths:
        print(Path(out.paths["table_md"]).read_text())
        print(f"written          {', '.join(out.paths.values())}")
    for r in report.failed:
        print(
            f"failed job {r.key}: {r.error}\n  re-run alone: nac-robot compare ... --only {r.key}",
            file=sys.stderr,
        )
    return 1 if report.failed else 0
