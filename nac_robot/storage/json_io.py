"""JSON at the file boundary: the one conversion of records to plain JSON values, and its files.

Records travel between modules as typed values (dataclasses, NamedTuples, numpy arrays); they
become JSON only here, when they are written. :func:`jsonable` is that conversion: numpy scalars
and arrays become Python numbers and lists, tuples become lists, paths become strings, and a
non-finite float becomes ``null`` (JSON has no NaN), so every file is strict JSON.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from nac_robot.errors import CheckpointError, InvalidInputError
from nac_robot.storage.atomic import atomic_write_text

JSON = Any
"""A plain JSON value: dict, list, str, int, float, bool or None (nested)."""


def jsonable(value: object) -> JSON:
    """``value`` as plain JSON values (see the module docstring); unknown objects as ``str``."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return v if math.isfinite(v) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)


def canonical_json(value: JSON) -> str:
    """Sorted keys, no white space, no NaN: the text that hashes and fingerprints are taken of."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def write_json(path: str | Path, value: object, *, indent: int = 1) -> None:
    """Write :func:`jsonable` of ``value`` to ``path`` atomically, one trailing newline."""
    atomic_write_text(path, json.dumps(jsonable(value), indent=indent, allow_nan=False) + "\n")


def read_json(path: str | Path) -> JSON:
    """Read a JSON file: :class:`InvalidInputError` where it does not exist,
    :class:`CheckpointError` where it is not valid JSON (torn or hand-edited)."""
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError as exc:
        raise InvalidInputError(f"{path} does not exist") from exc
    except json.JSONDecodeError as exc:
        raise CheckpointError(f"{path} is not valid JSON ({exc})") from exc
