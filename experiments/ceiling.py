"""The task's ceiling: the farthest fair carry the arm can hit in this world, by CMA-ES.

The learners maximise ``distance_m`` (a fair ball's carry, 0 for a foul one) within their DMP
family; how far from the best possible they stop is only known against a search that tries
much harder. This script runs CMA-ES with IPOP restarts (``experiments/arm_limits.py``'s
``cma_search``) in that script's two families:

* ``primitive``: the learners' own family, the imitated DMP (``--imitation DIR``, imitated first
  if missing): 70 weights, 7 goals and the log time scale of learn-swing, run as learn-swing
  runs it. Every swing is put on the grid of the longest duration allowed (the imitation's own,
  the last target held after the swing's end), so that its outcome is the same in any batch and
  alone. Restart 0 starts at the imitation sped up to 0.7 of its duration (where learn-swing's
  runs settle; at its own duration the imitation carries 4-5 m), later ones at random
  perturbations of it.
* ``knots``: any path of servo targets (8 knots per joint over a searched duration), tracked by
  the drives' PD law. Restart 0 starts at the fast scripted swing, later ones at random knots.

The primitive family is tracked by computed torque, as learn-swing's swings are; the knots by
the PD law (their piecewise-linear paths have no accelerations to feed forward). Both are ways
this arm's drives can be run, so the ceiling is the better of the two.

Every episode is a whole episode of the world as learn-swing simulates it (the swing, then the
flight until the ball lands or 6 s). The search maximises a shaped value: the ``distance_m`` of
a valid hit, and at least ``SHAPING`` x the swing's peak sweet-spot speed [m/s], so that a miss
or a foul ball scores a little more for a faster swing and the search is drawn towards fast,
square hits; an invalid episode scores 0. The reported ceiling is the largest real
``distance_m`` of a valid hit; that swing is re-simulated alone (a fresh ``TBallSimulator``),
which must give the same carry, and reported with its launch and contact.

Budget: the default (CI) runs one short restart per family (24 episodes, seconds); ``--full``
runs 4 restarts of up to 110 generations per family (up to 21 120 episodes, about 20 minutes on
2 cores; run it under ``nice``). Outputs in ``--out``: ``summary.json``, ``ceiling.png``
(best-so-far carry against episodes, per family) and ``best_swing.npz`` (the best swing's servo
targets ``t_s``, ``q_rad``, ``qd_radps`` and its search point ``x``). ``--write-result`` also
writes the summary's essential fields to ``experiments/results/ceiling.json``, the committed
result.

Usage::

    python experiments/ceiling.py [--seed N] [--out DIR] [--full | --budget R,G,P]
                                  [--imitation DIR] [--n-threads N] [--write-result]
"""

from __future__ import annotations

import math
import shlex
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from _common import write_json, write_summary  # beside this script
from arm_limits import (
    KNOT_DURATION_S,
    LOG_TIME_SCALE,
    KnotFamily,
    PrimitiveFamily,
    cma_search,
    search_parser,
    search_setup,
    squash,
    unsquash,
)

from nac_robot.errors import InvalidInputError
from nac_robot.primitives import DMP
from nac_robot.tball.outcome import SwingOutcome
from nac_robot.tball.simulator import TBallSimulator
from nac_robot.tball.world import world_digest

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "experiments" / "results" / "ceiling.json"
FAMILIES = ("primitive", "knots")
SHAPING = 0.1
"""Score of a miss or a foul ball per m/s of the swing's peak sweet-spot speed [m / (m/s)]: a
37.6 m/s swing (the arm's top) scores 3.8 m, under a fair hit's typical carry."""
SIGMA0 = (0.2, 0.7)
"""CMA-ES's initial step size, restart 0 and later (times the family's stds): restart 0 refines
its start, a hit, locally (at 0.2 most perturbations of the imitation still hit, at 1.0 few do);
later ones explore."""
START_TIME_SCALE = 0.7
"""Restart 0 of the primitive family: the imitation at this fraction of its duration."""
RESULT_FIELDS = (
    "carry_m", "distance_m", "fair", "landed", "flight_time_s", "landing_azimuth_deg",
    "sweet_spot_speed_at_contact_mps", "peak_sweet_spot_speed_mps", "launch_speed_mps",
    "launch_angle_deg", "launch_direction_deg", "backspin_rpm", "spin_about_vertical_rpm",
    "contact_duration_s", "impact_from_barrel_end_m", "tee_strike", "tee_touch_after_contact",
    "torque_saturation_fraction", "swing_duration_s", "family", "searches", "episodes",
    "budget", "full", "seed", "wall_seconds", "world_digest", "command",
)  # fmt: skip


