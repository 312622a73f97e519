"""CMA-ES checkpoints as data: plain arrays that replay the run bit for bit, never a pickle."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _learn_swing_standin import QuadraticTask, standin_config

from nac_robot.errors import InvalidInputError
from nac_robot.learners.cma_es import CMAES
from nac_robot.storage import config_fingerprint, load_checkpoint, save_checkpoint
from nac_robot.swing.loop import run_learning
from nac_robot.swing.records import RunSummary, Stopped

OPTIMUM = np.array([1.0, -2.0, 0.5, 3.0])


def _returns(params: np.ndarray) -> np.ndarray:
    return -np.sum((np.atleast_2d(params) - OPTIMUM) ** 2, axis=1)


def _learner() -> CMAES:
    return CMAES(np.zeros(OPTIMUM.size), 0.7, batch_size=6, seed=11)


def _through_a_checkpoint(state: dict, path: Path) -> dict:
    """``state`` saved and read back the way the loop does: arrays in the npz, the rest JSON."""
    arrays = {k: v for k, v in state.items() if isinstance(v, np.ndarray)}
    meta = {k: v for k, v in state.items() if not isinstance(v, np.ndarray)}
    save_checkpoint(path, fingerprint="f", arrays=arrays, meta=meta)
    ck = load_checkpoint(path, fingerprint="f")
    return {**ck.meta, **ck.arrays}


def _step(learner: CMAES, clip: bool = False) -> np.ndarray:
    p = learner.ask()
    if clip:  # tell other solutions than the asked ones
        p = p._replace(params=np.clip(p.params, -1.0, 1.0))
    learner.tell(p, _returns(p.params))
    return p.params


def test_a_checkpointed_state_is_plain_data_and_resumes_bit_for_bit(tmp_path):
    full = _learner()
    asked = [_step(full, clip=u % 3 == 1) for u in range(10)]
    part = _learner()
    for u in range(4):
        _step(part, clip=u % 3 == 1)
    state = part.state_dict()
    assert all(
        isinstance(v, np.ndarray) and v.dtype.kind in "fb" or isinstance(v, int | float | str)
        for v in state.values()
    ), {k: type(v) for k, v in state.items()}
    resumed = _learner()
    resumed.load_state_dict(_through_a_checkpoint(state, tmp_path / "ck.npz"))
    assert resumed.update == 4 and resumed.sigma == part.sigma
    np.testing.assert_array_equal(resumed.mean(), part.mean())
    for u in range(4, 10):
        np.testing.assert_array_equal(_step(resumed, clip=u % 3 == 1), asked[u])
    np.testing.assert_array_equal(resumed.mean(), full.mean())
    assert resumed.sigma == full.sigma


def test_only_the_asked_generation_is_told():
    a = _learner()
    _step(a)
    proposal = a.ask()
    b = _learner()
    b.load_state_dict(a.state_dict())  # b was not asked for this generation
    with pytest.raises(InvalidInputError, match="call ask first"):
        b.tell(proposal, _returns(proposal.params))
    a.tell(proposal, _returns(proposal.params))
    b.ask()
    b.tell(proposal, _returns(proposal.params))
    np.testing.assert_array_equal(b.mean(), a.mean())


def test_a_pickle_another_start_or_torn_arrays_are_refused():
    learner = _learner()
    _step(learner)
    state = learner.state_dict()
    with pytest.raises(InvalidInputError, match="pickled strategy, which is never loaded"):
        _learner().load_state_dict({**state, "es_pickle": np.zeros(8, dtype=np.uint8)})
    with pytest.raises(InvalidInputError, match="another initial mean"):
        _learner().load_state_dict({**state, "theta0": np.ones(OPTIMUM.size)})
    with pytest.raises(InvalidInputError, match=r"must hold told_params \(1, 6, 4\)"):
        _learner().load_state_dict({**state, "told_fitness": np.zeros((2, 6))})
    with pytest.raises(InvalidInputError, match="sigma0"):
        CMAES(np.zeros(OPTIMUM.size), 0.5, batch_size=6, seed=11).load_state_dict(state)
    mine = _learner()
    mine.ask(np.random.default_rng(0))
    with pytest.raises(InvalidInputError, match="caller's generator"):
        mine.state_dict()


def test_cma_es_in_the_loop_stops_and_resumes_bit_for_bit(tmp_path):
    def make(out: Path) -> tuple:
        cfg = standin_config(out, episodes=36, batch_size=6)
        task = QuadraticTask()
        learner = CMAES(task.initial_params(), 0.3, batch_size=6, seed=cfg.seed)
        return cfg, task, learner, config_fingerprint(cfg.fingerprint_values("cma"))

    cfg, task, learner, fp = make(tmp_path / "full")
    full = run_learning(cfg, task, learner, fingerprint=fp)
    cfg, task, learner, fp = make(tmp_path / "resumed")
    assert isinstance(
        run_learning(cfg, task, learner, fingerprint=fp, stop_after_updates=2), Stopped
    )
    cfg, task, learner, fp = make(tmp_path / "resumed")
    resumed = run_learning(cfg, task, learner, fingerprint=fp)
    assert isinstance(full, RunSummary) and isinstance(resumed, RunSummary)
    assert repr(resumed.history) == repr(full.history)  # exact floats; NaN where CMA-ES has none
    assert resumed.final_distance_m == full.final_distance_m
