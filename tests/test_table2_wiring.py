"""The Table-2 learner in the application: learn-swing's config and loop, the comparison's rows.

The loop on the quadratic stand-in (``tests/_learn_swing_standin.py``): the records carry the
critic's figures and the summary the step statistics, a run resumes bit for bit; the
fingerprint of a batch-critic run is the one it had before the Table-2 options existed; the
comparison's baseline rows are unchanged (so cached runs are reused) and its Table-2 rows build
the Table-2 learner.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from _learn_swing_standin import QuadraticTask, standin_config  # noqa: E402

from nac_robot.comparison.hyperparameters import (  # noqa: E402
    DEFAULT_HYPERPARAMETERS,
    TABLE2_LEARNERS,
    hyperparameters,
)
from nac_robot.comparison.jobs import build_compare_learner  # noqa: E402
from nac_robot.errors import ConfigError  # noqa: E402
from nac_robot.learners import EpisodicNAC, Learner, Table2NAC, Table2Settings  # noqa: E402
from nac_robot.policies import LearnedGaussianExploration  # noqa: E402
from nac_robot.primitives import fit_dmp  # noqa: E402
from nac_robot.storage import config_fingerprint  # noqa: E402
from nac_robot.swing.config import TABLE2_KEYS, LearnSwingConfig  # noqa: E402
from nac_robot.swing.loop import run_learning  # noqa: E402
from nac_robot.swing.records import RunSummary, Stopped, UpdateRecord  # noqa: E402
from nac_robot.swing.reward import SwingRewardWeights  # noqa: E402

BASELINE_HYPERPARAMETERS = {
    "enac_step": {"batch_size": 10, "accel_sigma_radps2": 50.0, "step_size": 1.0},
    "enac_param": {"batch_size": 10, "param_sigma": 1.0, "step_size": 0.5},
    "reinforce": {
        "batch_size": 10,
        "accel_sigma_radps2": 60.0,
        "step_size": 2.0,
        "step_rule": "kl",
    },
    "gpomdp": {"batch_size": 10, "accel_sigma_radps2": 60.0, "step_size": 2.0, "step_rule": "kl"},
    "cma_es": {"batch_size": 15, "sigma0": 0.3},
    "power": {"batch_size": 5, "param_sigma": 1.0, "n_best": 10, "beta": 10.0},
}
"""The baseline rows' hyperparameters as the cached comparison ran them: a job's key is a hash of
them, so any change would recompute every baseline run."""


def _table2_standin(config: LearnSwingConfig) -> tuple[QuadraticTask, Table2NAC, str]:
    task = QuadraticTask()
    exploration = LearnedGaussianExploration(kind="parameter", n_w=task.n_params, sigma0=0.3)
    settings = Table2Settings(batch_size=config.batch_size, step_size=0.3, max_critic_batches=2)
    learner = Table2NAC(task.initial_params(), exploration, settings, seed=config.seed)
    return task, learner, config_fingerprint(config.fingerprint_values("standin"))


def test_the_baseline_rows_are_unchanged():
    for name, hp in BASELINE_HYPERPARAMETERS.items():
        assert DEFAULT_HYPERPARAMETERS[name] == hp
        assert json.dumps(hyperparameters(name)) == json.dumps(hp)  # same types, same order


def test_batch_critic_fingerprint_has_no_table2_keys():
    """A run of the batch critic keeps the fingerprint it had before the Table-2 options
    existed (so it resumes); a Table-2 run's fingerprint holds every one of them."""
    batch = LearnSwingConfig(critic="batch").fingerprint_values("x")
    assert "critic" not in batch and not set(TABLE2_KEYS) & set(batch)
    assert batch == LearnSwingConfig(critic="batch", ess_floor=3.0).fingerprint_values("x")
    table2 = LearnSwingConfig().fingerprint_values("x")
    assert table2["critic"] == "table2" and set(TABLE2_KEYS) <= set(table2)
    assert table2 != LearnSwingConfig(ess_floor=3.0).fingerprint_values("x")


