"""Imitation: a demonstrated Cartesian swing -> joint paths (mink IK) -> movement primitive.

The first step of the paper's robot experiment (Peters & Schaal 2008, Sec. 4.2, Fig. 5): the
swing is "taught in by supervised learning" (Fig. 5(b)), a demonstration turned into the 7 joint
paths and fitted into the motor primitives of Eq. (13); this imitated swing does not hit the ball
well (Fig. 5(c)), which the episodic NAC then improves.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from nac_robot.errors import CheckpointError, ConfigError, InvalidInputError, PlanError
from nac_robot.primitives import PrimitiveFit, fit_primitive
from nac_robot.recording import EpisodeRecorder, Layout, RecorderOptions
from nac_robot.storage import jsonable, read_json, write_json
from nac_robot.storage.json_io import JSON
from nac_robot.swing.demonstration import Demonstration, load_demonstration
from nac_robot.swing.ik import IKResult, IKSettings, solve_ik
from nac_robot.swing.kinetic_chain import (
    ContactGeometry,
    SwingDemoConfig,
    contact_geometry,
    default_demonstration,
)
from nac_robot.swing.plan_torques import PlanTorques, plan_torques
from nac_robot.swing.plots import COLORS, plot_imitation
from nac_robot.swing.recording import VIEW_CAMERA, ball_flight
from nac_robot.tball import SwingBatch, TBallSimulator, append_flight
from nac_robot.tball.constants import (
    ARM_JOINTS,
    BALL_JOINT,
    BALL_REST_POSITION_M,
    JOINT_LOWER_RAD,
    JOINT_UPPER_RAD,
    N_ARM_JOINTS,
    READY_POSE_RAD,
    SWEET_SPOT_SITE,
)
from nac_robot.tball.outcome import tracking_rms_rad
from nac_robot.tball.world import build_model


@dataclass(frozen=True)
class ImitationConfig:
    """Settings of :func:`run_imitation` (the library functions take plain arguments)."""

    demo: SwingDemoConfig = field(default_factory=SwingDemoConfig)
    """The generated demonstration (used when no demonstration file is given)."""
    n_basis: int = 15
    """Gaussian basis functions per joint of the primitive: 7 x 15 = 105 weights for the learner.
    Fewer cannot follow the kinetic chain's accelerations: with 10 the primitive asks the wrist-yaw
    drive for 1.5x its peak torque where the demonstration asks 0.82x (the README's imitation
    section measures both)."""
    dmp_dt_s: float = 0.002
    """Integration step of the primitive [s] (500 Hz, the demonstration's rate)."""
    velocity_limits_radps: tuple[float, ...] = (12.0, 12.0, 15.0, 15.0, 20.0, 20.0, 20.0)
    """Joint speed limits of the IK path [rad/s], shoulder to wrist: a batting arm's shoulder
    turns at up to ~10-20 rad/s (human trunk-arm rotation in a swing), the distal joints faster."""
    ik_posture_cost: float = 1e-3
    """Weight of the posture task (per radian) relative to the frame task (per metre / radian)."""
    allow_undeliverable: bool = False
    """Go on when the plan's inverse-dynamics torques exceed a drive's limits
    (:mod:`~nac_robot.swing.plan_torques`), with a warning that names the joints; False stops the
    imitation with a :class:`~nac_robot.errors.PlanError` before the primitive is fitted."""
    n_threads: int = 0
    """Simulation threads; 0 uses every core."""
    record_every: int = 8
    """Keep every n-th physics step of the executed swing (8 x 0.25 ms = 2 ms) for the tracking
    error, the plots and the recording."""

    def __post_init__(self) -> None:
        if int(self.n_basis) != self.n_basis or self.n_basis < 2:
            raise ConfigError(f"n_basis must be an integer >= 2, got {self.n_basis!r}")
        if not (math.isfinite(self.dmp_dt_s) and 0.0 < self.dmp_dt_s <= 0.01):
            raise ConfigError(f"dmp_dt_s must be in (0, 0.01] s, got {self.dmp_dt_s!r}")
        if len(self.velocity_limits_radps) != N_ARM_JOINTS or not all(
            math.isfinite(v) and v > 0 for v in self.velocity_limits_radps
        ):
            raise ConfigError(
                f"velocity_limits_radps must be {N_ARM_JOINTS} positive numbers [rad/s], got "
                f"{self.velocity_limits_radps!r}"
            )
        if not (math.isfinite(self.ik_posture_cost) and self.ik_posture_cost >= 0):
            raise ConfigError(f"ik_posture_cost must be >= 0, got {self.ik_posture_cost!r}")
        if int(self.n_threads) != self.n_threads or self.n_threads < 0:
            raise ConfigError(
                f"n_threads must be an integer >= 0 (0: every core), got {self.n_threads!r}"
            )
        if int(self.record_every) != self.record_every or self.record_every < 1:
            raise ConfigError(f"record_every must be an integer >= 1, got {self.record_every!r}")


class ImitationSummary(NamedTuple):
    """What :func:`run_imitation` measured and wrote (``to_dict`` is ``summary.json``)."""

    ik_position_error_mm: dict[str, float]
    ik_orientation_error_deg: dict[str, float]
    plan_torques: dict[str, JSON]
    planned_contact: dict[str, JSON] | None
    contact_on_barrel: dict[str, JSON]
    dmp_fit_rmse_rad: dict[str, JSON]
    tracking_rmse_rad: dict[str, JSON]
    distance_m: float
    hit: bool
    launch_speed_mps: float
    launch_angle_deg: float
    details: dict[str, JSON]
    paths: dict[str, str]

    def to_dict(self) -> dict[str, JSON]:
        """JSON-ready (NaN -> None)."""
        return jsonable(self._asdict())  # type: ignore[no-any-return]


def _per_joint(values: np.ndarray) -> dict[str, float]:
    return {name.split("/")[-1]: float(v) for name, v in zip(ARM_JOINTS, values, strict=True)}


def sweet_spot_path(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """Sweet-spot positions in the world frame [m] ``(N, 3)`` by forward kinematics of full
    ``qpos`` rows or of arm joint angles [rad] (the rest at ``qpos0``) ``(N, nq|7)``."""
    return sweet_spot_frames(model, qpos)[0]


def sweet_spot_frames(model: mujoco.MjModel, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sweet-spot positions ``(N, 3)`` [m] and site frames ``(N, 3, 3)`` (x: the bat's axis) in the
    world frame, as :func:`sweet_spot_path`."""
    data = mujoco.MjData(model)
    site = model.site(SWEET_SPOT_SITE).id
    qadr = np.array([model.joint(name).qposadr[0] for name in ARM_JOINTS])
    pos = np.empty((qpos.shape[0], 3))
    rot = np.empty((qpos.shape[0], 3, 3))
    for i, row in enumerate(np.asarray(qpos, dtype=float)):
        if row.shape[0] == model.nq:
            data.qpos[:] = row
        else:
            data.qpos[:] = model.qpos0
            data.qpos[qadr] = row
        mujoco.mj_kinematics(model, data)
        pos[i] = data.site_xpos[site]
        rot[i] = data.site_xmat[site].reshape(3, 3)
    return pos, rot


class _Run(NamedTuple):
    """What the stages of one imitation produced (for its summary)."""

    ik: IKResult
    torques: PlanTorques
    fit: PrimitiveFit
    batch: SwingBatch
    executed: np.ndarray  # (N, 3) the executed sweet-spot path [m]
    paths: dict[str, str]  # the files written
    model: mujoco.MjModel  # the world it ran in
    contacts: dict[str, ContactGeometry | None]  # the DMP's and the executed swing's contact


class _Stages:
    """The progress bar over the imitation's stages, and each stage's wall time."""

    NAMES = ("model", "inverse kinematics", "plan torques", "DMP fit", "simulation", "outputs")

    def __init__(self, progress: bool, timings: dict[str, float]) -> None:
        self.timings = timings
        self.bar = tqdm(
            total=len(self.NAMES),
            desc="imitate",
            unit="stage",
            disable=not progress,
            bar_format="{desc}: {n_fmt}/{total_fmt} {bar} [{elapsed}] {postfix}",
        )

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        """Time the block as stage ``name`` and advance the bar past it."""
        self.bar.set_postfix_str(name)
        t0 = time.perf_counter()
        yield
        self.timings[name] = time.perf_counter() - t0
        self.bar.update(1)


def _stages(cfg: ImitationConfig, demo: Demonstration, out: Path, stages: _Stages) -> _Run:
    """Model, IK, fit, simulation and outputs, each a stage of the progress bar."""
    with stages("model"):
        model = build_model()
    with stages("inverse kinematics"):
        ik = solve_ik(
            model,
            demo,
            joint_names=ARM_JOINTS,
            site_name=SWEET_SPOT_SITE,
            q_start_rad=READY_POSE_RAD,
            velocity_limits_radps=np.array(cfg.velocity_limits_radps),
            settings=IKSettings(posture_cost=cfg.ik_posture_cost),
        )
    with stages("plan torques"):
        torques = plan_torques(model, ik.t_s, ik.q_rad)
        _check_deliverable(torques, cfg.allow_undeliverable)
    with stages("DMP fit"):
        fit = fit_primitive(ik.t_s, ik.q_rad, cfg.n_basis, dt_s=cfg.dmp_dt_s)
        primitive_path = fit.dmp.save(out / "primitive.npz")
    with stages("simulation"), TBallSimulator(model, n_threads=cfg.n_threads or None) as sim:
        batch = sim.simulate(
            fit.t_s, fit.q_rad[None], fit.qd_radps[None], record_every=cfg.record_every
        )
        executed, executed_rot = sweet_spot_frames(model, batch.qpos[0])  # (N, 3), (N, 3, 3)
    with stages("outputs"):
        dmp_path, dmp_rot = sweet_spot_frames(model, fit.q_rad)
        # the executed path up to the first record at or after contact: its velocity there is
        # the bat's before the ball's impulse, not a difference across it
        n = int(np.count_nonzero(batch.time_s < batch.outcomes[0].first_contact_s)) + 1
        contacts = {
            "DMP": contact_geometry(fit.t_s, dmp_path, dmp_rot),
            "executed": contact_geometry(batch.time_s[:n], executed[:n], executed_rot[:n]),
        }
        figure_path = plot_imitation(
            out / "imitation.png",
            demo=demo,
            ik=ik,
            fit=fit,
            batch=batch,
            dmp_path=dmp_path,
            executed=executed,
            contacts=contacts,
        )
        paths = (demo.position_m, ik.position_m, dmp_path, executed)
        recording_path = _record(out / "imitation.rrd", model, batch, paths)
    files = {
        "primitive": str(primitive_path),
        "summary": str(out / "summary.json"),
        "figure": str(figure_path),
        "recording": str(recording_path),
    }
    return _Run(ik, torques, fit, batch, executed, files, model, contacts)


def _check_deliverable(torques: PlanTorques, allow: bool) -> None:
    """Stop (or, if ``allow``, warn) when the plan asks more torque than a drive can give."""
    if torques.deliverable:
        return
    text = (
        f"the demonstration asks more than the drives can give: {torques.message()} "
        "(inverse-dynamics torque over the peak torque or the speed-torque line; slow the "
        "demonstration down, or pass --allow-undeliverable to go on)"
    )
    if not allow:
        raise PlanError(text)
    warnings.warn(text, stacklevel=3)


def run_imitation(
    config: ImitationConfig | None = None,
    out_dir: str | Path = "runs/imitation",
    demo_path: str | Path | None = None,
    *,
    progress: bool = True,
) -> ImitationSummary:
    """Demonstration -> IK (mink) -> DMP fit -> simulated swing -> files in ``out_dir`` (created).

    Writes ``primitive.npz`` (:meth:`nac_robot.primitives.DMP.save`, the file learn-swing starts
    from), ``summary.json`` (:meth:`ImitationSummary.to_dict`), ``imitation.png`` (demonstration
    vs IK vs DMP vs executed, Cartesian and per joint) and ``imitation.rrd`` (the demonstrated
    path, the arm, bat and ball over time).

    Args:
        demo_path: A demonstration file (:func:`~nac_robot.swing.demonstration.load_demonstration`);
            None generates :func:`~nac_robot.swing.demonstration.default_demonstration`.
        progress: Show a tqdm progress bar (on stderr).

    Raises:
        InvalidInputError: a bad demonstration file or a pose the arm cannot reach.
    """
    cfg = config if config is not None else ImitationConfig()
    wall0 = time.perf_counter()
    timings: dict[str, float] = {}
    # The demonstration first, so a bad file is reported before anything else happens.
    if demo_path is None:
        demo, source = default_demonstration(cfg.demo), "default"
    else:
        demo, source = load_demonstration(demo_path), str(demo_path)
    t_offset = float(demo.t_s[0])
    if t_offset != 0.0:
        demo = replace(demo, t_s=demo.t_s - t_offset)  # its times from 0, its row labels kept
    timings["demonstration"] = time.perf_counter() - wall0
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stages = _Stages(progress, timings)
    try:
        run = _stages(cfg, demo, out, stages)
    except BaseException:
        stages.bar.leave = False  # an error: clear the bar so the one-line message stands alone
        stages.bar.close()
        raise
    stages.bar.close()
    demo_info = {
        "source": source,
        "samples": demo.n_samples,
        "duration_s": demo.duration_s,
        "time_offset_s": t_offset,
        "peak_speed_mps": float(demo.speed_mps().max()),
        "config": asdict(cfg.demo) if demo_path is None else None,
    }
    summary = _summary(cfg, run, demo_info, timings, wall0)
    write_json(out / "summary.json", summary.to_dict(), indent=2)
    return summary


def _summary(
    cfg: ImitationConfig,
    run: _Run,
    demo_info: dict[str, JSON],
    timings: dict[str, float],
    wall0: float,
) -> ImitationSummary:
    """What the imitation measured: IK, fit and tracking errors, the swing, the stages' times."""
    ik, fit, batch = run.ik, run.fit, run.batch
    outcome = batch.outcomes[0]
    lag = batch.q_des_rad[0] - batch.q_arm_rad[0]  # (N, 7) desired - executed [rad]
    # the ball's impulse knocks the bat back at contact: the tracking up to it, and after
    first = outcome.first_contact_s
    rms_before, rms_after = tracking_rms_rad(batch, 0)
    k_contact = max(int(np.count_nonzero(batch.time_s < first)) - 1, 0)  # the last record before
    planned_at = sweet_spot_path(run.model, batch.q_des_rad[0][k_contact : k_contact + 1])[0]
    to_ball = run.executed - BALL_REST_POSITION_M
    i_close = int(np.argmin(np.linalg.norm(to_ball, axis=1)))
    fit_fraction = fit.rmse_rad / np.maximum(fit.motion_range_rad, 1e-12)
    joint_fraction = fit.rmse_rad / (JOINT_UPPER_RAD - JOINT_LOWER_RAD)
    lag_rms = np.sqrt(np.mean(lag**2, axis=0))
    rotation = Rotation.from_quat(ik.quat_wxyz, scalar_first=True).as_matrix()
    planned = contact_geometry(ik.t_s, ik.position_m, rotation)
    return ImitationSummary(
        **ik.error_summary(),
        plan_torques=run.torques.to_dict(),  # type: ignore[arg-type]
        planned_contact=None if planned is None else planned._asdict(),
        contact_on_barrel={
            name: None if c is None else c._asdict() for name, c in run.contacts.items()
        },
        dmp_fit_rmse_rad={
            "per_joint": _per_joint(fit.rmse_rad),
            "max": float(fit.rmse_rad.max()),
            "fraction_of_motion_range": _per_joint(fit_fraction),
            "fraction_of_joint_range": _per_joint(joint_fraction),
        },
        tracking_rmse_rad={
            "per_joint": _per_joint(lag_rms),
            "all": float(np.sqrt(np.mean(lag**2))),
            "max_abs_per_joint": _per_joint(np.abs(lag).max(axis=0)),
            "to_contact_per_joint": _per_joint(rms_before),
            "to_contact_max": float(rms_before.max()),
            "after_contact_per_joint": _per_joint(rms_after),
            "first_contact_s": first if math.isfinite(first) else None,
            "sweet_spot_error_at_contact_m": float(
                np.linalg.norm(run.executed[k_contact] - planned_at)
            ),
            "tracking": "computed torque (PD + the arm's inverse dynamics along the plan)",
        },
        distance_m=float(outcome.distance_m),
        hit=bool(outcome.hit),
        launch_speed_mps=float(outcome.launch_speed_mps),
        launch_angle_deg=float(outcome.launch_angle_deg),
        details={
            "demonstration": demo_info,
            "ik": {
                "iterations_total": int(ik.iterations.sum()),
                "iterations_first_sample": int(ik.iterations[0]),
                "joint_limit_margin_rad": _per_joint(ik.joint_limit_margin_rad),
                "joint_speed_fraction_of_limit": _per_joint(ik.joint_speed_fraction),
                "joint_range_rad": _per_joint(np.ptp(ik.q_rad, axis=0)),
                "q_start_rad": _per_joint(ik.q_rad[0]),
            },
            "primitive": {
                "n_basis": cfg.n_basis,
                "n_params": fit.dmp.n_params,
                "duration_s": fit.dmp.duration_s,
                "dt_s": fit.dmp.dt_s,
            },
            "outcome": outcome.to_dict(),
            "closest_approach": {
                "distance_m": float(np.linalg.norm(to_ball[i_close])),
                "sweet_spot_minus_ball_m": to_ball[i_close].tolist(),
                "time_s": float(batch.time_s[i_close]),
            },
            "timings_s": timings,
            "wall_seconds": time.perf_counter() - wall0,
            "config": {k: v for k, v in asdict(cfg).items() if k != "demo"},
        },
        paths=run.paths,
    )


def _record(
    path: Path, model: mujoco.MjModel, batch: SwingBatch, paths: Sequence[np.ndarray]
) -> Path:
    """``imitation.rrd``: the demonstrated, IK, DMP and executed sweet-spot ``paths`` [m] (static
    line strips under ``world/paths/``), the arm, bat and ball over the swing and the ball's
    flight to its landing with its trail and landing marker (episode 0), and the outcome under
    ``metrics/``; the 3D view opens from the scene's camera ``VIEW_CAMERA``."""
    time_s, qpos = batch.time_s, batch.qpos[0]
    ball_t = batch.ball_time_s[0] if batch.ball_time_s else np.zeros(0)
    ball_p = batch.ball_pos_m[0] if batch.ball_pos_m else np.zeros((0, 3))
    later = ball_t > time_s[-1]
    if later.any():  # the flight: the arm holds its last pose, the ball moves on
        adr = int(model.jnt_qposadr[model.joint(BALL_JOINT).id])
        time_s, qpos = append_flight(time_s, qpos, ball_t[later], ball_p[later], adr)
    o = batch.outcomes[0]
    layout = Layout(plots=(), view_camera=VIEW_CAMERA)  # one swing: its joint angles only
    options = RecorderOptions(layout=layout, joint_names=ARM_JOINTS)
    with EpisodeRecorder(path, model, options=options) as rec:
        for name, points in zip(COLORS, paths, strict=True):  # demonstration, IK, DMP, executed
            radius = 0.006 if name == "demonstration" else 0.003
            rec.log_path(f"world/paths/{name.lower()}", points, color=COLORS[name], radius_m=radius)
        slot = rec.log_episode(0, time_s, qpos, flight=ball_flight(o))
        scalars = {
            "distance_m": o.distance_m,
            "hit": float(o.hit),
            "peak_sweet_spot_speed_mps": o.peak_sweet_spot_speed_mps,
        }
        if o.hit:
            scalars |= {
                "launch_speed_mps": o.launch_speed_mps,
                "launch_angle_deg": o.launch_angle_deg,
            }
        rec.log_scalars(slot, {k: v for k, v in scalars.items() if math.isfinite(v)})
    return path


def ensure_imitation(imitation_dir: Path, *, progress: bool = True) -> Path:
    """Path of the imitated primitive; runs the imitation first if it is missing."""
    primitive = Path(imitation_dir) / "primitive.npz"
    if not primitive.is_file():
        run_imitation(out_dir=Path(imitation_dir), progress=progress)
        if not primitive.is_file():
            raise CheckpointError(f"the imitation ran but wrote no {primitive}")
    return primitive


def imitation_distance(imitation_dir: Path) -> float | None:
    """The imitated swing's distance [m] from its ``summary.json`` (None if there is none)."""
    try:
        d = read_json(Path(imitation_dir) / "summary.json").get("distance_m")
    except (OSError, InvalidInputError, CheckpointError):
        return None
    return float(d) if isinstance(d, int | float) else None
