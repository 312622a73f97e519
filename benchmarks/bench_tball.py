"""Benchmark of the T-ball simulator (``make bench``): episodes per second of a batch of 64 full
episodes (swing + the ball's flight until landing) with the two flights side by side in one run,
through ``mujoco.rollout`` with 1 and 2 threads, beside a plain Python ``mj_step`` loop doing the
same work, and beside the physical limit

    limit [episodes/s] = threads / (n_swing / r_full + n_flight / r_flight + n_cont / r_full)

where ``r_full`` and ``r_flight`` are the raw single-core ``mj_step`` rates [steps/s] of the full
and of the ball-only model (measured in C with ``mj_step(..., nstep=N)``: the full model on the
batch's own swings, 40 steps per call under each 10 ms sample of their controls; the ball-only
model on a typical flight) and ``n_*`` the mean steps an episode of the batch runs in each MuJoCo
phase. The flights: ``"mujoco"`` (the ball-only MuJoCo model once the ball is out of reach, the
old path) and ``"ode"`` (the baseball aerodynamics from the launch, the default); the ODE's own
cost is not in its limit (it is no ``mj_step``), so its fraction of the limit shows what it and
the numpy work around the phases cost. Also: the landing error of the ODE flights against a fine
reference from the same launch states, and the world's physical figures
(``benchmarks/bench_physics.py``). Writes ``runs/bench/tball.json``.

Also: the raw full-model rate of every core stepping at once (``mj_step`` in C on each core, the
same swings): a shared virtual machine's cores slow each other down, so ``threads x one core`` is
a limit no program reaches there, and the 2-thread rollout is also given against what the cores
do together; where a full-model step's time goes by MuJoCo's own timers (``mjData.timer``); the
default learn-swing job, whole, against both limits with its recording on and off
(``benchmarks/learn_swing_share.py``); and the Gymnasium vector env against looping the single
env (``benchmarks/gym_vector.py``).

Every figure is given twice: by wall-clock time and by the process's CPU time, and with the load
average seen at each timing. On a machine whose cores are busy with other work the wall-clock
rates (and the 2-thread speed-up) are what this process got, not what the code can do; the
CPU-time rates of the single-thread paths are what they would do on a free core, and CPU / wall
of the 2-thread runs shows how many cores they had.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from bench_physics import landing_errors_m, physics_figures, print_physics  # beside this script
from gym_vector import gym_vector_speedup  # beside this script
from learn_swing_share import learn_swing_share  # beside this script

from nac_robot.tball import TBallSimulator, default_n_threads
from nac_robot.tball import constants as C
from nac_robot.tball.scripted import HIT_AIM, SCRIPTED_TRACKING, min_jerk_swing

STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS
FLIGHTS = ("mujoco", "ode")  # old, new


def make_batch(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` fast swings (0.3 s) with aims scattered around the scripted hit: mostly hits that
    fly 10-45 m, some misses, under the PD law they were aimed for (``SCRIPTED_TRACKING``).
    Returns ``t (T,)``, ``q (n, T, 7)``, ``qd (n, T, 7)``."""
    rng = np.random.default_rng(seed)
    qs, qds = [], []
    for _ in range(n):
        aim = tuple(np.asarray(HIT_AIM) + rng.normal(0.0, [0.03, 0.05, 0.03, 0.05]))
        t, q, qd = min_jerk_swing(0.3, aim)  # type: ignore[arg-type]
        qs.append(q)
        qds.append(qd)
    return t, np.stack(qs), np.stack(qds)


def raw_step_run(model: mujoco.MjModel, data: mujoco.MjData, nstep: int) -> Callable[[], None]:
    """A function that runs ``nstep`` ``mj_step`` in C (one call, no Python in between) from the
    state the caller put into ``data`` now."""
    state = np.empty(mujoco.mj_stateSize(model, STATE))
    mujoco.mj_getState(model, data, state, STATE)

    def run() -> None:
        mujoco.mj_setState(model, data, state, STATE)
        data.qacc_warmstart[:] = 0
        mujoco.mj_step(model, data, nstep=nstep)

    return run