def test_bad_table2_options_are_config_errors():
    with pytest.raises(ConfigError, match="critic"):
        LearnSwingConfig(critic="nope")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="mirrored"):
        LearnSwingConfig(mirrored=True, batch_size=5)
    with pytest.raises(ConfigError, match="ess_floor"):
        LearnSwingConfig(ess_floor=-1.0)
    with pytest.raises(ConfigError, match="exploration"):
        hyperparameters("enac_table2", {"exploration": "sideways"})
    assert hyperparameters("enac_table2", {"learn_sigma": "false"})["learn_sigma"] is False


def test_table2_rows_build_the_table2_learner():
    dmp = fit_dmp(np.linspace(0, 1, 51), np.linspace(0, 1, 51)[:, None] * np.ones(2), 4)
    for name in TABLE2_LEARNERS:
        for kind in ("parameter", "per_step"):
            hp = hyperparameters(name, {"exploration": kind, "sigma": "0.3"})
            learner, got = build_compare_learner(name, dmp, hp, 0, SwingRewardWeights())
            assert isinstance(learner, Table2NAC) and isinstance(learner, Learner)
            assert got == kind and learner.exploration.kind == kind
            assert learner.mean().shape == (dmp.n_params,)
    for name in ("enac_step", "enac_param"):  # the batch critic, whatever learn-swing's default
        learner, _ = build_compare_learner(
            name, dmp, hyperparameters(name), 0, SwingRewardWeights()
        )
        assert isinstance(learner, EpisodicNAC)


def test_table2_in_the_loop_records_its_critic_and_resumes_bit_for_bit(tmp_path: Path):
    cfg = standin_config(tmp_path / "full", episodes=48)
    task, learner, fp = _table2_standin(cfg)
    full = run_learning(cfg, task, learner, fingerprint=fp)
    assert isinstance(full, RunSummary)
    critics = [h.critic for h in full.history]
    assert all(c is not None and c.ess > 0 and len(c.sigma) == 1 for c in critics)
    assert full.steps.actor_steps == critics[-1].actor_steps > 0  # type: ignore[union-attr]
    assert full.steps.median_ess is not None and full.steps.sigma_last is not None
    assert full.steps.median_step_angle_deg is not None and full.steps.step_angles_measured > 0
    assert full.final_distance_m > full.initial_distance_m
    summary = json.loads((tmp_path / "full" / "summary.json").read_text())
    assert summary["steps"]["actor_steps"] == full.steps.actor_steps
    assert [UpdateRecord.from_json(h) for h in summary["history"]] == list(full.history)
    update = json.loads((tmp_path / "full" / "updates" / "update_0001.json").read_text())
    assert len(update["policy_theta"]) == task.n_params + 1  # the weights and the log sigma

    cfg = standin_config(tmp_path / "resumed", episodes=48)
    task, learner, fp = _table2_standin(cfg)
    assert isinstance(
        run_learning(cfg, task, learner, fingerprint=fp, stop_after_updates=3), Stopped
    )
    task, learner, fp = _table2_standin(cfg)
    resumed = run_learning(cfg, task, learner, fingerprint=fp)
    assert isinstance(resumed, RunSummary)
    assert resumed.final_distance_m == full.final_distance_m
    assert resumed.history == full.history


def test_batch_enac_in_the_loop_reports_angles_between_its_steps(tmp_path: Path):
    """The batch learner with an exact Fisher matrix: the loop measures the angle between its
    successive steps; old records without the new fields still read back."""
    from _learn_swing_standin import make  # noqa: PLC0415

    cfg = standin_config(tmp_path / "run", episodes=36, critic="batch")
    task, learner, fp = make(cfg)
    learner.fisher = np.eye(task.n_params) / 0.3**2
    summary = run_learning(cfg, task, learner, fingerprint=fp)
    assert isinstance(summary, RunSummary)
    angles = [h.step_angle_deg for h in summary.history]
    assert angles[0] is None and all(a is not None and 0 <= a <= 180 for a in angles[1:])
    assert summary.steps.step_angles_measured == len(angles) - 1
    assert summary.steps.actor_steps is None and summary.history[0].critic is None
    old = summary.history[1].to_json()
    del old["step_angle_deg"], old["critic"]
    assert UpdateRecord.from_json(old).step_angle_deg is None
