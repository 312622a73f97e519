"""The batch simulator: native rollout equals a plain mj_step loop bit for bit, determinism, the
ball-only flight model lands where the full model lands, the free flight starts from the same
launch, invalid episodes are flagged without crashing the batch, input validation, recording and
JSON records."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.tball import SwingOutcome, TBallSimulator, closest_approach, world
from nac_robot.tball import constants as C
from nac_robot.tball.scripted import ABOVE_AIM, HIT_AIM, SCRIPTED_TRACKING, min_jerk_swing
from nac_robot.tball.stepping import python_rollout, shared_state_indices


@pytest.fixture(scope="module")
def sim() -> TBallSimulator:
    s = TBallSimulator(n_threads=2, tracking=SCRIPTED_TRACKING)
    yield s
    s.close()


@pytest.fixture(scope="module")
def batch_inputs():
    """Three different episodes on one grid: a hit, a perturbed hit, a swing over the ball."""
    t, q_hit, qd_hit = min_jerk_swing(0.3, HIT_AIM)
    _, q_hi, qd_hi = min_jerk_swing(0.3, ABOVE_AIM)
    _, q_mis, qd_mis = min_jerk_swing(0.3, (0.13, 0.22, 0.0, 0.05))
    return t, np.stack([q_hit, q_mis, q_hi]), np.stack([qd_hit, qd_mis, qd_hi])


def _same(a: SwingOutcome, b: SwingOutcome) -> bool:
    return json.dumps(a.to_dict()) == json.dumps(b.to_dict())


def test_native_rollout_equals_a_plain_mj_step_loop_bit_for_bit(sim, batch_inputs):
    t, q, qd = batch_inputs
    n = int(np.ceil((t[-1] + sim.post_swing_s) / sim.dt))
    ctrl, _ = sim.control_sequence(t, q, qd, n)
    init = sim.initial_states(q[:, 0])
    native, sens_native, _ = sim._rollout(sim.model, sim._datas, init, ctrl, "rollout")
    loop, sens_loop = python_rollout(sim.model, mujoco.MjData(sim.model), init, ctrl)
    assert np.array_equal(native, loop) and np.array_equal(sens_native, sens_loop)
    # and the whole outcome pipeline, both backends
    a = sim.simulate(t, q, qd)
    b = sim.simulate(t, q, qd, backend="python")
    assert all(_same(x, y) for x, y in zip(a.outcomes, b.outcomes, strict=True))
    assert a.outcomes[0].hit and not a.outcomes[2].hit


def test_deterministic_across_calls_threads_and_batch_splits(sim, batch_inputs):
    t, q, qd = batch_inputs
    ref = sim.simulate(t, q, qd).outcomes
    again = sim.simulate(t, q, qd).outcomes
    with TBallSimulator(n_threads=1, max_batch=2, tracking=SCRIPTED_TRACKING) as one:
        split = one.simulate(t, q, qd).outcomes
    alone = [sim.simulate(t, q[b], qd[b]).outcomes[0] for b in range(3)]
    for outs in (again, split, alone):
        assert all(_same(x, y) for x, y in zip(ref, outs, strict=True))


def test_ball_only_flight_lands_where_the_full_model_lands(batch_inputs):
    t, q, qd = batch_inputs
    with (
        TBallSimulator(n_threads=2, flight="mujoco", tracking=SCRIPTED_TRACKING) as fast,
        TBallSimulator(n_threads=2, flight="full", tracking=SCRIPTED_TRACKING) as full,
    ):
        a, b = fast.simulate(t, q[:2], qd[:2]), full.simulate(t, q[:2], qd[:2])
    for x, y in zip(a.outcomes, b.outcomes, strict=True):
        assert x.hit and x.landed and y.landed and x.distance_m > 3.0
        gap = np.linalg.norm(np.array(x.landing_point_m) - np.array(y.landing_point_m))
        assert gap < 0.01, gap  # within 1 cm
        assert x.launch_speed_mps == y.launch_speed_mps  # same swing phase, bit for bit
        assert abs(x.flight_time_s - y.flight_time_s) < 1e-3


def test_the_flights_share_the_swing_and_the_launch(batch_inputs):
    """The three flights of a hit start from the same launch (the swing phase is the same full
    model); MuJoCo's fluid model and the baseball aerodynamics then land a few per cent apart."""
    t, q, qd = batch_inputs
    out = {}
    for flight in ("ode", "mujoco", "full"):
        with TBallSimulator(n_threads=2, flight=flight, tracking=SCRIPTED_TRACKING) as s:
            out[flight] = s.simulate(t, q[:2], qd[:2]).outcomes
    for ode, muj, full in zip(out["ode"], out["mujoco"], out["full"], strict=True):
        assert (ode.flight_model, muj.flight_model, full.flight_model) == (
            "ode", "mujoco_ball_only", "mujoco_full",
        )  # fmt: skip
        for field in ("launch_time_s", "launch_position_m", "launch_velocity_mps",
                      "launch_spin_radps", "peak_sweet_spot_speed_mps"):  # fmt: skip
            assert getattr(ode, field) == getattr(muj, field) == getattr(full, field)
        assert ode.carry_m == pytest.approx(muj.carry_m, rel=0.05)
        assert np.linalg.norm(ode.launch_spin_radps) > 10.0  # a hit ball spins
        # the ODE's spin decays slowly: most of it is left at the landing
        assert (
            0.5
            < np.linalg.norm(ode.landing_spin_radps) / np.linalg.norm(ode.launch_spin_radps)
            < 1.0
        )


