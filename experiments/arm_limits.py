"""The arm's true limits: the fastest sweet spot its torque-limited servos can swing, by CMA-ES.

Every swing the simulator runs is within the torque limits (the drives saturate), so the top
sweet-spot speed is a maximum over swings. This script searches for it with CMA-ES (the ``cma``
package) and restarts whose population doubles every second restart (IPOP), in two families:

* ``primitive``: the learners' own family, the imitated DMP (``--imitation DIR``, imitated first
  if missing) with its 70 weights, 7 goals and the log time scale of learn-swing
  (``nac_robot.primitives.timed_primitive``, time scale in [0.3, 1]: the imitation's 0.66 s
  down to the 0.2 s that learn-swing's clip allows), run exactly as learn-swing runs it (targets
  clipped to the joint limits, the DMP's velocities as desired velocities). Restart 0 starts at
  the imitation, later ones at random perturbations of it.
* ``knots``: any path of servo targets, coarsely: 8 knots per joint on an even grid over a
  duration in [0.12, 0.8] s, each mapped into its joint's range (``lo + (hi - lo)(1 + tanh z)/2``),
  linear in between and the last knot held until 0.8 s, desired velocities the slopes. A
  target at a joint limit saturates that joint's drive, so bang-bang torque profiles are in the
  family; its bound therefore holds for any exploration episode, not only for primitives.
  Restart 0 starts at the fast scripted swing (``nac_robot.tball.scripted``, 0.25 s), later ones
  at random knots.

Two objectives, each searched in both families:

* ``peak``: the largest sweet-spot speed of the swing phase (``peak_sweet_spot_speed_mps`` of the
  outcome, swing plus the 0.1 s hold), whatever the swing touches;
* ``contact``: the sweet-spot speed at the first bat-ball contact of a swing that hits
  (``sweet_spot_speed_at_contact_mps``); a miss scores a quarter of its peak speed, so the
  search is drawn towards fast swings but prefers any hit faster than about 10 m/s.

The top (the best ``peak`` over everything evaluated) is re-simulated and reported with where it
occurs: the time, the sweet spot's position relative to the ball, the joint angles, whether the
swing hits. The README gives the ``--full`` result.

Budget: the default (CI) runs one short restart per family and objective (36 episodes, well
under a minute on 2 cores); ``--full`` runs 5 restarts of up to 150 generations for
``peak`` and 3 of up to 100 for ``contact`` in each family (tens of thousands of episodes; run it
under ``nice``). Outputs in ``--out``: ``summary.json``, ``arm_limits.png`` (best-so-far against
episodes, and the sweet-spot speed over time of each family's best swing) and ``best_swings.npz``
(the best swings' servo targets: ``<objective>_<family>_{t_s,q_rad,qd_radps}``).

Usage::

    python experiments/arm_limits.py [--seed N] [--out DIR] [--full | --budget R,G,P,CR,CG]
                                     [--imitation DIR]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import cma
import matplotlib.pyplot as plt
import mujoco
import numpy as np
from _common import make_parser, write_summary  # experiments/_common.py, beside this script
from mujoco import rollout

from nac_robot.errors import InvalidInputError
from nac_robot.primitives import DMP
from nac_robot.swing.imitation import ensure_imitation
from nac_robot.swing.reward import SwingRewardWeights
from nac_robot.swing.task import TBallSwingTask
from nac_robot.tball import constants as C
from nac_robot.tball.scripted import SCRIPTED_TRACKING, min_jerk_swing
from nac_robot.tball.simulator import TBallSimulator

POST_SWING_S = 0.1  # the simulator's default hold after the swing [s]
KNOTS = 8
KNOT_DURATION_S = (0.12, 0.8)
LOG_TIME_SCALE = (math.log(0.3), 0.0)
DT_S = 0.002  # target grid of the knot family [s]
FAMILIES = ("primitive", "knots")
OBJECTIVES = ("peak", "contact")


@dataclass(frozen=True)
class Budget:
    """How hard each (objective, family) search tries."""

    restarts: int
    """CMA-ES runs; the population doubles every second restart."""
    generations: int
    """Generations per restart at most (a restart also stops when CMA-ES says it converged)."""
    popsize: int
    """Population of the first restart."""
    contact_restarts: int
    contact_generations: int


CI = Budget(restarts=1, generations=2, popsize=6, contact_restarts=1, contact_generations=1)
FULL = Budget(restarts=5, generations=150, popsize=16, contact_restarts=3, contact_generations=100)


def squash(z: np.ndarray, lo: np.ndarray | float, hi: np.ndarray | float) -> np.ndarray:
    """Map R -> (lo, hi) smoothly: lo + (hi - lo)(1 + tanh z) / 2."""
    return lo + (hi - lo) * 0.5 * (1.0 + np.tanh(z))


def unsquash(x: np.ndarray, lo: np.ndarray | float, hi: np.ndarray | float) -> np.ndarray:
    """The inverse of :func:`squash`, the value clipped just inside (lo, hi)."""
    u = np.clip(2.0 * (np.asarray(x) - lo) / (hi - lo) - 1.0, -0.999, 0.999)
    return np.arctanh(u)


class KnotFamily:
    """Servo targets at KNOTS knots per joint over a searched duration (module docstring),
    tracked by the drives' PD law: piecewise-linear targets have no accelerations to feed
    forward (a computed torque would kick at every knot), and the PD law smooths them."""

    name = "knots"
    tracking = SCRIPTED_TRACKING

    def __init__(self) -> None:
        self.lo, self.hi = C.JOINT_LOWER_RAD, C.JOINT_UPPER_RAD
        self.n = KNOTS * C.N_ARM_JOINTS + 1

    def x0(self, restart: int, rng: np.random.Generator) -> np.ndarray:
        if restart == 0:  # the fast scripted swing, sampled at the knots
            t, q, _ = min_jerk_swing(0.25)
            tk = np.linspace(0.0, t[-1], KNOTS)
            qk = np.stack([np.interp(tk, t, q[:, j]) for j in range(C.N_ARM_JOINTS)], axis=1)
            u = unsquash(0.25, *KNOT_DURATION_S)
            return np.concatenate([unsquash(qk, self.lo, self.hi).ravel(), [u]])
        return rng.normal(0.0, 1.0, self.n)

    def stds(self) -> np.ndarray:
        return np.ones(self.n)

    def targets(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t (T,), q (B, T, 7), qd (B, T, 7)) on one grid up to the longest duration
        allowed; each swing holds its last knot until then, so that a swing's outcome is the
        same in any batch and alone."""
        x = np.atleast_2d(x)
        dur = squash(x[:, -1], *KNOT_DURATION_S)
        t = np.arange(int(math.ceil(KNOT_DURATION_S[1] / DT_S)) + 1) * DT_S
        q = np.empty((len(x), t.size, C.N_ARM_JOINTS))
        for b, (row, d) in enumerate(zip(x, dur, strict=True)):
            qk = squash(row[:-1].reshape(KNOTS, C.N_ARM_JOINTS), self.lo, self.hi)
            tk = np.linspace(0.0, d, KNOTS)
            for j in range(C.N_ARM_JOINTS):
                q[b, :, j] = np.interp(t, tk, qk[:, j])
        return t, q, np.gradient(q, t, axis=1)


