"""The recorded states of a simulated batch: every n-th swing-phase state, and the ball's path,
MuJoCo's until its launch and the free flight's after it, so that a recording shows the ball
landing where the outcome says."""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from nac_robot.tball.continuation import FLIGHT_ODE, EpisodeEnds
from nac_robot.tball.free_flight import interpolate_path
from nac_robot.tball.outcome import SwingBatch, SwingOutcome
from nac_robot.tball.readouts import QPOS_IN_STATE


class Recorded(NamedTuple):
    """The recorded states of one part of a batch (:class:`~nac_robot.tball.outcome.SwingBatch`)."""

    time_s: np.ndarray  # (N,)
    qpos: np.ndarray  # (B, N, nq)
    q_arm: np.ndarray  # (B, N, 7)
    q_des: np.ndarray  # (B, N, 7)
    ball_t: list[np.ndarray]  # per episode (M,)
    ball_p: list[np.ndarray]  # per episode (M, 3)


class Part(NamedTuple):
    """What simulating one part of a batch produced."""

    outcomes: list[SwingOutcome]
    recorded: Recorded | None  # None unless recording
    n_flight: np.ndarray  # (B,) steps in the ball-only flight model
    n_continuation: np.ndarray  # (B,) full-model steps after the swing phase


def join_parts(parts: list[Part], *, timestep_s: float, n_swing_steps: int) -> SwingBatch:
    """The batch whose episodes are those of ``parts``, in order."""
    outcomes = [o for p in parts for o in p.outcomes]
    n_flight = np.concatenate([p.n_flight for p in parts])
    n_cont = np.concatenate([p.n_continuation for p in parts])
    batch = SwingBatch(
        outcomes, timestep_s, n_swing_steps, n_flight_steps=n_flight, n_continuation_steps=n_cont
    )
    rec = [p.recorded for p in parts if p.recorded is not None]
    if not rec:
        return batch
    return replace(
        batch,
        time_s=rec[0].time_s,
        qpos=np.concatenate([r.qpos for r in rec]),
        q_arm_rad=np.concatenate([r.q_arm for r in rec]),
        q_des_rad=np.concatenate([r.q_des for r in rec]),
        ball_time_s=[x for r in rec for x in r.ball_t],
        ball_pos_m=[x for r in rec for x in r.ball_p],
    )


def record_states(
    init: np.ndarray,
    state: np.ndarray,
    q_at_steps: np.ndarray,
    *,
    every: int,
    dt: float,
    ends: EpisodeEnds,
    nq: int,
    arm_qpos: np.ndarray,
    ball_qpos: int,
) -> Recorded:
    """Every ``every``-th swing-phase state of a part: times, ``qpos``, arm angles and targets;
    after a free flight's launch the ball's position is that flight's (cubic Hermite between its
    steps, at rest at its landing point once landed).

    ``init`` (B, nstate) are the initial full-physics states, ``state`` (B, n_swing, nstate) those
    after each swing step and ``q_at_steps`` (B, n_swing, 7) [rad] the servo targets at each step;
    ``arm_qpos`` (7,) and ``ball_qpos`` index ``qpos``.
    """
    n_swing = state.shape[1]
    idx = np.arange(every - 1, n_swing, every)
    qs = slice(QPOS_IN_STATE, QPOS_IN_STATE + nq)
    qpos = np.concatenate([init[:, None, qs], state[:, idx, qs]], axis=1)
    time_s = np.concatenate([[0.0], (idx + 1) * dt])
    for b, model in enumerate(ends.flight_model):
        if model != FLIGHT_ODE or ends.ball_t[b].size == 0:
            continue
        after = time_s > ends.ball_t[b][0]
        qpos[b, after, ball_qpos : ball_qpos + 3] = interpolate_path(
            time_s[after], ends.ball_t[b], ends.ball_p[b], ends.ball_v[b]
        )
    q_des = np.concatenate(
        [q_at_steps[:, :1], q_at_steps[:, np.minimum(idx + 1, n_swing - 1)]], axis=1
    )
    return Recorded(time_s, qpos, qpos[:, :, arm_qpos], q_des, ends.ball_t, ends.ball_p)
