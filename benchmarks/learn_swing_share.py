"""The default learn-swing job against the simulator's limit, and its recording's cost (make bench).

Runs the default ``nac-robot learn-swing`` configuration for ``updates`` updates in a temporary
folder, with the recording on and then off (one after the other, best of ``repeats`` each), and
counts the full-model physics steps the job simulated at the world's step (the fine steps around
impacts and the ball-only model left out, as the bench's limit leaves them out). Its share of
the limit is

    (full-model steps / wall time) / (cores x raw full-model mj_step rate on one core),

the fraction of the cores' raw stepping the whole job turns into its episodes' physics; the
recording's cost is the wall time with it over the wall time without it.
"""

from __future__ import annotations

import dataclasses
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from nac_robot.swing.config import LearnSwingConfig
from nac_robot.swing.imitation import ensure_imitation
from nac_robot.swing.learn import learn_swing
from nac_robot.tball import simulator

_LOCK = threading.Lock()


def _run(updates: int, record: bool, imitation: Path, root: Path, tag: str) -> tuple[float, int]:
    """(wall time [s], full-model steps) of one learn-swing run of ``updates`` updates."""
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
        learn_swing(config)
        wall = time.perf_counter() - t0
    finally:
        simulator.TBallSimulator._rollout = raw  # type: ignore[method-assign]
    return wall, steps[0]


def learn_swing_share(
    updates: int, raw_full_steps_per_s: float, cores: int, repeats: int = 1
) -> dict[str, Any]:
    """The job's share of the limit with the recording on and off, and the recording's cost."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        imitation = root / "imitation"
        ensure_imitation(imitation, progress=False)  # not part of the job's time
        runs: dict[bool, list[tuple[float, int]]] = {True: [], False: []}
        for k in range(repeats):
            for record in (True, False):
                runs[record].append(_run(updates, record, imitation, root, f"r{k}{record}"))
    limit = cores * raw_full_steps_per_s
    out: dict[str, Any] = {"updates": updates, "cores": cores, "limit_steps_per_s": limit}
    for record, name in ((True, "recording_on"), (False, "recording_off")):
        wall, steps = min(runs[record])
        out[name] = {
            "wall_s": wall,
            "full_model_steps": steps,
            "share_of_limit": steps / wall / limit,
        }
    out["recording_cost"] = out["recording_on"]["wall_s"] / out["recording_off"]["wall_s"]
    return out
