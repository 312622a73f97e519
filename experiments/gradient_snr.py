"""How much does one episode tell eNAC? The natural gradient's signal-to-noise on the swing.

At one policy (the imitated swing's parameters, weights only, like ``nac-robot compare``), run N
exploration episodes, then estimate the natural gradient of Eq. 12 from disjoint subsets of M
episodes and report the Fisher-metric angle between pairs of *independent* estimates (two disjoint
subsets of equal size): 90 deg means the estimates share nothing (pure noise), 0 deg that they
agree. With the true gradient g and estimation noise of covariance ~C/M, the expected cosine of
two independent estimates is about |g|^2 / (|g|^2 + tr(C)/M) in the metric, so the angle falls
with M only as fast as the information per episode allows.

Also reported: the returns' spread and hit / fair-ball fractions at that policy, and (with
``--regressor``) the estimate with the Fisher ridge (covariant) at several lambda.

Usage::

    python experiments/gradient_snr.py --kind parameter --sigma 0.5 --episodes 400 \\
        --out runs/gradient_snr/param_0.5
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from nac_robot.estimators.fisher_ridge import enac_fisher_ridge, fisher_angle_deg
from nac_robot.policies.exploration import primitive_exploration
from nac_robot.primitives import DMP
from nac_robot.swing.imitation import ensure_imitation
from nac_robot.swing.records import distance_or_zero
from nac_robot.swing.reward import SwingRewardWeights
from nac_robot.swing.task import TBallSwingTask


def pair_angles(
    psi: np.ndarray,
    returns: np.ndarray,
    fisher: np.ndarray,
    m: int,
    *,
    ridge: float,
    rng: np.random.Generator,
    mirrored: bool = False,
) -> list[float]:
    """Fisher angles between estimates from disjoint pairs of M-episode subsets (shuffled;
    mirrored pairs of episodes stay together)."""
    out = []
    n = psi.shape[0]
    for _ in range(8):
        if mirrored:
            idx = (2 * rng.permutation(n // 2)[:, None] + np.arange(2)).ravel()
        else:
            idx = rng.permutation(n)
        for k in range(n // (2 * m)):
            a, b = idx[2 * k * m : (2 * k + 1) * m], idx[(2 * k + 1) * m : (2 * k + 2) * m]
            wa = enac_fisher_ridge(psi[a], returns[a], fisher, ridge=ridge).w
            wb = enac_fisher_ridge(psi[b], returns[b], fisher, ridge=ridge).w
            out.append(fisher_angle_deg(wa, wb, fisher))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--kind", choices=["parameter", "per_step"], default="parameter")
    ap.add_argument("--sigma", type=float, default=0.5)
    ap.add_argument("--learn-sigma", action="store_true", help="include the log-sigma columns")
    ap.add_argument("--episodes", type=int, default=400)
    ap.add_argument("--mirrored", action="store_true", help="antithetic pairs of episodes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--theta", type=Path, default=None, help="a DMP file: its parameters instead")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--imitation", type=Path, default=Path("runs/imitation"))
    args = ap.parse_args()
    dmp = DMP.load(ensure_imitation(args.imitation))
    theta0 = dmp.get_params() if args.theta is None else DMP.load(args.theta).get_params()
    ex = primitive_exploration(
        dmp, args.kind, args.sigma, learn_sigma=args.learn_sigma, mirrored=args.mirrored
    )
    theta = ex.initial_theta(theta0)
    task = TBallSwingTask(dmp, weights=SwingRewardWeights())
    seeds = np.random.default_rng(args.seed).integers(0, 2**62, size=args.episodes)
    if args.mirrored:
        seeds = np.repeat(2 * (seeds[: args.episodes // 2] // 2), 2) + np.tile(
            [0, 1], args.episodes // 2
        )
    t0 = time.perf_counter()
    pert = ex.perturb(theta, seeds)
    res = task.run(pert.params, pert.accel_noise, record=False)
    wall = time.perf_counter() - t0
    R = res.returns
    fisher = ex.fisher(theta)
    rng = np.random.default_rng(1)
    full = enac_fisher_ridge(pert.psi, R, fisher).w
    table = {}
    for m in (20, 40, 80, 100, 200):
        if 2 * m > args.episodes:
            continue
        angles = pair_angles(pert.psi, R, fisher, m, ridge=0.0, rng=rng, mirrored=args.mirrored)
        ridge_angles = pair_angles(
            pert.psi, R, fisher, m, ridge=1.0 * theta.size / m, rng=rng, mirrored=args.mirrored
        )
        table[m] = {
            "median_pair_angle_deg": float(np.median(angles)),
            "median_pair_angle_fisher_ridge_deg": float(np.median(ridge_angles)),
            "pairs": len(angles),
        }
        print(
            f"M = {m:4d}: independent estimates {np.median(angles):5.1f} deg apart "
            f"(Fisher ridge lambda0 = 1: {np.median(ridge_angles):5.1f} deg), {len(angles)} pairs"
        )
    hits = np.mean([bool(o.hit) for o in res.outcomes])
    fair = np.mean([bool(o.to_dict().get("fair")) for o in res.outcomes])
    dist = np.array([distance_or_zero(o.distance_m) for o in res.outcomes])
    summary = {
        "kind": args.kind,
        "sigma": args.sigma,
        "learn_sigma": args.learn_sigma,
        "mirrored": args.mirrored,
        "episodes": args.episodes,
        "n_params": int(theta.size),
        "return_mean": float(R.mean()),
        "return_std": float(R.std()),
        "distance_mean_m": float(dist.mean()),
        "distance_max_m": float(dist.max()),
        "hit_fraction": float(hits),
        "fair_fraction": float(fair),
        "natural_gradient_fisher_norm": float(np.sqrt(full @ fisher @ full)),
        "pair_angles": table,
        "wall_s": wall,
    }
    print(json.dumps({k: v for k, v in summary.items() if k != "pair_angles"}, indent=1))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    np.savez(args.out / "data.npz", psi=pert.psi, returns=R, distance=dist)
    return 0


if __name__ == "__main__":
    sys.exit(main())