class PrimitiveFamily:
    """The imitated DMP: weights, goals and log time scale (module docstring), tracked as
    learn-swing tracks it (computed torque)."""

    name = "primitive"
    tracking = "computed_torque"

    def __init__(self, dmp: DMP, sim: TBallSimulator) -> None:
        self.dmp = dmp.replace(learn_goal=True)
        self.task = TBallSwingTask(
            self.dmp, weights=SwingRewardWeights(), learn_duration=True, simulator=sim
        )
        self.theta0 = self.dmp.get_params()
        self.n = self.theta0.size + 1

    def x0(self, restart: int, rng: np.random.Generator) -> np.ndarray:
        x = np.append(self.theta0, 0.0)  # time scale tanh(0): the middle of its range
        if restart > 0:
            x = x + rng.normal(0.0, 1.0, self.n) * self.stds()
        return x

    def stds(self) -> np.ndarray:
        n_w = self.dmp.n_dofs * self.dmp.n_basis
        return np.concatenate([np.full(n_w, 1.0), np.full(self.dmp.n_dofs, 0.5), [1.0]])

    def params(self, x: np.ndarray) -> np.ndarray:
        """Search point -> learn-swing parameters (weights, goals, log time scale)."""
        x = np.atleast_2d(x).copy()
        x[:, -1] = squash(x[:, -1], *LOG_TIME_SCALE)
        return x

    def targets(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t, q, qd, _effort = self.task.targets(self.params(x), None)
        return t, q, qd


def _simulator(t_end_s: float, n_threads: int | None, tracking: str) -> TBallSimulator:
    """A simulator whose episodes end just after the swing phase (no flight: only the swing's
    read-outs are needed)."""
    return TBallSimulator(
        n_threads=n_threads, time_limit_s=t_end_s + POST_SWING_S + 0.005, tracking=tracking
    )


def _score(outcomes: list[Any], objective: str) -> np.ndarray:
    """Objective values to maximise [m/s]; invalid episodes score 0."""
    out = []
    for o in outcomes:
        if not o.valid:
            out.append(0.0)
        elif objective == "peak":
            out.append(o.peak_sweet_spot_speed_mps)
        elif o.hit:
            out.append(o.sweet_spot_speed_at_contact_mps)
        else:
            out.append(0.25 * o.peak_sweet_spot_speed_mps)
    return np.array(out, dtype=float)


SimulatorFactory = Callable[[float, int | None, str], TBallSimulator]
"""(end of the target grid [s], threads, tracking) -> a simulator for swings on that grid."""


class Evaluator:
    """Simulates batches of one family's search points, with a simulator per grid length
    (``make_sim``; by default one whose episodes end just after the swing phase)."""

    def __init__(
        self, family: Any, n_threads: int | None, make_sim: SimulatorFactory | None = None
    ) -> None:
        self.family = family
        self.n_threads = n_threads
        self.make_sim = make_sim or _simulator
        self._sims: dict[int, TBallSimulator] = {}
        self.episodes = 0

    def sim_for(self, t_end_s: float) -> TBallSimulator:
        key = int(math.ceil(t_end_s / 0.1))  # one simulator per 0.1 s of grid length
        if key not in self._sims:
            self._sims[key] = self.make_sim(key * 0.1, self.n_threads, self.family.tracking)
        return self._sims[key]

    def __call__(self, xs: np.ndarray) -> list[Any]:
        t, q, qd = self.family.targets(xs)
        self.episodes += len(q)
        return self.sim_for(float(t[-1])).simulate(t, q, qd).outcomes

    def close(self) -> None:
        for s in self._sims.values():
            s.close()


def cma_search(
    family: Any,
    score: Callable[[list[Any]], np.ndarray],
    *,
    restarts: int,
    generations: int,
    popsize: int,
    seed: int,
    n_threads: int | None,
    measure: Callable[[list[Any]], np.ndarray] | None = None,
    sigma0: tuple[float, float] = (1.0, 0.7),
    evaluate_start: bool = False,
    make_sim: SimulatorFactory | None = None,
    label: str = "",
    unit: str = "m/s",
    progress: bool = False,
) -> dict[str, Any]:
    """CMA-ES with IPOP restarts (the population doubles every second restart) on one family,
    maximising ``score`` (outcomes -> (B,) values). The best episode is the one with the largest
    ``measure`` (outcomes -> (B,), -inf for an episode that does not count; default the score).
    ``sigma0``: CMA-ES's initial step size in restart 0 and in the later ones (times the family's
    ``stds``); ``evaluate_start``: each restart's first generation includes its start point.
    Returns its point ``x``, ``value`` and ``outcome``, the best-so-far ``history`` as
    (episodes, value) after each generation, per-restart records and the ``episodes`` run."""
    rng = np.random.default_rng(seed)
    ev = Evaluator(family, n_threads, make_sim)
    measure = measure or score
    best: dict[str, Any] = {"value": -math.inf}
    history: list[tuple[int, float]] = []
    per_restart = []
    try:
        for r in range(restarts):
            pop = popsize * 2 ** (r // 2)
            x0 = family.x0(r, rng)
            es = cma.CMAEvolutionStrategy(
                x0,
                sigma0[0] if r == 0 else sigma0[1],
                {
                    "popsize": pop,
                    "seed": int(rng.integers(1, 2**31 - 1)),
                    "CMA_stds": family.stds(),
                    "maxiter": generations,
                    "verbose": -9,
                },
            )
            if evaluate_start:
                es.inject([x0], force=True)
            r_best = -math.inf
            while not es.stop():
                xs = np.array(es.ask())
                outs = ev(xs)
                es.tell(list(xs), list(-score(outs)))
                m = measure(outs)
                i = int(np.argmax(m))
                r_best = max(r_best, float(m[i]))
                if m[i] > best["value"]:
                    best = {"value": float(m[i]), "x": xs[i].copy(), "outcome": outs[i]}
                history.append((ev.episodes, best["value"]))
            per_restart.append({"restart": r, "popsize": pop, "best": r_best,
                                "generations": int(es.countiter)})  # fmt: skip
            if progress:
                print(f"  {label or family.name} restart {r}: popsize {pop}, {es.countiter} "
                      f"generations, best {r_best:.2f} {unit} (overall {best['value']:.2f}), "
                      f"{ev.episodes} episodes", flush=True)  # fmt: skip
    finally:
        ev.close()
    best["history"] = history
    best["restarts"] = per_restart
    best["episodes"] = ev.episodes
    return best


def search(
    family: Any,
    objective: str,
    budget: Budget,
    seed: int,
    n_threads: int | None,
    *,
    progress: bool = False,
) -> dict[str, Any]:
    """:func:`cma_search` for one objective (``peak`` or ``contact``) on one family."""
    peak = objective == "peak"
    best = cma_search(
        family,
        lambda outcomes: _score(outcomes, objective),
        restarts=budget.restarts if peak else budget.contact_restarts,
        generations=budget.generations if peak else budget.contact_generations,
        popsize=budget.popsize,
        seed=seed,
        n_threads=n_threads,
        label=f"{objective}/{family.name}",
        progress=progress,
    )
    best["restarts"] = [
        {"restart": r["restart"], "popsize": r["popsize"], "best_mps": r["best"],
         "generations": r["generations"]}
        for r in best["restarts"]
    ]  # fmt: skip
    return best


def where(family: Any, x: np.ndarray, n_threads: int | None) -> dict[str, Any]:
    """Re-simulate one swing and say where its sweet spot is fastest (and at contact)."""
    t, q, qd = family.targets(x[None])
    sim = _simulator(float(t[-1]), n_threads, family.tracking)
    try:
        outcome = sim.simulate(t, q, qd).outcomes[0]
        n = int(math.ceil((t[-1] + sim.post_swing_s) / sim.dt - 1e-9))
        ctrl, _ = sim.control_sequence(t, q, qd, n)
        init = sim.initial_states(q[:, 0])
        model = sim.model
    finally:
        sim.close()
    d = mujoco.MjData(model)
    st, sens = rollout.rollout(model, d, init, ctrl, initial_warmstart=np.zeros((1, model.nv)))
    a = int(model.sensor("sweet_spot_linvel").adr[0])
    speed = np.linalg.norm(sens[0, :, a : a + 3], axis=1)  # sensordata[k]: state before step k
    k = int(np.argmax(speed))
    state = init[0] if k == 0 else st[0, k - 1]
    mujoco.mj_setState(model, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(model, d)
    sweet = d.site(C.SWEET_SPOT_SITE).xpos.copy()
    v = sens[0, k, a : a + 3]
    arm = [model.joint(j).qposadr[0] for j in C.ARM_JOINTS]
    s_bat = int(model.sensor("contact_ball_bat").adr[0])
    contact = np.nonzero(sens[0, :, s_bat] > 0)[0]
    return {
        "peak_sweet_spot_speed_mps": float(speed[k]),
        "time_of_peak_s": float(k * sim.dt),
        "swing_duration_s": float(t[-1]),
        "sweet_spot_at_peak_m": sweet,
        "sweet_spot_minus_ball_m": sweet - C.BALL_REST_POSITION_M,
        "distance_to_ball_m": float(np.linalg.norm(sweet - C.BALL_REST_POSITION_M)),
        "velocity_at_peak_mps": v,
        "velocity_azimuth_deg": float(np.degrees(np.arctan2(v[1], v[0]))),
        "velocity_elevation_deg": float(np.degrees(np.arctan2(v[2], np.hypot(v[0], v[1])))),
        "joint_angles_at_peak_rad": d.qpos[arm].copy(),
        "hit": bool(outcome.hit),
        "time_of_first_contact_s": float(contact[0] * sim.dt) if contact.size else None,
        "sweet_spot_speed_at_contact_mps": outcome.sweet_spot_speed_at_contact_mps,
        "torque_saturation_fraction": outcome.torque_saturation_fraction,
        "tee_strike": bool(outcome.tee_strike),
        "robot_ground_contact": bool(outcome.robot_ground_contact),
        "speed_profile_mps": speed,
        "t_s": t,
        "q_rad": q[0],
        "qd_radps": qd[0],
    }


_PROFILES = ("speed_profile_mps", "t_s", "q_rad", "qd_radps")


def _scalars(detail: dict[str, Any]) -> dict[str, Any]:
    """A :func:`where` record without its time series (for summary.json)."""
    return {k: v for k, v in detail.items() if k not in _PROFILES}


def _plot(out: Path, results: dict[str, dict[str, Any]], details: dict[str, Any]) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for key, res in results.items():
        h = np.array(res["history"])
        axes[0].plot(h[:, 0], h[:, 1], label=key)
    axes[0].set_xlabel("episodes")
    axes[0].set_ylabel("best so far [m/s]")
    axes[0].set_title("CMA-ES with restarts")
    axes[0].legend(fontsize=8)
    for key, det in details.items():
        prof = det["speed_profile_mps"]
        axes[1].plot(np.arange(prof.size) * 2.5e-4, prof, label=key)
        if det["time_of_first_contact_s"] is not None:
            axes[1].axvline(det["time_of_first_contact_s"], ls=":", lw=0.8)
    axes[1].set_xlabel("time [s]")
    axes[1].set_ylabel("sweet-spot speed [m/s]")
    axes[1].set_title("best swings (dotted: first bat-ball contact)")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    path = out / "arm_limits.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def search_parser(
    description: str, default_out: str, budget_names: str, budget_help: str
) -> argparse.ArgumentParser:
    """The parser of a search over swings: the common options (:func:`make_parser`) and
    ``--imitation``, ``--budget`` (``budget_names``, e.g. ``"R,G,P"``) and ``--n-threads``."""
    parser = make_parser(description, default_out)
    parser.add_argument(
        "--imitation", type=Path, default=Path("runs/imitation"), metavar="DIR",
        help="imitation folder whose primitive.npz starts the primitive family (imitated first "
        "if missing; default runs/imitation)",
    )  # fmt: skip
    parser.add_argument(
        "--budget", type=str, default=None, metavar=budget_names,
        help=f"a budget of your own instead of CI's or --full's: {budget_help}",
    )  # fmt: skip
    parser.add_argument(
        "--n-threads", type=int, default=None, metavar="N",
        help="simulation threads (default: every core)",
    )  # fmt: skip
    return parser


def search_setup(
    args: argparse.Namespace, budget_type: type, *, ci: Any, full: Any
) -> tuple[Any, DMP]:
    """The budget (``--budget``, else ``full`` with ``--full``, else ``ci``) and the imitated DMP
    of a search's parsed options; a bad option raises :class:`InvalidInputError` saying why."""
    if args.n_threads is not None and args.n_threads < 1:
        raise InvalidInputError(f"--n-threads must be >= 1, got {args.n_threads}")
    budget = full if args.full else ci
    if args.budget is not None:
        names = [f.name for f in fields(budget_type)]
        try:
            budget = budget_type(*(int(v) for v in args.budget.split(",")))
        except (TypeError, ValueError):
            raise InvalidInputError(
                f"--budget takes {len(names)} integers ({', '.join(names)}), got {args.budget!r}"
            ) from None
        if min(asdict(budget).values()) < 1:
            raise InvalidInputError(f"every --budget number must be >= 1, got {args.budget!r}")
    try:
        dmp = DMP.load(ensure_imitation(args.imitation, progress=False))
    except OSError as exc:
        raise InvalidInputError(str(exc)) from exc
    return budget, dmp


def main(argv: list[str] | None = None) -> int:
    parser = search_parser(
        __doc__.split("\n\n")[0], "runs/experiments/arm_limits", "R,G,P,CR,CG",
        "restarts, generations, popsize of the peak searches, restarts and generations of the "
        "contact searches",
    )  # fmt: skip
    args = parser.parse_args(argv)
    try:
        budget, dmp = search_setup(args, Budget, ci=CI, full=FULL)
    except InvalidInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    wall0 = time.perf_counter()
    host_sim = TBallSimulator(n_threads=args.n_threads, time_limit_s=3.0)
    families = {"primitive": PrimitiveFamily(dmp, host_sim), "knots": KnotFamily()}
    results: dict[str, dict[str, Any]] = {}
    details: dict[str, Any] = {}
    try:
        for i, objective in enumerate(OBJECTIVES):
            for j, name in enumerate(FAMILIES):
                key = f"{objective}_{name}"
                fam = families[name]
                seed = args.seed * 100 + 10 * i + j
                res = search(
                    fam, objective, budget, seed, args.n_threads,
                    progress=args.full or args.budget is not None,
                )  # fmt: skip
                results[key] = res
                details[key] = where(fam, res["x"], args.n_threads)
                print(f"{key}: {res['value']:.2f} m/s after {res['episodes']} episodes", flush=True)
    finally:
        host_sim.close()
    top_key = max((k for k in results if k.startswith("peak_")), key=lambda k: results[k]["value"])
    best_contact = max(
        (
            (k, r["outcome"].sweet_spot_speed_at_contact_mps)
            for k, r in results.items()
            if r["outcome"].hit
        ),
        key=lambda kv: kv[1],
        default=(None, None),
    )
    args.out.mkdir(parents=True, exist_ok=True)
    np.savez(
        args.out / "best_swings.npz",
        **{f"{k}_{a}": details[k][a] for k in details for a in _PROFILES[1:]},
    )
    figure = _plot(args.out, results, details)
    summary = {
        "top_sweet_spot_speed_mps": results[top_key]["value"],
        "top_found_by": top_key,
        "where_top": _scalars(details[top_key]),
        "top_at_contact_mps": best_contact[1],
        "top_at_contact_found_by": best_contact[0],
        "searches": {
            k: {
                "best_mps": r["value"],
                "episodes": r["episodes"],
                "restarts": r["restarts"],
                "outcome": r["outcome"].to_dict(),
                "where": _scalars(details[k]),
            }
            for k, r in results.items()
        },
        "budget": asdict(budget),
        "episodes": sum(r["episodes"] for r in results.values()),
        "wall_seconds": time.perf_counter() - wall0,
        "full": bool(args.full),
        "seed": args.seed,
        "figures": [figure.name],
    }
    path = write_summary(args.out, summary)
    at_contact = "none" if best_contact[1] is None else f"{best_contact[1]:.2f} m/s"
    print(
        f"top sweet-spot speed {summary['top_sweet_spot_speed_mps']:.2f} m/s ({top_key}); "
        f"fastest at contact {at_contact} ({best_contact[0]}); {summary['episodes']} episodes; "
        f"wrote {path}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
