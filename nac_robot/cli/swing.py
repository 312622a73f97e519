"""``nac-robot swing TRAJ.npz [--json OUT]``: simulate a user's joint trajectory (T-ball world).

``TRAJ.npz`` holds ``t`` [s], shape (T,), strictly increasing from t >= 0, and ``q`` [rad], shape
(T, 7), the desired angles of the 7 arm joints (shoulder to wrist, see
``nac_robot.tball.constants.ARM_JOINTS``), within the joint limits; optionally ``qd`` [rad/s],
shape (T, 7), the desired velocities (default: the finite-difference derivative of ``q``). The arm
starts at rest at ``q[0]``; the servos track the targets, hold the last one, and the ball is
followed until it lands. The outcome is printed; ``--json OUT`` also writes it as JSON.

Example (from Python)::

    np.savez("swing.npz", t=t, q=q)          # t (T,), q (T, 7)
    $ nac-robot swing swing.npz --json outcome.json
"""

from __future__ import annotations

import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import tyro

from nac_robot.cli import options
from nac_robot.errors import InvalidInputError
from nac_robot.storage import write_json
from nac_robot.tball import TBallSimulator


@dataclass(frozen=True)
class SwingArgs:
    """The options of ``nac-robot swing``."""

    traj: Annotated[tyro.conf.Positional[Path], tyro.conf.arg(metavar="TRAJ.npz")]
    """The trajectory file (.npz with t [s] (T,), q [rad] (T, 7), optional qd [rad/s])."""
    json: Path | None = None
    """Also write the outcome as JSON to this file."""
    n_threads: int = 1
    """Rollout threads; 0 uses every core."""
    tracking: Literal["computed_torque", "pd"] = "computed_torque"
    """How the drives track the targets: PD plus the arm's inverse dynamics along them, or the PD
    law alone (:mod:`nac_robot.tball.targets`)."""

    def __post_init__(self) -> None:
        if self.n_threads < 0:
            raise InvalidInputError(f"n_threads must be >= 0 (0: every core), got {self.n_threads}")


def parse(argv: Sequence[str], prog: str = "nac-robot swing") -> SwingArgs:
    """The validated :class:`SwingArgs` of the arguments."""
    return options.parse(SwingArgs, argv, prog=prog, description=__doc__)


def load_trajectory(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Read ``t (T,)``, ``q (T, 7)`` and optional ``qd (T, 7)`` from an ``.npz`` file, or raise
    :class:`InvalidInputError` naming what is wrong (missing file or array, not an npz, wrong
    shape, non-numeric). :meth:`~nac_robot.tball.TBallSimulator.validate` checks the values."""
    if not path.exists():
        raise InvalidInputError(f"trajectory file {path} does not exist")
    if not path.is_file():
        raise InvalidInputError(f"trajectory path {path} is not a file")
    try:
        loaded = np.load(path, allow_pickle=False)
        if isinstance(loaded, np.lib.npyio.NpzFile):
            with loaded as npz:
                arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InvalidInputError(f"{path} is not a readable .npz archive ({exc})") from exc
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise InvalidInputError(
            f"{path} is a single .npy array; expected an .npz archive with arrays t and q"
        )
    for name in ("t", "q"):
        if name not in arrays:
            raise InvalidInputError(
                f"{path} has no array '{name}' (found: {', '.join(sorted(arrays)) or 'none'}); "
                "expected t [s] (T,), q [rad] (T, 7), optional qd [rad/s] (T, 7)"
            )
    out: list[np.ndarray | None] = []
    for name in ("t", "q", "qd"):
        a = arrays.get(name)
        if a is not None and (
            not np.issubdtype(a.dtype, np.number) or np.issubdtype(a.dtype, np.complexfloating)
        ):
            raise InvalidInputError(f"array '{name}' must be real numbers, got dtype {a.dtype}")
        out.append(None if a is None else np.asarray(a, dtype=float))
    t, q, qd = out
    assert t is not None and q is not None
    if t.ndim != 1:
        raise InvalidInputError(f"array 't' must have shape (T,), got {t.shape}")
    if q.shape != (t.shape[0], 7):
        raise InvalidInputError(
            f"array 'q' must have shape (T, 7) = ({t.shape[0]}, 7), got {q.shape}"
        )
    if qd is not None and qd.shape != q.shape:
        raise InvalidInputError(f"array 'qd' must have the shape of q {q.shape}, got {qd.shape}")
    return t, q, qd


def format_outcome(outcome: dict[str, Any]) -> str:
    """A readable table of an outcome dict (``SwingOutcome.to_dict()``)."""
    lines = []
    for key, value in outcome.items():
        if isinstance(value, float):
            text = f"{value:.4g}"
        elif isinstance(value, list) and value and all(isinstance(v, float) for v in value):
            text = "(" + ", ".join(f"{v:.4g}" for v in value) + ")"
        elif value is None or (isinstance(value, list) and all(v is None for v in value)):
            text = "-"
        else:
            text = str(value)
        lines.append(f"  {key:28s} {text}")
    return "\n".join(lines)


def run(args: SwingArgs) -> int:
    """Simulate the trajectory of ``args`` and print its outcome; returns the exit code."""
    t, q, qd = load_trajectory(args.traj)
    with TBallSimulator(n_threads=args.n_threads or None, tracking=args.tracking) as sim:
        t, q3, qd3, _ = sim.validate(t, q, qd)  # one-line errors for NaN, time, joint limits
        outcome = sim.simulate(t, q3, qd3).outcomes[0].to_dict()
    print(f"swing {args.traj} ({t.shape[0]} samples, {t[-1]:.3f} s):")
    print(format_outcome(outcome))
    if args.json is not None:
        try:
            write_json(args.json, outcome, indent=2)
        except OSError as exc:
            raise InvalidInputError(f"cannot write {args.json}: {exc}") from exc
        print(f"outcome written to {args.json}")
    return 0 if outcome["valid"] else 1
