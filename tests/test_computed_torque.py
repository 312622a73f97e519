"""Computed-torque tracking: the arm's inverse dynamics against its forward dynamics, and the
tracking of the imitated swing and of exploration episodes in the world."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.policies import primitive_exploration
from nac_robot.primitives import DMP, fit_primitive
from nac_robot.swing.imitation import ImitationConfig, sweet_spot_path
from nac_robot.swing.kinetic_chain import default_demonstration
from nac_robot.swing.plan_torques import plan_torques
from nac_robot.swing.reward import SwingRewardWeights
from nac_robot.swing.task import TBallSwingTask
from nac_robot.tball import constants as C
from nac_robot.tball.inverse_dynamics import ArmInverseDynamics
from nac_robot.tball.outcome import tracking_rms_rad
from nac_robot.tball.simulator import TBallSimulator
from nac_robot.tball.world import build_model
from tests._exploration_swings import SWINGS, exploration_targets
from tests._imitation_plan import plan_ik


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model()


@pytest.fixture(scope="module")
def imitated(model):
    """The default imitation's primitive rollout ``(t, q, qd)``."""
    ik = plan_ik(model, default_demonstration())
    fit = fit_primitive(ik.t_s, ik.q_rad, ImitationConfig().n_basis, dt_s=0.002)
    return fit.t_s, fit.q_rad[None], fit.qd_radps[None]


