"""The command line's options, built by tyro from the configuration dataclasses.

Every field of a sub-command's dataclass is one option named after it (``batch_size`` ->
``--batch-size``), with the docstring written under the field as its help and its default shown;
a boolean is ``--name/--no-name``. The options every job shares are spelled alike because their
fields are: ``--out-dir``, ``--imitation-dir``, ``--seed``, ``--n-threads`` (0: every core),
``--progress/--no-progress``.

A field that is itself a dataclass (a group of settings) gives its fields as options without a
prefix (learn-swing's learner settings: ``--batch-size``), unless the sub-command keeps the
field's name as their prefix (learn-swing's reward weights: ``--reward.miss``), see :func:`parse`.

A usage error (unknown option, bad value, a value the dataclass rejects with a ``ValueError``
such as :class:`~nac_robot.errors.ConfigError`) is raised as :class:`UsageError`, tyro's message
on one line; the ``nac-robot`` entry point prints it with exit code 2.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import re
import sys
import typing
from collections.abc import Collection, Sequence
from functools import cache
from typing import Annotated, Any, TypeVar

import tyro

from nac_robot.errors import NacRobotError

T = TypeVar("T")


class UsageError(NacRobotError):
    """The command line was not understood (unknown option, bad value, value out of range)."""


def parse(
    cls: type[T],
    args: Sequence[str],
    *,
    prog: str,
    description: str | None = None,
    prefixed: Collection[str] = (),
) -> T:
    """The instance of the dataclass ``cls`` that ``args`` (those after the sub-command's name)
    describe; each field of ``cls`` is an option (see the module docstring). ``prog`` is the
    program name shown in the help and in errors (``nac-robot learn-swing``), ``description`` the
    help's (default: the class docstring), ``prefixed`` the dataclass fields whose options keep the
    field's name as prefix (``reward`` -> ``--reward.miss``). Raises :class:`UsageError` (one line)
    where the arguments describe no valid instance, ``SystemExit`` (code 0) after printing the help
    for ``--help``.
    """
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            parsed: Any = tyro.cli(
                _cli_type(cls, tuple(sorted(prefixed))),  # type: ignore[arg-type]
                args=list(args),
                prog=prog,
                description=description,
            )
    except SystemExit as exc:
        if exc.code not in (0, None):
            raise UsageError(one_line(captured.getvalue())) from None
        raise
    sys.stderr.write(captured.getvalue())  # warnings, if any
    if type(parsed) is cls:
        return parsed
    # the subclass made for the options: the same values in the class asked for
    return cls(**{f.name: getattr(parsed, f.name) for f in dataclasses.fields(parsed) if f.init})


@cache
def _cli_type(cls: type, prefixed: tuple[str, ...]) -> type:
    """``cls``, or a dataclass subclass of it whose nested dataclass fields that are not in
    ``prefixed`` are marked for options without a prefix (``tyro.conf.OmitArgPrefixes``)."""
    hints = typing.get_type_hints(cls, include_extras=True)
    nested = {
        f.name: f
        for f in dataclasses.fields(cls)  # type: ignore[arg-type]
        if f.init and isinstance(hints[f.name], type) and dataclasses.is_dataclass(hints[f.name])
    }
    unknown = sorted(set(prefixed) - set(nested))
    if unknown:
        raise TypeError(f"{cls.__name__} has no dataclass fields {unknown} to prefix")
    flat = [name for name in nested if name not in prefixed]
    if not flat:
        return cls
    namespace: dict[str, Any] = {
        "__module__": cls.__module__,
        "__doc__": cls.__doc__,
        "__annotations__": {n: Annotated[hints[n], tyro.conf.OmitArgPrefixes] for n in flat},
    }
    for name in flat:
        f = nested[name]
        namespace[name] = dataclasses.field(default=f.default, default_factory=f.default_factory)
    params = cls.__dataclass_params__  # type: ignore[attr-defined]
    return dataclasses.dataclass(frozen=params.frozen)(type(cls.__name__, (cls,), namespace))


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def one_line(rendered: str) -> str:
    """tyro's error (a title, the message, a rule, a line pointing at ``--help``, drawn in a box
    or, where stdout is not UTF-8, under a rule of hyphens) as the message alone on one line."""
    lines = [_ANSI.sub("", line).strip().strip("│┃").strip() for line in rendered.splitlines()]
    lines = [line for line in lines if line]

    def is_rule(line: str) -> bool:
        return len(line) >= 3 and set(line) <= set("─━-")

    if lines and (lines[0].startswith(("╭", "┏")) or (len(lines) > 1 and is_rule(lines[1]))):
        title = lines.pop(0).strip("╭┏╮┓─━ ")
    else:
        title = ""
    while lines and is_rule(lines[0]):
        lines.pop(0)
    body: list[str] = []
    for line in lines:
        if is_rule(line) or line.startswith(("╰", "┗")):
            break
        body.append(line)
    message = " ".join(" ".join(body or [title]).split()) or "invalid arguments"
    return re.sub(r"^Error parsing [A-Za-z_]\w*: ", "", message)
