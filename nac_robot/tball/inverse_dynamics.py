"""The arm's rigid-body inverse dynamics along a joint path, and the computed-torque feed-forward.

Along a desired path :math:`q_d(t), \\dot q_d(t), \\ddot q_d(t)` of the 7 arm joints, MuJoCo's
inverse dynamics (``mj_inverse``) with constraints and contacts off (the arm and the bat alone;
the ball and the tee held at rest in ``qpos0``) gives the joint torques

.. math::

    \\tau(t) = M(q_d)\\,\\ddot q_d + c(q_d, \\dot q_d) - \\tau_{passive}(q_d, \\dot q_d)

inertia (armature included), Coriolis and centrifugal terms, gravity, the transmission's
viscous damping, and the air's drag on the moving links and bat (MuJoCo's fluid forces at the
world's air density, part of the passive forces: e.g. 0.6 N m at the shoulder turning at
12 rad/s) (``qfrc_inverse``). ``assets/arm.xml`` routes the gravity compensation through
the actuators (``actuatorgravcomp``): it is part of every drive's torque whatever its control,
reported here as ``gravity_nm`` (``qfrc_gravcomp``).

**Computed-torque tracking** (Craig 1989, Sec. 10.5; Siciliano et al. 2009, Sec. 8.5.2): each
drive delivers

.. math::

    \\tau = k_p (q_d - q) + k_v (\\dot q_d - \\dot q) + \\tau_{ff}, \\qquad
    \\tau_{ff} = \\tau(t) - \\tau_g

the PD law on the tracking error plus the feed-forward of the dynamics along the plan, less the
gravity compensation the model already adds. Through the drives' position actuators
(:mod:`~nac_robot.tball.drives`) this is the control ``u = q_d + (k_v/k_p)\\dot q_d +
\\tau_{ff}/k_p``; the envelope of each drive still clamps the sum. Were the model exact and no
drive saturated, the arm would follow the plan exactly from a matching start.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.tball.constants import ARM_JOINTS


class PathTorques(NamedTuple):
    """Inverse-dynamics torques along joint paths; arrays (..., 7) like the path's."""

    torque_nm: np.ndarray
    """Joint torques the drives must deliver along the path, gravity included [N m]."""
    gravity_nm: np.ndarray
    """The gravity-compensation share of it, which the model's actuators add [N m]."""

    @property
    def feedforward_nm(self) -> np.ndarray:
        """The computed-torque feed-forward ``torque_nm - gravity_nm`` [N m]."""
        return self.torque_nm - self.gravity_nm


def arm_only(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``model`` with constraints (contacts, joint limits) off: the arm and the bat
    alone, as the drives see them; its sensors off too (they take no part in the dynamics, and
    the bat-ball distance sensor is a collision query: 8 % of an ``mj_inverse``)."""
    out = model.__copy__()
    out.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    out.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    return out


class ArmInverseDynamics:
    """``mj_inverse`` of the arm along batches of joint paths (module docstring).

    Args:
        model: any compiled model holding the arm of ``assets/arm.xml`` (the full world, say);
            a copy with constraints off is used, the non-arm joints held at ``qpos0`` at rest.
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = arm_only(model)
        self._data = mujoco.MjData(self.model)
        joints = [self.model.joint(name) for name in ARM_JOINTS]
        # the arm's entries as slices (one kinematic chain: consecutive addresses), so that the
        # loop over samples, one mj_inverse each, copies through views rather than indices
        self._qpos = _consecutive(np.array([j.qposadr[0] for j in joints]), "qpos")
        self._dof = _consecutive(np.array([j.dofadr[0] for j in joints]), "dof")

    def __call__(
        self, q_rad: np.ndarray, qd_radps: np.ndarray, qdd_radps2: np.ndarray
    ) -> PathTorques:
        """Torques along the samples of ``q_rad``, ``qd_radps``, ``qdd_radps2`` [rad, rad/s,
        rad/s^2], arrays of one shape (..., 7); raise :class:`InvalidInputError` if they do not
        fit or are not finite."""
        q, qd, qdd = (np.asarray(a, dtype=float) for a in (q_rad, qd_radps, qdd_radps2))
        if q.shape[-1:] != (len(ARM_JOINTS),) or qd.shape != q.shape or qdd.shape != q.shape:
            raise InvalidInputError(
                f"inverse dynamics needs joint angles, velocities and accelerations of one shape "
                f"(..., {len(ARM_JOINTS)}), got {q.shape}, {qd.shape}, {qdd.shape}"
            )
        if not (np.isfinite(q).all() and np.isfinite(qd).all() and np.isfinite(qdd).all()):
            raise InvalidInputError("inverse dynamics: the joint path contains NaN or inf")
        m, d = self.model, self._data
        fq, fv, fa = (np.ascontiguousarray(a.reshape(-1, a.shape[-1])) for a in (q, qd, qdd))
        tau = np.empty_like(fq)
        grav = np.empty_like(fq)
        d.qpos[:] = m.qpos0
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        qpos, qvel, qacc = d.qpos[self._qpos], d.qvel[self._dof], d.qacc[self._dof]
        inverse, gravcomp = d.qfrc_inverse[self._dof], d.qfrc_gravcomp[self._dof]
        for k in range(fq.shape[0]):
            qpos[:] = fq[k]
            qvel[:] = fv[k]
            qacc[:] = fa[k]
            mujoco.mj_inverse(m, d)
            tau[k] = inverse
            grav[k] = gravcomp
        return PathTorques(tau.reshape(q.shape), grav.reshape(q.shape))


def _consecutive(adr: np.ndarray, what: str) -> slice:
    """The addresses ``adr`` of the arm's joints as a slice; an :class:`InvalidInputError` if they
    are not consecutive (not the one chain of ``assets/arm.xml``)."""
    if not np.array_equal(adr, np.arange(adr[0], adr[0] + adr.size)):
        raise InvalidInputError(
            f"the arm's joints {ARM_JOINTS} need consecutive {what} addresses, got {adr}"
        )
    return slice(int(adr[0]), int(adr[0]) + adr.size)


__all__ = ["ArmInverseDynamics", "PathTorques", "arm_only"]
