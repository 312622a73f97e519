"""The swing jobs' figures: the learning curve of learn-swing and the imitation's comparison,
drawn with matplotlib's object API (no pyplot: no display, no global backend, nothing to close).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from nac_robot.primitives import PrimitiveFit
from nac_robot.storage import atomic_replace, read_json
from nac_robot.swing.records import UpdateRecord, update_name
from nac_robot.tball.constants import (
    ARM_JOINTS,
    BALL_RADIUS_M,
    BALL_REST_POSITION_M,
    BAT_BARREL_RADIUS_M,
    SHOULDER_POSITION_M,
    SWEET_SPOT_FROM_BARREL_END_M,
)
from nac_robot.tball.outcome import tracking_rms_rad

if TYPE_CHECKING:
    from nac_robot.swing.demonstration import Demonstration
    from nac_robot.swing.ik import IKResult
    from nac_robot.swing.kinetic_chain import ContactGeometry
    from nac_robot.tball import SwingBatch


def save_figure(fig: Figure, path: Path, *, dpi: int) -> None:
    """Save a figure to ``path`` atomically (a reader never sees half a PNG)."""
    with atomic_replace(path, suffix=path.suffix) as tmp:
        fig.savefig(tmp, dpi=dpi)


def plot_learning_curve(
    path: Path,
    out: Path,
    history: Sequence[UpdateRecord],
    reference_distance_m: float | None,
    final: tuple[float, float] | None = None,
) -> None:
    """Distance and return against episodes: every exploration episode, the batch means, the mean
    policy at the number of episodes it was learned from, ``final`` (distance [m], return) after
    the last update, and the imitation's distance as the reference line."""
    ep, dist, ret = [], [], []
    x_mean, d_mean, r_mean = [], [], []
    for h in history:
        rec = read_json(out / "updates" / f"{update_name(h.update)}.json")
        for e in rec["episodes"]:
            ep.append(e["episode"] + 1)
            dist.append(e["outcome"]["distance_m"] or 0.0)
            ret.append(e["return"])
        x_mean.append(rec["episodes"][0]["episode"])  # learned from the episodes before this batch
        d_mean.append(h.mean_policy_distance_m)
        r_mean.append(h.mean_policy_return)
    if final is not None and history:
        x_mean.append(history[-1].episodes)
        d_mean.append(final[0])
        r_mean.append(final[1])
    x_batch = [h.episodes for h in history]
    fig = Figure(figsize=(8, 6.5))
    axes = fig.subplots(2, 1, sharex=True)
    panels = (
        (axes[0], dist, [h.mean_distance_m for h in history], d_mean, "tab:blue",
         "distance scored [m] (fair carry)"),
        (axes[1], ret, [h.mean_return for h in history], r_mean, "tab:green", "return [m]"),
    )  # fmt: skip
    for ax, per_episode, batch_mean, mean_policy, colour, ylabel in panels:
        ax.plot(ep, per_episode, ".", ms=3, alpha=0.35, color=colour, label="exploration episodes")
        ax.plot(x_batch, batch_mean, "-", color=colour, label="batch mean")
        ax.plot(x_mean, mean_policy, "-o", ms=3, color="k", label="mean policy (no exploration)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    if reference_distance_m is not None:
        axes[0].axhline(
            reference_distance_m, ls="--", color="tab:red",
            label=f"imitation ({reference_distance_m:.2f} m)",
        )  # fmt: skip
    for ax in axes:
        ax.legend(loc="best", fontsize=8)
    axes[1].set_xlabel("episodes")
    fig.suptitle("learn-swing: episodic NAC on the T-ball swing")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


COLORS = {
    "demonstration": (0.10, 0.45, 0.85),
    "IK": (0.95, 0.55, 0.10),
    "DMP": (0.20, 0.65, 0.25),
    "executed": (0.85, 0.15, 0.15),
}


def _plot_barrel_contact(ax: Axes, contacts: dict[str, ContactGeometry | None]) -> None:
    """The barrel's last 30 cm seen from the ball's side, to scale, with the ball where each swing
    first meets it: its centre along the axis from the barrel end, and its height above the bat's
    axis (the undercut that gives backspin)."""
    r_bat, r_ball = BAT_BARREL_RADIUS_M * 100, BALL_RADIUS_M * 100
    ax.add_patch(Rectangle((0.0, -r_bat), 30.0, 2 * r_bat, color="0.75", alpha=0.6))
    ax.axvline(SWEET_SPOT_FROM_BARREL_END_M * 100, color="k", lw=0.8, ls=":")
    ax.text(SWEET_SPOT_FROM_BARREL_END_M * 100, -r_bat - 0.6, "sweet spot", ha="center",
            va="top", fontsize=8)  # fmt: skip
    for name, c in contacts.items():
        if c is None:
            continue
        x, z = c.from_barrel_end_m * 100, c.undercut_m * 100
        ax.add_patch(Circle((x, z), r_ball, fill=False, color=COLORS[name], lw=1.5))
        ax.plot(x, z, "o", color=COLORS[name], ms=4,
                label=f"{name}: {x:.1f} cm from the end, {z:.1f} cm above")  # fmt: skip
    ax.set(xlim=(30.0, -2.0), ylim=(-r_bat - 3.0, r_bat + r_ball + 4.0),
           xlabel="from the barrel end [cm]", ylabel="height above the axis [cm]",
           title="first contact on the barrel")  # fmt: skip
    ax.set_aspect("equal")
    ax.legend(fontsize=7, loc="upper left")


def plot_imitation(
    path: Path,
    *,
    demo: Demonstration,
    ik: IKResult,
    fit: PrimitiveFit,
    batch: SwingBatch,
    dmp_path: np.ndarray,
    executed: np.ndarray,
    contacts: dict[str, ContactGeometry | None] | None = None,
) -> Path:
    """Demonstration vs IK vs DMP vs executed: sweet spot (top view, height, speed), 7 joints,
    and where the DMP's and the executed swing's bat first meet the ball on the barrel."""
    t_exec = batch.time_s
    paths = {
        "demonstration": (demo.t_s, demo.position_m),
        "IK": (ik.t_s, ik.position_m),
        "DMP": (fit.t_s, dmp_path),
        "executed": (t_exec, executed),
    }
    fig = Figure(figsize=(17, 11))
    axes = fig.subplots(3, 4)
    fig.subplots_adjust(left=0.05, right=0.98, bottom=0.05, top=0.93, wspace=0.3, hspace=0.35)
    ax_top, ax_z, ax_v, ax_note = axes[0]
    for name, (t, p) in paths.items():
        style = {"color": COLORS[name], "lw": 2.5 if name == "demonstration" else 1.3}
        if name == "IK":
            style["ls"] = "--"
        ax_top.plot(p[:, 0], p[:, 1], label=name, **style)
        ax_z.plot(t, p[:, 2], **style)
        speed = np.linalg.norm(np.gradient(p, t, axis=0), axis=1)
        ax_v.plot(t, speed, **style)
    ball_xy = (float(BALL_REST_POSITION_M[0]), float(BALL_REST_POSITION_M[1]))
    ax_top.add_patch(Circle(ball_xy, BALL_RADIUS_M, color="k", alpha=0.4))
    ax_top.plot(*SHOULDER_POSITION_M[:2], "k+", ms=10)
    ax_top.set(xlabel="x [m] (field direction)", ylabel="y [m]", title="sweet spot, top view")
    ax_top.set_aspect("equal")
    ax_top.legend(loc="lower left", fontsize=8)
    ball_z = BALL_REST_POSITION_M[2]
    ax_z.axhline(ball_z, color="k", lw=0.8, ls=":")
    ax_z.axhspan(ball_z - BALL_RADIUS_M, ball_z + BALL_RADIUS_M, color="k", alpha=0.1)
    ax_z.set(xlabel="t [s]", ylabel="z [m]", title="sweet-spot height (band: the ball)")
    ax_v.set(xlabel="t [s]", ylabel="speed [m/s]", title="sweet-spot speed")
    o = batch.outcomes[0]
    err = ik.error_summary()
    lag = batch.q_des_rad - batch.q_arm_rad
    note = [
        f"IK position error: max {err['ik_position_error_mm']['max']:.3f} mm",
        f"                   RMS {err['ik_position_error_mm']['rms']:.3f} mm",
        f"IK orientation error: max {err['ik_orientation_error_deg']['max']:.4f} deg",
        f"DMP fit RMSE (max joint): {fit.rmse_rad.max():.2e} rad",
        f"tracking RMSE to contact: {tracking_rms_rad(batch, 0)[0].max():.4f} rad",
        f"  (worst joint); all: {np.sqrt(np.mean(lag**2)):.3f} rad",
        f"hit: {o.hit}   distance: {o.distance_m:.2f} m",
        f"launch: {o.launch_speed_mps:.1f} m/s at {o.launch_angle_deg:.1f} deg",
        f"peak sweet-spot speed: {o.peak_sweet_spot_speed_mps:.1f} m/s",
        f"at contact: {o.sweet_spot_speed_at_contact_mps:.1f} m/s,",
        f"  {100 * o.impact_from_barrel_end_m:.1f} cm from the barrel end",
    ]
    ax_note.axis("off")
    text_style = {"va": "top", "family": "monospace", "fontsize": 9}
    ax_note.text(0.0, 1.0, "\n".join(note), transform=ax_note.transAxes, **text_style)
    joint_axes = list(axes[1]) + list(axes[2])
    for j, (ax, name) in enumerate(zip(joint_axes, ARM_JOINTS, strict=False)):
        ax.plot(ik.t_s, ik.q_rad[:, j], color=COLORS["IK"], lw=2.0, ls="--", label="IK")
        ax.plot(fit.t_s, fit.q_rad[:, j], color=COLORS["DMP"], lw=1.3, label="DMP (desired)")
        q_exec = batch.q_arm_rad[0, :, j]
        ax.plot(t_exec, q_exec, color=COLORS["executed"], lw=1.3, label="executed")
        ax.set(title=name.split("/")[-1], xlabel="t [s]", ylabel="q [rad]")
    joint_axes[0].legend(fontsize=8)
    _plot_barrel_contact(joint_axes[-1], contacts or {})
    fig.suptitle("Imitation: demonstration -> mink IK -> DMP -> executed in the T-ball world")
    save_figure(fig, path, dpi=90)
    return path
