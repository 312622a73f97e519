"""The default demonstration: a kinetic-chain bat swing, and the contact geometry of a bat path.

A batter's swing is a proximal-to-distal sequence: the trunk turns first, the lead arm
straightens, and the wrists uncock last, so each segment's peak speed follows the one before
it and the bat is fastest at contact (Welch et al. 1995, "Hitting a baseball: a biomechanical
description", J Orthop Sports Phys Ther 22(5):193-201: hips 714 deg/s, then shoulders 937 deg/s,
then 31 m/s of bat; Escamilla et al. 2009, "A comparison of age level on baseball hitting
kinematics", J Appl Biomech 25:210-218: adults' peak lead-elbow extension 752 deg/s and 30 m/s
of bat at contact). This module builds that sequence for the T-ball arm, in Cartesian space and
without a simulator, as a planar three-link chain turning about the arm's shoulder:

* **turn** ``theta(t)``: the whole chain rotates in the swing plane about the shoulder (the
  trunk's and shoulder's rotation of a batter, which this arm has at its shoulder only);
* **elbow** ``e(t)``: the upper arm (0.30 m) to the forearm (0.28 m); flexed at the start, it
  extends to ``elbow_contact_rad`` and is done before contact (zero rate at contact);
* **wrist cock** ``c(t)``: the forearm to the hand + bat (0.08 m to the grip, 0.60 m more to
  the sweet spot); cocked at the start, so the hands lead the barrel, and released during the
  last ``release_time_s`` before contact, still releasing at contact and after.

The grip follows from the chain and the bat's pose from the grip and the bat's axis, so the
demonstration is the bat's pose over time: the sweet spot's position and the site frame.

**Contact.** At ``contact_time_s`` the bat first touches the ball on the tee at its sweet spot
(``SWEET_SPOT_SITE``): the ball's centre lies ``r_ball + r_barrel`` from the bat's axis, on the
normal through the sweet spot, ``undercut_m`` above it (the vertical offset of the centres that
gives a hit ball backspin and lift: Sawicki, Hubbard & Stronge 2003, "How to hit home runs",
Am J Phys 71:1152; Nathan 2015, "Optimizing the swing", The Hardball Times); and the sweet
spot moves ``attack_angle_deg`` above the horizontal (good hitters swing up into the ball:
pitches arrive 4-21 deg downward and pro hitters' attack angles lie in that band, Driveline
Baseball 2018, "Using swing plane to coach hitters"). The swing plane's tilt, the turn angle at
contact and the wrist angle at contact are solved for these conditions (:func:`solve_contact`);
the hands-leading wrist angle at contact is what the arm's reach leaves: the ball on the tee is
1.259 m from the shoulder, one straight arm + bat (1.26 m) away.

Each angle follows quintic (C2) Hermite pieces between rest, its contact value and rate, and
rest again: the proximal-to-distal order is in their timing (the turn over the whole
``contact_time_s``, the elbow over ``elbow_time_s``, the wrist over ``release_time_s``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from nac_robot.errors import ConfigError
from nac_robot.swing.demonstration import MIN_SAMPLES, Demonstration
from nac_robot.tball.constants import (
    BALL_RADIUS_M,
    BALL_REST_POSITION_M,
    BAT_BARREL_RADIUS_M,
    FOREARM_LENGTH_M,
    HAND_LENGTH_M,
    SHOULDER_POSITION_M,
    SWEET_SPOT_FROM_BARREL_END_M,
    SWEET_SPOT_X_ON_BAT_M,
    UPPER_ARM_LENGTH_M,
)

CONTACT_DISTANCE_M = BALL_RADIUS_M + BAT_BARREL_RADIUS_M
"""Distance of the ball's centre from the bat's axis when they touch [m]."""

_LINKS_M = (UPPER_ARM_LENGTH_M, FOREARM_LENGTH_M, HAND_LENGTH_M + SWEET_SPOT_X_ON_BAT_M)
"""The chain's links [m]: shoulder-elbow, elbow-wrist, wrist-sweet spot (the hand and the bat
are in one line, as in the arm's contact pose)."""


