"""The measured figures of the T-ball world in the README, from one command.

Each figure is measured the way its test measures it (the set-ups the tests bound are the
package's, :mod:`nac_robot.tball.probes`, :mod:`~nac_robot.tball.reference_flight` and
:mod:`~nac_robot.tball.scripted`; the swings are the tests' data, ``tests/data/``): the ball
resting in the tee's cup, the tee's stiffness, frequencies and strike, the fairness of tee strikes
(each swing with and without robot-tee collisions), MuJoCo's ballistics during the swing phase, the
bat-ball restitution, the exit speed of a square sweet-spot hit with the arm holding the bat, the
bat-ball contact's smoothness along parameter lines (against the former stiff onset), the baseball
aerodynamics against the published lift relation and an independent scipy integration (landing
error per RK4 step), the flights of real swings re-integrated from their recorded launch states,
and MuJoCo's own flight against the free flight.

Usage::

    python experiments/world_figures.py [--out DIR] [--full]

``--full`` adds the landing error per RK4 step size over 600 launches (default: 49).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import mujoco
import numpy as np
from _common import make_parser, write_summary  # experiments/_common.py, beside this script

from nac_robot.primitives import DMP
from nac_robot.swing.reward import SwingRewardWeights
from nac_robot.swing.task import TBallSwingTask
from nac_robot.tball import BaseballAero, TBallSimulator, integrate_flight, world
from nac_robot.tball import constants as C
from nac_robot.tball import probes as P
from nac_robot.tball import reference_flight as ref
from nac_robot.tball.scripted import (
    SCRIPTED_TRACKING,
    hold_pose,
    low_swing_batches,
    varied_swings,
)

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
SWINGS = DATA / "swings"
"""The imitation and the swings learn-swing learned from it, seeds 0-4 (the tests' swings)."""


def ball_at_rest() -> dict:
    """The ball in the cup, the arm holding its ready pose, 3 s: drift and tube tilt."""
    t, q = hold_pose(C.READY_POSE_RAD, 3.0)
    with TBallSimulator(n_threads=1, post_swing_s=0.0) as sim:
        batch = sim.simulate(t, q, record_every=40)
        m = sim.model
    bq = m.joint(C.BALL_JOINT).qposadr[0]
    drift = np.linalg.norm(batch.qpos[0, :, bq : bq + 3] - C.BALL_REST_POSITION_M, axis=1)
    bend = batch.qpos[0][:, [m.joint(j).qposadr[0] for j in C.TEE_BEND_JOINTS]]
    return {"drift_m": float(drift.max()), "tube_tilt_rad": float(np.abs(bend).max())}


def tee_figures() -> dict:
    """The tube's static deflection, natural frequencies and damping, and a bat-speed strike."""
    model, d, q_eq = P.bare_tee()
    tube, top = model.body(C.TEE_TUBE_BODY).id, model.site(C.TEE_TOP_SITE).id
    for _ in range(int(3.0 / model.opt.timestep)):  # a constant 5 N along +x at the cup
        d.qfrc_applied[:] = 0.0
        mujoco.mj_applyFT(model, d, [5.0, 0, 0], [0, 0, 0], d.site_xpos[top], tube, d.qfrc_applied)
        mujoco.mj_step(model, d)
    out: dict = {"push_5N_deflection_m": float(d.site_xpos[top][0])}
    for name, joint, offset, span in (
        ("bend_bare", "tee_bend_y", 0.05, 0.6),
        ("squash_bare", C.TEE_SQUASH_JOINT, 1e-3, 0.15),
    ):
        model, d, q_eq = P.bare_tee()
        j = model.joint(joint)
        rest = q_eq if joint == C.TEE_SQUASH_JOINT else 0.0
        d.qpos[j.qposadr[0]] = rest + offset
        st = P.roll_on(model, d, int(span / model.opt.timestep))
        w, z = P.frequency_and_damping(st[:, 0], st[:, 1 + j.qposadr[0]] - rest)
        out[name] = {"omega_radps": float(w), "damping_ratio": float(z)}
    model = world.build_flight_model()
    d = mujoco.MjData(model)
    j = model.joint("tee_bend_y")
    d.qvel[j.dofadr[0]] = 0.2
    st = P.roll_on(model, d, int(1.0 / model.opt.timestep))
    w, z = P.frequency_and_damping(st[:, 0], st[:, 1 + j.qposadr[0]])
    out["bend_with_ball"] = {"omega_radps": float(w), "damping_ratio": float(z)}
    for v in (20.0, 35.0):
        t, vel, _x, theta, touch = P.strike_tee(v)
        after = vel[np.nonzero(touch)[0][-1] + 1]
        out[f"strike_{v:.0f}mps"] = {
            "bat_slowed_fraction": float(1 - after[0] / v),
            "max_bend_rad": float(theta.max()),
            "bend_after_2s_rad": float(np.abs(theta[t > 2.0]).max()),
        }
    return out


def tee_fairness() -> dict:
    """Each swing of the fairness set (the learned tee-strike swings, then the low scripted ones)
    with the tee and with robot-tee collisions disabled."""
    z = np.load(DATA / "learned_tee_strike_swings.npz")
    batches = [(z["t_s"], z["q_rad"], z["qd_radps"]), *low_swing_batches()]
    res = {}
    for name, model in (
        ("tee", world.build_model()),
        ("free", world.build_model(robot_tee_collisions=False)),
    ):
        with TBallSimulator(model, n_threads=2, tracking=SCRIPTED_TRACKING) as sim:
            res[name] = [o for t, q, qd in batches for o in sim.simulate(t, q, qd).outcomes]
    pairs = [(a, b) for a, b in zip(res["tee"], res["free"], strict=True)]
    strikes = [(a, b) for a, b in pairs if a.hit and a.tee_strike and b.hit]
    hits = [(a, b) for a, b in strikes if b.distance_m >= P.DRIBBLE_M]
    dribbles = [(a, b) for a, b in strikes if b.distance_m < P.DRIBBLE_M]
    ratio = np.array([a.carry_m / b.carry_m for a, b in hits])
    return {
        "swings": len(pairs),
        "hits_that_strike_the_tee": len(strikes),
        "of_them_carrying_at_least_2m_without_the_tee": len(hits),
        "carry_with_over_without_tee": {"max": float(ratio.max()), "min": float(ratio.min())},
        "dribbles_carry_m": [{"tee": a.carry_m, "free": b.carry_m} for a, b in dribbles],
        "learned_swings_carry_m": [
            {"tee": a.carry_m, "no_robot_tee_collisions": b.carry_m, "fair": a.fair}
            for a, b in pairs[:2]
        ],
    }


def exit_speeds() -> dict:
    """Exit speed over sweet-spot speed of a square sweet-spot hit, the arm holding the bat (the
    wood bat's vibration loss on, and a rigid bat against the two-body formula), and the exit
    speed of one 25 m/s swing against where on the barrel it meets the ball (the sweet spot)."""
    model = world.build_model()
    m_eff = P.effective_mass(model, C.CONTACT_POSE_RAD, [1, 0, 0])
    out: dict = {"effective_mass_kg": m_eff}
    for speed in (10.0, 20.0, 27.0, 35.0):
        ratios: dict[str, list[float]] = {"wood": [], "rigid": []}
        for phase in (0.0, 0.25, 0.5, 0.75):
            for name, flexible in (("wood", True), ("rigid", False)):
                exit_v, v_bat, _axis, _miss = P.square_hit(
                    model, speed, phase, bat_vibration=flexible
                )
                ratios[name].append(float(np.linalg.norm(exit_v) / np.linalg.norm(v_bat)))
        e = P.fire_at_fixed_bat([speed], C.SWEET_SPOT_X_ON_BAT_M, n_phase=8).restitution
        out[f"{speed:.0f}mps"] = {
            "ratio_wood_bat": float(np.mean(ratios["wood"])),
            "ratio_rigid_bat": float(np.mean(ratios["rigid"])),
            "expected_rigid_(1+e)m/(m+m_ball)": float(
                (1 + e.mean()) * m_eff / (m_eff + C.BALL_MASS_KG)
            ),
        }
    z = [0.02, 0.04, 0.08, 0.10, 0.12, 0.14, 0.16, 0.18, 0.20, 0.25, 0.30]
    out["exit_speed_along_barrel_25mps"] = {
        name: {
            f"{zi * 100:.0f}cm": float(
                np.linalg.norm(P.square_hit(model, 25.0, 0.3, zi, bat_vibration=flexible)[0])
            )
            for zi in z
        }
        for name, flexible in (("wood", True), ("rigid", False))
    }
    return out


STIFF_ONSET = (0.95, 0.99, 0.001, 0.5, 2.0)
"""The bat-ball contact's former solimp (a stiff onset), for the smoothness comparison."""


def contact_figures() -> dict:
    """Bat-ball contact: restitution per impact speed and its spread over contact phases,
    penetration at 1.5x the arm's top speed at contact, and the roughness of launch speed,
    angle and carry along parameter lines through learned swings, the ramped onset (the world)
    against the former stiff one."""
    speeds = [5.0, 15.0, 20.0, 26.0, 30.0, 40.0, 50.0, 60.0]
    shots = P.fire_at_fixed_bat(speeds, C.SWEET_SPOT_X_ON_BAT_M)
    e = shots.restitution.reshape(len(speeds), -1)
    duration = shots.contact_duration_s.reshape(len(speeds), -1)
    v_fast = 1.5 * C.TOP_SWEET_SPOT_SPEED_AT_CONTACT_MPS
    fast = P.fire_at_fixed_bat([v_fast], C.SWEET_SPOT_X_ON_BAT_M, n_phase=6)
    spin = {
        f"{a:.0f}deg": [
            float(x)
            for x in P.fire_at_fixed_bat(
                [20.0, 30.0, 40.0], C.SWEET_SPOT_X_ON_BAT_M, n_phase=2, oblique_deg=a
            )
            .spin_to_rolling.reshape(3, -1)
            .mean(1)
        ]
        for a in (15.0, 25.0, 35.0)
    }
    out: dict = {
        "restitution_per_speed": {f"{v:.0f}mps": float(x) for v, x in zip(speeds, e.mean(1))},
        "restitution_phase_spread_max": float(np.ptp(e, axis=1).max()),
        "contact_duration_ms_per_speed": {
            f"{v:.0f}mps": 1e3 * float(x) for v, x in zip(speeds, duration.mean(1))
        },
        "spin_over_rolling_at_20_30_40mps": spin,
        "penetration_at_1.5x_top_at_contact_mm": float(
            1e3 * (fast.contact_radius_m - fast.closest_gap_m.min())
        ),
        "speed_1.5x_top_at_contact_mps": v_fast,
    }
    lines = {}
    for onset in ("ramped", "stiff"):
        model = world.build_model()
        if onset == "stiff":
            model.pair_solimp[:] = STIFF_ONSET
        with TBallSimulator(model, n_threads=2) as sim:
            for name, line in (("learned_seed0", 0), ("learned_seed2", 1)):
                dmp = DMP.load(SWINGS / f"{name}.npz")
                theta = dmp.get_params()
                d = np.random.default_rng(line).standard_normal(theta.size)
                x = P.LINE_OFFSETS_RAD
                r = dmp.rollout(theta[None] + x[:, None] * d[None], None)
                q = np.clip(r.q, C.JOINT_LOWER_RAD, C.JOINT_UPPER_RAD)
                outs = sim.simulate(r.t_s, q, r.qd).outcomes
                sp = np.array([o.launch_speed_mps for o in outs])
                an = np.array([o.launch_angle_deg for o in outs])
                ca = np.array([o.carry_m for o in outs])
                lines[f"{onset}_{name}"] = {
                    "launch_speed_mps": float(sp.mean()),
                    "speed_roughness_pct": 100 * P.roughness(x, sp) / float(sp.mean()),
                    "angle_roughness_deg": P.roughness(x, an),
                    "carry_m": float(ca.mean()),
                    "carry_roughness_m": P.roughness(x, ca),
                }
    out["parameter_lines"] = lines
    return out


def mujoco_ballistics() -> dict:
    """MuJoCo's ball (the swing phase's air): vacuum and drag flights, restitution."""
    out = {}
    for name, with_air, qa, va, hold in P.flight_models():
        model = P.no_air(with_air)
        p0, v0 = np.array([0.0, 0.0, 1.0]), np.array([20.0, 3.0, 15.0])
        times, pos, _ = P.free_flight(model, qa, va, p0, v0, t_max=3.5, arm_hold=hold)
        (x, _y, _), _t = P.landing(times, pos)
        tf = (v0[2] + math.sqrt(v0[2] ** 2 + 2 * P.G * (p0[2] - C.BALL_RADIUS_M))) / P.G
        out[f"vacuum_{name}_range_error"] = float(abs(x / (v0[0] * tf) - 1))
    for name, model, qa, va, hold in P.flight_models():
        p0, v0 = np.array([0.0, 0.0, 0.9]), np.array([30.0, 0.0, 15.0])  # clear of the cup
        times, pos, _ = P.free_flight(model, qa, va, p0, v0, t_max=4.5, arm_hold=hold)
        (x, _y, _), _t = P.landing(times, pos)
        x_ref = P.quadratic_drag_landing(p0, v0, P.SCENE_DRAG_COEFFICIENT)[0]
        out[f"drag_{name}_range_error"] = float(abs(x / x_ref - 1))
    e = P.fire_at_fixed_bat([5.0, 15.0, 30.0, 45.0, 60.0], C.SWEET_SPOT_X_ON_BAT_M).restitution
    out["restitution_fixed_bat"] = {"min": e.min(), "mean": e.mean(), "max": e.max()}
    return out


def aerodynamics(full: bool) -> dict:
    """The lift relation, and flights against the independent scipy integration."""
    model = BaseballAero()
    s = np.linspace(0.0, 0.5, 501)[1:]
    published = np.array([ref.sawicki_lift(x) for x in s])
    out: dict = {
        "lift_max_relative_deviation": float(
            np.max(np.abs(model.lift_coefficient(s) / published - 1))
        )
    }
    p, v, w = ref.random_launches(600 if full else 40, seed=11)
    pc, vc, wc = ref.corner_launches()
    p, v, w = np.concatenate([p, pc]), np.concatenate([v, vc]), np.concatenate([w, wc])
    refs = [ref.reference_flight(p[b], v[b], w[b]) for b in range(len(p))]
    land = np.array([r[1][:3] for r in refs])
    t_ref = np.array([r[0] for r in refs])
    carry = np.hypot(*land[:, :2].T)
    out["launches"] = len(p)
    for step in (0.02, 0.05, 0.1, 0.2) if full else (0.05,):
        res = integrate_flight(p, v, w, time_step_s=step)
        err = np.linalg.norm(res.landing_position_m - land, axis=1)
        out[f"rk4_{step}s"] = {
            "max_landing_error_m": float(err.max()),
            "max_carry_relative_error": float(
                np.max(np.abs(np.hypot(*res.landing_position_m[:, :2].T) / carry - 1))
            ),
            "max_flight_time_relative_error": float(np.max(np.abs(res.flight_time_s / t_ref - 1))),
        }
    return out


def launches_and_flights() -> dict:
    """Real swings (scripted; the imitation and learned swings of ``tests/data/swings``): their
    flights re-integrated from the recorded launch, and MuJoCo's flight of the same swings."""
    with (
        TBallSimulator(n_threads=2, tracking=SCRIPTED_TRACKING) as pd,
        TBallSimulator(n_threads=2, flight="mujoco", tracking=SCRIPTED_TRACKING) as muj,
    ):
        ode_out, muj_out = [], []
        for t, q, qd in varied_swings():
            ode_out += pd.simulate(t, q, qd).outcomes
            muj_out += muj.simulate(t, q, qd).outcomes
    with TBallSimulator(n_threads=2) as sim:
        learned = []
        for path in sorted(SWINGS.glob("*.npz")):
            dmp = DMP.load(path)
            task = TBallSwingTask(dmp, weights=SwingRewardWeights(), simulator=sim)
            t, q, qd, _effort = task.targets(dmp.get_params()[None], None)
            learned.append((path.stem, sim.simulate(t, q, qd).outcomes[0]))
    diff = np.array([a.carry_m / b.carry_m - 1 for a, b in zip(ode_out, muj_out, strict=True)
                     if a.flight_model == "ode" and a.carry_m > 5.0])  # fmt: skip
    return {
        "scripted_swings": len(ode_out),
        "scripted_reintegrated_worst_relative_error": float(ref.launch_errors(ode_out)[:, 0].max()),
        "primitive_swings_reintegrated_worst_relative_error": float(
            ref.launch_errors([o for _, o in learned])[:, 0].max()
        ),
        "primitive_swings": {
            name: {
                "distance_m": o.distance_m,
                "fair": o.fair,
                "landing_azimuth_deg": o.landing_azimuth_deg,
                "launch_speed_mps": o.launch_speed_mps,
                "launch_angle_deg": o.launch_angle_deg,
                "launch_spin_radps": o.launch_spin_radps,
                "tee_strike": o.tee_strike,
            }
            for name, o in learned
        },
        "ode_over_mujoco_carry_minus_1": {
            "min": diff.min(),
            "median": np.median(diff),
            "max": diff.max(),
        },
    }


def main() -> int:
    parser = make_parser(__doc__.splitlines()[0], "runs/world_figures")
    args = parser.parse_args()
    t0 = time.perf_counter()
    summary = {
        "ball_at_rest": ball_at_rest(),
        "tee": tee_figures(),
        "tee_fairness": tee_fairness(),
        "exit_speed": exit_speeds(),
        "contact": contact_figures(),
        "mujoco_ballistics": mujoco_ballistics(),
        "aerodynamics": aerodynamics(args.full),
        "launches_and_flights": launches_and_flights(),
    }
    summary["wall_seconds"] = time.perf_counter() - t0
    path = write_summary(args.out, summary)
    for key, value in summary.items():
        print(f"{key}: {value}")
    print(f"written to {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
