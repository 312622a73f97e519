"""Learners in the application: one registry builds every learner that learn-swing, the
comparison and the experiments run, and the loop records every one of them the same way.

The loop runs on the quadratic stand-in (``tests/_learn_swing_standin.py``): the records carry the
critic's figures, the exploration's sigmas and the step angles, and a run resumes bit for bit.
"""

from __future__ import annotations

import json
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pytest
from _learn_swing_standin import make, standin_config

from nac_robot.comparison.hyperparameters import LEARNERS, ROWS, hyperparameters
from nac_robot.comparison.jobs import build_compare_learner, compare_jobs
from nac_robot.errors import ConfigError
from nac_robot.learners import (
    CMAES,
    SETTINGS,
    ENACSettings,
    EpisodicNAC,
    PoWER,
    VanillaPolicyGradient,
    build_learner,
    make_settings,
    settings_from_json,
)
from nac_robot.primitives import fit_dmp
from nac_robot.swing.config import LearnSwingConfig
from nac_robot.swing.loop import run_learning
from nac_robot.swing.records import RunSummary, Stopped, UpdateRecord

DMP_2D = fit_dmp(np.linspace(0, 1, 51), np.linspace(0, 1, 51)[:, None] * np.ones(2), 4)
CLASSES = {"enac": EpisodicNAC, "vanilla": VanillaPolicyGradient, "power": PoWER, "cma_es": CMAES}


@pytest.mark.parametrize("row", LEARNERS)
def test_every_comparison_row_is_built_by_the_registry_and_asks_a_batch(row):
    """A row's job builds its registry learner; its first batch has the row's size, runs the
    primitive's parameters, and its report is told back."""
    job = compare_jobs(DMP_2D, learners=[row], seeds=[3], episodes=30)[0]
    learner = build_compare_learner(job.to_json())
    name, _ = ROWS[row]
    assert type(learner) is CLASSES[name]
    settings = hyperparameters(row)
    p = learner.ask()
    assert p.params.shape == (settings.batch_size, DMP_2D.n_params)
    info = learner.tell(p, -np.sum(p.params**2, axis=1))
    assert info.update == 0 and learner.update == 1
    assert (info.critic is not None) == (name == "enac")
    assert learner.mean().shape == (DMP_2D.n_params,)


def test_the_batch_critic_rows_are_episodic_nac_without_memory():
    for row in ("enac_step", "enac_param"):
        s = hyperparameters(row)
        assert isinstance(s, ENACSettings)
        assert (s.reuse, s.max_critic_batches, s.learn_sigma) == ("none", 1, False)


def test_one_name_and_one_check_per_setting():
    """The comparison's overrides, learn-swing's config and the registry use the same settings
    class: the same names, the same errors."""
    assert hyperparameters("enac_table2", {"learn_sigma": "false"}).learn_sigma is False
    assert hyperparameters("enac_step", {"step_size": "0.3"}).step_size == 0.3
    with pytest.raises(ConfigError, match="exploration"):
        hyperparameters("enac_table2", {"exploration": "sideways"})
    with pytest.raises(ConfigError, match="has no setting 'sigma'"):
        hyperparameters("enac_table2", {"sigma": "0.3"})
    with pytest.raises(ConfigError, match="ess_floor"):
        LearnSwingConfig(learner=ENACSettings(ess_floor=-1.0))
    with pytest.raises(ConfigError, match="batch_size must be an integer, got .2.5."):
        make_settings("enac", {"batch_size": "2.5"})
    with pytest.raises(ConfigError, match="unknown learner"):
        make_settings("sgd")
    with pytest.raises(ConfigError, match="parameter space.*'per_step'"):
        make_settings("power", {"exploration": "per_step"})
    with pytest.raises(ConfigError, match="with learned sigmas"):
        make_settings("power", {"learn_sigma": "true"})
    with pytest.raises(ConfigError, match="without the duration"):
        build_learner(make_settings("vanilla", {"estimator": "gpomdp"}), DMP_2D, seed=0,
                      duration_sigma0=0.1)  # fmt: skip
    for name, cls in SETTINGS.items():  # every learner's defaults build a learner
        assert build_learner(cls(), DMP_2D, seed=0).n_params >= DMP_2D.n_params, name


