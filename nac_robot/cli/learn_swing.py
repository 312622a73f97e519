"""``nac-robot learn-swing``: episodic NAC on the T-ball swing (resumes if interrupted).

Every field of :class:`nac_robot.swing.config.LearnSwingConfig` is an option (the fields of its
groups of settings without a prefix, the reward weights as ``--reward.<weight>``), built by
:mod:`nac_robot.cli.options`. Values are checked by the config itself, so a bad value and an
unknown option both end in a one-line error with exit code 2, and so does a run folder another
process is writing. Ctrl-C stops the run once the update under way is checkpointed, with a
one-line message saying how to resume (exit code 130).
"""

from __future__ import annotations

import shlex
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field, fields

from nac_robot.cli import options
from nac_robot.learners import ENACSettings
from nac_robot.swing.config import LearnSwingConfig
from nac_robot.swing.learn import learn_swing
from nac_robot.swing.loop import Interrupted
from nac_robot.swing.records import StepStatistics

PREFIXED = ("reward",)
"""The groups of settings whose options keep the group's name as prefix (``--reward.miss``)."""


@dataclass(frozen=True)
class LearnSwingArgs(LearnSwingConfig):
    """learn-swing's options: a :class:`~nac_robot.swing.config.LearnSwingConfig` whose learner
    is episodic NAC (the command runs it; the comparison runs the other learners)."""

    learner: ENACSettings = field(default_factory=ENACSettings)
    """Episodic NAC's exploration, critic and actor (:class:`nac_robot.learners.ENACSettings`)."""


def parse(argv: Sequence[str], prog: str = "nac-robot learn-swing") -> LearnSwingConfig:
    """The validated :class:`~nac_robot.swing.config.LearnSwingConfig` of the arguments."""
    args = options.parse(LearnSwingArgs, argv, prog=prog, description=__doc__, prefixed=PREFIXED)
    return LearnSwingConfig(**{f.name: getattr(args, f.name) for f in fields(LearnSwingConfig)})


def _same_command(config: LearnSwingConfig) -> str:
    """The command line resuming this run: this process's own if it is ``nac-robot learn-swing``."""
    if sys.argv[1:2] == ["learn-swing"]:
        return shlex.join(["nac-robot", *sys.argv[1:]])
    return shlex.join(["nac-robot", "learn-swing", "--out-dir", str(config.out_dir)]) + " ..."


def run(config: LearnSwingConfig) -> int:
    """Learn (or resume) the run of ``config`` and print its summary; returns the exit code."""
    summary = learn_swing(config)
    if isinstance(summary, Interrupted):
        print(
            f"nac-robot learn-swing: interrupted after update {summary.update} of "
            f"{config.n_updates}, checkpoint saved in {config.out_dir}; resume with the same "
            f"command: {_same_command(config)}",
            file=sys.stderr,
        )
        return 130
    fo, init, final = summary.final_outcome, summary.initial_distance_m, summary.final_distance_m
    factor = f"{final / init:.2f}x" if init > 0 else "the imitation did not send the ball forward"
    print(
        f"learn-swing: {summary.updates} updates, {summary.episodes} episodes, "
        f"{summary.wall_seconds:.0f} s\n"
        f"  distance: imitation {init:.2f} m -> learned {final:.2f} m ({factor}); "
        f"best episode {summary.best_distance_m:.2f} m\n"
        f"  learned swing: hit={fo.get('hit')}, peak sweet-spot speed "
        f"{_fmt(fo.get('peak_sweet_spot_speed_mps'))} m/s, "
        f"launch {_fmt(fo.get('launch_speed_mps'))} m/s at {_fmt(fo.get('launch_angle_deg'))} deg\n"
        f"{_steps_line(summary.steps)}"
        f"  outputs in {config.out_dir}/ (summary.json, learning_curve.png"
        f"{', episodes.rrd' if config.record else ''})"
    )
    return 0


def _steps_line(steps: StepStatistics) -> str:
    """The summary's line on the actor's steps (empty where no angle was measured)."""
    if steps.median_step_angle_deg is None:
        return ""
    line = (
        f"  successive natural-gradient steps: median angle {steps.median_step_angle_deg:.1f} deg"
        f" in the Fisher metric ({steps.step_angles_measured} pairs)"
    )
    if steps.median_ess is not None:
        line += f"; {steps.actor_steps} actor steps, median critic ESS {steps.median_ess:.1f}"
    if steps.sigma_first is not None and steps.sigma_last is not None:
        line += (
            f"; sigma {min(steps.sigma_first):.3g}-{max(steps.sigma_first):.3g} -> "
            f"{min(steps.sigma_last):.3g}-{max(steps.sigma_last):.3g}"
        )
    return line + "\n"


def _fmt(x: object) -> str:
    return f"{x:.2f}" if isinstance(x, int | float) else str(x)
