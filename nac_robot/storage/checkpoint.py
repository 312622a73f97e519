"""Atomic, verified checkpoints of a learning run: killed at any instant, no work is lost.

A checkpoint is one ``.npz`` file (a zip archive, no pickles) holding

* ``__meta__``: UTF-8 JSON with the format version, the run's configuration fingerprint, a
  SHA-256 digest of the payload, and the JSON-able part of the state (update index, history ...);
* one array per named numpy array of the state (e.g. the learner's ``theta``).

Writing is atomic (:mod:`nac_robot.storage.atomic`): a process killed at any instant leaves the
previous complete checkpoint or the new one, never a torn file. Reading verifies everything and
raises :class:`~nac_robot.errors.CheckpointError` (never a silent restart) for a truncated or
corrupt file (zip CRC, payload digest), a file of another format version, or one written by a
run with a different configuration (fingerprint mismatch).
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from nac_robot.errors import CheckpointError
from nac_robot.storage.atomic import atomic_write_bytes
from nac_robot.storage.json_io import JSON, canonical_json

FORMAT_VERSION = 1
_META_KEY = "__meta__"


def config_fingerprint(values: Mapping[str, JSON]) -> str:
    """SHA-256 (hex) of the canonical JSON of ``values``: only the settings that change the result
    of a run (seed, batch size, step size, the initial primitive's digest ...), not those that may
    differ between a run and its resumption (episode budget, output folder, thread count)."""
    try:
        text = canonical_json(values)
    except (TypeError, ValueError) as exc:
        raise CheckpointError(
            f"configuration is not JSON-serialisable for fingerprinting: {exc}"
        ) from exc
    return hashlib.sha256(text.encode()).hexdigest()


def file_digest(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes, e.g. of the imitated primitive a run starts from."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


class Checkpoint(NamedTuple):
    """A checkpoint read back by :func:`load_checkpoint`."""

    fingerprint: str  # configuration fingerprint of the run that wrote it
    arrays: dict[str, np.ndarray]  # the named arrays of the state
    meta: dict[str, JSON]  # the JSON part of the state


def _payload_digest(arrays: Mapping[str, np.ndarray], meta_state: Any) -> str:
    h = hashlib.sha256()
    # sort_keys as in canonical_json, but NaN passes here: save_checkpoint reports it below
    h.update(json.dumps(meta_state, sort_keys=True, separators=(",", ":")).encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        for part in (name.encode(), str(a.dtype).encode(), str(a.shape).encode(), a.tobytes()):
            h.update(part)
    return h.hexdigest()


def save_checkpoint(
    path: str | Path,
    *,
    fingerprint: str,
    arrays: Mapping[str, np.ndarray],
    meta: Mapping[str, JSON],
) -> None:
    """Write a checkpoint atomically: ``fingerprint`` is :func:`config_fingerprint` of the run's
    configuration, ``arrays`` named numpy arrays (no name starting with ``__``), ``meta`` the
    JSON-serialisable state (numbers, strings, lists, dicts; no NaN)."""
    bad = next((name for name in arrays if name.startswith("__")), None)
    if bad is not None:
        raise CheckpointError(f"array name {bad!r} is reserved (names must not start with '__')")
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    state = dict(meta)
    header = {
        "format_version": FORMAT_VERSION,
        "fingerprint": fingerprint,
        "digest": _payload_digest(arrays, state),
        "state": state,
    }
    try:
        meta_bytes = json.dumps(header, sort_keys=True, allow_nan=False).encode()
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint meta is not JSON-serialisable: {exc}") from exc
    buf = io.BytesIO()
    members: dict[str, JSON] = {_META_KEY: np.frombuffer(meta_bytes, dtype=np.uint8), **arrays}
    np.savez(buf, **members)
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: str | Path, *, fingerprint: str | None = None) -> Checkpoint:
    """Read and verify a checkpoint written by :func:`save_checkpoint`, by a run with the
    configuration ``fingerprint`` if one is given: a :class:`CheckpointError` naming the file and
    what to do for each fault the module docstring lists."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    hint = "delete it (and the run folder) to start over, or restore a good copy"
    try:
        with np.load(path, allow_pickle=False) as npz:
            names = list(npz.files)
            if _META_KEY not in names:
                raise CheckpointError(f"checkpoint {path} has no {_META_KEY} record; {hint}")
            data = {name: np.array(npz[name]) for name in names}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
        raise CheckpointError(f"checkpoint {path} is truncated or corrupt ({exc}); {hint}") from exc
    try:
        header = json.loads(data.pop(_META_KEY).tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(
            f"checkpoint {path} has an unreadable header ({exc}); {hint}"
        ) from exc
    if not isinstance(header, dict) or header.get("format_version") != FORMAT_VERSION:
        version = header.get("format_version") if isinstance(header, dict) else None
        raise CheckpointError(
            f"checkpoint {path} has format version {version!r}; this nac_robot reads version "
            f"{FORMAT_VERSION}; {hint}"
        )
    state = header.get("state")
    if not isinstance(state, dict) or _payload_digest(data, state) != header.get("digest"):
        raise CheckpointError(f"checkpoint {path} fails its SHA-256 payload check; {hint}")
    if fingerprint is not None and header.get("fingerprint") != fingerprint:
        raise CheckpointError(
            f"checkpoint {path} was written by a run with a different configuration "
            f"(fingerprint {str(header.get('fingerprint'))[:12]}... != {fingerprint[:12]}...): "
            "use the same settings (seed, batch size, step size, exploration, primitive) to "
            "resume, or choose another output folder"
        )
    return Checkpoint(fingerprint=str(header["fingerprint"]), arrays=data, meta=state)