@pytest.mark.parametrize(
    ("qd_bad", "warning"), [(1e6, ("unstable", "diverged")), (1e12, ("BADCTRL",))]
)
def test_unstable_episode_is_flagged_and_does_not_spoil_the_batch(batch_inputs, qd_bad, warning):
    t, q, qd = batch_inputs
    # a model without torque limits, where an absurd velocity target blows the arm up
    model = world.build_model()
    model.jnt_actfrclimited[:] = 0
    model.actuator_forcelimited[:] = 0
    with TBallSimulator(model, n_threads=2, tracking=SCRIPTED_TRACKING) as wild:
        bad_qd = qd.copy()
        bad_qd[1] = qd_bad
        out = wild.simulate(t, q, bad_qd).outcomes
        ref = [wild.simulate(t, q[b], qd[b]).outcomes[0] for b in (0, 2)]
    assert not out[1].valid, out[1].warnings
    assert any(word in w for w in out[1].warnings for word in warning), out[1].warnings
    assert np.isnan(out[1].distance_m)
    assert out[0].valid and out[2].valid
    assert _same(out[0], ref[0]) and _same(out[2], ref[1])
    json.dumps(out[1].to_dict(), allow_nan=False)


def test_recording(sim, batch_inputs):
    t, q, qd = batch_inputs
    rec = sim.simulate(t, q, qd, record_every=20)
    n = rec.time_s.shape[0]
    assert rec.qpos.shape == (3, n, sim.model.nq)
    assert rec.q_arm_rad.shape == rec.q_des_rad.shape == (3, n, 7)
    assert rec.time_s[0] == 0.0 and np.allclose(np.diff(rec.time_s), 20 * sim.dt)
    np.testing.assert_array_equal(rec.q_arm_rad[:, 0], q[:, 0])  # starts at the first target
    np.testing.assert_allclose(rec.q_des_rad[:, -1], q[:, -1])  # holds the last target
    # the hit's recorded ball path is its free flight from the launch to its landing point; the
    # untouched ball has none
    o = rec.outcomes[0]
    assert rec.ball_time_s[0][0] == pytest.approx(o.launch_time_s)
    np.testing.assert_allclose(rec.ball_pos_m[0][0], o.launch_position_m)
    np.testing.assert_array_equal(rec.ball_pos_m[0][-1], o.landing_point_m)
    assert rec.ball_time_s[0][-1] == pytest.approx(o.launch_time_s + o.flight_time_s)
    assert rec.ball_pos_m[2].shape == (0, 3)
    # the swing-phase frames show MuJoCo's ball up to the launch, the free flight's after it
    bq = sim.model.joint(C.BALL_JOINT).qposadr[0]
    after = rec.time_s > o.launch_time_s
    assert after.any() and not after.all()
    ball = rec.qpos[0][:, bq : bq + 3]
    with TBallSimulator(n_threads=2, flight="mujoco", tracking=SCRIPTED_TRACKING) as muj:
        muj_rec = muj.simulate(t, q, qd, record_every=20)
    np.testing.assert_array_equal(muj_rec.qpos[0][~after], rec.qpos[0][~after])
    np.testing.assert_array_equal(muj_rec.qpos[2], rec.qpos[2])  # the miss: MuJoCo's ball
    gap = np.linalg.norm(muj_rec.qpos[0][after, bq : bq + 3] - ball[after], axis=1)
    assert 0.0 < gap.max() < 0.05  # two models of the air, 0.1 s after the launch
    step = np.linalg.norm(np.diff(ball[after], axis=0), axis=1)
    assert np.all(step < 1.0)  # a continuous path (20 physics steps apart: < 1 m at any speed)
    # recording does not change outcomes
    plain = sim.simulate(t, q, qd)
    assert all(_same(x, y) for x, y in zip(rec.outcomes, plain.outcomes, strict=True))