@dataclass(frozen=True)
class SwingDemoConfig:
    """Parameters of the generated kinetic-chain swing (:func:`default_demonstration`).

    The published figures behind the defaults are in the module docstring; where a default is a
    choice for this arm (its drives are weaker than a batter's body), its field says so.
    """

    contact_speed_mps: float = 20.5
    """Speed of the sweet spot at contact [m/s]. Good adult hitters reach 30-31 m/s (Welch et al.
    1995; Escamilla et al. 2009); this arm's drives deliver the default (summary.json's
    ``plan_torques`` says by how much), and near 21 m/s the backswing this shape needs reaches
    the shoulder's yaw limit."""
    attack_angle_deg: float = 14.0
    """Angle of the sweet spot's velocity above the horizontal at contact [deg]; a choice inside
    the 5-15 deg of good hitters' upward swings."""
    undercut_m: float = 0.03
    """Height of the ball's centre above the bat's axis at contact [m]; a choice at the top of
    1.5-3 cm: at this bat speed the most backspin and lift (the README's imitation section
    compares 2.25, 2.5 and 3 cm)."""
    duration_s: float = 0.9
    """Swing duration from rest to rest [s]."""
    contact_time_s: float = 0.45
    """Time of bat-ball contact from the start [s], in (0, duration_s): the turn's time."""
    elbow_time_s: float = 0.4
    """The elbow extends during this time before contact [s] (it starts after the turn)."""
    release_time_s: float = 0.3
    """The wrist releases during this time before contact [s] (it starts last); a choice: 0.25
    asks the wrist-yaw drive for 0.93 of its peak torque, 0.3 for 0.83."""
    elbow_start_rad: float = 1.2
    """Elbow flexion at the start [rad]: the lead arm bent, the hands near the body (a choice)."""
    elbow_contact_rad: float = 0.15
    """Elbow flexion at contact [rad]: the lead arm nearly straight, clear of the singular
    straight pose (a choice)."""
    release_rate_ratio: float = 0.8
    """The wrist's release rate at contact over the turn's rate [1]: the bat still whips
    forward about the hands at contact (a choice; 0 would end the release at contact)."""
    follow_through_s: float = 0.18
    """The elbow and the wrist come to rest during this time after contact [s]."""
    turn_follow_through_s: float = 0.45
    """The turn comes to rest during this time after contact [s], at most the rest of the
    swing (a choice: long enough for the shoulder's drives, short enough to stay clear of the
    shoulder's yaw limit)."""
    sample_rate_hz: float = 500.0
    """Samples per second of the generated demonstration [Hz]."""

    def __post_init__(self) -> None:
        def need(ok: bool, what: str) -> None:
            if not ok:
                raise ConfigError(f"SwingDemoConfig: {what}")

        for name in (
            "contact_speed_mps",
            "duration_s",
            "elbow_time_s",
            "release_time_s",
            "follow_through_s",
            "turn_follow_through_s",
            "sample_rate_hz",
        ):
            value = getattr(self, name)
            need(math.isfinite(value) and value > 0.0, f"{name} must be > 0, got {value!r}")
        need(
            0.0 < self.contact_time_s < self.duration_s,
            f"contact_time_s must be in (0, duration_s = {self.duration_s}), "
            f"got {self.contact_time_s!r}",
        )
        for name in ("elbow_time_s", "release_time_s"):
            need(
                getattr(self, name) <= self.contact_time_s,
                f"{name} must be <= contact_time_s = {self.contact_time_s}, "
                f"got {getattr(self, name)!r}",
            )
        need(
            self.follow_through_s <= self.duration_s - self.contact_time_s,
            f"follow_through_s must be <= duration_s - contact_time_s = "
            f"{self.duration_s - self.contact_time_s:.3g}, got {self.follow_through_s!r}",
        )
        need(
            self.turn_follow_through_s <= self.duration_s - self.contact_time_s,
            f"turn_follow_through_s must be <= duration_s - contact_time_s = "
            f"{self.duration_s - self.contact_time_s:.3g}, got {self.turn_follow_through_s!r}",
        )
        need(
            -45.0 < self.attack_angle_deg < 45.0,
            f"attack_angle_deg must be in (-45, 45), got {self.attack_angle_deg!r}",
        )
        need(
            0.0 <= self.undercut_m < CONTACT_DISTANCE_M,
            f"undercut_m must be in [0, {CONTACT_DISTANCE_M:.4f}) m, got {self.undercut_m!r}",
        )
        for name in ("elbow_start_rad", "elbow_contact_rad", "release_rate_ratio"):
            value = getattr(self, name)
            need(math.isfinite(value), f"{name} must be finite, got {value!r}")
        need(
            self.duration_s * self.sample_rate_hz >= MIN_SAMPLES,
            f"duration_s * sample_rate_hz must give at least {MIN_SAMPLES} samples",
        )