def raw_full_run(
    sim: TBallSimulator, t: np.ndarray, q: np.ndarray, qd: np.ndarray, n_swing: int
) -> Callable[[], None]:
    """The batch's own swings in the full model, stepped in C 40 steps at a time (10 ms) under each
    10 ms sample of the episode's servo controls, so that the contacts (bat-ball, bat-tee) and
    saturations of the real episodes are in the raw rate too."""
    full, d = sim.model, mujoco.MjData(sim.model)
    ctrl, _ = sim.control_sequence(t, q, qd, n_swing)
    init = sim.initial_states(q[:, 0])
    chunk = 40

    def run() -> None:
        for b in range(q.shape[0]):
            mujoco.mj_setState(full, d, init[b], STATE)
            d.qacc_warmstart[:] = 0
            for k in range(0, n_swing, chunk):
                d.ctrl[:] = ctrl[b, k]
                mujoco.mj_step(full, d, nstep=min(chunk, n_swing - k))

    return run


def raw_full_run_together(
    sim: TBallSimulator, t: np.ndarray, q: np.ndarray, qd: np.ndarray, n_swing: int, *, cores: int
) -> Callable[[], None]:
    """:func:`raw_full_run` on ``cores`` threads at once, each stepping its share of the
    episodes with its own ``MjData`` (``mj_step`` releases the GIL): the raw rate the cores reach
    together, which on a shared virtual machine is less than ``cores`` times one core's."""
    parts = [
        raw_full_run(sim, t, q[k::cores], qd[k::cores], n_swing)
        for k in range(cores)
        if q[k::cores].shape[0]
    ]

    def run() -> None:
        threads = [threading.Thread(target=part) for part in parts]
        for th in threads:
            th.start()
        for th in threads:
            th.join()

    return run


def raw_rate_probe(
    sim: TBallSimulator, cores: int, episodes: int = 16
) -> Callable[[], tuple[float, float]]:
    """A function that measures the raw full-model ``mj_step`` rate [steps/s] of one core alone
    and of ``cores`` cores at once, on ``episodes`` of the bench's swings (best of two each)."""
    t, q, qd = make_batch(episodes, seed=1)
    n_swing = sim.simulate(t, q, qd).n_swing_steps
    one = raw_full_run(sim, t, q, qd, n_swing)
    together = raw_full_run_together(sim, t, q, qd, n_swing, cores=cores)

    def probe() -> tuple[float, float]:
        best = [np.inf, np.inf]
        for _ in range(2):
            for i, fn in enumerate((one, together)):
                t0 = time.perf_counter()
                fn()
                best[i] = min(best[i], time.perf_counter() - t0)
        steps = episodes * n_swing
        return steps / best[0], steps / best[1]

    return probe


def step_timers(
    sim: TBallSimulator, t: np.ndarray, q: np.ndarray, qd: np.ndarray, n_swing: int
) -> dict[str, Any]:
    """Where a full-model step's time goes, by MuJoCo's own timers (``mjData.timer``), over the
    batch's swings stepped as :func:`raw_full_run` steps them: microseconds per step of each
    stage that ran, and the contacts, constraint rows and solver iterations per step."""
    full, d = sim.model, mujoco.MjData(sim.model)
    ctrl, _ = sim.control_sequence(t, q, qd, n_swing)
    init = sim.initial_states(q[:, 0])
    for i in range(int(mujoco.mjtTimer.mjNTIMER)):
        d.timer[i].duration, d.timer[i].number = 0.0, 0
    counts = np.zeros(3)
    steps = 0
    for b in range(q.shape[0]):
        mujoco.mj_setState(full, d, init[b], STATE)
        d.qacc_warmstart[:] = 0
        for k in range(n_swing):
            if k % 40 == 0:
                d.ctrl[:] = ctrl[b, k]
            mujoco.mj_step(full, d)
            counts += (d.ncon, d.nefc, d.solver_niter[0])
            steps += 1
    stages = {
        mujoco.mjtTimer(i).name.removeprefix("mjTIMER_").lower(): 1e6 * d.timer[i].duration / steps
        for i in range(int(mujoco.mjtTimer.mjNTIMER))
        if d.timer[i].number
    }
    c, e, it = counts / steps
    return {"us_per_step": stages, "contacts": c, "constraint_rows": e, "solver_iterations": it}


