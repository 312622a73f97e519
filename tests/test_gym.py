"""The Gymnasium environments: Gymnasium's own checker, registration, and that they are the swing
learn-swing and the comparison learn on (the same returns, outcomes and physics)."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import AutoresetMode  # noqa: E402

from nac_robot.errors import InvalidInputError  # noqa: E402
from nac_robot.gym import PRIMITIVE_ID, SWING_ID  # noqa: E402
from nac_robot.gym.primitive import (  # noqa: E402
    ACTION_SCALE_RAD,
    DEFAULT_PRIMITIVE,
    TBallPrimitiveEnv,
    TBallPrimitiveVectorEnv,
)
from nac_robot.gym.swing import N_OBSERVATION, OBSERVATION_FIELDS, TBallSwingEnv  # noqa: E402
from nac_robot.primitives import DMP  # noqa: E402
from nac_robot.swing.reward import SwingRewardWeights, acceleration_effort  # noqa: E402
from nac_robot.swing.task import TBallSwingTask  # noqa: E402
from nac_robot.tball import TBallSimulator  # noqa: E402
from tests.test_launch import SWINGS  # noqa: E402


@pytest.fixture(scope="module")
def task() -> TBallSwingTask:
    """learn-swing's task (duration fixed, as the comparison) on the shipped imitation."""
    sim = TBallSimulator(n_threads=1)
    yield TBallSwingTask(DMP.load(DEFAULT_PRIMITIVE), weights=SwingRewardWeights(), simulator=sim)
    sim.close()


@pytest.fixture(scope="module")
def primitive_env() -> TBallPrimitiveEnv:
    env = gym.make(PRIMITIVE_ID)
    yield env
    env.close()


@pytest.fixture(scope="module")
def swing_env() -> TBallSwingEnv:
    env = gym.make(SWING_ID)
    yield env
    env.close()


def _run_swing(env, actions: np.ndarray, seed: int = 0):
    """One episode of the step-based environment: observations, rewards, the last step."""
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for k, a in enumerate(actions):
        obs, r, terminated, truncated, info = env.step(a)
        observations.append(obs)
        rewards.append(r)
        if terminated or truncated:
            assert k == len(actions) - 1, f"ended at step {k} of {len(actions)}"
            return np.array(observations), np.array(rewards), terminated, truncated, info
    raise AssertionError("the episode did not end after the primitive's last step")


def test_the_shipped_primitive_is_the_imitation() -> None:
    """The environments' default start is ``nac-robot imitate``'s primitive, the one the tests'
    learned swings start from (``tests/data/swings``: regenerated with the imitation)."""
    shipped, tests_copy = DMP.load(DEFAULT_PRIMITIVE), DMP.load(SWINGS / "imitation.npz")
    assert shipped.digest() == tests_copy.digest()


@pytest.mark.parametrize("env_id", [SWING_ID, PRIMITIVE_ID])
def test_both_pass_gymnasiums_checker(env_id: str) -> None:
    env = gym.make(env_id)
    try:
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            check_env(env.unwrapped, skip_render_check=True)  # rendering: the EGL test below
        assert not [str(w.message) for w in seen], [str(w.message) for w in seen]
    finally:
        env.close()


