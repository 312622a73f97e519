"""Inverse kinematics of a demonstrated swing with mink: the joint path that follows the bat.

At every demonstration sample mink solves a differential-IK quadratic program (a frame task on
the sweet-spot site, a posture task resolving the arm's one redundant DOF, joint position and
velocity limits), iterated to convergence and warm-started from the previous sample.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import mink
import mujoco
import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.swing.demonstration import Demonstration

REACH_POSITION_TOLERANCE_M = 0.01
"""A demonstration sample whose IK leaves the sweet spot further than this [m] from its target is
reported as a pose the arm cannot reach (or follow)."""

REACH_ORIENTATION_TOLERANCE_DEG = 5.0
"""Same, for the bat's orientation [deg]."""


class IKResult(NamedTuple):
    """Joint path solved by :func:`solve_ik` and its Cartesian tracking error."""

    t_s: np.ndarray  # (T,) sample times [s] (the demonstration's)
    q_rad: np.ndarray  # (T, 7) arm joint angles, shoulder to wrist [rad]
    position_m: np.ndarray  # (T, 3) sweet-spot position the solution reaches [m]
    quat_wxyz: np.ndarray  # (T, 4) sweet-spot site orientation the solution reaches
    position_error_m: np.ndarray  # (T,) distance to the demonstrated position [m]
    orientation_error_rad: np.ndarray  # (T,) angle between reached and demonstrated frames [rad]
    iterations: np.ndarray  # (T,) QP iterations spent per sample
    joint_limit_margin_rad: np.ndarray  # (7,) least distance to a joint limit [rad]; < 0: violated
    joint_speed_fraction: np.ndarray  # (7,) largest |q_k - q_{k-1}| / (dt v_max); <= 1 if obeyed

    def error_summary(self) -> dict[str, dict[str, float]]:
        """Max and RMS of the tracking errors, position in [mm] and orientation in [deg]."""
        errors = {
            "ik_position_error_mm": 1e3 * self.position_error_m,
            "ik_orientation_error_deg": np.degrees(self.orientation_error_rad),
        }
        return {
            name: {"max": float(np.max(x)), "rms": float(np.sqrt(np.mean(np.square(x))))}
            for name, x in errors.items()
        }


class _VelocityLimitFromPrevious(mink.VelocityLimit):
    """:class:`mink.VelocityLimit` measured from the previous sample's solution.

    mink's limit bounds one QP step, ``|dq| <= v_max dt``; the IK iterates several per sample,
    whose sum could exceed ``v_max dt``. This bounds ``|q + dq - q_prev| <= v_max dt`` instead, so
    the converged path obeys the velocity limit exactly."""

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


@dataclass(frozen=True, eq=False)
class IKSettings:
    """How :func:`solve_ik` weighs its tasks, iterates and checks (defaults fit the T-ball arm)."""

    posture_rad: np.ndarray | None = None
    """Posture the redundancy is resolved towards [rad], (7,); None: the first sample's solution."""
    position_cost: float = 1.0
    """Cost of the frame task's position error [per m]."""
    orientation_cost: float = 1.0
    """Cost of the frame task's orientation error [per rad]."""
    posture_cost: float = 1e-3
    """Cost of the posture task [per rad]."""
    damping: float = 1e-6
    """Levenberg-Marquardt damping of the QP."""
    limit_margin_rad: float = 0.0
    """Keep this far inside the joint ranges [rad]."""
    max_iterations: int = 20
    """QP steps per demonstration sample at most."""
    start_iterations: int = 150
    """Pseudo-time steps at most to reach the first sample from the start pose."""
    start_step_rad: float = 0.1
    """Largest move of a joint per pseudo-time step towards the first sample [rad]."""
    n_restarts: int = 16
    """Further starts for the first sample, uniform within the joint ranges, if it stalls."""
    restart_batch: int = 8
    """Restarts tried together before the closest exact solution is kept."""
    seed: int = 0
    """Seed of the restarts."""
    tolerance: float = 1e-7
    """A sample has converged when a QP step moves the joints less than this [rad]."""
    solver: str = "daqp"
    """The QP solver (a ``qpsolvers`` name)."""
    check_reach: bool = True
    """Raise if a sample's error exceeds :data:`REACH_POSITION_TOLERANCE_M` or
    :data:`REACH_ORIENTATION_TOLERANCE_DEG`."""