def test_config_round_trips_and_fingerprints_every_learner_setting():
    cfg = LearnSwingConfig(learner=make_settings("power", {"n_best": 4}))
    again = LearnSwingConfig.from_json(json.loads(json.dumps(cfg.to_json())))
    assert again == cfg and again.learner == cfg.learner
    with pytest.raises(ConfigError, match="name their learner"):
        settings_from_json({"batch_size": 3})
    base = LearnSwingConfig().fingerprint_values("x")
    assert base["learner"]["name"] == "enac" and set(asdict(ENACSettings())) < set(base["learner"])
    changed = LearnSwingConfig(learner=ENACSettings(ess_floor=3.0)).fingerprint_values("x")
    assert changed != base
    assert LearnSwingConfig(episodes=10, progress=False).fingerprint_values("x") == base


def test_episodic_nac_in_the_loop_records_its_critic_and_resumes_bit_for_bit(tmp_path: Path):
    reuse = {"reuse": "importance", "learn_sigma": True, "max_critic_batches": 2, "step_size": 0.3}
    cfg = standin_config(tmp_path / "full", episodes=48, **reuse)
    task, learner, fp = make(cfg)
    full = run_learning(cfg, task, learner, fingerprint=fp)
    assert isinstance(full, RunSummary)
    critics = [h.critic for h in full.history]
    assert all(c is not None and c.ess > 0 for c in critics)
    assert all(h.sigma is not None and len(h.sigma) == 1 for h in full.history)
    assert full.steps.actor_steps == critics[-1].actor_steps > 0  # type: ignore[union-attr]
    assert full.steps.median_ess is not None and full.steps.sigma_last != full.steps.sigma_first
    assert full.steps.median_step_angle_deg is not None and full.steps.step_angles_measured > 0
    assert full.final_distance_m > full.initial_distance_m
    summary = json.loads((tmp_path / "full" / "summary.json").read_text())
    assert summary["steps"]["actor_steps"] == full.steps.actor_steps
    assert [UpdateRecord.from_json(h) for h in summary["history"]] == list(full.history)
    update = json.loads((tmp_path / "full" / "updates" / "update_0001.json").read_text())
    assert len(update["policy_theta"]) == task.n_params + 1  # the weights and the log sigma

    cfg = replace(cfg, out_dir=tmp_path / "resumed")
    task, learner, fp = make(cfg)
    assert isinstance(
        run_learning(cfg, task, learner, fingerprint=fp, stop_after_updates=3), Stopped
    )
    task, learner, fp = make(cfg)
    resumed = run_learning(cfg, task, learner, fingerprint=fp)
    assert isinstance(resumed, RunSummary)
    assert resumed.final_distance_m == full.final_distance_m
    assert resumed.history == full.history


def test_the_batch_critic_in_the_loop_steps_every_update_and_reports_its_angles(tmp_path: Path):
    """The batch critic: a step after every batch, the angle between successive steps measured
    in the exploration's exact Fisher metric, the fixed sigma recorded."""
    cfg = standin_config(tmp_path / "run", episodes=36)
    task, learner, fp = make(cfg)
    summary = run_learning(cfg, task, learner, fingerprint=fp)
    assert isinstance(summary, RunSummary)
    angles = [h.step_angle_deg for h in summary.history]
    assert angles[0] is None and all(a is not None and 0 <= a <= 180 for a in angles[1:])
    assert summary.steps.step_angles_measured == len(angles) - 1
    assert summary.steps.actor_steps == summary.updates
    assert summary.steps.sigma_first == summary.steps.sigma_last == (0.3,)
