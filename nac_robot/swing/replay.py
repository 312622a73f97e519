"""Replaying a rollout of a learn-swing run, bit for bit: an exploration episode from its update's
theta and its noise seed, an update's mean policy from that theta, or the final policy.

Each is rebuilt from the run's own files (``config.json``, ``policies/initial.npz``,
``updates/update_U.json``, ``updates/final.json``) and simulated in the very batch it was first
simulated in (an update's explorative rollouts with their stored noise seeds and its mean policy,
or the final policy alone): the batch's longest swing sets the shared time grid, and the ball's
flight is integrated for the batch together, whose vectorised arithmetic may round a rollout's
last bit differently in another batch. The rollout is recorded at the full physics rate to
``replay_<what>.rrd`` in the run folder; its outcome is compared with the recorded one field by
field through the same JSON conversion, so equal means bit-identical floats.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import numpy as np

from nac_robot.errors import InvalidInputError
from nac_robot.primitives import DMP
from nac_robot.recording import TIMELINE_SIM_TIME, EpisodeRecorder, Layout, Plot, RecorderOptions
from nac_robot.storage import read_json
from nac_robot.storage.json_io import JSON
from nac_robot.swing.config import LearnSwingConfig
from nac_robot.swing.learn import build_learner, build_task
from nac_robot.swing.loop import update_name
from nac_robot.swing.recording import VIEW_CAMERA, ball_flight
from nac_robot.swing.records import Outcome, distance_or_zero
from nac_robot.swing.task import BatchResult, TBallSwingTask
from nac_robot.tball import constants


class ReplayResult(NamedTuple):
    """What a replay found."""

    what: str  # what was replayed, e.g. "episode 7 (update 0)"
    episode: int | None  # the exploration episode replayed (None: a mean or the final policy)
    update: int  # the update it belongs to (the number of updates for the final policy)
    outcome: dict[str, JSON]  # the outcome of the re-simulation (its JSON form)
    recorded_outcome: dict[str, JSON]  # the outcome stored when it was first run
    identical: bool  # outcome == recorded_outcome and the returns are equal, bit for bit
    differences: list[str]  # the fields that differ (empty when identical)
    return_: float  # return of the re-simulation
    recorded_return: float  # return stored for it
    recording: Path | None  # the replay recording written (None if not recorded)


def _check_index(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise InvalidInputError(f"{name} must be an integer >= 0, got {value!r}")
    return int(value)


class _Run:
    """A learn-swing run folder, as far as a replay needs it."""

    def __init__(self, run_dir: Path) -> None:
        self.dir = Path(run_dir)
        if not (self.dir / "config.json").is_file():
            raise InvalidInputError(
                f"{self.dir} holds no learn-swing run (no config.json); run `nac-robot "
                "learn-swing --out-dir DIR` first"
            )
        self.config = LearnSwingConfig.from_json(read_json(self.dir / "config.json")["config"])
        dmp = DMP.load(self.dir / "policies" / "initial.npz")
        self.task: TBallSwingTask = build_task(self.config, dmp)  # results do not depend on it
        exploration = build_learner(self.config, dmp).exploration
        if exploration is None:
            raise InvalidInputError(
                f"{self.dir} was learned by a black-box learner whose episodes have no noise "
                "seeds to replay"
            )
        self.exploration = exploration

    def n_updates(self) -> int:
        return len(list((self.dir / "updates").glob("update_*.json")))

    def update_record(self, update: int, what: str) -> dict[str, JSON]:
        path = self.dir / "updates" / f"{update_name(update)}.json"
        if not path.is_file():
            done, m = self.n_updates(), self.config.learner.batch_size
            raise InvalidInputError(
                f"{what} is not in {self.dir}: the run holds updates 0..{done - 1} "
                f"(episodes 0..{done * m - 1}, {m} per update)"
            )
        return read_json(path)

    def update_batch(self, rec: dict[str, JSON], record: bool) -> BatchResult:
        """The batch of update ``rec`` again: its M explorative rollouts, then its mean policy."""
        theta = np.asarray(rec["theta"], dtype=float)
        policy_theta = np.asarray(rec["policy_theta"], dtype=float)  # with any learned sigmas
        seeds = np.array([e["noise_seed"] for e in rec["episodes"]], dtype=np.int64)
        pert = self.exploration.perturb(policy_theta, seeds)
        params = np.vstack([pert.params, theta[None]])
        noise = pert.accel_noise
        if noise is not None:  # the mean policy without exploration: zero noise
            noise = np.concatenate([noise, np.zeros_like(noise[:1])], axis=0)
        return self.task.run(params, noise, record=record, record_every=1)


def _compare(
    run: _Run,
    result: BatchResult,
    row: int,
    stored: dict[str, JSON],
    *,
    what: str,
    at: tuple[int | None, int],
    name: str | None,
) -> ReplayResult:
    """Rollout ``row`` of the batch beside the stored one, recorded to ``replay_<name>.rrd``."""
    outcome = result.outcomes[row].to_dict()
    recorded = stored["outcome"]
    keys = sorted(set(outcome) | set(recorded))
    diffs = [k for k in keys if json.dumps(outcome.get(k)) != json.dumps(recorded.get(k))]
    return_ = float(result.returns[row])
    path = None
    if name is not None and result.frames is not None:
        path = run.dir / f"replay_{name}.rrd"
        _record(path, run.task, result.frames[row], result.outcomes[row], return_=return_, at=at)
    return ReplayResult(
        what=what,
        episode=at[0],
        update=at[1],
        outcome=outcome,
        recorded_outcome=recorded,
        identical=not diffs and return_ == float(stored["return"]),
        differences=diffs,
        return_=return_,
        recorded_return=float(stored["return"]),
        recording=path,
    )


def _record(
    path: Path,
    task: TBallSwingTask,
    frames: tuple[np.ndarray, np.ndarray],
    outcome: Outcome,
    *,
    return_: float,
    at: tuple[int | None, int],
) -> None:
    """One rollout at the full rate, its ball trail and landing, its return and distance."""
    layout = Layout(
        plots=(Plot("return and distance [m]", subtree="metrics"),),
        timeline=TIMELINE_SIM_TIME,
        view_camera=VIEW_CAMERA,
    )
    options = RecorderOptions(layout=layout, joint_names=tuple(constants.ARM_JOINTS))
    episode, update = at
    with EpisodeRecorder(path, task.model, application_id="nac_robot_replay", options=options) as r:
        slot = r.log_episode(episode, *frames, update=update, flight=ball_flight(outcome))
        r.log_scalars(slot, {"return": return_, "distance_m": distance_or_zero(outcome.distance_m)})


def replay_episode(run_dir: Path, episode: int, *, record: bool = True) -> ReplayResult:
    """Re-simulate exploration episode ``episode`` of a learn-swing run (see the module
    docstring); record it to ``replay_episode_<episode>.rrd``."""
    episode = _check_index("episode", episode)
    run = _Run(run_dir)
    update = episode // run.config.learner.batch_size
    rec = run.update_record(update, f"episode {episode}")
    by_episode = {int(e["episode"]): e for e in rec["episodes"]}
    if episode not in by_episode:
        raise InvalidInputError(f"episode {episode} is not recorded in update {update}'s file")
    row = [int(e["episode"]) for e in rec["episodes"]].index(episode)
    return _compare(
        run,
        run.update_batch(rec, record),
        row,
        by_episode[episode],
        what=f"episode {episode} (update {update})",
        at=(episode, update),
        name=f"episode_{episode}" if record else None,
    )


def replay_update(run_dir: Path, update: int, *, record: bool = True) -> ReplayResult:
    """Re-simulate the mean policy of update ``update`` (the policy that update explored
    around, without exploration); record it to ``replay_update_<update>.rrd``."""
    update = _check_index("update", update)
    run = _Run(run_dir)
    rec = run.update_record(update, f"update {update}")
    return _compare(
        run,
        run.update_batch(rec, record),
        len(rec["episodes"]),
        rec["mean_policy"],
        what=f"the mean policy of update {update}",
        at=(None, update),
        name=f"update_{update}" if record else None,
    )


def replay_final(run_dir: Path, *, record: bool = True) -> ReplayResult:
    """Re-simulate the final policy of a finished run (``updates/final.json``), recorded to
    ``replay_final.rrd``."""
    run = _Run(run_dir)
    path = run.dir / "updates" / "final.json"
    if not path.is_file():
        raise InvalidInputError(
            f"{run.dir} holds no final policy (no updates/final.json): the run has not finished; "
            "run the same learn-swing command again to finish it"
        )
    final = read_json(path)
    theta = np.asarray(final["theta"], dtype=float)
    update = int(final["update"])
    return _compare(
        run,
        run.task.run(theta[None, :], None, record=record, record_every=1),
        0,
        final,
        what=f"the final policy (after {update} updates)",
        at=(None, update),
        name="final" if record else None,
    )
