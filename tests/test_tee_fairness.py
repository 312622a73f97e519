"""The tee never makes a hit longer, and a touch of it after the ball's first contact does not
change the flight: swings that strike the tee first fly no farther than the same swings with the
tee out of the robot's way (a dribble of under 2 m may be flicked on by the sprung tube, but stays
a dribble); swings that clip it only after the first contact began carry within 1 % of the same
swings without it; and no hit leaves the tee faster than a ball with nothing under it.

The swing set: low scripted swings whose barrel passes through the tee post around impact (a
grid of min-jerk swings below the level hit) and two swings learned by PoWER (``nac-robot
compare``, seeds 0 and 1, each run's best mean policy; ``tests/data/learned_tee_strike_swings.npz``)
on an earlier rigid tee post; in this world their bats clip the cup after the first contact.
All are servo targets aimed for the drives' PD law, and simulated with it (``SCRIPTED_TRACKING``).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from nac_robot.tball import world
from nac_robot.tball.impact_stepping import step_model
from nac_robot.tball.probes import DRIBBLE_M
from nac_robot.tball.scripted import SCRIPTED_TRACKING, low_swing_batches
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
        with TBallSimulator(model, n_threads=2, tracking=SCRIPTED_TRACKING) as sim:
            res[name] = [o for t, q, qd in _batches() for o in sim.simulate(t, q, qd).outcomes]
    return res["tee"], res["free"]


def test_a_tee_strike_never_lengthens_the_flight(with_and_without_tee):
    """A swing whose bat touches the tee before it meets the ball (or props on it while the ball
    is on the bat) flies no farther than the same swing with the tee out of the robot's way
    (measured: 3-53 % shorter)."""
    tee, free = with_and_without_tee
    strikes = [(a, b) for a, b in zip(tee, free, strict=True) if a.hit and a.tee_strike]
    assert len(strikes) >= 6  # the low scripted swings strike the tee first
    assert not any(b.robot_tee_contact for b in free)
    hits = [(a, b) for a, b in strikes if b.distance_m >= DRIBBLE_M]
    assert len(hits) >= 5
    for a, b in strikes:
        assert a.valid and b.valid and b.hit
    for a, b in hits:
        assert a.distance_m <= b.distance_m + 0.01 * abs(b.distance_m), (a, b)
        assert a.launch_speed_mps <= 1.01 * b.launch_speed_mps
    # a bat that grazes the ball's top and strikes the tube lets the sprung tube flick the ball
    # off; such a dribble stays a dribble
    for a, b in strikes:
        if b.distance_m < DRIBBLE_M:
            assert a.distance_m < DRIBBLE_M, (a, b)


def test_a_touch_of_the_tee_after_the_first_contact_changes_the_carry_by_under_1_percent(
    with_and_without_tee,
):
    """The follow-through clipping the cup (the bat's lower edge, 1.5-3 cm below the ball's
    centre for a fly ball) after the ball's first contact began is no strike: with and without
    robot-tee collisions the carries agree within 1 % (measured: 0-0.4 %); a push on the tee
    harder than TEE_PROP_IMPULSE_NS while the ball is on the bat is a strike (measured: the one
    such swing, 0.30 N s, loses 2.8 %)."""
    tee, free = with_and_without_tee
    late = [
        (a, b)
        for a, b in zip(tee, free, strict=True)
        if a.hit and a.tee_touch_after_contact and not a.tee_strike
    ]
    assert len(late) >= 15
    for a, b in late:
        assert a.valid and b.valid and b.hit
        assert abs(a.carry_m - b.carry_m) <= 0.01 * b.carry_m, (a, b)


def _first_contact_states(model, t, q, qd):
    """For each swing: the state two steps before the first bat-ball contact and the controls
    from there on (None for a miss)."""
    sim = TBallSimulator(model, n_threads=1, tracking=SCRIPTED_TRACKING)
    n = int(np.ceil((t[-1] + sim.post_swing_s) / sim.dt))
    ctrl, _ = sim.control_sequence(t, q, qd, n)
    init = sim.initial_states(q[:, 0])
    st, sens, _w, _i = step_model(model, init, ctrl)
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
                st, _sd, _w, _i = step_model(m, state[None], ctrl[None, :n_after])
                v.append(st[0, -1, bv : bv + 3])
            assert np.linalg.norm(v[0]) <= 1.01 * np.linalg.norm(v[1])
            n_hits += 1
    assert n_hits >= 20
