"""The physical figures of the T-ball world that ``make bench`` reports beside its timings.

The same quantities the tests check (``tests/test_tball_physics.py``, ``tests/test_tee.py``,
``tests/test_free_flight.py``), measured once more in the benchmark's run as a sanity check beside
its timings (the README's table of the world comes from ``experiments/world_figures.py``):
MuJoCo's drag on the ball during the swing phase, the bat-ball restitution against a fixed bat
and the deepest penetration at 1.5x the arm's top sweet-spot speed at contact (both fired as the
test fires them), the ball's drift on the tee, the free flight against a fine reference, and the
scripted hit in each flight model.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from scipy.integrate import solve_ivp

from nac_robot.tball import BaseballAero, TBallSimulator, world
from nac_robot.tball import constants as C
from nac_robot.tball.probes import fire_at_fixed_bat
from nac_robot.tball.scripted import (
    ABOVE_AIM,
    HIT_AIM,
    SCRIPTED_TRACKING,
    hold_pose,
    min_jerk_swing,
)


def fixed_bat_rebound(speeds: list[float], n_phase: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Ball fired straight down at the fixed bat's sweet spot (no gravity, no air) with random
    contact phases, as ``tests/test_tball_physics.py`` fires it: (rebound / incoming speed,
    deepest penetration [m]) per shot."""
    shots = fire_at_fixed_bat(speeds, C.SWEET_SPOT_X_ON_BAT_M, n_phase)
    return shots.restitution, shots.contact_radius_m - shots.closest_gap_m


def fine_reference_landing(
    position_m: np.ndarray, velocity_mps: np.ndarray, spin_radps: np.ndarray
) -> np.ndarray:
    """Landing point [m] (3,) of one ball under the same aerodynamics, integrated by scipy
    (DOP853, rtol 1e-11) to the ground touch: the fine reference of the free flight."""
    model = BaseballAero()

    def f(_t: float, y: np.ndarray) -> np.ndarray:
        return model.derivative(y[:, None])[:, 0]  # type: ignore[no-any-return]

    def ground(_t: float, y: np.ndarray) -> float:
        return float(y[2] - model.radius_m)

    ground.terminal, ground.direction = True, -1  # type: ignore[attr-defined]
    y0 = np.concatenate([position_m, velocity_mps, spin_radps])
    sol = solve_ivp(f, (0.0, 30.0), y0, method="DOP853", rtol=1e-11, atol=1e-12, events=ground)
    return np.asarray(sol.y_events[0][0][:3])


def landing_errors_m(outcomes: list) -> np.ndarray:
    """Per free flight of ``outcomes``: its landing point's distance [m] from the fine
    reference integrated from the same launch state."""
    errors = []
    for o in outcomes:
        if o.flight_model == "ode" and o.landed:
            ref = fine_reference_landing(
                np.array(o.launch_position_m),
                np.array(o.launch_velocity_mps),
                np.array(o.launch_spin_radps),
            )
            errors.append(float(np.linalg.norm(ref - np.array(o.landing_point_m))))
    return np.array(errors)


def _scripted_hit(sim: TBallSimulator) -> dict:
    """The scripted hit in each flight: distance, launch, spin, and the flights' landing gaps."""
    swing = min_jerk_swing(0.3, HIT_AIM)
    hit = {}
    for flight in ("ode", "mujoco", "full"):
        with TBallSimulator(n_threads=1, flight=flight, tracking=SCRIPTED_TRACKING) as s:
            hit[flight] = s.simulate(*swing).outcomes[0]
    o = hit["ode"]

    def gap(a: str, b: str) -> float:
        return float(np.linalg.norm(np.subtract(hit[a].landing_point_m, hit[b].landing_point_m)))

    return {
        "distance_m": o.distance_m,
        "carry_mujoco_m": hit["mujoco"].carry_m,
        "launch_speed_mps": o.launch_speed_mps,
        "launch_angle_deg": o.launch_angle_deg,
        "launch_spin_radps": float(np.linalg.norm(o.launch_spin_radps)),
        "peak_sweet_spot_speed_mps": o.peak_sweet_spot_speed_mps,
        "ball_only_vs_full_model_landing_gap_m": gap("mujoco", "full"),
        "ode_vs_mujoco_landing_gap_m": gap("ode", "mujoco"),
        "ode_landing_error_vs_fine_reference_m": float(landing_errors_m([o]).max()),
    }


