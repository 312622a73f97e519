"""Run a screening grid of comparison jobs (learner + ``--set`` overrides) as one cached sweep.

``nac-robot compare`` runs one set of overrides per learner and call; a screening wants several
variants of the same learner side by side. Each variant here is ``LEARNER`` or
``LEARNER:NAME=VALUE,NAME=VALUE``; every (variant, seed) is a job of
:func:`nac_robot.comparison.jobs.compare_jobs`, so it is cached under the same key as the equal
``nac-robot compare`` job would be and ``experiments/sweep_table.py`` prints the results.

Usage::

    python experiments/screen.py --cache runs/screen/cache --seeds 100 --episodes 300 \\
        "enac_table2" "enac_table2:sigma=1.0" "power"
"""

from __future__ import annotations

import argparse
from pathlib import Path

from nac_robot.comparison.jobs import WORKER, compare_jobs
from nac_robot.comparison.sweep import run_sweep
from nac_robot.primitives import DMP
from nac_robot.swing.imitation import ensure_imitation


def parse_variant(text: str) -> tuple[str, dict[str, str]]:
    learner, _, rest = text.partition(":")
    over: dict[str, str] = {}
    for item in filter(None, rest.split(",")):
        k, eq, v = item.partition("=")
        if not eq:
            raise SystemExit(f"bad override {item!r} in {text!r} (NAME=VALUE)")
        over[k] = v
    return learner, over


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("variants", nargs="+")
    ap.add_argument("--cache", type=Path, required=True)
    ap.add_argument("--seeds", default="100", help="comma-separated seeds")
    ap.add_argument("--episodes", type=int, default=300)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--imitation", type=Path, default=Path("runs/imitation"))
    args = ap.parse_args()
    dmp = DMP.load(ensure_imitation(args.imitation))
    seeds = [int(s) for s in args.seeds.split(",")]
    jobs = []
    for v in args.variants:
        learner, over = parse_variant(v)
        jobs += compare_jobs(
            dmp,
            learners=[learner],
            seeds=seeds,
            episodes=args.episodes,
            overrides={learner: over},
        )

    def on_result(r):  # noqa: ANN001, ANN202
        if r.status == "failed":
            print(f"FAILED {r.key}: {r.error}", flush=True)
        else:
            print(f"{r.status:6s} {r.key}: {r.result['final_distance_m']:.2f} m", flush=True)

    report = run_sweep(jobs, WORKER, args.cache, n_workers=args.jobs, on_result=on_result)
    print(f"{len(report.results)} jobs, {len(report.failed)} failed, {report.wall_seconds:.0f} s")


if __name__ == "__main__":
    main()