def test_outcome_record_is_json_ready(sim, batch_inputs):
    t, q, qd = batch_inputs
    for o in sim.simulate(t, q, qd).outcomes:
        d = o.to_dict()
        assert set(d) == set(SwingOutcome._fields)
        json.dumps(d, allow_nan=False)
    miss = sim.simulate(t, q[2], qd[2]).outcomes[0].to_dict()
    assert miss["launch_speed_mps"] is None and miss["landing_point_m"] == [None] * 3


@pytest.mark.parametrize(
    ("t", "q", "qd", "match"),
    [
        (np.array([0.0]), np.zeros((1, 7)), None, "at least 2 samples"),
        (np.linspace(0, 1, 5), np.zeros((5, 6)), None, r"shape \(B, T, 7\)"),
        (np.linspace(0, 1, 5), np.zeros((4, 7)), None, "T = len"),
        (np.array([0.0, 0.5, 0.5]), np.zeros((3, 7)), None, "strictly increasing"),
        (np.array([0.0, np.nan]), np.zeros((2, 7)), None, "NaN"),
        (np.linspace(0, 1, 3), np.full((3, 7), np.nan), None, "NaN"),
        (np.linspace(0, 1, 3), np.full((3, 7), 3.0), None, "outside its limits"),
        (np.linspace(0, 1, 3), np.zeros((3, 7)), np.zeros((3, 6)), "shape of q"),
        (np.linspace(0, 1, 3), np.zeros((3, 7)), np.full((3, 7), np.inf), "NaN or inf"),
        (np.linspace(-1, 1, 3), np.zeros((3, 7)), None, "t >= 0"),
        (np.linspace(0, 10, 3), np.zeros((3, 7)), None, "time limit"),
    ],
)
def test_bad_inputs_raise_invalid_input_error(sim, t, q, qd, match):
    with pytest.raises(InvalidInputError, match=match):
        sim.simulate(t, q, qd)


def test_bad_simulator_options_raise_invalid_input_error():
    with pytest.raises(InvalidInputError, match="flight must be one of"):
        TBallSimulator(flight="bullet")
    with pytest.raises(InvalidInputError, match="n_threads"):
        TBallSimulator(n_threads=0)


def test_targets_out_of_limits_name_the_joint(sim):
    q = np.repeat(np.array(C.READY_POSE_RAD)[None], 3, axis=0)
    q[1, 3] = C.JOINT_UPPER_RAD[3] + 0.1
    with pytest.raises(InvalidInputError, match="arm/elbow"):
        sim.simulate(np.linspace(0, 1, 3), q)


def test_flight_hand_over_copies_the_ball_and_the_tee_by_joint_name(sim):
    full, flight = sim.model, sim.flight_model
    src, dst = shared_state_indices(full, flight)
    rng = np.random.default_rng(0)
    state = rng.normal(size=mujoco.mj_stateSize(full, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    fstate = np.zeros(mujoco.mj_stateSize(flight, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    fstate[dst] = state[src]
    assert fstate[0] == state[0]  # time
    assert len(set(dst.tolist())) == fstate.size  # every entry of the flight state is set
    for name in (C.BALL_JOINT, *C.TEE_JOINTS):
        a, b = full.joint(name), flight.joint(name)
        n = 7 if name == C.BALL_JOINT else 1
        m = 6 if name == C.BALL_JOINT else 1
        qa, qb = 1 + a.qposadr[0], 1 + b.qposadr[0]
        va, vb = 1 + full.nq + a.dofadr[0], 1 + flight.nq + b.dofadr[0]
        np.testing.assert_array_equal(fstate[qb : qb + n], state[qa : qa + n])
        np.testing.assert_array_equal(fstate[vb : vb + m], state[va : va + m])


def test_closest_approach_of_a_miss_is_mujocos_ball_to_bat_distance(sim, batch_inputs):
    """A swing over the ball: the closest gap between the ball and the bat's barrel and taper
    that the task's reward shapes a miss with is, frame for frame, what MuJoCo's own collision
    distance between those geoms gives (``mj_geomDistance``); a hit is 0."""
    t, q, qd = batch_inputs
    batch = sim.simulate(t, q, qd, record_every=4)
    assert batch.outcomes[0].hit and not batch.outcomes[2].hit
    gaps = closest_approach(sim.model, batch)
    assert gaps[0] == 0.0
    m, d = sim.model, mujoco.MjData(sim.model)
    ball = m.geom(C.BALL_GEOM).id
    caps = [m.geom(C.BAT_PREFIX + g).id for g in ("taper", "barrel")]
    fromto = np.zeros(6)
    nearest = np.inf
    for qpos in batch.qpos[2]:
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        for g in caps:
            nearest = min(nearest, mujoco.mj_geomDistance(m, d, ball, g, 1.0, fromto))
    assert 0.0 < nearest < 0.5
    assert gaps[2] == pytest.approx(nearest, abs=1e-9)
