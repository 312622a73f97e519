"""The T-ball recordings in a real browser: what their 3D view must show, taken from the model.
``python tests/browser_check.py FILE.rrd --out PNG`` serves a recording of the T-ball world to
rerun's web viewer, screenshots it in headless Chromium (:func:`browser_support.check_recording`,
beside this script) and checks that the 3D view shows the arm, the bat and the ball in their model
colours, and (``--flight``) the ball's trail and landing marker. It exits 0 when they are all
there, 1 when one is missing, 2 on an error (one line, e.g. no Chromium). ``make browser-check``
runs it.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import mujoco
import numpy as np
from browser_support import ExpectedColour, ViewExpectation, build_parser, run_check

from nac_robot.errors import NacRobotError
from nac_robot.recording.flight import MARKER_RGB, TRAIL_RGB
from nac_robot.recording.geometry import material_rgba
from nac_robot.recording.layout import VIEW_BACKGROUND_RGB
from nac_robot.tball import constants as C


def _rgb(rgba: Sequence[float] | np.ndarray) -> tuple[int, int, int]:
    r, g, b = (int(round(float(v) * 255.0)) for v in rgba[:3])
    return (r, g, b)


def tball_view(model: mujoco.MjModel, *, flight: bool = False) -> ViewExpectation:
    """The colours the 3D view of a T-ball recording must show, each with the fewest pixels that
    count as shown on a 1280 x 800 page: the arm (its upper link's colour), the bat's barrel, the
    ball (on the tee, 40 px; with ``flight``, where it landed, often 30 m out: 2 px); with
    ``flight`` also the trail and the landing marker. The view is found by its background and the
    ground (the grass material's mean colour)."""
    ground = _rgb(material_rgba(model, int(model.geom_matid[model.geom(C.GROUND_GEOM).id])))
    expect = [
        ExpectedColour("arm", _rgb(model.geom_rgba[model.geom(C.ARM_GEOMS[2]).id]), 200),
        ExpectedColour("bat", _rgb(model.geom_rgba[model.geom(C.BAT_BARREL_GEOM).id]), 30),
        ExpectedColour(
            "ball", _rgb(model.geom_rgba[model.geom(C.BALL_GEOM).id]), 2 if flight else 40
        ),
    ]
    if flight:
        expect += [ExpectedColour("trail", TRAIL_RGB, 50), ExpectedColour("marker", MARKER_RGB, 10)]
    return ViewExpectation(
        expect=tuple(expect), view_background=VIEW_BACKGROUND_RGB, view_fill=(ground,)
    )


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (see the module docstring)."""
    parser = build_parser(prog="python tests/browser_check.py")
    parser.add_argument("--flight", action="store_true", help="the trail and marker too")
    args = parser.parse_args(argv)
    try:
        from nac_robot.tball.world import build_model  # noqa: PLC0415

        return run_check(args, tball_view(build_model(), flight=args.flight))
    except NacRobotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())


__all__ = ["main", "tball_view"]
