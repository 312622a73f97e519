"""``nac-robot imitate``: demonstration -> mink IK -> DMP -> simulated swing.

Writes ``primitive.npz``, ``summary.json``, ``imitation.png`` and ``imitation.rrd`` under
``--out-dir`` (default ``runs/imitation/``) and prints the measured figures. Without ``--demo``
the generated default swing (:class:`nac_robot.swing.kinetic_chain.SwingDemoConfig`, whose fields
are options) is imitated. A demonstration file is a CSV (header ``t,x,y,z,qw,qx,qy,qz``) or an
NPZ (arrays ``t``, ``position``, ``quat_wxyz``); see :mod:`nac_robot.swing.demonstration`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path

from nac_robot.cli import options
from nac_robot.errors import InvalidInputError
from nac_robot.swing.imitation import ImitationConfig, run_imitation
from nac_robot.swing.kinetic_chain import SwingDemoConfig


@dataclass(frozen=True)
class ImitateArgs:
    """The options of ``nac-robot imitate``."""

    demo: Path | None = None
    """Demonstration file (.csv with columns t,x,y,z,qw,qx,qy,qz, or .npz with arrays t,
    position, quat_wxyz); None: the generated swing (the demonstration options below)."""
    out_dir: Path = Path("runs/imitation")
    """Output folder."""
    progress: bool = True
    """Show the progress bar."""
    imitation: ImitationConfig = field(default_factory=ImitationConfig)
    """The imitation's settings (the generated demonstration's among them)."""

    def __post_init__(self) -> None:
        changed = [
            "--" + f.name.replace("_", "-")
            for f in fields(SwingDemoConfig)
            if getattr(self.imitation.demo, f.name) != getattr(SwingDemoConfig(), f.name)
        ]
        if self.demo is not None and changed:
            raise InvalidInputError(
                f"{', '.join(changed)} only apply to the generated demonstration, not --demo"
            )


def parse(argv: Sequence[str], prog: str = "nac-robot imitate") -> ImitateArgs:
    """The validated :class:`ImitateArgs` of the arguments."""
    return options.parse(ImitateArgs, argv, prog=prog, description=__doc__)


def run(args: ImitateArgs) -> int:
    """Imitate the demonstration and print the measured figures; returns the exit code."""
    summary = run_imitation(args.imitation, args.out_dir, args.demo, progress=args.progress)

    def fmt(x: float, spec: str) -> str:
        return format(x, spec) if math.isfinite(x) else "n/a"

    pos, ori = summary.ik_position_error_mm, summary.ik_orientation_error_deg
    print(
        f"IK error         position max {pos['max']:.3f} mm (RMS {pos['rms']:.3f}), "
        f"orientation max {ori['max']:.4f} deg (RMS {ori['rms']:.4f})"
    )
    tq = summary.plan_torques
    ratios = tq["ratio"]
    assert isinstance(ratios, dict)
    worst = max(ratios, key=lambda name: float(ratios[name]))  # type: ignore[arg-type]
    print(
        f"plan torques     {'within' if tq['deliverable'] else 'BEYOND'} the drives' limits; "
        f"largest ratio {float(ratios[worst]):.2f} ({worst}); per joint "  # type: ignore[arg-type]
        + " ".join(f"{float(r):.2f}" for r in ratios.values())  # type: ignore[arg-type]
    )
    contact = summary.planned_contact
    if contact is not None:
        print(
            f"planned contact  attack {contact['attack_angle_deg']:.1f} deg, undercut "
            f"{100 * float(contact['undercut_m']):.2f} cm, "  # type: ignore[arg-type]
            f"{100 * float(contact['from_barrel_end_m']):.1f} cm from the barrel end, "  # type: ignore[arg-type]
            f"{contact['speed_mps']:.1f} m/s"
        )
    print(f"DMP fit RMSE     max over joints {summary.dmp_fit_rmse_rad['max']:.2e} rad")
    track = summary.tracking_rmse_rad
    print(
        f"tracking RMSE    {track['to_contact_max']:.4f} rad to contact (worst joint), "
        f"{track['all']:.3f} rad with the ball's impact after; sweet spot "
        f"{100 * track['sweet_spot_error_at_contact_m']:.2f} cm off the plan at contact"
    )
    print(
        f"swing            hit={summary.hit}  distance {summary.distance_m:.2f} m  launch "
        f"{fmt(summary.launch_speed_mps, '.1f')} m/s at {fmt(summary.launch_angle_deg, '.1f')} deg"
    )
    print(f"written          {', '.join(summary.paths.values())}")
    return 0