class ChainPose(NamedTuple):
    """The chain at an instant: joint points and the bat's frame in the world [m]."""

    elbow_m: np.ndarray  # (..., 3)
    wrist_m: np.ndarray  # (..., 3)
    sweet_spot_m: np.ndarray  # (..., 3)
    rotation: np.ndarray  # (..., 3, 3) site frame: x the bat's axis, y the swing direction


class ContactSolution(NamedTuple):
    """The swing plane and the chain's angles at contact (:func:`solve_contact`)."""

    normal: np.ndarray  # (3,) the swing plane's unit normal (the turn's axis)
    basis: np.ndarray  # (2, 3) in-plane unit vectors e1, e2 (angle 0 along e1, turning to e2)
    theta_rad: float  # turn angle at contact
    wrist_rad: float  # wrist cock at contact (> 0: the hands lead the barrel)
    rates_radps: tuple[float, float, float]  # (turn, elbow, wrist) rates at contact


class ContactGeometry(NamedTuple):
    """Where and how a bat path first meets the ball on the tee (:func:`contact_geometry`)."""

    sample: int  # first sample at which the bat's axis is within CONTACT_DISTANCE_M of the ball
    time_s: float
    attack_angle_deg: float  # the sweet spot's velocity above the horizontal
    direction_deg: float  # its horizontal direction from +x towards +y
    speed_mps: float  # the sweet spot's speed
    undercut_m: float  # ball centre minus the closest axis point, vertically
    from_barrel_end_m: float  # the closest axis point's distance from the barrel end


def _chain(
    normal: np.ndarray,
    basis: np.ndarray,
    theta: np.ndarray,
    elbow: np.ndarray,
    wrist: np.ndarray,
) -> ChainPose:
    """Forward kinematics of the planar chain (module docstring); angles broadcast."""
    e1, e2 = basis

    def u(phi: np.ndarray) -> np.ndarray:
        phi = np.asarray(phi, dtype=float)[..., None]
        return np.cos(phi) * e1 + np.sin(phi) * e2

    l1, l2, l3 = _LINKS_M
    bat = theta - elbow - wrist  # the bat's angle in the plane
    elbow_p = SHOULDER_POSITION_M + l1 * u(theta)
    wrist_p = elbow_p + l2 * u(theta - elbow)
    sweet = wrist_p + l3 * u(bat)
    x_axis, y_axis = u(bat), u(np.asarray(bat) + 0.5 * math.pi)
    z_axis = np.broadcast_to(normal, x_axis.shape)
    return ChainPose(elbow_p, wrist_p, sweet, np.stack([x_axis, y_axis, z_axis], axis=-1))


def _velocity(sol: ContactSolution, theta: float, elbow: float, wrist: float) -> np.ndarray:
    """The sweet spot's velocity [m/s] at the given angles with ``sol``'s rates. # (3,)"""
    e1, e2 = sol.basis
    l1, l2, l3 = _LINKS_M
    d_theta, d_elbow, d_wrist = sol.rates_radps

    def du(phi: float) -> np.ndarray:  # d u / d phi
        return -math.sin(phi) * e1 + math.cos(phi) * e2

    bat = theta - elbow - wrist
    return (
        l1 * d_theta * du(theta)
        + l2 * (d_theta - d_elbow) * du(theta - elbow)
        + l3 * (d_theta - d_elbow - d_wrist) * du(bat)
    )


