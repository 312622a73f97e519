"""A primitive's constructor arguments as a file, as JSON and as a digest (one table of fields).

Every serialised form of a :class:`~nac_robot.primitives.dmp.DMP` goes through :data:`FIELDS`,
the one place that names its arguments and their types: the ``.npz`` file (:meth:`DMP.save`), the
JSON numbers a sweep job carries (:meth:`DMP.to_json`, exact: floats round-trip through JSON) and
the SHA-256 digest a run's fingerprint holds (:meth:`DMP.digest`).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Mapping
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from nac_robot.errors import CheckpointError

FILE_FORMAT = "nac_robot.dmp/1"
"""The ``format`` entry of a primitive's ``.npz`` file."""


_floats = partial(np.asarray, dtype=float)

FIELDS: dict[str, Callable[[Any], Any]] = {
    "n_dofs": int,
    "n_basis": int,
    "duration_s": float,
    "dt_s": float,
    "alpha_z": float,
    "beta_z": float,
    "alpha_x": float,
    "start": _floats,
    "goal": _floats,
    "weights": _floats,
    "learn_goal": bool,
}
"""The DMP's constructor arguments, in order, each with the conversion that reads it back."""


def _converted(values: Mapping[str, Any]) -> dict[str, Any]:
    return {name: convert(values[name]) for name, convert in FIELDS.items()}


def save_arguments(path: str | Path, arguments: Mapping[str, Any]) -> Path:
    """Write constructor arguments to an ``.npz`` file (folders created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as fh:
        np.savez(fh, format=np.array(FILE_FORMAT), **{name: arguments[name] for name in FIELDS})
    return path


def load_arguments(path: str | Path) -> dict[str, Any]:
    """The constructor arguments stored by :func:`save_arguments`.

    Raises:
        CheckpointError: The file is missing, not an ``.npz``, of another format or incomplete.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"DMP file {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            fmt = str(data["format"]) if "format" in data.files else "<missing>"
            if fmt != FILE_FORMAT:
                raise CheckpointError(
                    f"{path} is not a DMP file: format {fmt!r}, expected {FILE_FORMAT!r}"
                )
            stored = {k: data[k] for k in data.files if k != "format"}
    except CheckpointError:
        raise
    except Exception as exc:  # zipfile/npz errors: truncated or not an npz at all
        raise CheckpointError(f"cannot read DMP file {path}: {exc}") from exc
    missing = set(FIELDS) - set(stored)
    if missing:
        raise CheckpointError(f"DMP file {path} lacks {sorted(missing)}")
    return _converted(stored)


def arguments_to_json(arguments: Mapping[str, Any]) -> dict[str, Any]:
    """Constructor arguments as plain JSON values (arrays as nested lists of floats)."""
    out: dict[str, Any] = {}
    for name, convert in FIELDS.items():
        value = convert(arguments[name])
        out[name] = value.tolist() if isinstance(value, np.ndarray) else value
    return out


def arguments_from_json(values: Mapping[str, Any]) -> dict[str, Any]:
    """Inverse of :func:`arguments_to_json`."""
    return _converted(values)


def arguments_digest(arguments: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of the scalar arguments' reprs, then the arrays' float64 bytes.

    A digest of the primitive itself, not of its file (the bytes of an ``.npz`` vary).
    """
    h = hashlib.sha256()
    for name in FIELDS:
        value = arguments[name]
        if not isinstance(value, np.ndarray):
            h.update(f"{name}={value!r};".encode())
    for name in FIELDS:
        value = arguments[name]
        if isinstance(value, np.ndarray):
            h.update(np.ascontiguousarray(value, dtype=np.float64).tobytes())
    return h.hexdigest()
