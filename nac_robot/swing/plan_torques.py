"""Can the drives deliver a planned swing? Inverse dynamics along the IK's joint path.

The joint path ``q(t)`` of the inverse kinematics, with its velocities and accelerations by
finite differences, is run through the arm's inverse dynamics
(:class:`~nac_robot.tball.inverse_dynamics.ArmInverseDynamics`: ``mj_inverse``, the arm and the
bat alone): the joint torque the drives must deliver, gravity included. Each joint's drive is
then checked against the two limits of its envelope (:mod:`nac_robot.tball.drives`):

* the **peak torque** (current limit, ``actuatorfrcrange``), ``|tau| <= tau_peak``. Gravity
  counts here: ``assets/arm.xml`` routes the gravity compensation through the actuators
  (``actuatorgravcomp``), so it draws on the same current;
* the **speed-torque line** (supply voltage), ``-tau_stall - b qdot <= tau - tau_g <=
  tau_stall - b qdot``: the servo's share, without the gravity compensation ``tau_g`` that the
  model adds after the back-EMF line.

A ratio above 1 means the plan asks more than the drive can give at that instant; a torque whose
direction the back-EMF line forbids at that speed (beyond the no-load speed) has ratio infinity.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.tball.constants import ARM_JOINTS
from nac_robot.tball.drives import Drives
from nac_robot.tball.inverse_dynamics import ArmInverseDynamics


class PlanTorques(NamedTuple):
    """Inverse-dynamics torques of a joint path and their ratios to the drives' limits; every
    per-joint array is (7,), shoulder to wrist."""

    t_s: np.ndarray  # (T,) sample times [s]
    qvel_radps: np.ndarray  # (T, 7) joint velocities [rad/s]
    qacc_radps2: np.ndarray  # (T, 7) joint accelerations [rad/s^2]
    torque_nm: np.ndarray  # (T, 7) joint torques the drives must deliver, gravity included [N m]
    gravity_nm: np.ndarray  # (T, 7) the gravity-compensation share of it [N m]
    peak_ratio: np.ndarray  # (7,) max |tau| / tau_peak
    envelope_ratio: np.ndarray  # (7,) max of (tau - tau_g) / the speed-torque line's bound
    peak_time_s: np.ndarray  # (7,) when each joint's larger ratio occurs [s]

    @property
    def ratio(self) -> np.ndarray:
        """The larger of the two ratios per joint. # (7,)"""
        return np.maximum(self.peak_ratio, self.envelope_ratio)

    @property
    def deliverable(self) -> bool:
        """Whether every joint stays within both limits along the whole path."""
        return bool((self.ratio <= 1.0).all())

    def worst(self) -> tuple[str, float, float]:
        """(joint name, ratio, time [s]) of the largest ratio."""
        j = int(np.argmax(self.ratio))
        return ARM_JOINTS[j].split("/")[-1], float(self.ratio[j]), float(self.peak_time_s[j])

    def message(self) -> str:
        """One line naming every joint over its limits, worst first (empty if none is)."""
        over = [j for j in np.argsort(-self.ratio) if self.ratio[j] > 1.0]
        names = [name.split("/")[-1] for name in ARM_JOINTS]
        parts = [
            f"{names[j]} {self.ratio[j]:.2f}x at t = {self.peak_time_s[j]:.3f} s" for j in over
        ]
        return ", ".join(parts)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready per-joint figures (for the imitation's ``summary.json``)."""

        def per_joint(values: np.ndarray) -> dict[str, float]:
            return {n.split("/")[-1]: float(v) for n, v in zip(ARM_JOINTS, values, strict=True)}

        return {
            "deliverable": self.deliverable,
            "ratio": per_joint(self.ratio),
            "peak_torque_ratio": per_joint(self.peak_ratio),
            "envelope_ratio": per_joint(self.envelope_ratio),
            "time_of_max_ratio_s": per_joint(self.peak_time_s),
            "max_abs_torque_nm": per_joint(np.abs(self.torque_nm).max(axis=0)),
            "max_abs_speed_radps": per_joint(np.abs(self.qvel_radps).max(axis=0)),
            "gravity_counts_against": "peak torque (current limit), not the speed-torque line",
        }


def _envelope_ratio(tau_cmd: np.ndarray, qvel: np.ndarray, drives: Drives) -> np.ndarray:
    """Per sample and joint: the command over the speed-torque line's bound in its direction
    (0 for no torque, inf where the line allows none in that direction). # (T, 7)"""
    hi = drives.stall_torque_nm - drives.back_emf_nms_per_rad * qvel
    lo = -drives.stall_torque_nm - drives.back_emf_nms_per_rad * qvel
    bound = np.where(tau_cmd >= 0.0, hi, lo)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(
            tau_cmd == 0.0, 0.0, np.where(tau_cmd * bound > 0.0, tau_cmd / bound, np.inf)
        )
    return ratio


def plan_torques(model: mujoco.MjModel, t_s: np.ndarray, q_rad: np.ndarray) -> PlanTorques:
    """Inverse-dynamics torques of the arm joint path ``q_rad`` (T, 7) [rad] at times ``t_s``
    (T,) [s], and their ratios to each drive's peak torque and speed-torque line (module
    docstring). Velocities and accelerations are second-order finite differences
    (``np.gradient``); every other degree of freedom (ball, tee) is held at ``qpos0`` at rest.

    Raises:
        InvalidInputError: the arrays do not fit (shapes, fewer than 3 samples, time not
            increasing).
    """
    t = np.asarray(t_s, dtype=float)
    q = np.asarray(q_rad, dtype=float)
    if t.ndim != 1 or t.shape[0] < 3 or q.shape != (t.shape[0], len(ARM_JOINTS)):
        raise InvalidInputError(
            f"plan_torques needs times (T,) and joint angles (T, {len(ARM_JOINTS)}) with T >= 3, "
            f"got {t.shape} and {q.shape}"
        )
    if (np.diff(t) <= 0.0).any():
        raise InvalidInputError("plan_torques: time must be strictly increasing")
    qvel = np.gradient(q, t, axis=0, edge_order=2)
    qacc = np.gradient(qvel, t, axis=0, edge_order=2)
    inverse = ArmInverseDynamics(model)
    tau, grav = inverse(q, qvel, qacc)
    drives = Drives.from_model(inverse.model)
    peak = np.abs(tau) / drives.peak_torque_nm  # (T, 7)
    envelope = _envelope_ratio(tau - grav, qvel, drives)
    larger = np.maximum(peak, envelope)
    return PlanTorques(
        t_s=t,
        qvel_radps=qvel,
        qacc_radps2=qacc,
        torque_nm=tau,
        gravity_nm=grav,
        peak_ratio=peak.max(axis=0),
        envelope_ratio=envelope.max(axis=0),
        peak_time_s=t[np.argmax(larger, axis=0)],
    )


__all__ = ["PlanTorques", "plan_torques"]