def timed_interleaved(
    fns: dict[str, tuple[Callable[[], Any], int]], rounds: int
) -> dict[str, tuple[tuple[float, float], Any, list[float]]]:
    """Best-of-``repeats`` (wall-clock [s], process CPU [s]), the result and the 1-minute load
    averages seen, of several ``name: (fn, repeats)``, taking turns: round r runs every fn with
    ``repeats > r`` once. On a machine whose speed drifts (cores shared with other work, other
    virtual machines on the host) every figure, the raw rates of the limit included, then samples
    the same stretch of time, instead of the limit being measured minutes after the runs it is
    compared with."""
    best: dict[str, list[Any]] = {k: [np.inf, np.inf, None, []] for k in fns}
    for r in range(rounds):
        for k, (fn, repeats) in fns.items():
            if r >= repeats:
                continue
            b = best[k]
            b[3].append(os.getloadavg()[0])
            w0, c0 = time.perf_counter(), time.process_time()
            out = fn()
            b[0] = min(b[0], time.perf_counter() - w0)
            b[1] = min(b[1], time.process_time() - c0)
            b[2] = out
    return {k: ((b[0], b[1]), b[2], b[3]) for k, b in best.items()}


def _rates_table(result: dict) -> None:
    """The table of episodes per second, wall and CPU, beside the physical limits and loads."""
    eps, cpu = result["episodes_per_s"]["wall"], result["episodes_per_s"]["cpu"]
    lim, lim_cpu = result["limit_episodes_per_s"]["wall"], result["limit_episodes_per_s"]["cpu"]
    load = result["load_average_at_timings"]
    print(
        f"  {'path':38s} {'ep/s wall':>9s} {'limit':>7s} {'of lim':>7s}   {'ep/s CPU':>8s} "
        f"{'limit':>7s} {'of lim':>7s}   load"
    )
    for key in eps:
        flight, n = key.rsplit("_", 1)
        n_threads = 1 if n == "loop" else int(n[0])
        lk = f"{flight.removesuffix('_python')}_{n_threads}"
        cpu_part = (
            f"{cpu[key]:8.2f} {lim_cpu[lk]:7.2f} {cpu[key] / lim_cpu[lk]:7.1%}"
            if n_threads == 1
            else f"{'(CPU sums both threads)':>24s}"
        )
        label = f"{lk[:-2]}, " + (
            "python mj_step loop" if n == "loop" else f"{n_threads} thread(s)"
        )
        print(
            f"  {label:38s} {eps[key]:9.2f} {lim[lk]:7.2f} {eps[key] / lim[lk]:7.1%}   "
            f"{cpu_part}   {min(load[key]):.1f}-{max(load[key]):.1f}"
        )


_TIMER_DEPTH = {
    **dict.fromkeys(("position", "velocity", "actuation", "constraint"), 1),
    **dict.fromkeys(("pos_kinematics", "pos_inertia", "pos_collision", "pos_make"), 2),
    **dict.fromkeys(("pos_project", "col_broad", "col_narrow"), 3),
}
"""How deep each of MuJoCo's timers sits under ``step``: forward (position, velocity, actuation,
acceleration, constraint) and advance; position's kinematics, inertia, collision (broad and
narrow phase), making the constraints and projecting them."""


def _timers_table(timers: dict[str, Any]) -> None:
    """Where a full-model step's time goes (:func:`step_timers`)."""
    us = timers["us_per_step"]
    step = us["step"]
    print(
        f"  a full-model step by MuJoCo's timers: {step:.2f} us ({timers['contacts']:.1f} "
        f"contacts, {timers['constraint_rows']:.1f} constraint rows, "
        f"{timers['solver_iterations']:.2f} solver iterations per step)"
    )
    for name, v in us.items():
        if name != "step":
            label = "  " * _TIMER_DEPTH.get(name, 0) + name
            print(f"    {label:26s} {v:6.2f} us {v / step:6.1%}")


