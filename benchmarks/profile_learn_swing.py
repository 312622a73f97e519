"""Where a learn-swing update's time goes (``make profile``): the default job, timed by phase.

Runs the default ``nac-robot learn-swing`` configuration (recording on) for ``--updates``
updates (default: all of them; the learner's memory, and so its cost, grows over the first 30)
in a fresh folder and times, with wall-clock timers wrapped around the job's own
functions (nothing in the package is changed to be profiled), each phase of an update:

* ``targets``: the primitive's rollouts into servo targets (``TBallSwingTask.targets``);
* ``simulate``: the batch's physics, ``TBallSimulator.simulate`` (lanes in parallel), and of it,
  summed over the lanes (so it can exceed the wall time it took): the full-model rollouts at the
  world's step (swing phase and continuation), the fine steps around impacts, the ball-only
  model, and the aerodynamics ODE of the flights;
* ``learner``: ``ask`` and ``tell`` of the learner (noise, critic, step);
* ``checkpoint`` and ``records``: the checkpoint and the per-update JSON records;
* ``recording``: building and writing the update's rerun part (every episode, the mean policy,
  the diagnostics), and merging the parts;
* ``plots``: the learning curve;
* ``other``: the rest of the wall time (the loop's bookkeeping, progress output).

Prints a table (seconds over the run, per update, share of the wall time) and writes it to
``--out`` as JSON. Usage::

    python benchmarks/profile_learn_swing.py [--updates N] [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import tempfile
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

from nac_robot.learners.enac import EpisodicNAC
from nac_robot.swing import loop, recording
from nac_robot.swing.config import LearnSwingConfig
from nac_robot.swing.imitation import ensure_imitation
from nac_robot.swing.learn import learn_swing
from nac_robot.swing.recording import RecordingPartsSink
from nac_robot.swing.task import TBallSwingTask
from nac_robot.tball import simulator

_TOTALS: dict[str, float] = defaultdict(float)
_LOCK = threading.Lock()
TOP_LEVEL = ("targets", "simulate", "learner", "checkpoint", "records", "recording", "plots")
IN_SIMULATE = ("rollout_full", "rollout_fine", "rollout_ball_only", "flight_ode")


def _timed(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            with _LOCK:
                _TOTALS[name] += time.perf_counter() - t0

    return wrapper


def _patch(owner: Any, attr: str, name: str) -> None:
    setattr(owner, attr, _timed(name, getattr(owner, attr)))


def _instrument() -> None:
    """Wrap the job's functions in timers (module docstring)."""
    _patch(TBallSwingTask, "targets", "targets")
    _patch(simulator.TBallSimulator, "simulate", "simulate")
    raw = simulator.TBallSimulator._rollout

    def rollout(self: Any, model: Any, *args: Any, **kwargs: Any) -> Any:
        if model is self.model:
            kind = "rollout_full"
        elif model is self.flight_model:
            kind = "rollout_ball_only"
        else:
            kind = "rollout_fine"
        t0 = time.perf_counter()
        try:
            return raw(self, model, *args, **kwargs)
        finally:
            with _LOCK:
                _TOTALS[kind] += time.perf_counter() - t0

    simulator.TBallSimulator._rollout = rollout  # type: ignore[method-assign]
    _patch(simulator, "fly_from_launches", "flight_ode")
    _patch(loop, "_checkpoint", "checkpoint")
    _patch(loop, "write_json", "records")
    _patch(loop, "plot_learning_curve", "plots")
    _patch(RecordingPartsSink, "open", "recording")
    _patch(RecordingPartsSink, "merge", "recording")
    for method in ("episode", "mean_policy", "diagnostics", "close"):
        _patch(recording._SwingPart, method, "recording")
    for method in ("ask", "tell"):
        _patch(EpisodicNAC, method, "learner")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    whole = LearnSwingConfig().n_updates
    parser.add_argument(
        "--updates",
        type=int,
        default=whole,
        help=f"updates to run (default {whole}: the whole job)",
    )
    parser.add_argument("--out", type=Path, default=Path("runs/bench/profile_learn_swing.json"))
    args = parser.parse_args()
    if args.updates < 2:
        parser.error(f"--updates must be >= 2, got {args.updates}")
    _instrument()
    with tempfile.TemporaryDirectory() as tmp:
        base = LearnSwingConfig()
        config = dataclasses.replace(
            base,
            episodes=args.updates * base.learner.batch_size,
            out_dir=Path(tmp) / "run",
            imitation_dir=Path(tmp) / "imitation",
            progress=False,
        )
        ensure_imitation(config.imitation_dir, progress=False)  # not part of an update's time
        _TOTALS.clear()
        t0 = time.perf_counter()
        learn_swing(config)
        wall = time.perf_counter() - t0
    totals = dict(_TOTALS)
    top = {k: totals.get(k, 0.0) for k in TOP_LEVEL}
    top["other"] = max(0.0, wall - sum(top.values()))
    inner = {k: totals.get(k, 0.0) for k in IN_SIMULATE}
    n = args.updates
    print(
        f"learn-swing profile: {n} updates of {config.learner.batch_size} episodes, recording "
        f"on, {wall:.1f} s wall ({wall / n:.2f} s per update)"
    )
    print(f"  {'phase':28s} {'total [s]':>9s} {'per update':>10s} {'of wall':>8s}")
    for k, v in top.items():
        print(f"  {k:28s} {v:9.2f} {v / n:10.3f} {v / wall:8.1%}")
    print("  of simulate, summed over the simulation lanes:")
    for k, v in inner.items():
        print(f"    {k:26s} {v:9.2f} {v / n:10.3f}")
    result = {"updates": n, "wall_s": wall, "phases_s": top, "simulate_lanes_s": inner}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"  written to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
