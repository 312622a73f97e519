"""The tee never makes a hit longer: swings that strike it fly no farther than the same swings with
the tee out of the robot's way (a dribble of under 2 m may be flicked on by the sprung tube, but
stays a dribble), and no hit leaves the tee faster than a ball with nothing under it.

The swing set: low scripted swings whose barrel passes through the tee post during impact (a grid
of min-jerk swings below the level hit) and two swings learned by PoWER (``nac-robot compare``,
seeds 0 and 1, each run's best mean policy; ``tests/data/learned_tee_strike_swings.npz``) on a
rigid tee post, which struck the post during impact.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from mujoco import rollout

from nac_robot.tball import world
from nac_robot.tball.probes import DRIBBLE_M
from nac_robot.tball.scripted import low_swing_batches
from nac_robot.tball.simulator import TBallSimulator

DATA = Path(__file__).parent / "data" / "learned_tee_strike_swings.npz"
STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


def _batches():
    """(t, q, qd) batches: the learned swings, then the scripted low ones grouped by duration."""
    z = np.load(DATA)
    return [(z["t_s"], z["q_rad"], z["qd_radps"]), *low_swing_batches()]


@pytest.fixture(scope="module")
def with_and_without_tee():
    """Outcomes of every swing with the tee and with robot-tee collisions disabled."""
    res = {}
    for name, model in (
        ("tee", world.build_model()),
        ("free", world.build_model(robot_tee_collisions=False)),
    ):
        with TBallSimulator(model, n_threads=2) as sim:
            res[name] = [o for t, q, qd in _batches() for o in sim.simulate(t, q, qd).outcomes]
    return res["tee"], res["free"]


def test_a_tee_strike_never_lengthens_the_flight(with_and_without_tee):
    tee, free = with_and_without_tee
    strikes = [(a, b) for a, b in zip(tee, free, strict=True) if a.hit and a.tee_strike]
    assert len(strikes) >= 20  # the set does strike the tee, mostly
    assert not any(b.robot_tee_contact for b in free)
    hits = [(a, b) for a, b in strikes if b.distance_m >= DRIBBLE_M]
    assert len(hits) >= 15
    for a, b in strikes:
        assert a.valid and b.valid and b.hit
    for a, b in hits:
        assert a.distance_m <= b.distance_m + 0.01 * abs(b.distance_m), (a, b)
        assert a.launch_speed_mps <= 1.01 * b.launch_speed_mps
    # a bat that grazes the ball's top and strikes the tube lets the sprung tube flick the ball
    # off (measured: 1.0 m instead of 0.3 m); such a dribble stays a dribble
    for a, b in strikes:
        if b.distance_m < DRIBBLE_M:
            assert a.distance_m < DRIBBLE_M, (a, b)
    # the two learned swings: they strike the tee and lose distance by it
    for a, b in zip(tee[:2], free[:2], strict=True):
        assert a.tee_strike and a.distance_m > 50.0
        assert a.distance_m < b.distance_m


def _first_contact_states(model, t, q, qd):
    """For each swing: the state two steps before the first bat-ball contact and the controls
    from there on (None for a miss)."""
    sim = TBallSimulator(model, n_threads=1)
    n = int(np.ceil((t[-1] + sim.post_swing_s) / sim.dt))
    ctrl, _ = sim.control_sequence(t, q, qd, n)
    init = sim.initial_states(q[:, 0])
    d = mujoco.MjData(model)
    st, sens = rollout.rollout(model, d, init, ctrl, initial_warmstart=np.zeros((len(q), model.nv)))
    s_bat = int(model.sensor("contact_ball_bat").adr[0])
    out = []
    for b in range(len(q)):
        k = np.nonzero(sens[b, :, s_bat] > 0)[0]
        out.append(None if k.size == 0 or k[0] < 2 else (st[b, k[0] - 2], ctrl[b, k[0] - 1 :]))
    return out


def test_no_hit_leaves_the_tee_faster_than_a_ball_with_nothing_under_it():
    """From just before the bat meets the ball, the same swing goes on with the tee (cup, tube,
    base) and with no tee at all (the ball in the air): the tee takes speed, never adds it. (It
    does carry a ball that the bat drives down into the cup, as a real tee does: such a ball
    leaves less steeply downwards than one with nothing under it.)"""
    model = world.build_model()
    bare = world.build_model()
    ids = world.tee_geom_ids(bare)
    bare.geom_contype[ids] = 0
    bare.geom_conaffinity[ids] = 0
    bv = 1 + model.nq + model.joint("ball_free").dofadr[0]
    n_after = int(0.03 / model.opt.timestep)  # 30 ms: the ball has left bat and tee
    n_hits = 0
    for t, q, qd in _batches():
        for start in _first_contact_states(model, t, q, qd):
            if start is None:
                continue
            state, ctrl = start
            v = []
            for m in (model, bare):
                st, _ = rollout.rollout(
                    m, mujoco.MjData(m), state[None], ctrl[None, :n_after],
                    initial_warmstart=np.zeros((1, m.nv)),
                )  # fmt: skip
                v.append(st[0, -1, bv : bv + 3])
            assert np.linalg.norm(v[0]) <= 1.01 * np.linalg.norm(v[1])
            n_hits += 1
    assert n_hits >= 20
