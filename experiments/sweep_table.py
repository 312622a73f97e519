"""Print every finished job of one or more comparison caches as one table (screening runs).

``nac-robot compare`` writes the table of the jobs of its own call; a screening of many
``--set`` variants leaves them all in one cache. This script reads ``CACHE/*/job.json`` and
``result.json`` and prints, per (learner, hyperparameters that differ from the defaults, world),
the seeds, final distance mean +- std, min, the median angle between successive natural-gradient
steps, the median critic ESS, actor steps and the final exploration sigma (where reported);
``world`` is the start of the world's digest.

Usage::

    python experiments/sweep_table.py runs/screen/cache [more caches] [--seeds 0,1,2,3,4]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from nac_robot.comparison.hyperparameters import ROWS, hyperparameters
from nac_robot.learners import settings_to_json


def rows(caches: list[Path], seeds: set[int] | None) -> dict[tuple[str, str, str, int], list[dict]]:
    groups: dict[tuple[str, str, str, int], list[dict]] = {}
    for cache in caches:
        for d in sorted(cache.iterdir()):
            res, job = d / "result.json", d / "job.json"
            if not (res.is_file() and job.is_file()):
                continue
            j = json.loads(job.read_text())
            r = json.loads(res.read_text())["result"]
            if seeds is not None and int(j["seed"]) not in seeds:
                continue
            hp = j["config"]["hyperparameters"]
            row = j["learner"]
            base = settings_to_json(hyperparameters(row)) if row in ROWS else {}
            diff = ",".join(f"{k}={v}" for k, v in sorted(hp.items()) if base.get(k) != v)
            world = str(j["config"].get("world", "-"))[:8]  # the world's digest
            key = (j["learner"], diff or "-", world, int(j["config"]["episodes"]))
            groups.setdefault(key, []).append(r)
    return groups


def _med(vals: list) -> str:
    v = [float(x) for x in vals if x is not None]
    return f"{np.median(v):.1f}" if v else "-"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("caches", nargs="+", type=Path)
    ap.add_argument("--seeds", default=None, help="only these seeds, e.g. 0,1,2,3,4")
    args = ap.parse_args()
    seeds = None if args.seeds is None else {int(s) for s in args.seeds.split(",")}
    print(
        "| learner | settings | world | episodes | seeds | final [m] mean ± std | min | max "
        "| median step angle [deg] | median ESS | actor steps | final sigma |"
    )
    print("|---|---|---|---:|---|---:|---:|---:|---:|---:|---:|---|")
    for (learner, diff, world, eps), unsorted in sorted(rows(args.caches, seeds).items()):
        rs = sorted(unsorted, key=lambda r: r["seed"])
        f = np.array([r["final_distance_m"] for r in rs])
        sd = f.std(ddof=1) if f.size > 1 else 0.0
        sig = rs[0].get("sigma_last")
        sig_s = "-" if not sig else "/".join(f"{s:.2g}" for s in sig)
        print(
            f"| {learner} | {diff} | {world} | {eps} | {','.join(str(r['seed']) for r in rs)} | "
            f"{f.mean():.2f} ± {sd:.2f} | {f.min():.2f} | {f.max():.2f} | "
            f"{_med([r.get('median_step_angle_deg') for r in rs])} | "
            f"{_med([r.get('median_ess') for r in rs])} | "
            f"{_med([r.get('actor_steps') for r in rs])} | {sig_s} |"
        )


if __name__ == "__main__":
    main()