def _measure(args: argparse.Namespace) -> dict:
    """Every timing of the run, interleaved, and the figures derived from them."""
    t, q, qd = make_batch(args.episodes)
    sims = {
        (f, n): TBallSimulator(n_threads=n, flight=f, tracking=SCRIPTED_TRACKING)
        for f in FLIGHTS
        for n in (1, 2)
    }
    work = {}  # mean steps per episode of each MuJoCo phase, per flight (and a warm-up)
    for f in FLIGHTS:
        b = sims[f, 1].simulate(t, q, qd)
        work[f] = {
            "swing": b.n_swing_steps,
            "flight": float(np.mean(b.n_flight_steps)),
            "continuation": float(np.mean(b.n_continuation_steps)),
        }
    sim = sims["ode", 1]
    flight, fd = sim.flight_model, mujoco.MjData(sim.flight_model)
    bq, bv = flight.joint(C.BALL_JOINT).qposadr[0], flight.joint(C.BALL_JOINT).dofadr[0]
    fd.qpos[bq : bq + 3] = C.BALL_REST_POSITION_M
    fd.qvel[bv : bv + 3] = (24.0, -9.0, 8.0)  # a typical launch; the flight lasts ~1.5 s
    n_raw_flight = max(1, int(work["mujoco"]["flight"]))
    fns: dict[str, tuple[Callable[[], Any], int]] = {}
    for f in FLIGHTS:
        for n in (1, 2):
            fns[f"{f}_{n}thread"] = (lambda s=sims[f, n]: s.simulate(t, q, qd), args.repeats)
    fns["ode_python_loop"] = (
        lambda: sims["ode", 1].simulate(t, q, qd, backend="python"),
        max(1, args.repeats - 1),
    )
    # every step at the world's time step, the bat-ball contact under-resolved: what the fine
    # steps around impacts cost
    coarse = TBallSimulator(n_threads=2, impact_substeps=1, tracking=SCRIPTED_TRACKING)
    sims["coarse", 2] = coarse
    fns["coarse_2thread"] = (lambda: coarse.simulate(t, q, qd), args.repeats)
    fns["raw_full"] = (raw_full_run(sim, t, q, qd, work["ode"]["swing"]), args.repeats)
    cores = default_n_threads()
    fns["raw_full_together"] = (
        raw_full_run_together(sim, t, q, qd, work["ode"]["swing"], cores=cores),
        args.repeats,
    )
    fns["raw_flight"] = (raw_step_run(flight, fd, n_raw_flight), args.repeats)
    runs = timed_interleaved(fns, args.repeats)
    timers = step_timers(sim, t, q, qd, work["ode"]["swing"])
    for s in sims.values():
        s.close()
    return _figures(args, runs, work, n_raw_flight) | {"full_model_step": timers}


