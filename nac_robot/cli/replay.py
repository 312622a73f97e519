"""``nac-robot replay``: look at a learn-swing run's recording, or re-simulate one of its rollouts.

* ``nac-robot replay [--out-dir DIR]`` opens ``DIR/episodes.rrd`` in the native rerun viewer;
  where that cannot start (no display, no X server, a viewer error) it prints how to serve the
  file to a browser; ``--serve`` serves it right away (127.0.0.1; ``--web-port``/``--grpc-port``
  choose the ports, 0 picks free ones; by default 9090/9876, or free ones where those are taken).
* ``--episode N``, ``--update N`` or ``--final`` re-simulate an exploration episode, the mean
  policy of an update or the final learned policy at the full physics rate from the run's stored
  parameters (and noise seed), write ``DIR/replay_*.rrd``, report the outcome next to the recorded
  one (exit code 1 if they are not bit-identical) and say how to open the file; with ``--serve``
  they serve it afterwards.
"""

from __future__ import annotations

import shlex
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro

from nac_robot.cli import options
from nac_robot.errors import InvalidInputError
from nac_robot.recording import merge_recordings, open_viewer, serve_web
from nac_robot.recording.server import DEFAULT_GRPC_PORT, DEFAULT_WEB_PORT, resolve_port
from nac_robot.swing import replay
from nac_robot.swing.replay import ReplayResult

_SHOWN = (
    "distance_m",
    "hit",
    "launch_speed_mps",
    "launch_angle_deg",
    "peak_sweet_spot_speed_mps",
    "torque_saturation_fraction",
    "joint_limit_hits",
    "tee_or_ground_contact",
    "valid",
)

_WHICH = tyro.conf.create_mutex_group(required=False, title="re-simulate one rollout")


@dataclass(frozen=True)
class ReplayArgs:
    """The options of ``nac-robot replay``."""

    out_dir: Path = Path("runs/learn-swing")
    """The learn-swing output folder."""
    episode: Annotated[int | None, _WHICH] = None
    """Re-simulate exploration episode N (0-based) and compare with its recorded outcome."""
    update: Annotated[int | None, _WHICH] = None
    """Re-simulate the mean policy of update N (the policy it explored around)."""
    final: Annotated[bool, _WHICH, tyro.conf.FlagCreatePairsOff] = False
    """Re-simulate the final learned policy."""
    serve: bool = False
    """Serve the recording (or the replay's) to a browser with rerun's web viewer on 127.0.0.1."""
    web_port: int | None = None
    """The web viewer's port with --serve (0: a free one; None: 9090, or a free one if taken)."""
    grpc_port: int | None = None
    """The viewer's data port with --serve (0: a free one; None: 9876, or a free one if taken)."""

    def __post_init__(self) -> None:
        for name in ("web_port", "grpc_port"):
            port = getattr(self, name)
            if port is not None and not 0 <= port <= 65535:
                flag = "--" + name.replace("_", "-")
                raise InvalidInputError(f"{flag} must be a port number in 0..65535, got {port}")


def parse(argv: Sequence[str], prog: str = "nac-robot replay") -> ReplayArgs:
    """The validated :class:`ReplayArgs` of the arguments."""
    return options.parse(ReplayArgs, argv, prog=prog, description=__doc__)


def _recording(run_dir: Path) -> Path:
    """``episodes.rrd``, merged again from the parts when a part is newer (a run that is still
    going, or one that was killed or interrupted)."""
    rrd = run_dir / "episodes.rrd"
    parts = sorted((run_dir / "recording").glob("part_*.rrd"))
    stale = not rrd.is_file() or any(p.stat().st_mtime > rrd.stat().st_mtime for p in parts)
    if parts and stale:
        return merge_recordings(parts, rrd)
    if rrd.is_file():
        return rrd
    raise InvalidInputError(
        f"no recording in {run_dir} (no episodes.rrd, no recording/part_*.rrd); "
        "run `make learn-swing` (or `nac-robot learn-swing --out-dir DIR`) first"
    )


def _show(path: Path, args: ReplayArgs) -> int:
    if args.serve:
        return serve_web(path, web_port=args.web_port, grpc_port=args.grpc_port)
    return open_viewer(path)


def _replay(args: ReplayArgs) -> ReplayResult:
    if args.episode is not None:
        return replay.replay_episode(args.out_dir, args.episode)
    if args.update is not None:
        return replay.replay_update(args.out_dir, args.update)
    return replay.replay_final(args.out_dir)


def _report(res: ReplayResult, run_dir: Path, args: ReplayArgs) -> None:
    print(f"replay of {res.what} from {run_dir}")
    print(f"  {'':28s} {'replayed':>22s} {'recorded':>22s}")
    print(f"  {'return [m]':28s} {res.return_!r:>22} {res.recorded_return!r:>22}")
    for key in _SHOWN:
        if key in res.outcome or key in res.recorded_outcome:
            a, b = res.outcome.get(key), res.recorded_outcome.get(key)
            print(f"  {key:28s} {a!r:>22} {b!r:>22}")
    if res.identical:
        print("  identical to the recorded outcome (every field, bit for bit)")
    else:
        print(f"  DIFFERS from the recorded outcome in: {', '.join(res.differences) or 'return'}")
    if res.recording is not None:
        print(f"  full-rate recording: {res.recording}")
        if not args.serve:
            which = "--final"
            if args.episode is not None:
                which = f"--episode {res.episode}"
            elif args.update is not None:
                which = f"--update {res.update}"
            again = shlex.join(["nac-robot", "replay", "--out-dir", str(run_dir)]) + f" {which}"
            native = shlex.join(["rerun", str(res.recording)])
            print(f"  open it: {native}   (in a browser: {again} --serve)")


def run(args: ReplayArgs) -> int:
    """Open the run's recording, or re-simulate the rollout asked for; returns the exit code."""
    run_dir: Path = args.out_dir
    if not run_dir.is_dir():
        raise InvalidInputError(
            f"run folder {run_dir} does not exist; run `make learn-swing` first"
        )
    if args.serve:  # a port that is taken: say so now, before any work
        resolve_port(args.web_port, DEFAULT_WEB_PORT, "--web-port")
        resolve_port(args.grpc_port, DEFAULT_GRPC_PORT, "--grpc-port")
    if args.episode is None and args.update is None and not args.final:
        return _show(_recording(run_dir), args)
    res = _replay(args)
    _report(res, run_dir, args)
    code = 0 if res.identical else 1
    if args.serve and res.recording is not None:
        served = _show(res.recording, args)
        code = code or served
    return code
