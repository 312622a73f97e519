"""The default learn-swing job against the simulator's limit, and its recording's cost (make bench).

Runs the default ``nac-robot learn-swing`` configuration (all of its updates unless told fewer)
in a temporary folder, with the recording on and then off, taking turns ``repeats`` times (best
of each), and counts the full-model physics steps the job simulated at the world's step (the
fine steps around impacts and the ball-only model left out, as the bench's limit leaves them
out). Its share of the limit is

    (full-model steps / wall time) / limit rate [steps/s]

for two limits, each measured by ``raw_rates`` just before every run of the job (the mean over
the runs of a kind): the issue's ``cores x the raw one-core mj_step rate``, and the raw rate the
cores reach stepping at the same time (``mj_step`` in C on every core at once; a shared
virtual machine's cores slow each other down, so this is what the cores can do together). The
recording's cost is the wall time with it over the wall time without it. Both runs must end
with the same final policy's distance (the recording changes nothing the job computes).
"""

from __future__ import annotations

import dataclasses
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from nac_robot.swing.config import LearnSwingConfig
from nac_robot.swing.imitation import ensure_imitation
from nac_robot.swing.learn import learn_swing
from nac_robot.tball import simulator

_LOCK = threading.Lock()


def _run(updates: int, record: bool, imitation: Path, root: Path, tag: str) -> dict[str, Any]:
    """Wall time [s], full-model steps and final distance [m] of one learn-swing run."""
    base = LearnSwingConfig()
    config = dataclasses.replace(
        base,
        episodes=updates * base.learner.batch_size,
        out_dir=root / tag,
        imitation_dir=imitation,
        record=record,
        progress=False,
    )
    steps = [0]
    raw = simulator.TBallSimulator._rollout

    def counted(self: Any, model: Any, datas: Any, init: np.ndarray, control: np.ndarray,
                *args: Any, **kwargs: Any) -> Any:  # fmt: skip
        if model is self.model:
            with _LOCK:
                steps[0] += int(init.shape[0]) * int(control.shape[1])
        return raw(self, model, datas, init, control, *args, **kwargs)

    simulator.TBallSimulator._rollout = counted  # type: ignore[method-assign]
    try:
        t0 = time.perf_counter()
        summary = learn_swing(config)
        wall = time.perf_counter() - t0
    finally:
        simulator.TBallSimulator._rollout = raw  # type: ignore[method-assign]
    final = float(getattr(summary, "final_distance_m", float("nan")))
    return {"wall_s": wall, "full_model_steps": steps[0], "final_distance_m": final}


def learn_swing_share(
    updates: int | None,
    raw_rates: Callable[[], tuple[float, float]],
    cores: int,
    repeats: int = 1,
) -> dict[str, Any]:
    """The job's share of the two limits with the recording on and off, and the recording's
    cost. ``updates``: None runs the default job whole; ``raw_rates()``: the raw full-model
    ``mj_step`` rates [steps/s] of one core alone and of ``cores`` cores at once."""
    n = LearnSwingConfig().n_updates if updates is None else int(updates)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        imitation = root / "imitation"
        ensure_imitation(imitation, progress=False)  # not part of the job's time
        runs: dict[bool, list[dict[str, Any]]] = {True: [], False: []}
        rates: dict[bool, list[tuple[float, float]]] = {True: [], False: []}
        for k in range(repeats):
            for record in (True, False):
                rates[record].append(raw_rates())
                runs[record].append(_run(n, record, imitation, root, f"r{k}{record}"))
    out: dict[str, Any] = {"updates": n, "cores": cores}
    for record, name in ((True, "recording_on"), (False, "recording_off")):
        best = min(runs[record], key=lambda r: r["wall_s"])
        one, together = np.mean(rates[record], axis=0)
        rate = best["full_model_steps"] / best["wall_s"]
        out[name] = best | {
            "steps_per_s": rate,
            "raw_one_core_steps_per_s": float(one),
            "raw_cores_together_steps_per_s": float(together),
            "share_of_limit": rate / (cores * float(one)),
            "share_of_cores_together": rate / float(together),
        }
    on, off = out["recording_on"], out["recording_off"]
    out["recording_cost"] = on["wall_s"] / off["wall_s"]
    out["same_final_distance"] = bool(on["final_distance_m"] == off["final_distance_m"])
    return out