@dataclass(frozen=True)
class Budget:
    """How hard each family's search tries."""

    restarts: int
    """CMA-ES runs; the population doubles every second restart."""
    generations: int
    """Generations per restart at most (a restart also stops when CMA-ES says it converged)."""
    popsize: int
    """Population of the first restart."""


CI = Budget(restarts=1, generations=2, popsize=6)
FULL = Budget(restarts=4, generations=110, popsize=16)


class FixedGridPrimitive(PrimitiveFamily):
    """:class:`arm_limits.PrimitiveFamily` on one grid for every swing, up to the imitation's
    duration (the longest allowed), and with restart 0 at ``START_TIME_SCALE``."""

    def __init__(self, dmp: DMP, sim: TBallSimulator) -> None:
        super().__init__(dmp, sim)
        self.grid_end_s = self.task.grid_end_s(np.append(self.theta0, LOG_TIME_SCALE[1])[None])

    def x0(self, restart: int, rng: np.random.Generator) -> np.ndarray:
        x = super().x0(restart, rng)
        if restart == 0:
            x[-1] = unsquash(math.log(START_TIME_SCALE), *LOG_TIME_SCALE)
        return x

    def swing_duration_s(self, x: np.ndarray) -> float:
        """The swing's own duration [s] (before the held last target)."""
        return float(self.task.grid_end_s(self.params(x)))

    def targets(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t, q, qd, _effort = self.task.targets(self.params(x), None, self.grid_end_s)
        return t, q, qd


def _episode_sim(_t_end_s: float, n_threads: int | None, tracking: str) -> TBallSimulator:
    """The world's whole episode, as learn-swing simulates it (swing, then the flight)."""
    return TBallSimulator(n_threads=n_threads, tracking=tracking)


def shaped_score(outcomes: list[SwingOutcome]) -> np.ndarray:
    """The searched value [m]: max(distance of a hit, SHAPING x peak speed); invalid: 0."""
    return np.array(
        [
            max(o.distance_m if o.hit else 0.0, SHAPING * o.peak_sweet_spot_speed_mps)
            if o.valid
            else 0.0
            for o in outcomes
        ]
    )


def fair_carry(outcomes: list[SwingOutcome]) -> np.ndarray:
    """The reported value [m]: ``distance_m`` of a valid hit, -inf for any other episode."""
    return np.array([o.distance_m if o.valid and o.hit else -math.inf for o in outcomes])


def spin_rpm(o: SwingOutcome) -> tuple[float, float]:
    """(backspin, spin about +z) of the launch [rpm]: backspin about v x z / |v x z|, the
    horizontal axis normal to the launch velocity (-y for a ball flying along +x)."""
    v, w = np.asarray(o.launch_velocity_mps), np.asarray(o.launch_spin_radps)
    axis = np.cross(v, [0.0, 0.0, 1.0])
    to_rpm = 60.0 / (2.0 * math.pi)
    return float(w @ axis / np.linalg.norm(axis) * to_rpm), float(w[2] * to_rpm)


def resimulate(family: Any, x: np.ndarray, n_threads: int | None) -> SwingOutcome:
    """The swing at search point ``x`` alone, in a fresh simulator."""
    t, q, qd = family.targets(x[None])
    with TBallSimulator(n_threads=n_threads, tracking=family.tracking) as sim:
        return sim.simulate(t, q, qd).outcomes[0]


def _plot(out: Path, results: dict[str, dict[str, Any]]) -> Path:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, res in results.items():
        h = np.array(res["history"], dtype=float)
        h = h[np.isfinite(h[:, 1])]
        ax.step(h[:, 0], h[:, 1], where="post", label=f"{name} ({res['value']:.1f} m)")
    ax.set_xlabel("episodes")
    ax.set_ylabel("best fair carry so far [m]")
    ax.set_title("the task's ceiling: CMA-ES with restarts")
    ax.legend()
    fig.tight_layout()
    path = out / "ceiling.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _command(argv: list[str] | None) -> str:
    script = Path(sys.argv[0] if argv is None else __file__).resolve()
    try:
        shown = str(script.relative_to(ROOT))
    except ValueError:
        shown = str(script)
    return shlex.join(["python", shown, *(sys.argv[1:] if argv is None else argv)])


def main(argv: list[str] | None = None) -> int:
    parser = search_parser(
        __doc__.split("\n\n")[0], "runs/ceiling", "R,G,P",
        "restarts, generations, popsize per family",
    )  # fmt: skip
    parser.add_argument(
        "--write-result", action="store_true",
        help=f"also write the result to {RESULT.relative_to(ROOT)}",
    )  # fmt: skip
    args = parser.parse_args(argv)
    try:
        budget, dmp = search_setup(args, Budget, ci=CI, full=FULL)
    except InvalidInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    wall0 = time.perf_counter()
    host_sim = TBallSimulator(n_threads=args.n_threads, time_limit_s=3.0)
    families = {"primitive": FixedGridPrimitive(dmp, host_sim), "knots": KnotFamily()}
    results: dict[str, dict[str, Any]] = {}
    try:
        for j, name in enumerate(FAMILIES):
            res = cma_search(
                families[name], shaped_score, restarts=budget.restarts,
                generations=budget.generations, popsize=budget.popsize, seed=args.seed * 100 + j,
                n_threads=args.n_threads, measure=fair_carry, sigma0=SIGMA0, evaluate_start=True,
                make_sim=_episode_sim, unit="m", progress=args.full or args.budget is not None,
            )  # fmt: skip
            results[name] = res
            print(f"{name}: {res['value']:.2f} m after {res['episodes']} episodes", flush=True)
    finally:
        host_sim.close()
    best_family = max(results, key=lambda k: results[k]["value"])
    best = results[best_family]
    if not math.isfinite(best["value"]):
        print("error: no search hit the ball", file=sys.stderr)
        return 1
    family = families[best_family]
    alone = resimulate(family, best["x"], args.n_threads)
    if alone.distance_m != best["outcome"].distance_m:
        print(f"error: the best swing re-simulated alone carries {alone.distance_m!r} m, in its "
              f"batch {best['outcome'].distance_m!r} m", file=sys.stderr)  # fmt: skip
        return 1
    t, q, qd = family.targets(best["x"][None])
    duration = (
        family.swing_duration_s(best["x"])
        if isinstance(family, FixedGridPrimitive)
        else float(squash(best["x"][-1], *KNOT_DURATION_S))
    )
    args.out.mkdir(parents=True, exist_ok=True)
    np.savez(args.out / "best_swing.npz", t_s=t, q_rad=q[0], qd_radps=qd[0], x=best["x"],
             family=np.array(best_family))  # fmt: skip
    figure = _plot(args.out, results)
    backspin, side = spin_rpm(alone)
    o = alone._asdict()
    summary = {
        **{k: o[k] for k in RESULT_FIELDS if k in o},
        "backspin_rpm": backspin,
        "spin_about_vertical_rpm": side,
        "swing_duration_s": duration,
        "family": best_family,
        "searches": {
            k: {"best_carry_m": r["value"], "episodes": r["episodes"], "restarts": r["restarts"]}
            for k, r in results.items()
        },
        "episodes": sum(r["episodes"] for r in results.values()),
        "budget": asdict(budget),
        "full": bool(args.full),
        "seed": args.seed,
        "wall_seconds": time.perf_counter() - wall0,
        "world_digest": world_digest(),
        "command": _command(argv),
        "searched_distance_m": best["outcome"].distance_m,
        "outcome": alone.to_dict(),
        "figures": [figure.name],
    }
    path = write_summary(args.out, summary)
    if args.write_result:
        write_json(RESULT, {k: summary[k] for k in RESULT_FIELDS})
    print(
        f"ceiling {alone.distance_m:.2f} m ({best_family}): {alone.launch_speed_mps:.1f} m/s at "
        f"{alone.launch_angle_deg:.1f} deg, {backspin:.0f} rpm of backspin, bat "
        f"{alone.sweet_spot_speed_at_contact_mps:.1f} m/s at contact; {summary['episodes']} "
        f"episodes in {summary['wall_seconds']:.0f} s; wrote {path}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
