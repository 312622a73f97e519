"""Imitation: a demonstrated Cartesian swing -> joint paths (mink IK) -> movement primitives.

This is the first step of the paper's robot experiment (Peters & Schaal 2008, Sec. 4.2, Fig. 5):
the swing is "taught in by supervised learning" (Fig. 5(b)), i.e. a demonstration is turned into
the 7 joint paths and fitted into the motor primitives of Eq. (13); executed on the robot this
imitated swing does not hit the ball well (Fig. 5(c)), which the episodic NAC then improves.

Pipeline (:func:`run_imitation`):

1. :func:`solve_ik`: at every demonstration sample, mink solves a differential-IK quadratic program
   (a :class:`mink.FrameTask` on the sweet-spot site, position and orientation; a
   :class:`mink.PostureTask` resolving the arm's one redundant DOF; :class:`mink.ConfigurationLimit`
   and a joint velocity limit), iterated to convergence and warm-started from the previous sample,
   so the joint path is continuous and never moves faster than the velocity limits allow.
2. :func:`fit_primitive`: the 7 joint paths are fitted into one DMP with a shared phase
   (:meth:`nac_robot.dmp.DMP.fit`) and the fit error per joint is measured.
3. The primitive's rollout is executed in the T-ball world (servo lag, contact, flight), and the
   outputs are written: ``primitive.npz``, ``summary.json``, ``imitation.png``, ``imitation.rrd``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import mink
import mujoco
import numpy as np

from nac_robot.demonstration import Demonstration
from nac_robot.errors import InvalidInputError

REACH_POSITION_TOLERANCE_M = 0.01
"""A demonstration sample whose IK leaves the sweet spot further than this [m] from its target is
reported as a pose the arm cannot reach (or follow)."""

REACH_ORIENTATION_TOLERANCE_DEG = 5.0
"""Same, for the bat's orientation [deg]."""


class IKResult(NamedTuple):
    """Joint path solved by :func:`solve_ik` and its Cartesian tracking error.

    Attributes:
        t_s: Sample times [s] (the demonstration's). # (T,)
        q_rad: Arm joint angles, shoulder to wrist [rad]. # (T, 7)
        position_m: Sweet-spot position the solution reaches [m]. # (T, 3)
        quat_wxyz: Sweet-spot site orientation the solution reaches. # (T, 4)
        position_error_m: Distance to the demonstrated position [m]. # (T,)
        orientation_error_rad: Rotation angle between reached and demonstrated frames [rad]. # (T,)
        iterations: QP iterations spent per sample. # (T,)
        joint_limit_margin_rad: Smallest distance to a joint limit along the path, per joint
            [rad]; negative means a violation. # (7,)
        joint_speed_fraction: Largest |q_k - q_{k-1}| / (dt v_max) along the path, per joint
            (<= 1 when the velocity limits hold). # (7,)
    """

    t_s: np.ndarray
    q_rad: np.ndarray
    position_m: np.ndarray
    quat_wxyz: np.ndarray
    position_error_m: np.ndarray
    orientation_error_rad: np.ndarray
    iterations: np.ndarray
    joint_limit_margin_rad: np.ndarray
    joint_speed_fraction: np.ndarray

    def error_summary(self) -> dict[str, dict[str, float]]:
        """Max and RMS of the tracking errors, position in [mm] and orientation in [deg]."""
        pos_mm = 1e3 * self.position_error_m
        ori_deg = np.degrees(self.orientation_error_rad)
        return {
            "ik_position_error_mm": _max_rms(pos_mm),
            "ik_orientation_error_deg": _max_rms(ori_deg),
        }


def _max_rms(x: np.ndarray) -> dict[str, float]:
    return {"max": float(np.max(x)), "rms": float(np.sqrt(np.mean(np.square(x))))}


class _VelocityLimitFromPrevious(mink.VelocityLimit):
    """:class:`mink.VelocityLimit` measured from the previous sample's solution.

    mink's limit bounds one QP step, ``|dq| <= v_max dt``. The IK iterates several QP steps per
    demonstration sample; bounding each of them would let their sum exceed ``v_max dt``. This
    subclass bounds the displacement from the previous sample's joint angles instead,
    ``|q + dq - q_prev| <= v_max dt``, so the converged path obeys the velocity limit exactly.
    """

    def __init__(self, model: mujoco.MjModel, velocities: dict[str, float]) -> None:
        super().__init__(model, velocities)
        jids = [model.joint(name).id for name in velocities]
        self._qpos_indices = np.asarray(model.jnt_qposadr[jids])
        self.q_previous: np.ndarray | None = None

    def compute_qp_inequalities(
        self, configuration: mink.Configuration, dt: float
    ) -> mink.Constraint:
        if self.projection_matrix is None:
            return mink.Constraint()
        if self.q_previous is None:  # first sample: no previous one; fall back to mink's limit
            return super().compute_qp_inequalities(configuration, dt)
        offset = configuration.q[self._qpos_indices] - self.q_previous[self._qpos_indices]
        G = np.vstack([self.projection_matrix, -self.projection_matrix])
        h = np.hstack([dt * self.limit - offset, dt * self.limit + offset])
        return mink.Constraint(G=G, h=h)


