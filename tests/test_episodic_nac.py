"""Episodic NAC (Table 2): it learns (quadratic, 1-DOF toy), learns its exploration (sigma
shrinks as the cost converges), its reuse is exact, and it resumes bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from nac_robot.errors import ConfigError, InvalidInputError
from nac_robot.estimators.fisher_ridge import fisher_angle_deg
from nac_robot.estimators.importance import effective_sample_size
from nac_robot.learners import ENACSettings, EpisodicNAC, build_learner
from nac_robot.policies.exploration import GaussianExploration, RolloutStats
from nac_robot.testbeds.motor_toy import MotorToyTask

THETA_STAR = np.array([1.0, -2.0, 0.5, 1.5, -1.0, 0.0])


def quadratic_returns(params: np.ndarray) -> np.ndarray:
    return -np.sum((params - THETA_STAR) ** 2, axis=1)


def _quadratic_learner(seed: int, **kw: object) -> EpisodicNAC:
    ex = GaussianExploration(kind="parameter", n_w=6, sigma0=0.5)
    base = {"batch_size": 6, "step_size": 0.5, "ess_floor": 0.0, "max_critic_batches": 8}
    settings = ENACSettings(**{**base, **kw})  # type: ignore[arg-type]
    return EpisodicNAC(np.zeros(6), ex, settings, seed=seed)


def _drive(learner: EpisodicNAC, episodes: int, returns_of) -> list:
    infos = []
    while learner.update * learner.batch_size < episodes:
        p = learner.ask()
        infos.append(learner.tell(p, returns_of(p)))
    return infos


def _step_angles(learner: EpisodicNAC, episodes: int, returns_of) -> list[float]:
    """The Fisher-metric angle [deg] between each actor step and the previous one."""
    assert learner.exploration is not None
    angles, last = [], None
    while learner.update * learner.batch_size < episodes:
        before = learner.theta
        p = learner.ask()
        learner.tell(p, returns_of(p))
        step = learner.theta - before
        if np.any(step):
            if last is not None:
                angles.append(fisher_angle_deg(step, last, learner.exploration.fisher(before)))
            last = step
    return angles


@pytest.mark.parametrize("reuse", ["importance", "none"])
def test_learns_the_quadratic_and_shrinks_its_sigma(reuse):
    """J = -||theta - theta*||^2 from theta = 0 (J = -8.5): close to the optimum, and the learned
    sigma falls well below its start (exploring costs sigma^2 per parameter at the optimum)."""
    learner = _quadratic_learner(0, reuse=reuse, max_critic_batches=3)
    infos = _drive(learner, 600, lambda p: quadratic_returns(p.params))
    err = float(np.sum((learner.mean() - THETA_STAR) ** 2))
    assert err < 0.05
    assert learner.exploration is not None
    assert learner.exploration.sigmas(learner.theta).sigma[0] < 0.2
    assert sum(i.critic.stepped for i in infos) >= 20


def test_reuse_makes_successive_steps_agree():
    """With importance reuse the critic's estimates overlap in data and the steps point the same
    way (median Fisher angle well below 90 deg); with fresh batches of 6 for 7 unknowns they do
    not."""

    def med_angle(reuse: str) -> float:
        learner = _quadratic_learner(1, reuse=reuse, max_critic_batches=1, step_size=0.05)
        return float(np.median(_step_angles(learner, 120, lambda p: quadratic_returns(p.params))))

    assert med_angle("importance") < 45.0
    assert med_angle("none") > med_angle("importance") + 15.0


def test_ess_reported_is_that_of_the_exact_mixture_weights():
    """Right after the batch is told, the ESS reported is Kong's ESS of the balance-heuristic
    weights of the four batches so far, computed here from each batch's seeds and the policy it
    was drawn under."""
    learner = _quadratic_learner(2, max_critic_batches=1)
    ex = learner.exploration
    assert ex is not None
    drawn: list[tuple[np.ndarray, RolloutStats]] = []
    for _ in range(4):  # four batches, four steps
        theta = learner.theta
        p = learner.ask()
        drawn.append((theta, ex.perturb(theta, p.noise_seeds).stats))
        info = learner.tell(p, quadratic_returns(p.params))
    stats = RolloutStats.concatenate([st for _, st in drawn])
    target = drawn[-1][0]  # the policy the last batch was told at
    num = np.exp(ex.log_prob(target, stats))
    den = np.stack([np.exp(ex.log_prob(th, stats)) for th, _ in drawn], 1)
    w = num / den.mean(axis=1)  # equal batch sizes: the mixture's weights are equal
    assert info.critic is not None
    assert info.critic.ess == pytest.approx(float(w.sum() ** 2 / np.sum(w**2)), rel=1e-9)
    assert info.critic.ess == pytest.approx(effective_sample_size(np.log(w)), rel=1e-9)
    assert 1.0 < info.critic.ess < 24.0


def test_ess_with_a_full_memory_is_that_of_the_batches_it_still_holds():
    """A memory of three batches of 6, twelve batches told, stepping at each: after every tell the
    ESS is that of the balance-heuristic weights of the last three batches alone (the learner
    keeps each batch's likelihoods under each policy instead of recomputing them; the oldest are
    forgotten with their batch), and a learner resumed from the state midway reports the same."""
    learner = _quadratic_learner(5, max_critic_batches=1, memory=18)
    ex = learner.exploration
    assert ex is not None
    drawn: list[tuple[np.ndarray, RolloutStats]] = []
    for update in range(12):
        if update == 6:
            resumed = _quadratic_learner(5, max_critic_batches=1, memory=18)
            resumed.load_state_dict(learner.state_dict())
            learner = resumed
        theta = learner.theta
        p = learner.ask()
        drawn.append((theta, ex.perturb(theta, p.noise_seeds).stats))
        info = learner.tell(p, quadratic_returns(p.params))
        held = drawn[-3:]
        stats = RolloutStats.concatenate([st for _, st in held])
        num = ex.log_prob(theta, stats)
        den = np.stack([ex.log_prob(th, stats) for th, _ in held], 1)
        log_w = -np.log(np.mean(np.exp(den - num[:, None]), axis=1))  # log pi / mixture
        assert info.critic is not None and info.critic.memory_size == stats.c.size
        assert info.critic.ess == pytest.approx(effective_sample_size(log_w), rel=1e-9)


def test_the_critic_waits_until_determined_and_converged():
    """Without reuse, 7 unknowns and batches of 6: no step before the regression is determined
    (ESS >= 7, i.e. two batches), and a step after max_critic_batches at the latest."""
    learner = _quadratic_learner(3, reuse="none", max_critic_batches=4, angle_deg=1.0)
    infos = _drive(learner, 6 * 12, lambda p: quadratic_returns(p.params))
    gaps = np.diff([-1] + [i.update for i in infos if i.critic.stepped])
    assert gaps.min() >= 2 and gaps.max() <= 4
    assert not infos[0].critic.stepped


def test_toy_task_sigma_shrinks_as_the_cost_converges():
    """Fig. 4's 1-DOF task with per-step exploration and learned sigma (Table 2's fixed rate
    alpha = 3, batches of 22): the expected cost comes within 2 % of the best the primitive can
    reach at the initial sigma, and sigma falls below half its start while doing so."""
    task = MotorToyTask()
    dmp = task.dmp()
    settings = ENACSettings(
        accel_sigma_radps2=10.0,
        learn_sigma=True,
        batch_size=22,
        step_size=3.0,
        step_rule="fixed",
        reuse="none",
        max_critic_batches=1,
        ess_floor=0.0,
    )
    learner = build_learner(settings, dmp, seed=0)
    ex = learner.exploration
    assert ex is not None
    j_star = float(task.expected_cost(task.primitive_optimum().theta, 10.0))
    costs, sigmas = [], []

    def returns(p):  # noqa: ANN001, ANN202
        r = dmp.rollout(p.params, p.accel_noise)
        return -task.cost(r.q, r.qd)

    while learner.update * 22 < 880:
        p = learner.ask()
        learner.tell(p, returns(p))
        sig = float(ex.split(learner.theta)[2][0])
        sigmas.append(sig)
        costs.append(float(task.expected_cost(learner.mean(), sig)))
    assert costs[-1] < 1.02 * j_star
    assert sigmas[-1] < 5.0
    # sigma decreases as the cost converges: larger in the first half than in the last quarter
    assert np.mean(sigmas[: len(sigmas) // 2]) > np.mean(sigmas[-len(sigmas) // 4 :])


def test_resumes_bit_for_bit():
    a = _quadratic_learner(4, max_critic_batches=2)
    _drive(a, 60, lambda p: quadratic_returns(p.params))
    b = _quadratic_learner(4, max_critic_batches=2)
    _drive(b, 30, lambda p: quadratic_returns(p.params))
    c = _quadratic_learner(4, max_critic_batches=2)
    c.load_state_dict(b.state_dict())
    _drive(c, 60, lambda p: quadratic_returns(p.params))
    np.testing.assert_array_equal(a.theta, c.theta)
    with pytest.raises(InvalidInputError, match="step_size"):
        _quadratic_learner(4, step_size=0.7).load_state_dict(b.state_dict())


def test_bad_settings():
    with pytest.raises(ConfigError, match="reuse"):
        ENACSettings(reuse="all")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="memory"):
        ENACSettings(batch_size=10, memory=5)
    with pytest.raises(ConfigError, match="forget"):
        ENACSettings(forget=0.0)
    with pytest.raises(ConfigError, match="even batch_size"):
        ENACSettings(mirrored=True, batch_size=7)
    with pytest.raises(ConfigError, match="step_size"):
        ENACSettings(step_size=float("nan"))
