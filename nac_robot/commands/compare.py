"""``nac-robot compare``: the learners side by side on the swing, as a cached sweep (issue 6).

Writes ``learning_curves.png``, ``table.md`` and ``table.json`` under ``--out`` (default
``runs/compare/``) and caches every (learner, seed) job under ``--out/cache/``: running the command
again recomputes nothing that finished, a failed or killed job is reported (exit code 1) and runs
again -- alone with ``--only KEY`` -- next time.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from nac_robot.errors import ConfigError

HELP = "compare eNAC, REINFORCE, GPOMDP, CMA-ES and PoWER on the swing (cached sweep, Ray optional)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from nac_robot.compare import LEARNERS  # noqa: PLC0415

    parser.add_argument(
        "--learners",
        default=",".join(LEARNERS),
        metavar="A,B,...",
        help=f"comma-separated learners (default: all: {','.join(LEARNERS)})",
    )
    parser.add_argument(
        "--seeds", type=int, default=5, metavar="N", help="seeds per learner (default: 5)"
    )
    parser.add_argument(
        "--first-seed",
        type=int,
        default=0,
        metavar="S",
        help="seeds are S..S+N-1 (default: 0; the hyperparameters were tuned on seed 100)",
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=300,
        metavar="N",
        help="exploration episodes per run, the same for every learner (default: 300)",
    )
    parser.add_argument(
        "--out", type=Path, default=Path("runs/compare"), metavar="DIR", help="output folder"
    )
    parser.add_argument(
        "--imitation",
        type=Path,
        default=Path("runs/imitation"),
        metavar="DIR",
        help="imitation folder (its primitive.npz is the start; imitated first if missing)",
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=0,
        metavar="N",
        help="parallel jobs (processes, or Ray CPUs with --ray local); 0: every core",
    )
    parser.add_argument(
        "--ray",
        default=None,
        metavar="ADDRESS",
        help="run the jobs as Ray tasks: 'local' starts Ray here (loopback only), anything else "
        "is a cluster address for ray.init (needs the extra: pip install -e '.[ray]')",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="LEARNER.NAME=VALUE",
        help="override a hyperparameter, e.g. --set enac_step.step_size=0.3 (repeatable)",
    )
    parser.add_argument(
        "--only",
        action="append",
        default=None,
        metavar="KEY",
        help="run only the job with this key (as printed for a failed job; repeatable)",
    )
    parser.add_argument("--no-progress", action="store_true", help="print nothing per job")


def parse_overrides(items: list[str]) -> dict[str, dict[str, Any]]:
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


def run(args: argparse.Namespace) -> int:
    from nac_robot.compare import LEARNERS, hyperparameters, run_compare  # noqa: PLC0415

    learners = [s.strip() for s in str(args.learners).split(",") if s.strip()]
    unknown = [name for name in learners if name not in LEARNERS]
    if unknown or not learners:
        raise ConfigError(f"unknown learners {unknown}; choose from: {', '.join(LEARNERS)}")
    if len(set(learners)) != len(learners):
        raise ConfigError(f"a learner is listed twice: {learners}")
    if args.seeds < 1:
        raise ConfigError(f"--seeds must be >= 1, got {args.seeds}")
    if args.first_seed < 0:
        raise ConfigError(f"--first-seed must be >= 0, got {args.first_seed}")
    if args.jobs < 0:
        raise ConfigError(f"--jobs must be >= 0 (0: every core), got {args.jobs}")
    overrides = parse_overrides(args.set)
    for name, values in overrides.items():
        if name not in learners:
            raise ConfigError(f"--set for {name!r}, which is not among --learners {learners}")
        hyperparameters(name, values)  # validates names and values

    def on_result(r: Any) -> None:
        if args.no_progress:
            return
        if r.status == "failed":
            print(f"  FAILED {r.key}: {r.error}", file=sys.stderr, flush=True)
        else:
            res = r.result
            print(
                f"  done   {r.key}: final {res['final_distance_m']:.2f} m "
                f"({res['episodes']} episodes, {res['wall_seconds']:.0f} s)",
                flush=True,
            )

    out = run_compare(
        learners=learners,
        seeds=list(range(args.first_seed, args.first_seed + args.seeds)),
        episodes=args.episodes,
        out_dir=args.out,
        imitation_dir=args.imitation,
        overrides=overrides,
        n_workers=args.jobs or None,
        ray_address=args.ray,
        only=args.only,
        progress=not args.no_progress,
        on_result=on_result,
    )
    report = out["report"]
    print(
        f"compare: {len(report.results)} jobs ({report.count('done')} computed, "
        f"{report.count('cached')} cached, {len(report.failed)} failed) in "
        f"{report.wall_seconds:.1f} s on {report.backend}"
    )
    if out["paths"]:
        print(Path(out["paths"]["table_md"]).read_text())
        print(f"written          {', '.join(out['paths'].values())}")
    for r in report.failed:
        print(
            f"failed job {r.key}: {r.error}\n  re-run alone: nac-robot compare ... --only {r.key}",
            file=sys.stderr,
        )
    return 1 if report.failed else 0
