"""The ``nac-robot`` command line: one sub-command per job, one vocabulary of options."""

# Each sub-command lives in its own module here (COMMANDS) and exposes parse(argv, prog) -> its
# arguments, a dataclass whose fields are the options (nac_robot.cli.options), and run(args) ->
# exit code. Only the sub-command that runs is imported, after the process settings are made
# (configure_process), so `nac-robot --help` needs no simulator. Errors the user caused are raised
# as NacRobotError and printed here as one line ("nac-robot COMMAND: error: ...") with exit
# code 2, never as a traceback.

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import NamedTuple, NoReturn

from threadpoolctl import threadpool_limits

from nac_robot.cli.options import UsageError
from nac_robot.errors import NacRobotError


class Command(NamedTuple):
    """A sub-command: its module under ``nac_robot.cli`` and its one-line description."""

    module: str
    help: str


COMMANDS: dict[str, Command] = {
    "swing": Command(
        "swing",
        "simulate a joint trajectory (npz with t [s] (T,), q [rad] (T, 7), optional qd [rad/s]) "
        "in the T-ball world and print the outcome",
    ),
    "imitate": Command(
        "imitate",
        "imitate a demonstrated swing: mink IK, DMP fit, simulated swing (writes runs/imitation/)",
    ),
    "learn-swing": Command(
        "learn_swing",
        "learn the swing with episodic NAC from the imitated primitive (resumes if interrupted)",
    ),
    "replay": Command(
        "replay",
        "open a learn-swing recording, or re-simulate one rollout (--episode/--update/--final)",
    ),
    "compare": Command(
        "compare",
        "compare eNAC, REINFORCE, GPOMDP, CMA-ES and PoWER on the swing "
        "(cached sweep, Ray optional)",
    ),
}
"""The sub-commands by name."""


class _OneLineErrorParser(argparse.ArgumentParser):
    """An argparse parser whose usage errors (no or an unknown sub-command) are one line, exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""The environment variables that set the thread counts of BLAS and OpenMP libraries."""


def configure_process() -> None:
    """The process settings of the command line, made before any sub-command is imported.

    * ``MUJOCO_GL=disable`` unless the user chose a backend: nac_robot never renders, and
      dm_control (imported by ``dm_control.mjcf``) otherwise tries GLFW, which warns where there is
      no display, or with ``egl`` fails where libEGL is missing.
    * One BLAS thread unless the user chose a count: the linear algebra is on matrices of at most a
      few hundred rows, where threads gain nothing and spin against the simulator's lanes. The
      libraries already loaded (numpy's BLAS) are limited through threadpoolctl; those loaded
      later and every worker process read the environment variables.
    """
    os.environ.setdefault("MUJOCO_GL", "disable")
    user_chose = any(name in os.environ for name in BLAS_THREAD_VARIABLES)
    for name in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, "1")
    if not user_chose:
        threadpool_limits(limits=1)


def build_parser() -> argparse.ArgumentParser:
    """The ``nac-robot`` parser of the sub-command's name (its options are the sub-command's)."""
    parser = _OneLineErrorParser(
        prog="nac-robot",
        description="Natural Actor-Critic for motor-skill learning: a 7-DOF arm hits a T-ball.",
        epilog="nac-robot COMMAND --help lists the options of COMMAND.",
    )
    sub = parser.add_subparsers(
        dest="command", metavar="COMMAND", parser_class=_OneLineErrorParser, required=True
    )
    for name, command in COMMANDS.items():
        sub.add_parser(name, help=command.help, add_help=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``nac-robot`` with ``argv`` (default: the process's); returns the exit code."""
    args = list(sys.argv[1:] if argv is None else argv)
    configure_process()
    prog = "nac-robot"
    try:
        name = build_parser().parse_args(args[:1]).command
        prog = f"nac-robot {name}"
        module = importlib.import_module(f"nac_robot.cli.{COMMANDS[name].module}")
        return int(module.run(module.parse(args[1:], prog=prog)))
    except SystemExit as exc:  # --help, or a usage error already printed
        return exc.code if isinstance(exc.code, int) else 0
    except NacRobotError as exc:
        see = f" (see {prog} --help)" if isinstance(exc, UsageError) else ""
        print(f"{prog}: error: {exc}{see}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


__all__ = [
    "BLAS_THREAD_VARIABLES",
    "COMMANDS",
    "Command",
    "build_parser",
    "configure_process",
    "main",
]
