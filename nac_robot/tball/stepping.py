"""Stepping episodes one by one: the plain ``mj_step`` loop that ``mujoco.rollout`` replaces (the
reference it equals bit for bit, the benchmark's baseline), and which episode raised a warning."""

from __future__ import annotations

import os

import mujoco
import numpy as np

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
"""The state a rollout starts from and records: the full physics state."""


def default_n_threads() -> int:
    """Number of CPU cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover (non-Linux)
        return max(1, os.cpu_count() or 1)


def python_rollout(
    model: mujoco.MjModel, data: mujoco.MjData, initial_state: np.ndarray, control: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The plain ``mj_step`` loop from full physics states (B, nstate) under controls
    (B, nstep, nu), step k applying ``control[:, k]``: states (B, nstep, nstate) after each step
    and sensordata (B, nstep, nsensordata)."""
    nbatch, nstep, _ = control.shape
    state = np.empty((nbatch, nstep, mujoco.mj_stateSize(model, STATE_SPEC)))
    sensordata = np.empty((nbatch, nstep, model.nsensordata))
    for b in range(nbatch):
        mujoco.mj_resetData(model, data)
        mujoco.mj_setState(model, data, initial_state[b], STATE_SPEC)
        data.qacc_warmstart[:] = 0.0
        for k in range(nstep):
            data.ctrl[:] = control[b, k]
            mujoco.mj_step(model, data)
            mujoco.mj_getState(model, data, state[b, k], STATE_SPEC)
            sensordata[b, k] = data.sensordata
    return state, sensordata


def shared_state_indices(
    source: mujoco.MjModel, target: mujoco.MjModel
) -> tuple[np.ndarray, np.ndarray]:
    """Index arrays ``(src, dst)``: ``state_target[dst] = state_source[src]`` copies the time and
    the ``qpos``/``qvel`` of every joint of ``target``, found by name in ``source`` (full-physics
    states; neither model may have actuator activations)."""
    n_qpos = {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4}
    n_qvel = {int(mujoco.mjtJoint.mjJNT_FREE): 6, int(mujoco.mjtJoint.mjJNT_BALL): 3}
    src, dst = [0], [0]
    for j in range(target.njnt):
        t_j = target.joint(j)
        s_j = source.joint(t_j.name)
        kind = int(t_j.type[0])
        nq, nv = n_qpos.get(kind, 1), n_qvel.get(kind, 1)  # hinge and slide: 1 and 1
        src += [1 + int(s_j.qposadr[0]) + i for i in range(nq)]
        dst += [1 + int(t_j.qposadr[0]) + i for i in range(nq)]
        src += [1 + source.nq + int(s_j.dofadr[0]) + i for i in range(nv)]
        dst += [1 + target.nq + int(t_j.dofadr[0]) + i for i in range(nv)]
    return np.array(src), np.array(dst)


def attribute_warnings(
    model: mujoco.MjModel, init: np.ndarray, control: np.ndarray
) -> list[tuple[str, ...]]:
    """Rare path: rerun episode by episode on one MjData to know whose step warned.

    ``mujoco.rollout`` clears an MjData's warning counters at the start of each episode, so after
    a batch they show only the last episode each thread ran: a warning seen there triggers this
    rerun, but one raised earlier on the same thread is not seen. The simulator's per-episode
    checks of non-finite or implausibly fast states and of controls do not need the counters."""
    d = mujoco.MjData(model)
    out = []
    for b in range(init.shape[0]):
        python_rollout(model, d, init[b : b + 1], control[b : b + 1])
        out.append(
            tuple(
                f"MuJoCo {mujoco.mjtWarning(i).name} x{w.number}"
                for i, w in enumerate(d.warning)
                if w.number
            )
        )
        for w in d.warning:
            w.number = 0
    return out