def test_the_module_id_form_registers_without_an_import() -> None:
    """Gymnasium >= 1.0 has no plugin entry points: ``module:id`` imports and registers."""
    code = (
        "import gymnasium\n"
        f"e = gymnasium.make('nac_robot.gym:{PRIMITIVE_ID}')\n"
        "print(type(e.unwrapped).__name__, e.action_space.shape)\n"
    )
    env = {**os.environ, "MUJOCO_GL": "disable"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert out.stdout.split() == ["TBallPrimitiveEnv", "(105,)"]


def test_a_zero_action_is_the_imitation_and_actions_move_theta(primitive_env, task) -> None:
    theta0 = task.initial_params()
    expected = task.run(theta0[None], None, record=False)
    obs, _ = primitive_env.reset(seed=0)
    assert primitive_env.observation_space.contains(obs)
    _, r, terminated, truncated, info = primitive_env.step(np.zeros(theta0.size))
    assert terminated and not truncated
    assert r == expected.returns[0]  # bit for bit: the same task
    assert info["distance_m"] == expected.outcomes[0].distance_m > 40.0
    assert info["hit"] and info["fair"] and not info["tee_strike"]
    assert info["reward_terms"] == expected.terms[0].as_dict()
    assert info["outcome"]["launch_speed_mps"] == pytest.approx(info["launch_speed_mps"])
    assert 200.0 < info["backspin_rpm"] < 2000.0  # a lofted drive carries backspin
    # an action moves theta by action_scale_rad per unit; beyond the box it is clipped
    a = np.zeros(theta0.size)
    a[3], a[7] = 0.1, -3.0
    _, _, _, _, info = primitive_env.step(a)
    expect = theta0.copy()
    expect[3] += 0.1 * ACTION_SCALE_RAD
    expect[7] -= ACTION_SCALE_RAD
    np.testing.assert_array_equal(info["params"], expect)
    assert info["action_clipped"]


def test_bad_actions_and_settings_are_one_line_errors(primitive_env, swing_env) -> None:
    with pytest.raises(InvalidInputError, match="105 entries"):
        primitive_env.step(np.zeros(10))
    with pytest.raises(InvalidInputError, match="NaN"):
        primitive_env.step(np.full(105, np.nan))
    with pytest.raises(InvalidInputError, match="action_scale_rad"):
        TBallPrimitiveEnv(action_scale_rad=0.0)
    with pytest.raises(InvalidInputError, match="does not exist"):
        TBallPrimitiveEnv(primitive="/nonexistent/primitive.npz")
    with pytest.raises(InvalidInputError, match="render_mode"):
        TBallSwingEnv(render_mode="human")
    swing_env.reset(seed=0)
    with pytest.raises(InvalidInputError, match="7 finite"):
        swing_env.step(np.zeros(3))


def test_the_vector_env_equals_the_single_env_and_resets_in_the_same_step(task) -> None:
    rng = np.random.default_rng(3)
    actions = 0.04 * rng.standard_normal((3, task.n_params))
    venv = gym.make_vec(PRIMITIVE_ID, num_envs=3, vectorization_mode="vector_entry_point")
    single = TBallPrimitiveEnv()
    try:
        assert isinstance(venv.unwrapped, TBallPrimitiveVectorEnv)
        assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
        obs, _ = venv.reset(seed=1)
        assert obs.shape == (3, 3) and venv.observation_space.contains(obs)
        obs, r, terminated, truncated, infos = venv.step(actions)
        assert terminated.all() and not truncated.any()
        single.reset(seed=1)
        for b in range(3):
            _, rb, _, _, info = single.step(actions[b])
            assert r[b] == rb  # one batch of three equals three episodes, bit for bit
            assert infos["distance_m"][b] == info["distance_m"]
            for key in ("launch_angle_deg", "launch_speed_mps", "hit"):
                v, w = infos["outcome"][key][b], info["outcome"][key]
                assert v == w or (w is None and np.isnan(v)), (key, v, w)  # None: NaN in arrays
        # and the next step starts new episodes at once: the same actions, the same returns
        assert np.array_equal(venv.step(actions)[1], r)
    finally:
        venv.close()
        single.close()


def test_the_step_based_swing_scores_learn_swings_return(swing_env, task) -> None:
    """Zero corrections are the imitation; random ones are learn-swing's per-step exploration
    with noise ``scale * action``: the episode's rewards sum to that swing's return, the last
    step's outcome is its outcome, and the effort is paid step by step."""
    n = task.dmp.n_steps()
    theta0 = task.initial_params()
    observations, rewards, terminated, truncated, info = _run_swing(swing_env, np.zeros((n, 7)))
    expected = task.run(theta0[None], None, record=False)
    assert terminated and not truncated
    assert observations.shape == (n + 1, N_OBSERVATION)
    assert rewards.sum() == pytest.approx(expected.returns[0], abs=1e-9)
    assert info["distance_m"] == expected.outcomes[0].distance_m
    # every step but the last pays its own effort: that of steps 0 .. N-2 of the plan
    plan = task.dmp.rollout()
    weight = task.weights.effort_per_unit
    paid = -weight * acceleration_effort(plan.qdd[:, :-2], task.dmp.dt_s)[0]
    assert rewards[:-1].sum() == pytest.approx(paid, rel=1e-9) and paid < 0
    assert np.all(rewards[:-1] <= 0.0)

    rng = np.random.default_rng(7)
    actions = rng.uniform(-0.5, 0.5, size=(n, 7))
    _, rewards, _, _, info = _run_swing(swing_env, actions)
    noise = swing_env.unwrapped.scale * actions
    expected = task.run(theta0[None], noise[None], record=False)
    assert rewards.sum() == pytest.approx(expected.returns[0], abs=1e-9)
    assert info["outcome"] == expected.outcomes[0].to_dict()
    np.testing.assert_array_equal(info["accel_correction_radps2"], noise)


def test_the_step_based_observations_follow_the_batch_physics(swing_env, task) -> None:
    """The observed arm is the batch simulator's arm before the bat-ball contact (1e-6 rad; only
    the solver's warm starts differ between the two chunkings), the observed plan is the DMP's,
    the phase is time over duration, and the ball is on the tee until the swing reaches it."""
    n = task.dmp.n_steps()
    observations, _, _, _, info = _run_swing(swing_env, np.zeros((n, 7)))
    fields = dict(
        zip([f for f, _ in OBSERVATION_FIELDS], np.cumsum([0] + [s for _, s in OBSERVATION_FIELDS]))
    )
    q_obs = observations[:, fields["arm_qpos_rad"] : fields["arm_qpos_rad"] + 7]
    phase = observations[:, fields["phase"]]
    t_obs = phase * task.dmp.duration_s
    t_s, q, qd, _ = task.targets(task.initial_params()[None], None)
    every = 8
    batch = task.sim.simulate(t_s, q, qd, record_every=every)
    contact = info["outcome"]["launch_time_s"] - info["outcome"]["contact_duration_s"]
    compared = 0
    for k in range(1, n + 1):
        if t_obs[k] >= contact - 0.01:
            break
        j = np.flatnonzero(np.abs(batch.time_s - t_obs[k]) < 1e-9)
        if j.size:
            np.testing.assert_allclose(q_obs[k], batch.q_arm_rad[0, j[0]], atol=1e-6)
            compared += 1
    assert compared > 100
    # the plan's head: observation k holds the DMP's state after k steps (row k of its path),
    # one control step ahead of the arm's
    plan = task.dmp.rollout()
    desired = observations[:, fields["desired_qpos_rad"] : fields["desired_qpos_rad"] + 7]
    np.testing.assert_array_equal(desired, plan.q[0])
    assert phase[0] == phase[1] == 0.0 and phase[-1] > 1.0
    ball = observations[:, fields["ball_position_m"] : fields["ball_position_m"] + 3]
    before = t_obs < contact - 0.01
    assert np.ptp(ball[before], axis=0).max() < 1e-3


def test_a_new_episode_repeats_the_last_under_the_same_seed(swing_env) -> None:
    rng = np.random.default_rng(11)
    actions = rng.uniform(-1, 1, size=(swing_env.unwrapped.n_steps, 7))
    a = _run_swing(swing_env, actions, seed=5)
    b = _run_swing(swing_env, actions, seed=5)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    with pytest.raises(InvalidInputError, match="reset"):
        swing_env.step(np.zeros(7))


def test_rendering_without_a_gl_context_is_a_clear_error() -> None:
    code = (
        "import gymnasium, nac_robot.gym\n"
        "from nac_robot.errors import RenderError\n"
        "try:\n"
        f"    gymnasium.make('{SWING_ID}', render_mode='rgb_array')\n"
        "except RenderError as e:\n"
        "    print(e)\n"
    )
    env = {**os.environ, "MUJOCO_GL": "disable"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert "MUJOCO_GL=disable" in out.stdout and "MUJOCO_GL=egl" in out.stdout, out.stdout


def test_rgb_frames_show_the_swing_headless() -> None:
    """With EGL (software Mesa here) both environments render frames of the world: the
    episodic one at the bat-ball contact, the step-based one at the physics' state; and they
    pass Gymnasium's checker with ``render_mode="rgb_array"``."""
    code = (
        "import numpy as np, gymnasium, nac_robot.gym\n"
        "from gymnasium.utils.env_checker import check_env\n"
        f"for i in ('{PRIMITIVE_ID}', '{SWING_ID}'):\n"
        "    check_env(gymnasium.make(i, render_mode='rgb_array', width=64, height=48).unwrapped)\n"
        f"p = gymnasium.make('{PRIMITIVE_ID}', render_mode='rgb_array', width=160, height=120)\n"
        "p.reset(seed=0); before = p.render(); p.step(np.zeros(105)); hit = p.render()\n"
        f"s = gymnasium.make('{SWING_ID}', render_mode='rgb_array', width=160, height=120)\n"
        "s.reset(seed=0); rest = s.render()\n"
        "for _ in range(300): s.step(np.zeros(7))\n"
        "late = s.render()\n"
        "for f in (before, hit, rest, late):\n"
        "    assert f.shape == (120, 160, 3) and f.dtype == np.uint8\n"
        "d = lambda a, b: float(np.abs(a.astype(int) - b).mean())\n"
        "print(d(hit, before), d(late, rest), float(before.std()))\n"
    )
    env = {**os.environ, "MUJOCO_GL": "egl"}
    run = [sys.executable, "-c", code]
    out = subprocess.run(run, capture_output=True, text=True, env=env, check=False)
    if out.returncode != 0 and "renderer could not start" in out.stderr:
        pytest.skip(f"no EGL on this machine: {out.stderr.strip().splitlines()[-1]}")
    assert out.returncode == 0, out.stderr
    moved_hit, moved_late, contrast = (float(x) for x in out.stdout.split())
    assert contrast > 10.0  # a scene, not a blank frame
    assert moved_hit > 0.5 and moved_late > 0.5  # the arm has moved in both
