"""Fine steps around bat-ball impacts (nac_robot.tball.impact_stepping): they resolve every
contact of a batch of swings, change nothing far from the ball, report each contact's duration and
place on the bat, and the vibration loss at separation is the impulse its formula says."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from nac_robot.tball import constants as C
from nac_robot.tball import world
from nac_robot.tball.impact_stepping import (
    IMPACT_SUBSTEPS,
    _unresolved_contacts,
    impact_stepping,
    separation_impulse,
    wood_bat_restitution,
)
from nac_robot.tball.scripted import ABOVE_AIM, SCRIPTED_TRACKING, min_jerk_swing, varied_swings
from nac_robot.tball.simulator import TBallSimulator

STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


@pytest.fixture(scope="module")
def batch():
    """Scripted swings of many kinds (hits, a turned face, second contacts) and their outcomes."""
    swings = varied_swings()
    with TBallSimulator(n_threads=2, tracking=SCRIPTED_TRACKING) as sim:
        return [sim.simulate(*s).outcomes[0] for s in swings]


def test_every_hit_is_resolved_by_fine_steps_and_reports_its_contact(batch):
    """Every hit's first contact was stepped finely (no warning that one began within a coarse
    step), lasted like a baseball's on a bat (0.4-1.2 ms for the hits launched at 15 m/s or
    more) and met the
    bat on its barrel or taper (the ball's centre up to 0.45 m from the barrel end, or up to a
    ball radius beyond it: a hit on the rounded end)."""
    hits = [o for o in batch if o.hit]
    assert len(hits) >= 20
    for o in hits:
        assert not any("coarse step" in w for w in o.warnings), o.warnings
        assert o.contact_duration_s > 0.0
        if o.launch_speed_mps >= 15.0:  # a push of a dribble lasts longer
            assert 0.4e-3 <= o.contact_duration_s <= 1.2e-3, o
        assert -C.BALL_RADIUS_M <= o.impact_from_barrel_end_m <= 0.45, o
    misses = [o for o in batch if not o.hit]
    assert all(
        np.isnan(o.contact_duration_s) and np.isnan(o.impact_from_barrel_end_m) for o in misses
    )


def test_far_from_the_ball_the_fine_steps_change_nothing():
    """A swing that passes 17 cm above the ball never comes within the fine steps' distance: its
    outcome is that of the same swing stepped coarsely throughout, to round-off (the stepping in
    chunks restarts the solver's warm start at each chunk: ~1e-20 m here)."""
    swing = min_jerk_swing(0.3, ABOVE_AIM)
    with (
        TBallSimulator(n_threads=1, tracking=SCRIPTED_TRACKING) as fine,
        TBallSimulator(n_threads=1, impact_substeps=1, tracking=SCRIPTED_TRACKING) as coarse,
    ):
        a, b = fine.simulate(*swing).outcomes[0], coarse.simulate(*swing).outcomes[0]
    assert not a.hit
    da, db = a.to_dict(), b.to_dict()
    assert da.keys() == db.keys()
    for key in da.keys() - {"landing_azimuth_deg"}:  # the direction of a 1e-20 m carry: any
        x, y = da[key], db[key]
        if isinstance(x, float) or (isinstance(x, list) and x and isinstance(x[0], float)):
            np.testing.assert_allclose(np.array(x, float), np.array(y, float), atol=1e-9)
        else:
            assert x == y, key


def test_the_contact_in_fine_steps_is_what_a_fine_world_gives():
    """The same hit in a world stepped finely throughout (time step / IMPACT_SUBSTEPS, the
    control held over each coarse step) launches the ball as the fine windows do, to 1 %: the
    windows cover the whole contact."""
    model = world.build_model()
    swing = min_jerk_swing(0.3, (0.1, 0.2, 0.0, 0.0))
    with TBallSimulator(
        model, n_threads=1, bat_vibration=False, tracking=SCRIPTED_TRACKING
    ) as windows:
        a = windows.simulate(*swing).outcomes[0]
    everywhere = world.build_model()
    everywhere.opt.timestep /= IMPACT_SUBSTEPS
    # the controller still runs at the world's step: the targets sampled at the coarse grid
    with TBallSimulator(
        everywhere, n_threads=1, impact_substeps=1, tracking=SCRIPTED_TRACKING
    ) as fine:
        t, q, qd = swing
        b = fine.simulate(t, q, qd).outcomes[0]
    assert a.hit and b.hit
    assert a.launch_speed_mps == pytest.approx(b.launch_speed_mps, rel=0.01)
    assert a.launch_angle_deg == pytest.approx(b.launch_angle_deg, abs=0.5)
    assert a.contact_duration_s == pytest.approx(0.75e-3, abs=0.2e-3)


def test_separation_impulse_scales_the_separation_speed_and_keeps_momentum():
    """At a state with the ball leaving the bat, the impulse makes the normal separation speed r
    times what it was, along the normal only: the ball's momentum change is opposite to the
    bat's impulse (the system's linear momentum along the normal is conserved), its spin is
    untouched, and the kinetic energy falls."""
    model = world.build_model()
    model.opt.gravity[:] = 0.0
    stepping = impact_stepping(model, restitution_factor=lambda z: 0.7)
    d = mujoco.MjData(model)
    qa = [model.joint(j).qposadr[0] for j in C.ARM_JOINTS]
    va = [model.joint(j).dofadr[0] for j in C.ARM_JOINTS]
    d.qpos[qa] = C.CONTACT_POSE_RAD
    d.qvel[va[0]] = 20.0  # the sweet spot at ~25 m/s along +x
    mujoco.mj_forward(model, d)
    bq, bv = model.joint(C.BALL_JOINT).qposadr[0], model.joint(C.BALL_JOINT).dofadr[0]
    # the ball just in front of the sweet spot, leaving faster than the bat
    d.qpos[bq : bq + 3] = d.site(C.SWEET_SPOT_SITE).xpos + [C.BALL_RADIUS_M + 0.0335, 0.0, 0.0]
    d.qvel[bv : bv + 3] = [35.0, 0.0, 0.0]
    d.qvel[bv + 3 : bv + 6] = [0.0, -50.0, 0.0]
    mujoco.mj_forward(model, d)
    state = np.empty(mujoco.mj_stateSize(model, STATE))
    mujoco.mj_getState(model, d, state, STATE)

    def separation(s: np.ndarray) -> float:
        dd = mujoco.MjData(model)
        mujoco.mj_setState(model, dd, s, STATE)
        mujoco.mj_forward(model, dd)
        p = dd.xpos[model.body(C.BALL_BODY).id] - [C.BALL_RADIUS_M, 0.0, 0.0]
        jac = np.zeros((3, model.nv))
        mujoco.mj_jac(model, dd, jac, None, p, model.body(C.BAT_BODY).id)
        return float(dd.qvel[bv] - (jac @ dd.qvel)[0])

    def energy(s: np.ndarray) -> float:
        dd = mujoco.MjData(model)
        mujoco.mj_setState(model, dd, s, STATE)
        mujoco.mj_forward(model, dd)
        mujoco.mj_energyVel(model, dd)
        return float(dd.energy[1])

    after, z, r = separation_impulse(model, mujoco.MjData(model), stepping, state)
    assert r == 0.7 and z == pytest.approx(C.SWEET_SPOT_FROM_BARREL_END_M, abs=1e-3)
    assert separation(after) == pytest.approx(0.7 * separation(state), rel=1e-9)
    qvel = slice(1 + model.nq, 1 + model.nq + model.nv)
    dv = after[qvel] - state[qvel]
    assert np.allclose(dv[bv + 1 : bv + 6], 0.0, atol=1e-12)  # along x only, no spin change
    assert dv[bv] < 0.0
    assert energy(after) < energy(state)
    # a ball moving towards the bat is not separating: nothing changes
    d.qvel[bv] = 10.0
    mujoco.mj_getState(model, d, state, STATE)
    same, _z, r1 = separation_impulse(model, mujoco.MjData(model), stepping, state)
    assert r1 == 1.0 and np.array_equal(same, state)


def test_wood_bat_restitution_is_the_bat_vibration_models():
    """The simulator's r(z) interpolates the beam model: close to 1 between the first two modes'
    barrel nodes (12-16 cm from the end), well below it at the tip and inside 30 cm."""
    r = wood_bat_restitution()
    assert r(0.14) > 0.97 and r(0.16) > 0.95
    assert r(0.02) < 0.7 and r(0.30) < 0.7
    assert 0.0 <= r(0.9) <= 1.0 and 0.0 <= r(-0.05) <= 1.0


def test_a_contact_outside_the_fine_windows_is_flagged_even_beside_a_resolved_one():
    """The check behind the "began within a coarse step" warning: a coarse row with a bat-ball
    contact that no fine window covers, also in an episode whose other contact was resolved."""
    model = world.build_model()
    sn = impact_stepping(model).sensors
    n, sub = 20, IMPACT_SUBSTEPS
    sens = np.zeros((3, n, model.nsensordata))
    window = (5, np.zeros((4 * sub, 1)), np.zeros((4 * sub, model.nsensordata)))  # rows 5-8
    sens[0, 6, sn.contact] = 1  # inside the window
    sens[1, [6, 14], sn.contact] = 1  # inside, and a second contact at row 14 outside it
    sens[2, 14, sn.contact] = 1  # no window at all
    flagged = _unresolved_contacts(sens, [[window], [window], []], sn, sub)
    np.testing.assert_array_equal(flagged, [False, True, True])