def _orientation_error_rad(quat_a: np.ndarray, quat_b: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions (w, x, y, z) [rad]. # (T, 4), (T, 4) -> (T,)"""
    dot = np.abs(np.einsum("ij,ij->i", quat_a, quat_b))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


class _Problem:
    """The QP of one demonstration: the arm's configuration, its tasks and its limits."""

    def __init__(
        self,
        model: mujoco.MjModel,
        joint_names: Sequence[str],
        site_name: str,
        *,
        q_start: np.ndarray,
        v_max: np.ndarray,
        s: IKSettings,
    ) -> None:
        self.model = model
        self.settings = s
        self.joint_names = list(joint_names)
        joint_ids = np.array([model.joint(name).id for name in joint_names])
        self.qadr = np.asarray(model.jnt_qposadr[joint_ids])
        self.lower, self.upper = model.jnt_range[joint_ids].T
        self.configuration = mink.Configuration(model, self.full(q_start))
        self.frame_task = mink.FrameTask(
            site_name, "site", position_cost=s.position_cost, orientation_cost=s.orientation_cost
        )
        self.posture_task = mink.PostureTask(model, cost=0.0)
        posture_cost_v = np.zeros(model.nv)
        posture_cost_v[model.jnt_dofadr[joint_ids]] = s.posture_cost
        self.posture_task.set_cost(posture_cost_v)
        self.tasks = [self.frame_task, self.posture_task]
        self.configuration_limit = mink.ConfigurationLimit(
            model, min_distance_from_limits=s.limit_margin_rad
        )
        self.start_step_limit = mink.VelocityLimit(
            model, {name: s.start_step_rad for name in joint_names}
        )
        self.velocity_limit = _VelocityLimitFromPrevious(
            model, {name: float(v) for name, v in zip(joint_names, v_max, strict=True)}
        )

    def full(self, q_arm: np.ndarray) -> np.ndarray:
        """The model's ``qpos`` with the arm at ``q_arm`` and everything else at ``qpos0``."""
        q = self.model.qpos0.copy()
        q[self.qadr] = q_arm
        return q

    def settle(self, limits: Sequence[mink.Limit], dt: float, budget: int) -> int:
        """Repeat QP steps ``q <- q + v dt`` until a step is below the tolerance; the count."""
        s = self.settings
        for it in range(1, budget + 1):
            velocity = mink.solve_ik(
                self.configuration,
                self.tasks,
                dt,
                solver=s.solver,
                damping=s.damping,
                limits=limits,
            )
            self.configuration.integrate_inplace(velocity, dt)
            if np.linalg.norm(velocity) * dt < s.tolerance:
                return it
        return budget

    def aim(self, demo: Demonstration, k: int) -> None:
        """Make demonstration sample ``k`` the frame task's target."""
        self.frame_task.set_target(
            mink.SE3.from_rotation_and_translation(mink.SO3(demo.quat_wxyz[k]), demo.position_m[k])
        )

    def first_sample(self, q_start: np.ndarray) -> int:
        """Converge on the first sample from ``q_start``, with restarts if that stalls; leave the
        configuration at the solution and return the iterations spent on it."""
        s = self.settings
        start_limits = [self.configuration_limit, self.start_step_limit]
        rng = np.random.default_rng(s.seed)
        seeds = [q_start] + [rng.uniform(self.lower, self.upper) for _ in range(s.n_restarts)]
        best: tuple[float, float, np.ndarray, int] | None = None  # (score, distance, q, iters)
        self.posture_task.set_target(self.full(q_start if s.posture_rad is None else s.posture_rad))
        for i, q_seed in enumerate(seeds):
            self.configuration.update(self.full(q_seed))
            iters = self.settle(start_limits, 1.0, s.start_iterations)
            error = self.frame_task.compute_error(self.configuration)
            seed_pos_err = float(np.linalg.norm(error[:3]))  # [m]
            seed_ori_err = float(np.linalg.norm(error[3:]))  # [rad]
            exact = seed_pos_err < 1e-4 and seed_ori_err < 1e-4
            score = 0.0 if exact else seed_pos_err + seed_ori_err
            distance = float(np.linalg.norm(self.configuration.q[self.qadr] - q_start))
            if best is None or (score, distance) < best[:2]:
                best = (score, distance, self.configuration.q[self.qadr].copy(), iters)
            if best[0] == 0.0 and i % s.restart_batch == 0:
                break  # an exact solution (from the start pose, or the closest of a batch)
        assert best is not None
        self.configuration.update(self.full(best[2]))
        self.posture_task.set_target(self.full(best[2] if s.posture_rad is None else s.posture_rad))
        # Settle once more with the path's posture target, so the path does not start with a jump.
        return best[3] + self.settle(start_limits, 1.0, s.start_iterations)


def solve_ik(
    model: mujoco.MjModel,
    demo: Demonstration,
    *,
    joint_names: Sequence[str],
    site_name: str,
    q_start_rad: np.ndarray,
    velocity_limits_radps: np.ndarray,
    settings: IKSettings | None = None,
) -> IKResult:
    """Joint angles that put the sweet-spot site on the demonstrated pose at every sample.

    Differential IK with mink: at each sample the QP

    ``min_dq  sum_i || c_i (J_i dq + e_i) ||^2 + damping ||dq||^2``
    ``s.t.    q_lo <= q + dq <= q_hi,   |q + dq - q_prev| <= v_max dt``

    with the frame task (``position_cost`` per metre, ``orientation_cost`` per radian) and the
    posture task (``posture_cost`` per radian; all in :class:`IKSettings`) is solved and ``q <- q +
    dq`` repeated until the step is below ``tolerance`` [rad] or ``max_iterations`` is reached; the
    next sample starts from this solution, so the path is continuous and obeys ``v_max`` between
    samples. The posture task pulls the arm's one redundant DOF towards ``posture_rad``; competing
    with the frame task in a weighted least-squares sense, it biases the frame error by a term
    proportional to ``posture_cost**2`` (``tests/test_imitation.py``).

    The first sample is solved from ``q_start_rad`` with up to ``start_iterations`` pseudo-time
    steps of at most ``start_step_rad`` per joint and no velocity limit. Near the workspace's edge
    a local solution can stall in a joint limit; then ``n_restarts`` further starts, uniform within
    the joint ranges (``seed``), are tried in batches of ``restart_batch`` until a batch holds an
    exact solution; the one closest to ``q_start_rad`` is kept.

    Args:
        model: A MuJoCo model holding the arm and its sweet-spot site; degrees of freedom other
            than ``joint_names`` (the ball's free joint) are held fixed.
        joint_names: The arm's joints, shoulder to wrist. # (7,)
        q_start_rad: Initial guess for the first sample, e.g. the ready pose [rad]. # (7,)
        velocity_limits_radps: Joint speed limits [rad/s]. # (7,)

    Raises:
        InvalidInputError: a demonstrated pose the arm cannot reach or follow (``check_reach``),
            naming the row and the remaining error.
    """
    s = settings if settings is not None else IKSettings()
    q_start = np.asarray(q_start_rad, dtype=float)
    v_max = np.asarray(velocity_limits_radps, dtype=float)
    p = _Problem(model, joint_names, site_name, q_start=q_start, v_max=v_max, s=s)
    p.aim(demo, 0)
    n = demo.n_samples
    iterations = np.zeros(n, dtype=int)
    iterations[0] = p.first_sample(q_start)
    # The path: warm-started, velocity-limited.
    q_path = np.empty((n, len(joint_names)))
    reached_pos = np.empty((n, 3))
    reached_quat = np.empty((n, 4))
    pos_err = np.zeros(n)
    ori_err = np.zeros(n)
    max_ori_err = math.radians(REACH_ORIENTATION_TOLERANCE_DEG)
    dt_samples = np.diff(demo.t_s, prepend=np.nan)
    site_id = model.site(site_name).id
    path_limits = [p.configuration_limit, p.velocity_limit]
    configuration = p.configuration
    for k in range(n):
        if k > 0:
            p.aim(demo, k)
            p.velocity_limit.q_previous = configuration.q.copy()
            iterations[k] = p.settle(path_limits, float(dt_samples[k]), s.max_iterations)
        q_path[k] = configuration.q[p.qadr]
        reached_pos[k] = configuration.data.site_xpos[site_id]
        mujoco.mju_mat2Quat(reached_quat[k], configuration.data.site_xmat[site_id])
        pos_err[k] = np.linalg.norm(reached_pos[k] - demo.position_m[k])
        ori_err[k] = _orientation_error_rad(reached_quat[k : k + 1], demo.quat_wxyz[k : k + 1])[0]
        if s.check_reach and (pos_err[k] > REACH_POSITION_TOLERANCE_M or ori_err[k] > max_ori_err):
            raise _unreachable(
                demo,
                k,
                p,
                q_path=q_path,
                errors=(pos_err, ori_err),
                v_max=v_max,
                dt_samples=dt_samples,
            )

    speed = np.abs(np.diff(q_path, axis=0)) / dt_samples[1:, None]
    return IKResult(
        t_s=demo.t_s.copy(),
        q_rad=q_path,
        position_m=reached_pos,
        quat_wxyz=reached_quat,
        position_error_m=pos_err,
        orientation_error_rad=ori_err,
        iterations=iterations,
        joint_limit_margin_rad=np.minimum(q_path - p.lower, p.upper - q_path).min(axis=0),
        joint_speed_fraction=(speed / v_max).max(axis=0),
    )


def _unreachable(
    demo: Demonstration,
    k: int,
    p: _Problem,
    *,
    q_path: np.ndarray,
    errors: tuple[np.ndarray, np.ndarray],
    v_max: np.ndarray,
    dt_samples: np.ndarray,
) -> InvalidInputError:
    """The error for demonstration row ``k``, saying why the IK could not follow it."""
    pos_err, ori_err = errors
    names = [name.split("/")[-1] for name in p.joint_names]
    step = np.abs(q_path[k] - q_path[k - 1]) / dt_samples[k] if k > 0 else 0.0 * v_max
    at_speed = [
        f"{names[j]} at its {v_max[j]:g} rad/s limit" for j in np.flatnonzero(step >= 0.999 * v_max)
    ]
    margin = np.minimum(q_path[k] - p.lower, p.upper - q_path[k])
    at_limit = [f"{names[j]} at its limit" for j in np.flatnonzero(margin < 1e-3)]
    if at_speed:
        why = f"follow this pose fast enough ({', '.join(at_speed)})"
    elif at_limit:
        why = f"reach this pose within its joint limits ({', '.join(at_limit)})"
    else:
        why = "reach this pose"
    return InvalidInputError(
        f"{demo.row_label(k)} (t = {demo.t_s[k]:.4f} s): the arm cannot {why}: the "
        f"closest solution leaves the sweet spot {1e3 * pos_err[k]:.1f} mm and "
        f"{math.degrees(ori_err[k]):.1f} deg from the demonstrated "
        f"{np.round(demo.position_m[k], 3).tolist()} m (allowed: "
        f"{1e3 * REACH_POSITION_TOLERANCE_M:.0f} mm, "
        f"{REACH_ORIENTATION_TOLERANCE_DEG:g} deg)"
    )
