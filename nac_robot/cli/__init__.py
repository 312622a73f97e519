"""The ``nac-robot`` command line: one sub-command per job, one vocabulary of options."""

# Each sub-command lives in its own module here and exposes HELP (a one-line description),
# add_arguments(parser) and run(args) -> exit code. Options shared by the sub-commands are spelled
# alike (nac_robot.cli.options). Errors the user caused are raised as NacRobotError and printed
# here as one line ("nac-robot COMMAND: error: ...") with exit code 2, never as a traceback.

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from types import ModuleType

from threadpoolctl import threadpool_limits

from nac_robot.cli.options import OneLineErrorParser
from nac_robot.errors import NacRobotError

# sub-command name -> module under nac_robot.cli (imported lazily, so `--help` is fast and a
# sub-command's heavy imports, e.g. mujoco or rerun, are paid only when it runs).
COMMANDS: dict[str, str] = {
    "swing": "swing",
    "imitate": "imitate",
    "learn-swing": "learn_swing",
    "replay": "replay",
    "compare": "compare",
}


BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""The environment variables that set the thread counts of BLAS and OpenMP libraries."""


def configure_process() -> None:
    """The process settings of the command line, made before any sub-command is imported.

    * ``MUJOCO_GL``: nac_robot simulates headlessly and never renders. dm_control picks an OpenGL
      backend when its rendering module is imported (``dm_control.mjcf`` imports it) and, with
      ``MUJOCO_GL`` unset, tries GLFW first, which warns on machines with no display; with
      ``MUJOCO_GL=egl`` it fails where libEGL is missing. Unless the user chose a backend: none.
    * BLAS threads: the numerical core's linear algebra is on matrices of at most a few hundred
      rows, where BLAS threads gain nothing; on a loaded machine they spin against the
      simulator's lanes and each other. Unless the user chose a thread count, use one: the
      libraries already loaded (numpy's BLAS, imported with nac_robot) are limited through
      threadpoolctl, those loaded later and every worker process read the environment variables.
    """
    os.environ.setdefault("MUJOCO_GL", "disable")
    user_chose = any(name in os.environ for name in BLAS_THREAD_VARIABLES)
    for name in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, "1")
    if not user_chose:
        threadpool_limits(limits=1)


def _available_commands() -> dict[str, ModuleType]:
    modules: dict[str, ModuleType] = {}
    for name, module_name in COMMANDS.items():
        try:
            modules[name] = importlib.import_module(f"nac_robot.cli.{module_name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"nac_robot.cli.{module_name}":
                raise
    return modules


def build_parser() -> argparse.ArgumentParser:
    """The ``nac-robot`` parser with every sub-command."""
    parser = OneLineErrorParser(
        prog="nac-robot",
        description="Natural Actor-Critic for motor-skill learning: a 7-DOF arm hits a T-ball.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, module in _available_commands().items():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``nac-robot`` with ``argv`` (default: the process's); returns the exit code."""
    configure_process()
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args))
    except NacRobotError as exc:
        print(f"nac-robot {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"nac-robot {args.command}: interrupted", file=sys.stderr)
        return 130


__all__ = ["BLAS_THREAD_VARIABLES", "COMMANDS", "build_parser", "configure_process", "main"]
