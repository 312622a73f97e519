"""A stand-in swing task for the generic learn-swing loop: a quadratic 'distance' of theta.

distance(theta) = D_MAX - ||theta - THETA_STAR||^2 [m], so the optimum is known in closed form
(D_MAX at THETA_STAR) and the initial policy theta = 0 flies D_MAX - ||THETA_STAR||^2 = 5 m.
Used by tests/test_learn_swing.py in-process and as a subprocess (killed with SIGKILL).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from nac_robot.learners import ENACSettings, EpisodicNAC
from nac_robot.policies.exploration import GaussianExploration
from nac_robot.storage import config_fingerprint
from nac_robot.swing.config import LearnSwingConfig
from nac_robot.swing.loop import run_learning
from nac_robot.swing.records import RunSummary
from nac_robot.swing.reward import swing_reward
from nac_robot.swing.task import BatchResult

N_PARAMS = 5
THETA_STAR = np.array([2.0, -2.0, 1.0, 1.5, -1.5])  # ||.||^2 = 13.5
D_MAX = 18.5


class _Outcome(NamedTuple):
    distance_m: float
    hit: bool
    valid: bool
    joint_limit_hits: int
    torque_saturation_fraction: float
    tee_or_ground_contact: bool
    launch_speed_mps: float
    robot_ground_contact: bool = False
    tee_strike: bool = False
    tee_touch_after_contact: bool = False

    def to_dict(self) -> dict:
        return self._asdict()


class QuadraticTask:
    n_params = N_PARAMS

    def __init__(self, delay_s: float = 0.0) -> None:
        self.delay_s = delay_s
        self.calls = 0

    def initial_params(self) -> np.ndarray:
        return np.zeros(N_PARAMS)

    def run(self, params: np.ndarray, accel_noise: np.ndarray | None, record: bool) -> BatchResult:
        self.calls += 1
        if self.delay_s:
            time.sleep(self.delay_s)
        dist = D_MAX - np.sum((params - THETA_STAR) ** 2, axis=1)
        outs = [_Outcome(float(d), True, True, 0, 0.0, False, 20.0 + float(d)) for d in dist]
        terms = [swing_reward(o, effort=0.0) for o in outs]
        t = np.linspace(0.0, 1.0, 11)
        frames = [(t, np.repeat(p[None, :], t.size, axis=0)) for p in params] if record else None
        return BatchResult(
            returns=np.array([tm.total for tm in terms]),
            terms=terms,
            outcomes=list(outs),
            frames=frames,
        )

    def save_policy(self, path: Path, theta: np.ndarray) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, theta=theta)


def make(config: LearnSwingConfig) -> tuple[QuadraticTask, EpisodicNAC, str]:
    task = QuadraticTask()
    settings = config.learner
    assert isinstance(settings, ENACSettings)
    expl = GaussianExploration(
        kind="parameter",
        n_w=N_PARAMS,
        sigma0=settings.param_sigma,
        learn_sigma=settings.learn_sigma,
        mirrored=settings.mirrored,
    )
    learner = EpisodicNAC(task.initial_params(), expl, settings, seed=config.seed)
    fp = config_fingerprint(config.fingerprint_values("standin"))
    return task, learner, fp


BATCH_CRITIC = {"learn_sigma": False, "reuse": "none", "max_critic_batches": 1, "ess_floor": 0.0}
"""Episodic NAC's batch critic (each fresh batch regressed alone, then a step)."""


def standin_config(out_dir: Path, **kw: object) -> LearnSwingConfig:
    """A run of the stand-in; ``kw`` sets the config's fields and the learner's settings (the
    batch critic's unless told otherwise)."""
    learner_fields = set(ENACSettings.__dataclass_fields__)
    learner = {"batch_size": 6, "exploration": "parameter", "param_sigma": 0.3, "step_size": 0.5}
    learner.update(BATCH_CRITIC)
    learner.update({k: v for k, v in kw.items() if k in learner_fields})
    base = dict(episodes=60, seed=7, out_dir=out_dir, record=False, progress=False)
    base.update({k: v for k, v in kw.items() if k not in learner_fields})
    return LearnSwingConfig(learner=ENACSettings(**learner), **base)  # type: ignore[arg-type]


if __name__ == "__main__":  # subprocess used by the SIGKILL test: a slow task, no progress bar
    cfg = standin_config(Path(sys.argv[1]), episodes=int(sys.argv[2]))
    task, learner, fp = make(cfg)
    task.delay_s = float(sys.argv[3])
    result = run_learning(cfg, task, learner, fingerprint=fp)
    if not isinstance(result, RunSummary):
        print(f"stopped: {result!r}", flush=True)


def make_imitation_dir(imitation_dir: Path) -> Path:
    """An imitation folder without running the imitation: the default imitation's primitive
    (``tests/data/swings/imitation.npz``) and a summary with a stand-in distance."""
    import json  # noqa: PLC0415
    import shutil  # noqa: PLC0415

    imitation_dir.mkdir(parents=True, exist_ok=True)
    shutil.copy(Path(__file__).parent / "data" / "swings" / "imitation.npz",
                imitation_dir / "primitive.npz")  # fmt: skip
    (imitation_dir / "summary.json").write_text(json.dumps({"distance_m": 30.0}))
    return imitation_dir / "primitive.npz"