def _orientation_error_rad(quat_a: np.ndarray, quat_b: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions (w, x, y, z) [rad]. # (T, 4), (T, 4) -> (T,)"""
    dot = np.abs(np.einsum("ij,ij->i", quat_a, quat_b))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


def _iterate(
    configuration: mink.Configuration,
    tasks: Sequence[mink.Task],
    limits: Sequence[mink.Limit],
    dt: float,
    budget: int,
    tolerance: float,
    solver: str,
    damping: float,
) -> int:
    """Repeat QP steps ``q <- q + v dt`` until the step is below ``tolerance``; return the count."""
    for it in range(1, budget + 1):
        velocity = mink.solve_ik(
            configuration, tasks, dt, solver=solver, damping=damping, limits=limits
        )
        configuration.integrate_inplace(velocity, dt)
        if np.linalg.norm(velocity) * dt < tolerance:
            return it
    return budget


def _frame_error(configuration: mink.Configuration, task: mink.FrameTask) -> tuple[float, float]:
    """(position error [m], orientation error [rad]) of the frame task at ``configuration``."""
    error = task.compute_error(configuration)
    return float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))


def solve_ik(
    model: mujoco.MjModel,
    demo: Demonstration,
    *,
    joint_names: Sequence[str],
    site_name: str,
    q_start_rad: np.ndarray,
    velocity_limits_radps: np.ndarray,
    posture_rad: np.ndarray | None = None,
    position_cost: float = 1.0,
    orientation_cost: float = 1.0,
    posture_cost: float = 1e-3,
    damping: float = 1e-6,
    limit_margin_rad: float = 0.0,
    max_iterations: int = 20,
    start_iterations: int = 300,
    start_step_rad: float = 0.1,
    n_restarts: int = 32,
    seed: int = 0,
    tolerance: float = 1e-7,
    solver: str = "daqp",
    check_reach: bool = True,
) -> IKResult:
    """Joint angles that put the sweet-spot site on the demonstrated pose at every sample.

    Differential IK with mink: at each sample the QP

    ``min_dq  sum_i || c_i (J_i dq + e_i) ||^2 + damping ||dq||^2``
    ``s.t.    q_lo <= q + dq <= q_hi,   |q + dq - q_prev| <= v_max dt``

    with the frame task (cost ``position_cost`` per metre and ``orientation_cost`` per radian)
    and the posture task (``posture_cost`` per radian) is solved and ``q <- q + dq`` repeated
    until the step is below ``tolerance`` [rad] or ``max_iterations`` is reached; the next sample
    starts from this solution (warm start), so the path is continuous and obeys the velocity limit
    ``v_max`` between samples. The posture task pulls the arm's one redundant DOF towards
    ``posture_rad`` with a weight 1e-3 that of the frame task, which biases the frame error by
    only ~(1e-3)^2 rad ~ micrometres.

    The first sample is solved from ``q_start_rad`` (the arm moves there before the swing) with
    up to ``start_iterations`` pseudo-time steps of at most ``start_step_rad`` per joint and no
    velocity limit. Near the edge of the workspace a local solution can stall in a joint limit;
    then ``n_restarts`` further starts, drawn uniformly within the joint ranges (``seed``), are
    tried and the exact solution closest to ``q_start_rad`` is kept.

    Args:
        model: A MuJoCo model holding the arm and its sweet-spot site. Degrees of freedom other
            than ``joint_names`` (e.g. the ball's free joint) are held fixed.
        demo: The demonstrated sweet-spot path (its times are used as they are).
        joint_names: The arm's joints, shoulder to wrist. # (7,)
        site_name: The sweet-spot site.
        q_start_rad: Initial guess for the first sample, e.g. the ready pose [rad]. # (7,)
        velocity_limits_radps: Joint speed limits [rad/s]. # (7,)
        posture_rad: Posture the redundancy is resolved towards [rad]; None = the first
            sample's solution, so the path keeps the arm's configuration it started with.
        limit_margin_rad: Keep this far inside the joint ranges [rad].
        check_reach: Raise if a sample's error exceeds :data:`REACH_POSITION_TOLERANCE_M` or
            :data:`REACH_ORIENTATION_TOLERANCE_DEG`.

    Raises:
        InvalidInputError: a demonstrated pose the arm cannot reach or follow (``check_reach``),
            naming the row and the remaining error.
    """
    joint_ids = np.array([model.joint(name).id for name in joint_names])
    qadr = np.asarray(model.jnt_qposadr[joint_ids])
    lower, upper = model.jnt_range[joint_ids].T
    q_start_rad = np.asarray(q_start_rad, dtype=float)
    v_max = np.asarray(velocity_limits_radps, dtype=float)

    def full(q_arm: np.ndarray) -> np.ndarray:
        q = model.qpos0.copy()
        q[qadr] = q_arm
        return q

    configuration = mink.Configuration(model, full(q_start_rad))
    frame_task = mink.FrameTask(
        site_name, "site", position_cost=position_cost, orientation_cost=orientation_cost
    )
    posture_task = mink.PostureTask(model, cost=0.0)
    posture_cost_v = np.zeros(model.nv)
    posture_cost_v[model.jnt_dofadr[joint_ids]] = posture_cost
    posture_task.set_cost(posture_cost_v)
    tasks = [frame_task, posture_task]
    configuration_limit = mink.ConfigurationLimit(model, min_distance_from_limits=limit_margin_rad)
    start_step_limit = mink.VelocityLimit(model, {name: start_step_rad for name in joint_names})
    velocity_limit = _VelocityLimitFromPrevious(
        model, {name: float(v) for name, v in zip(joint_names, v_max, strict=True)}
    )

    def target(k: int) -> mink.SE3:
        rotation = mink.SO3(demo.quat_wxyz[k])
        return mink.SE3.from_rotation_and_translation(rotation, demo.position_m[k])

    # --- first sample: converge from the start pose, with restarts if that stalls ---------------
    frame_task.set_target(target(0))
    start_limits = [configuration_limit, start_step_limit]
    rng = np.random.default_rng(seed)
    seeds = [q_start_rad] + [rng.uniform(lower, upper) for _ in range(n_restarts)]
    best: tuple[float, float, np.ndarray, int] | None = None  # (error score, distance, q, iters)
    for i, q_seed in enumerate(seeds):
        configuration.update(full(q_seed))
        posture_task.set_target(full(q_start_rad if posture_rad is None else posture_rad))
        iters = _iterate(
            configuration, tasks, start_limits, 1.0, start_iterations, tolerance, solver, damping
        )
        pos_err, ori_err = _frame_error(configuration, frame_task)
        exact = pos_err < 1e-4 and ori_err < 1e-4
        score = 0.0 if exact else pos_err + ori_err
        distance = float(np.linalg.norm(configuration.q[qadr] - q_start_rad))
        if best is None or (score, distance) < best[:2]:
            best = (score, distance, configuration.q[qadr].copy(), iters)
        if i == 0 and exact:
            break  # the start pose leads to an exact solution: no restarts needed
    assert best is not None
    configuration.update(full(best[2]))
    posture_task.set_target(full(best[2] if posture_rad is None else posture_rad))
    # Settle once more with the path's posture target, so the path does not start with a jump.
    extra = _iterate(
        configuration, tasks, start_limits, 1.0, start_iterations, tolerance, solver, damping
    )

    # --- the path: warm-started, velocity-limited ------------------------------------------------
    n = demo.n_samples
    q_path = np.empty((n, len(joint_names)))
    reached_pos = np.empty((n, 3))
    reached_quat = np.empty((n, 4))
    iterations = np.zeros(n, dtype=int)
    iterations[0] = best[3] + extra
    dt_samples = np.diff(demo.t_s, prepend=np.nan)
    site_id = model.site(site_name).id
    path_limits = [configuration_limit, velocity_limit]
    for k in range(n):
        if k > 0:
            frame_task.set_target(target(k))
            velocity_limit.q_previous = configuration.q.copy()
            iterations[k] = _iterate(
                configuration,
                tasks,
                path_limits,
                float(dt_samples[k]),
                max_iterations,
                tolerance,
                solver,
                damping,
            )
        q_path[k] = configuration.q[qadr]
        reached_pos[k] = configuration.data.site_xpos[site_id]
        mujoco.mju_mat2Quat(reached_quat[k], configuration.data.site_xmat[site_id])

    pos_err = np.linalg.norm(reached_pos - demo.position_m, axis=1)
    ori_err = _orientation_error_rad(reached_quat, demo.quat_wxyz)
    margin = np.minimum(q_path - lower, upper - q_path).min(axis=0)
    speed = np.abs(np.diff(q_path, axis=0)) / dt_samples[1:, None]
    speed_fraction = (speed / v_max).max(axis=0)
    if check_reach:
        bad = (pos_err > REACH_POSITION_TOLERANCE_M) | (
            ori_err > math.radians(REACH_ORIENTATION_TOLERANCE_DEG)
        )
        if bad.any():
            k = int(np.argmax(bad))
            why = "reach" if k == 0 else "reach or follow within its joint and velocity limits"
            raise InvalidInputError(
                f"{demo.row_label(k)} (t = {demo.t_s[k]:.4f} s): the arm cannot {why} this pose: "
                f"the closest solution leaves the sweet spot {1e3 * pos_err[k]:.1f} mm and "
                f"{math.degrees(ori_err[k]):.1f} deg from it (allowed: "
                f"{1e3 * REACH_POSITION_TOLERANCE_M:.0f} mm, {REACH_ORIENTATION_TOLERANCE_DEG:g} "
                f"deg); sweet spot demanded at {np.round(demo.position_m[k], 3).tolist()} m"
            )
    return IKResult(
        t_s=demo.t_s.copy(),
        q_rad=q_path,
        position_m=reached_pos,
        quat_wxyz=reached_quat,
        position_error_m=pos_err,
        orientation_error_rad=ori_err,
        iterations=iterations,
        joint_limit_margin_rad=margin,
        joint_speed_fraction=speed_fraction,
    )