def _figures(args: argparse.Namespace, runs: dict, work: dict, n_raw_flight: int) -> dict:
    """Rates, limits, ratios and accuracy from the interleaved timings."""
    n_ep = args.episodes
    (w_full, c_full), _, _ = runs["raw_full"]
    (w_flight, c_flight), _, _ = runs["raw_flight"]
    r_full = {
        "wall": n_ep * work["ode"]["swing"] / w_full,
        "cpu": n_ep * work["ode"]["swing"] / c_full,
    }
    r_flight = {"wall": n_raw_flight / w_flight, "cpu": n_raw_flight / c_flight}
    # the cores stepping at once (wall): the ODE path's 2-thread limit as the cores reach it
    r_together = n_ep * work["ode"]["swing"] / runs["raw_full_together"][0][0]
    ode_steps = work["ode"]["swing"] + work["ode"]["continuation"]
    paths = [k for k in runs if not k.startswith(("raw_", "coarse_"))]
    eps = {c: {k: n_ep / runs[k][0][i] for k in paths} for i, c in enumerate(("wall", "cpu"))}
    limit: dict[str, dict[str, float]] = {"wall": {}, "cpu": {}}
    for clock in ("wall", "cpu"):
        for f in FLIGHTS:
            w = work[f]
            s = (w["swing"] + w["continuation"]) / r_full[clock] + w["flight"] / r_flight[clock]
            for n in (1, 2):
                limit[clock][f"{f}_{n}"] = n / s
    new, old = runs["ode_2thread"][1], runs["mujoco_2thread"][1]
    same = all(
        json.dumps(a.to_dict()) == json.dumps(b.to_dict())
        for a, b in zip(new.outcomes, runs["ode_python_loop"][1].outcomes, strict=True)
    )
    errors = landing_errors_m(new.outcomes)
    return {
        "episodes": n_ep,
        "timestep_s": float(new.timestep_s),
        "hits": int(sum(o.hit for o in new.outcomes)),
        "mean_distance_m": {
            f: float(np.nanmean(b.distances_m())) for f, b in (("mujoco", old), ("ode", new))
        },
        "steps_per_episode": work,
        "raw_mj_step_rate_steps_per_s": {"full_model": r_full, "flight_model": r_flight},
        "raw_full_model_cores_together_steps_per_s": r_together,
        "cores_together_over_one_core": r_together / r_full["wall"],
        "ode_2thread_of_cores_together": eps["wall"]["ode_2thread"] * ode_steps / r_together,
        "episodes_per_s": eps,
        "limit_episodes_per_s": limit,
        "fraction_of_limit": {
            k: eps["wall"][k] / limit["wall"][f"{k.split('_')[0]}_{2 if '2thread' in k else 1}"]
            for k in paths
        },
        "ode_over_mujoco": {
            "2thread_wall": eps["wall"]["ode_2thread"] / eps["wall"]["mujoco_2thread"],
            "1thread_cpu": eps["cpu"]["ode_1thread"] / eps["cpu"]["mujoco_1thread"],
        },
        "ode_landing_error_vs_fine_reference_m": {
            "flights": int(errors.size),
            "max": float(errors.max(initial=0.0)),
            "median": float(np.median(errors)) if errors.size else 0.0,
        },
        "speedup_2thread_over_python_loop_wall": eps["wall"]["ode_2thread"]
        / eps["wall"]["ode_python_loop"],
        "cores_used_by_2thread_runs": {
            f: runs[f"{f}_2thread"][0][1] / runs[f"{f}_2thread"][0][0] for f in FLIGHTS
        },
        "python_loop_outcomes_identical": bool(same),
        "impact_steps": {
            "episodes_per_s_2thread_wall": eps["wall"]["ode_2thread"],
            "coarse_only_episodes_per_s_2thread_wall": n_ep / runs["coarse_2thread"][0][0],
            "ratio_wall": eps["wall"]["ode_2thread"] / (n_ep / runs["coarse_2thread"][0][0]),
            "contact_duration_ms_median": float(
                1e3 * np.nanmedian([o.contact_duration_s for o in new.outcomes])
            ),
        },
        "load_average_at_timings": {k: v[2] for k, v in runs.items()},
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=3, help="best of N timings")
    parser.add_argument("--out", type=Path, default=Path("runs/bench/tball.json"))
    parser.add_argument(
        "--learn-swing-updates", type=int, default=None,
        help="updates of the default learn-swing job timed against the limit (default: the "
        "whole job; 0: skip)",
    )  # fmt: skip
    parser.add_argument(
        "--gym-batch", type=int, default=64,
        help="swings of the Gymnasium vector env timed against looping the single env (0: skip)",
    )  # fmt: skip
    args = parser.parse_args()
    if args.gym_batch < 0:
        parser.error(f"--gym-batch must be >= 0, got {args.gym_batch}")
    if args.learn_swing_updates is not None and args.learn_swing_updates < 0:
        parser.error(f"--learn-swing-updates must be >= 0, got {args.learn_swing_updates}")
    load_before = os.getloadavg()
    result = _measure(args)
    result |= {
        "cores_available": default_n_threads(),
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "machine": platform.processor() or platform.machine(),
        "mujoco": mujoco.__version__,
    }
    with TBallSimulator(n_threads=2, tracking=SCRIPTED_TRACKING) as sim:
        result["physics"] = phys = physics_figures(sim)
    w = result["steps_per_episode"]
    print(
        f"T-ball benchmark: {args.episodes} episodes ({result['hits']} hits), timestep "
        f"{result['timestep_s'] * 1e3:g} ms, {result['cores_available']} cores"
    )
    for f in FLIGHTS:
        print(
            f"  flight {f!r}: steps per episode: swing {w[f]['swing']}, continuation "
            f"{w[f]['continuation']:.0f} (full model), flight {w[f]['flight']:.0f} (ball-only "
            f"model); mean distance {result['mean_distance_m'][f]:.2f} m"
        )
    r = result["raw_mj_step_rate_steps_per_s"]
    print(
        f"  raw mj_step rate, one core [steps/s]: full model {r['full_model']['wall']:,.0f} wall"
        f" / {r['full_model']['cpu']:,.0f} CPU; ball-only model {r['flight_model']['wall']:,.0f}"
        f" wall / {r['flight_model']['cpu']:,.0f} CPU"
    )
    _rates_table(result)
    print(
        f"  raw mj_step rate, full model, {result['cores_available']} cores at once: "
        f"{result['raw_full_model_cores_together_steps_per_s']:,.0f} steps/s "
        f"({result['cores_together_over_one_core']:.2f}x one core); the ode flight's "
        f"{result['cores_available']}-thread rollout reaches "
        f"{result['ode_2thread_of_cores_together']:.1%} of it"
    )
    _timers_table(result["full_model_step"])
    ratio, err = result["ode_over_mujoco"], result["ode_landing_error_vs_fine_reference_m"]
    print(
        f"  new (ode) / old (mujoco) flight: {ratio['2thread_wall']:.2f}x episodes/s (2 threads,"
        f" wall), {ratio['1thread_cpu']:.2f}x (1 thread, CPU); target 1.5x"
    )
    print(
        f"  ODE landing vs a fine reference from the same launch, {err['flights']} flights: max "
        f"{err['max'] * 1e6:.2f} um, median {err['median'] * 1e6:.3f} um (target 1 cm)"
    )
    print(
        f"  2-thread rollout / python loop (ode, wall): "
        f"{result['speedup_2thread_over_python_loop_wall']:.2f}x; python-loop outcomes "
        f"identical: {result['python_loop_outcomes_identical']}"
    )
    print(
        f"  load average before/after: {load_before[0]:.2f} / {os.getloadavg()[0]:.2f} on "
        f"{result['cores_available']} cores (above 0: other processes shared them)"
    )
    imp = result["impact_steps"]
    print(
        f"  fine steps around impacts (ode, 2 threads, wall): "
        f"{imp['episodes_per_s_2thread_wall']:.2f} episodes/s, {imp['ratio_wall']:.2f}x the same "
        f"batch stepped coarsely throughout "
        f"({imp['coarse_only_episodes_per_s_2thread_wall']:.2f}); median contact "
        f"{imp['contact_duration_ms_median']:.2f} ms"
    )
    print_physics(phys)
    if args.learn_swing_updates != 0:
        cores = result["cores_available"]
        with TBallSimulator(n_threads=1, tracking=SCRIPTED_TRACKING) as probe_sim:
            probe = raw_rate_probe(probe_sim, cores)
            job = learn_swing_share(args.learn_swing_updates, probe, cores)
        result["learn_swing"] = job
        on, off = job["recording_on"], job["recording_off"]
        print(
            f"  learn-swing, default job, {job['updates']} updates: {on['share_of_limit']:.1%} of "
            f"the {cores}-core limit ({cores} x one core's raw rate) with the recording on, "
            f"{off['share_of_limit']:.1%} off; {on['share_of_cores_together']:.1%} / "
            f"{off['share_of_cores_together']:.1%} of the raw rate the cores reach together; "
            f"recording costs {job['recording_cost']:.2f}x ({on['wall_s']:.1f} s against "
            f"{off['wall_s']:.1f} s); same final distance: {job['same_final_distance']}"
        )
    if args.gym_batch:
        result["gym_vector"] = g = gym_vector_speedup(args.gym_batch)
        print(
            f"  Gymnasium TBallPrimitive-v0, {g['batch']} swings: vector env "
            f"{g['vector_s']:.2f} s, the single env looped {g['single_loop_s']:.2f} s: "
            f"{g['speedup']:.2f}x (target 3x); returns identical: {g['returns_identical']}"
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"  written to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
