"""``nac-robot imitate``: demonstration -> mink IK -> DMP -> simulated swing (issue 4).

Writes ``primitive.npz``, ``summary.json``, ``imitation.png`` and ``imitation.rrd`` under
``--out`` (default ``runs/imitation/``) and prints the measured figures. Without ``--demo`` the
generated default swing (:class:`nac_robot.demonstration.SwingDemoConfig`) is imitated; its
parameters are options. A demonstration file is a CSV (header ``t,x,y,z,qw,qx,qy,qz``) or an NPZ
(arrays ``t``, ``position``, ``quat_wxyz``); see :mod:`nac_robot.demonstration`.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

HELP = "imitate a demonstrated swing: mink IK, DMP fit, simulated swing (writes runs/imitation/)"

DEFAULT_OUT = Path("runs/imitation")

# option -> SwingDemoConfig field (only used for the generated demonstration)
_DEMO_OPTIONS = {
    "duration": ("duration_s", "swing duration from rest to rest [s]"),
    "contact_time": ("contact_time_s", "time of bat-ball contact from the swing's start [s]"),
    "speed": ("contact_speed_mps", "sweet-spot speed at contact [m/s]"),
    "radius": ("arc_radius_m", "radius of the sweet spot's arc [m]"),
    "height": ("height_m", "height of the swing plane [m] (default: 5 cm below the ball centre)"),
    "tilt": ("bat_tilt_deg", "tilt of the bat below the horizontal [deg]"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from nac_robot.demonstration import SwingDemoConfig  # noqa: PLC0415  (keep --help fast)

    defaults = SwingDemoConfig()
    parser.add_argument(
        "--demo",
        type=Path,
        metavar="FILE",
        help="demonstration file (.csv with columns t,x,y,z,qw,qx,qy,qz, or .npz with arrays "
        "t, position, quat_wxyz); default: the generated swing below",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"output folder (default: {DEFAULT_OUT})",
    )
    group = parser.add_argument_group("generated demonstration (without --demo)")
    for option, (name, text) in _DEMO_OPTIONS.items():
        default = getattr(defaults, name)
        group.add_argument(
            "--" + option.replace("_", "-"),
            dest=option,
            type=float,
            default=None,
            metavar="X",
            help=f"{text} (default: {default if default is not None else 'see text'})",
        )
    parser.add_argument(
        "--n-basis",
        type=int,
        default=None,
        metavar="N",
        help="basis functions per joint of the primitive (default: 10)",
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=None,
        metavar="N",
        help="simulation threads (default: all cores)",
    )
    parser.add_argument("--no-progress", action="store_true", help="do not show the progress bar")


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace  # noqa: PLC0415

    from nac_robot.demonstration import SwingDemoConfig  # noqa: PLC0415
    from nac_robot.errors import InvalidInputError  # noqa: PLC0415
    from nac_robot.imitation import ImitationConfig, run_imitation  # noqa: PLC0415

    demo_changes = {
        name: getattr(args, option)
        for option, (name, _) in _DEMO_OPTIONS.items()
        if getattr(args, option) is not None
    }
    if args.demo is not None and demo_changes:
        flags = ", ".join(
            "--" + o.replace("_", "-") for o in _DEMO_OPTIONS if getattr(args, o) is not None
        )
        raise InvalidInputError(f"{flags} only apply to the generated demonstration, not --demo")
    config = ImitationConfig(demo=SwingDemoConfig(**demo_changes), n_threads=args.threads)
    if args.n_basis is not None:
        config = replace(config, n_basis=args.n_basis)
    summary = run_imitation(config, args.out, args.demo, progress=not args.no_progress)

    def fmt(x: float, spec: str) -> str:
        return format(x, spec) if math.isfinite(x) else "n/a"

    pos, ori = summary.ik_position_error_mm, summary.ik_orientation_error_deg
    print(
        f"IK error         position max {pos['max']:.3f} mm (RMS {pos['rms']:.3f}), "
        f"orientation max {ori['max']:.4f} deg (RMS {ori['rms']:.4f})"
    )
    print(f"DMP fit RMSE     max over joints {summary.dmp_fit_rmse_rad['max']:.2e} rad")
    print(f"tracking RMSE    {summary.tracking_rmse_rad['all']:.3f} rad (desired - executed)")
    print(
        f"swing            hit={summary.hit}  distance {summary.distance_m:.2f} m  launch "
        f"{fmt(summary.launch_speed_mps, '.1f')} m/s at {fmt(summary.launch_angle_deg, '.1f')} "
        "deg"
    )
    print(f"written          {', '.join(summary.paths.values())}")
    return 0