def physics_figures(sim: TBallSimulator) -> dict:
    """The physical figures the tests check, measured once more for the report."""
    flight = world.build_flight_model()
    fd = mujoco.MjData(flight)
    bq, bv = flight.joint(C.BALL_JOINT).qposadr[0], flight.joint(C.BALL_JOINT).dofadr[0]
    fd.qpos[bq + 2], fd.qvel[bv] = 5.0, 30.0
    mujoco.mj_forward(flight, fd)
    cd = -2 * fd.qfrc_passive[bv] / (C.AIR_DENSITY_KG_PER_M3 * math.pi * C.BALL_RADIUS_M**2 * 900)
    cor, _ = fixed_bat_rebound([5.0, 15.0, 30.0, 45.0, 60.0])
    top = max(
        sim.simulate(*min_jerk_swing(d, ABOVE_AIM)).outcomes[0].peak_sweet_spot_speed_mps
        for d in (0.2, 0.25, 0.3)
    )
    fast = 1.5 * C.TOP_SWEET_SPOT_SPEED_AT_CONTACT_MPS
    _, pen = fixed_bat_rebound([fast])
    t, q = hold_pose(C.READY_POSE_RAD, 3.0)
    with TBallSimulator(n_threads=1, post_swing_s=0.0, tracking=SCRIPTED_TRACKING) as s1:
        rest = s1.simulate(t, q, record_every=40)
    ball = s1.model.joint(C.BALL_JOINT).qposadr[0]
    drift = np.linalg.norm(rest.qpos[0, :, ball : ball + 3] - C.BALL_REST_POSITION_M, axis=1)
    return {
        "mujoco_drag_coefficient_at_30mps": float(cd),
        "restitution_fixed_bat_5_to_60mps": {
            "min": float(cor.min()),
            "mean": float(cor.mean()),
            "max": float(cor.max()),
        },
        "top_sweet_spot_speed_scripted_mps": float(top),
        "max_penetration_at_1.5x_top_speed_at_contact_mm": float(pen.max() * 1e3),
        "ball_rest_drift_3s_mm": float(drift.max() * 1e3),
        "scripted_hit": _scripted_hit(sim),
    }


def print_physics(phys: dict) -> None:
    """The physical figures, as measured in this run."""
    c = phys["restitution_fixed_bat_5_to_60mps"]
    h = phys["scripted_hit"]
    pen = phys["max_penetration_at_1.5x_top_speed_at_contact_mm"]
    print(
        f"  physics: MuJoCo's Cd on the ball {phys['mujoco_drag_coefficient_at_30mps']:.3f}; "
        f"bat-ball COR {c['min']:.3f}-{c['max']:.3f} (mean {c['mean']:.3f}); top sweet-spot "
        f"speed of the scripted swings {phys['top_sweet_spot_speed_scripted_mps']:.1f} m/s; "
        f"penetration at 1.5x the arm's top at contact {pen:.1f} mm (ball radius 36.6 mm); "
        f"ball drift on the tee in 3 s {phys['ball_rest_drift_3s_mm']:.2e} mm"
    )
    print(
        f"  scripted hit: {h['distance_m']:.2f} m (MuJoCo's flight: {h['carry_mujoco_m']:.2f} m), "
        f"launch {h['launch_speed_mps']:.1f} m/s at {h['launch_angle_deg']:.1f} deg, spin "
        f"{h['launch_spin_radps']:.0f} rad/s, bat {h['peak_sweet_spot_speed_mps']:.1f} m/s; "
        f"landing gaps: ball-only vs full model {h['ball_only_vs_full_model_landing_gap_m']:.1e} m,"
        f" ODE vs fine reference {h['ode_landing_error_vs_fine_reference_m']:.1e} m"
    )


__all__ = ["fine_reference_landing", "landing_errors_m", "physics_figures", "print_physics"]
