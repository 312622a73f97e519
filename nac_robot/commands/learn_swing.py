"""``nac-robot learn-swing``: episodic NAC on the T-ball swing (issue 5).

Every field of :class:`nac_robot.learn_swing.LearnSwingConfig` is an option, named after the field
(``batch_size`` -> ``--batch-size``; the reward weights as ``--reward-<weight>``), with the field's
docstring as its help and the field's default as its default. Values are checked by the config
itself, so a bad value and an unknown option both end in a one-line error with exit code 2.
"""

from __future__ import annotations

import argparse
import ast
import inspect
import re
import sys
import textwrap
import typing
from dataclasses import MISSING, Field, fields
from functools import cache
from pathlib import Path
from typing import Any, NoReturn

HELP = "learn the swing with episodic NAC from the imitated primitive (resumes if interrupted)"

_REWARD_PREFIX = "reward_"


@cache
def field_docs(cls: type) -> dict[str, str]:
    """The docstring written under each field of a dataclass (``name: type = default`` then a
    string literal), as ``{name: text}``; read from the source with :mod:`ast`."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs: dict[str, str] = {}
    for prev, node in zip(body, body[1:], strict=False):
        if (
            isinstance(prev, ast.AnnAssign)
            and isinstance(prev.target, ast.Name)
            and isinstance(node, ast.Expr)
            and isinstance(node.value, ast.Constant)
            and isinstance(node.value.value, str)
        ):
            text = " ".join(node.value.value.split())
            text = re.sub(r":\w+:`~?([^`]+)`", r"\1", text).replace("``", "")
            docs[prev.target.id] = text
    return docs


def _default(f: Field) -> Any:  # type: ignore[type-arg]
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    return None


def _add_field(group: Any, dest: str, f: Field, hint: Any, doc: str) -> None:  # type: ignore[type-arg]
    flag = "--" + dest.replace("_", "-")
    default = _default(f)
    help_text = f"{doc} (default: {default})".replace("%", "%%")
    origin = typing.get_origin(hint)
    if hint is bool:
        group.add_argument(
            flag, dest=dest, action=argparse.BooleanOptionalAction, default=default, help=help_text
        )
    elif origin is typing.Literal:
        group.add_argument(
            flag, dest=dest, choices=list(typing.get_args(hint)), default=default, help=help_text
        )
    elif hint in (int, float, Path, str):
        metavar = {int: "N", float: "X", Path: "DIR", str: "S"}[hint]
        group.add_argument(
            flag, dest=dest, type=hint, default=default, metavar=metavar, help=help_text
        )
    else:  # pragma: no cover - a new field type needs a line here
        raise TypeError(f"LearnSwingConfig.{f.name}: no CLI conversion for type {hint!r}")


def _one_line_error(parser: argparse.ArgumentParser) -> None:
    """Make argparse errors (unknown option, bad value) one line with exit code 2, like the
    errors of :mod:`nac_robot.cli`."""

    def error(message: str) -> NoReturn:
        print(f"{parser.prog}: error: {message} (see --help)", file=sys.stderr)
        raise SystemExit(2)

    parser.error = error  # type: ignore[method-assign]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from nac_robot.learn_swing import LearnSwingConfig  # noqa: PLC0415
    from nac_robot.reward import SwingRewardWeights  # noqa: PLC0415

    _one_line_error(parser)
    hints = typing.get_type_hints(LearnSwingConfig)
    docs = field_docs(LearnSwingConfig)
    run = parser.add_argument_group("run")
    for f in fields(LearnSwingConfig):
        if f.name == "reward":
            continue
        _add_field(run, f.name, f, hints[f.name], docs.get(f.name, ""))
    reward = parser.add_argument_group(
        "reward weights", "costs of the reward terms, in metres of ball flight (nac_robot.reward)"
    )
    rhints = typing.get_type_hints(SwingRewardWeights)
    rdocs = field_docs(SwingRewardWeights)
    for f in fields(SwingRewardWeights):
        _add_field(reward, _REWARD_PREFIX + f.name, f, rhints[f.name], rdocs.get(f.name, ""))


def config_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~nac_robot.learn_swing.LearnSwingConfig` of parsed arguments (validated)."""
    from nac_robot.learn_swing import LearnSwingConfig  # noqa: PLC0415
    from nac_robot.reward import SwingRewardWeights  # noqa: PLC0415

    values = vars(args)
    reward = SwingRewardWeights(
        **{f.name: values[_REWARD_PREFIX + f.name] for f in fields(SwingRewardWeights)}
    )
    kwargs = {f.name: values[f.name] for f in fields(LearnSwingConfig) if f.name != "reward"}
    return LearnSwingConfig(**kwargs, reward=reward)


def run(args: argparse.Namespace) -> int:
    from nac_robot.learn_swing import learn_swing  # noqa: PLC0415

    config = config_from_args(args)
    summary = learn_swing(config)
    fo = summary["final_outcome"]
    init = summary["initial_distance_m"]
    final = summary["final_distance_m"]
    factor = f"{final / init:.2f}x" if init > 0 else "the imitation did not send the ball forward"
    print(
        f"learn-swing: {summary['updates']} updates, {summary['episodes']} episodes, "
        f"{summary['wall_seconds']:.0f} s\n"
        f"  distance: imitation {init:.2f} m -> learned {final:.2f} m ({factor}); "
        f"best episode {summary['best_distance_m']:.2f} m\n"
        f"  learned swing: hit={fo.get('hit')}, peak sweet-spot speed "
        f"{_fmt(fo.get('peak_sweet_spot_speed_mps'))} m/s, "
        f"launch {_fmt(fo.get('launch_speed_mps'))} m/s at {_fmt(fo.get('launch_angle_deg'))} deg\n"
        f"  outputs in {config.out_dir}/ (summary.json, learning_curve.png"
        f"{', episodes.rrd' if config.record else ''})"
    )
    return 0


def _fmt(x: object) -> str:
    return f"{x:.2f}" if isinstance(x, int | float) else str(x)