def _plane(tilt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The swing plane's normal and in-plane basis for two tilt angles [rad] about x and y of a
    normal that starts vertical; e1 points from the shoulder towards the ball, in the plane."""
    normal = Rotation.from_rotvec([tilt[0], tilt[1], 0.0]).apply([0.0, 0.0, 1.0])
    to_ball = BALL_REST_POSITION_M - SHOULDER_POSITION_M
    e1 = to_ball - np.dot(to_ball, normal) * normal
    e1 /= np.linalg.norm(e1)
    return normal, np.stack([e1, np.cross(normal, e1)])


def solve_contact(cfg: SwingDemoConfig) -> ContactSolution:
    """The swing plane, the turn angle and the wrist angle at contact that put the bat on the
    ball as ``cfg`` asks (module docstring), and the rates that give the contact speed.

    Four unknowns (the plane's two tilts, the turn and wrist angles) against four conditions:
    the ball's centre ``CONTACT_DISTANCE_M`` from the sweet spot, on the bat's normal there,
    ``undercut_m`` above it, and the sweet spot's velocity ``attack_angle_deg`` above the
    horizontal (the velocity's direction does not depend on the speed, only its size does).

    Raises:
        ConfigError: no such contact within 0.1 mm / 0.01 deg (the ball beyond the chain's
            reach for these angles), or a contact with the bat moving back or the wrist
            re-cocking.
    """
    ball = BALL_REST_POSITION_M
    alpha = math.radians(cfg.attack_angle_deg)
    e_c = cfg.elbow_contact_rad

    def unpack(x: np.ndarray) -> ContactSolution:
        normal, basis = _plane(x[:2])
        # unit rates: turn 1 rad/s, elbow at rest, the wrist releasing (c decreasing)
        return ContactSolution(
            normal, basis, float(x[2]), float(x[3]), (1.0, 0.0, -cfg.release_rate_ratio)
        )

    def residuals(x: np.ndarray) -> np.ndarray:
        sol = unpack(x)
        pose = _chain(sol.normal, sol.basis, np.array(x[2]), np.array(e_c), np.array(x[3]))
        axis = pose.rotation[:, 0]
        gap = ball - pose.sweet_spot_m
        v = _velocity(sol, x[2], e_c, x[3])
        elevation = math.atan2(v[2], math.hypot(v[0], v[1]))
        return np.array(
            [
                np.linalg.norm(gap) - CONTACT_DISTANCE_M,
                np.dot(gap, axis),
                gap[2] - cfg.undercut_m,
                (elevation - alpha) * 0.1,  # 0.01 deg ~ 1.7e-5 m
            ]
        )

    x0 = np.array([0.24, -0.17, 0.08, 0.2])
    fit = least_squares(residuals, x0, xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=2000)
    sol = unpack(fit.x)
    res = residuals(fit.x)
    if not (np.abs(res[:3]).max() < 1e-4 and abs(res[3]) * 10 < math.radians(0.01)):
        raise ConfigError(
            f"SwingDemoConfig: no contact with attack angle {cfg.attack_angle_deg:g} deg, "
            f"undercut {cfg.undercut_m * 100:g} cm and elbow {e_c:g} rad at contact: the ball "
            f"is beyond the arm's reach for them (residual {np.abs(res[:3]).max() * 1e3:.2g} mm)"
        )
    v = _velocity(sol, sol.theta_rad, e_c, sol.wrist_rad)
    pose = _chain(
        sol.normal, sol.basis, np.array(sol.theta_rad), np.array(e_c), np.array(sol.wrist_rad)
    )
    if np.dot(v, ball - pose.sweet_spot_m) <= 0.0:
        raise ConfigError("SwingDemoConfig: at that contact the bat moves away from the ball")
    scale = cfg.contact_speed_mps / float(np.linalg.norm(v))
    rates = (scale, 0.0, -cfg.release_rate_ratio * scale)
    return sol._replace(rates_radps=rates)


def _hermite(
    t: np.ndarray, t0: float, t1: float, *, p0: float, v0: float, p1: float, v1: float
) -> np.ndarray:
    """Quintic Hermite from (p0, v0, 0) at t0 to (p1, v1, 0) at t1, constant outside. # (T,)"""
    h = t1 - t0
    s = np.clip((t - t0) / h, 0.0, 1.0)
    h00 = 1 - 10 * s**3 + 15 * s**4 - 6 * s**5
    h10 = s - 6 * s**3 + 8 * s**4 - 3 * s**5
    h01 = 10 * s**3 - 15 * s**4 + 6 * s**5
    h11 = -4 * s**3 + 7 * s**4 - 3 * s**5
    out = h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1
    # before t0 / after t1: at rest (v = 0) or moving on at the end rate
    out = np.where(t < t0, p0 + v0 * (t - t0), out)
    return np.where(t > t1, p1 + v1 * (t - t1), out)


def _angle_path(
    t: np.ndarray,
    t_c: float,
    *,
    lead_s: float,
    after_s: float,
    q_c: float,
    qd_c: float,
    q_start: float | None = None,
) -> np.ndarray:
    """One chain angle: at rest until ``t_c - lead_s``, through ``q_c`` at ``qd_c`` at ``t_c``,
    at rest again at ``t_c + after_s``. The start is ``q_start`` or, if None, where a smooth
    acceleration from rest puts it (``q_c - qd_c lead_s / 2``); the end is where a smooth
    deceleration brings it (``q_c + qd_c after_s / 2``)."""
    q0 = q_c - 0.5 * qd_c * lead_s if q_start is None else q_start
    q1 = q_c + 0.5 * qd_c * after_s
    before = _hermite(t, t_c - lead_s, t_c, p0=q0, v0=0.0, p1=q_c, v1=qd_c)
    after = _hermite(t, t_c, t_c + after_s, p0=q_c, v0=qd_c, p1=q1, v1=0.0)
    return np.where(t <= t_c, before, after)


def default_demonstration(config: SwingDemoConfig | None = None) -> Demonstration:
    """The kinetic-chain swing of ``config`` (defaults if None), sampled at
    ``config.sample_rate_hz`` from 0 to ``config.duration_s`` (module docstring).

    Raises:
        ConfigError: the contact ``config`` asks for cannot be made (:func:`solve_contact`).
    """
    cfg = config if config is not None else SwingDemoConfig()
    sol = solve_contact(cfg)
    n = int(round(cfg.duration_s * cfg.sample_rate_hz)) + 1
    t = np.linspace(0.0, cfg.duration_s, n)
    t_c = cfg.contact_time_s
    d_theta, _, d_wrist = sol.rates_radps
    theta = _angle_path(
        t, t_c, lead_s=t_c, after_s=cfg.turn_follow_through_s, q_c=sol.theta_rad, qd_c=d_theta
    )
    elbow = _angle_path(
        t,
        t_c,
        lead_s=cfg.elbow_time_s,
        after_s=cfg.follow_through_s,
        q_c=cfg.elbow_contact_rad,
        qd_c=0.0,
        q_start=cfg.elbow_start_rad,
    )
    wrist = _angle_path(
        t,
        t_c,
        lead_s=cfg.release_time_s,
        after_s=cfg.follow_through_s,
        q_c=sol.wrist_rad,
        qd_c=d_wrist,
    )
    pose = _chain(sol.normal, sol.basis, theta, elbow, wrist)
    quat = Rotation.from_matrix(pose.rotation).as_quat(scalar_first=True)
    return Demonstration(t, pose.sweet_spot_m, quat)


def contact_geometry(
    t_s: np.ndarray, position_m: np.ndarray, rotation: np.ndarray
) -> ContactGeometry | None:
    """The first contact of a bat path with the ball on the tee, or None if it never comes
    within ``CONTACT_DISTANCE_M``: the sweet spot's positions (T, 3) [m] and site frames
    (T, 3, 3) (x: the bat's axis, knob to barrel) at times (T,) [s].

    The instant of contact is interpolated linearly between the last sample apart and the first
    touching one (at 20 m/s the bat moves 4 cm between samples 2 ms apart), and the geometry is
    read there: the sweet spot's velocity (finite differences), the vertical offset of the ball's
    centre above the bat's closest axis point, and that point's distance from the barrel end (the
    barrel: the axis from 0.2 m before the sweet spot to the barrel end).
    """
    ball = BALL_REST_POSITION_M

    def closest(p: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        along = np.clip(
            np.einsum("...j,...j->...", ball - p, axis), -0.2, SWEET_SPOT_FROM_BARREL_END_M
        )
        return p + along[..., None] * axis, along

    axes = rotation[:, :, 0]
    point, _ = closest(position_m, axes)
    gap = np.linalg.norm(ball - point, axis=1) - CONTACT_DISTANCE_M
    touching = np.flatnonzero(gap <= 0.0)
    if touching.size == 0:
        return None
    k = int(touching[0])
    w = 1.0 if k == 0 else float(gap[k - 1] / (gap[k - 1] - gap[k]))  # from sample k-1 to k
    j = max(k - 1, 0)
    p = (1.0 - w) * position_m[j] + w * position_m[k]
    axis = (1.0 - w) * axes[j] + w * axes[k]
    axis /= np.linalg.norm(axis)
    velocity = np.gradient(position_m, t_s, axis=0)
    v = (1.0 - w) * velocity[j] + w * velocity[k]
    at, along = closest(p, axis)
    return ContactGeometry(
        sample=k,
        time_s=float((1.0 - w) * t_s[j] + w * t_s[k]),
        attack_angle_deg=math.degrees(math.atan2(v[2], math.hypot(v[0], v[1]))),
        direction_deg=math.degrees(math.atan2(v[1], v[0])),
        speed_mps=float(np.linalg.norm(v)),
        undercut_m=float(ball[2] - at[2]),
        from_barrel_end_m=float(SWEET_SPOT_FROM_BARREL_END_M - along),
    )