def _arm_indices(m: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    joints = [m.joint(n) for n in C.ARM_JOINTS]
    return np.array([j.qposadr[0] for j in joints]), np.array([j.dofadr[0] for j in joints])


def test_inverse_dynamics_inverts_the_forward_dynamics(model) -> None:
    """Applying the inverse-dynamics torques to the arm (no actuators: no gravity compensation
    either) gives back the accelerations they were computed for."""
    inverse = ArmInverseDynamics(model)
    rng = np.random.default_rng(3)
    q = rng.uniform(0.5 * C.JOINT_LOWER_RAD, 0.5 * C.JOINT_UPPER_RAD, (6, 7))
    qd, qdd = rng.normal(0.0, 3.0, (6, 7)), rng.normal(0.0, 50.0, (6, 7))
    torques = inverse(q, qd, qdd)
    free = inverse.model.__copy__()
    free.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
    data = mujoco.MjData(free)
    qadr, dadr = _arm_indices(free)
    for k in range(q.shape[0]):
        data.qpos[:] = free.qpos0
        data.qpos[qadr] = q[k]
        data.qvel[:] = 0.0
        data.qvel[dadr] = qd[k]
        data.qfrc_applied[:] = 0.0
        data.qfrc_applied[dadr] = torques.torque_nm[k]
        mujoco.mj_forward(free, data)
        np.testing.assert_allclose(data.qacc[dadr], qdd[k], atol=1e-8)
    # batches keep their shape and equal one-by-one evaluation
    batch = inverse(q.reshape(2, 3, 7), qd.reshape(2, 3, 7), qdd.reshape(2, 3, 7))
    np.testing.assert_array_equal(batch.torque_nm.reshape(6, 7), torques.torque_nm)


def test_a_pose_held_at_rest_needs_no_feed_forward(model) -> None:
    """Gravity is compensated by the actuators (``actuatorgravcomp``): at rest the feed-forward
    is zero, so a held target (the dm_env environment's action) is tracked by the PD law alone."""
    rng = np.random.default_rng(4)
    q = rng.uniform(0.5 * C.JOINT_LOWER_RAD, 0.5 * C.JOINT_UPPER_RAD, (5, 7))
    torques = ArmInverseDynamics(model)(q, np.zeros_like(q), np.zeros_like(q))
    assert np.abs(torques.gravity_nm).max() > 1.0  # gravity is there, and compensated
    np.testing.assert_allclose(torques.feedforward_nm, 0.0, atol=1e-9)


def test_bad_paths_are_refused(model) -> None:
    inverse = ArmInverseDynamics(model)
    with pytest.raises(InvalidInputError, match="one shape"):
        inverse(np.zeros((3, 7)), np.zeros((3, 7)), np.zeros((2, 7)))
    with pytest.raises(InvalidInputError, match="NaN or inf"):
        inverse(np.full((1, 7), np.nan), np.zeros((1, 7)), np.zeros((1, 7)))
    with pytest.raises(InvalidInputError, match="tracking must be one of"):
        TBallSimulator(model, n_threads=1, tracking="pid")


def _lag(model, targets, tracking: str, contacts: bool = True) -> tuple[np.ndarray, object]:
    m = model.__copy__()
    if not contacts:
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    with TBallSimulator(m, n_threads=1, tracking=tracking) as sim:
        batch = sim.simulate(*targets, record_every=4)
    return batch.q_des_rad - batch.q_arm_rad, batch


def test_the_arm_follows_the_imitated_plan_without_the_ball(model, imitated) -> None:
    """With nothing to hit, computed torque follows the whole swing to 5 mrad RMS on every joint;
    the PD law alone, the same gains, trails it by more than 0.05 rad on the wrist."""
    lag, _ = _lag(model, imitated, "computed_torque", contacts=False)
    rms = np.sqrt(np.mean(lag[0] ** 2, axis=0))
    assert rms.max() < 0.005, rms
    pd_lag, _ = _lag(model, imitated, "pd", contacts=False)
    pd_rms = np.sqrt(np.mean(pd_lag[0] ** 2, axis=0))
    assert pd_rms.max() > 0.05 and pd_rms.max() > 10 * rms.max(), (rms, pd_rms)


def test_the_imitated_swing_is_tracked_to_contact_and_hits(model, imitated) -> None:
    """Up to the first contact every joint is within 0.02 rad RMS of the plan, the sweet spot
    within 1 cm of the planned one; the ball flies fair at least 40 m without a tee strike."""
    lag, batch = _lag(model, imitated, "computed_torque")
    o = batch.outcomes[0]
    assert o.valid and o.hit and o.fair and not o.tee_strike, o
    assert o.distance_m >= 40.0, o.distance_m
    rms, after = tracking_rms_rad(batch, 0)
    assert rms.max() < 0.02, rms
    # the split is at the first contact's start: the launch less the contact's duration
    before = batch.time_s < o.launch_time_s - o.contact_duration_s
    np.testing.assert_allclose(rms, np.sqrt(np.mean(lag[0][before] ** 2, axis=0)), rtol=1e-12)
    np.testing.assert_allclose(after, np.sqrt(np.mean(lag[0][~before] ** 2, axis=0)), rtol=1e-12)
    k = int(np.count_nonzero(before)) - 1
    executed = sweet_spot_path(model, batch.qpos[0][k : k + 1])
    planned = sweet_spot_path(model, batch.q_des_rad[0][k : k + 1])
    assert np.linalg.norm(executed - planned) < 0.01


def _to_contact(sim, t, q, qd):
    """Per episode: the worst joint's RMS tracking error up to the first contact (the whole swing
    for a miss) and the largest ratio of the plan's torques there to the drives' limits."""
    batch = sim.simulate(t, q, qd, record_every=4)
    out = []
    for b, o in enumerate(batch.outcomes):
        rms = tracking_rms_rad(batch, b)[0].max()
        plan = t < min(o.first_contact_s, t[-1])
        ratio = plan_torques(sim.model, t[plan], q[b][plan]).ratio.max()
        out.append((float(rms), float(ratio)))
    return out


def test_perturbed_imitations_are_tracked_to_contact(model) -> None:
    """Random exploration episodes about the imitation, per-step noise of 10 rad/s^2 on the
    accelerations and parameter noise of 0.05 rad on the weights: every one is within 0.02 rad RMS
    of its own plan on every joint up to contact (measured: 0.003-0.010). Their plans ask up to
    1.4x a drive's peak torque for a few milliseconds at the start; the saturation stays brief."""
    dmp = DMP.load(SWINGS / "imitation.npz")
    with TBallSimulator(model, n_threads=2) as sim:
        task = TBallSwingTask(dmp, weights=SwingRewardWeights(), simulator=sim)
        results = []
        for kind, sigma in (("per_step", 10.0), ("parameter", 0.05)):
            p = primitive_exploration(dmp, kind, sigma).perturb(dmp.get_params(), np.arange(6))
            t, q, qd, _ = task.targets(p.params, p.accel_noise)
            results += _to_contact(sim, t, q, qd)
    rms = np.array([r for r, _ in results])
    assert (rms < 0.02).all(), results


def test_the_learners_exploration_asks_more_than_the_drives_give(model) -> None:
    """The exception, reported: learn-swing's exploration (per-step noise of 50 rad/s^2, here
    about the imitation) plans torques beyond the drives' limits in every episode (measured
    2.5-6.8x), so the drives clip the noise and the arm trails such a plan by more than 0.02 rad
    (0.03-0.10)."""
    with TBallSimulator(model, n_threads=2) as sim:
        targets = next(iter(exploration_targets(sim, [1.0], per_batch=4)))
        results = _to_contact(sim, *targets)
    assert all(ratio > 1.5 for _, ratio in results), results
    assert max(r for r, _ in results) > 0.02, results
