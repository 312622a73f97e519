"""Look at a recording the way a person does: rerun's web viewer in headless Chromium.

:func:`check_recording` serves an ``.rrd`` file with rerun's bundled web viewer on 127.0.0.1 (free
ports, :class:`~nac_robot.recording.server.WebViewerServer`), opens the page in headless Chromium
(Debian's ``chromium`` package, driven by the ``playwright`` package; WebGL drawn by the
SwiftShader software rasteriser), waits until the viewer holds the recording and the picture has
settled, saves a PNG screenshot and counts, inside the 3D view, the pixels of each expected colour
(:func:`count_colours`, below). Every process it starts is stopped before it returns; the
page may reach 127.0.0.1 only (its requests elsewhere, e.g. for web fonts, are refused).

Waiting, polled within one overall timeout (never a blind sleep):

1. the page's script has started the viewer app (``window._handle`` is set; a viewer panic is
   reported with its message);
2. the viewer holds the whole recording: ``_handle.save_recording()`` (the bytes of the active
   recording) is non-empty and the same length at two polls in a row;
3. the 3D view is drawn: every expected colour reaches its pixel count, or the view's region of
   the screenshot stops changing (then the check reports what is missing).

Command line::

    python tests/browser_support.py FILE.rrd --out shot.png \\
        --view-background 135,184,224 --expect-colour ball=0.96,0.96,0.93:4 ...

exits 0 when every expected colour is found, 1 when one is missing, 2 on an error (one line; e.g.
no Chromium or no playwright).

Colours
-------
The viewer shades surfaces, so a pixel ``p`` (sRGB, 0-255) matches an expected colour ``c`` when
``|p - s c|_inf <= tolerance`` for the shade ``s = clip(p.c / c.c, shade_min, shade_max)`` (the
least-squares shade; measured on rerun 0.41's renderer, lit surfaces span about 0.5-1.0 of the
logged colour). A pixel counts for the closest matching colour only, so two colours never
share a pixel. Pixels of the view's background are never counted.

The 3D view's region
--------------------
If the blueprint gives the 3D view a solid background (``rrb.Spatial3DView(background=[r, g, b])``)
and that colour is passed as ``background_rgb``, the region is the bounding box of the rows and
columns that hold a run of that colour or of a ``fill`` colour (e.g. the ground).
"""

from __future__ import annotations

import argparse
import io
import os
import re
import shutil
import sys
import time
import urllib.parse
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from nac_robot.errors import InvalidInputError, NacRobotError
from nac_robot.recording.server import WebViewerServer


def parse_colour(text: str) -> tuple[int, int, int]:
    """A colour as sRGB 0-255: ``"#8cf"``/``"#88ccff"``, ``"R,G,B[,A]"`` as 0-255 integers, or the
    same as floats in [0, 1] written with a decimal point (``"0.55,0.58,0.62,1"``). Alpha is
    ignored."""
    s = text.strip()
    if s.startswith("#"):
        h = s[1:]
        if len(h) == 3:
            h = "".join(ch * 2 for ch in h)
        if not re.fullmatch(r"[0-9a-fA-F]{6}", h):
            raise InvalidInputError(f"colour {text!r}: expected #RGB or #RRGGBB")
        return (int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16))
    parts = [p.strip() for p in s.split(",")]
    if len(parts) not in (3, 4) or not all(parts):
        raise InvalidInputError(f"colour {text!r}: expected R,G,B or R,G,B,A")
    try:
        values = [float(p) for p in parts[:3]]
    except ValueError:
        raise InvalidInputError(f"colour {text!r}: components must be numbers") from None
    if any("." in p for p in parts[:3]):
        if not all(0.0 <= v <= 1.0 for v in values):
            raise InvalidInputError(f"colour {text!r}: float components must lie in [0, 1]")
        r, g, b = (int(round(v * 255.0)) for v in values)
        return (r, g, b)
    if not all(v.is_integer() and 0 <= v <= 255 for v in values):
        raise InvalidInputError(f"colour {text!r}: integer components must lie in 0..255")
    r, g, b = (int(v) for v in values)
    return (r, g, b)


@dataclass(frozen=True)
class ExpectedColour:
    """A colour the 3D view must show, e.g. the ball's rgba as logged.

    Attributes:
        name: a label for the report (``"ball"``).
        rgb: sRGB 0-255.
        min_pixels: the fewest matching pixels that count as "shown".
    """

    name: str
    rgb: tuple[int, int, int]
    min_pixels: int = 30

    def __post_init__(self) -> None:
        if not self.name or any(ch in self.name for ch in "=,:"):
            raise InvalidInputError(f"colour name {self.name!r}: non-empty, without '=', ',', ':'")
        if len(self.rgb) != 3 or not all(0 <= int(v) <= 255 for v in self.rgb):
            raise InvalidInputError(f"colour {self.name}: rgb must be 3 values in 0..255")
        if self.min_pixels < 1:
            raise InvalidInputError(f"colour {self.name}: min_pixels must be >= 1")


def parse_expected_colour(text: str) -> ExpectedColour:
    """``NAME=COLOUR[:MIN_PIXELS]``, COLOUR as in :func:`parse_colour`, e.g. ``ball=#f5f5ed:20``."""
    name, sep, rest = text.partition("=")
    if not sep:
        raise InvalidInputError(f"expected colour {text!r}: write NAME=COLOUR[:MIN_PIXELS]")
    colour, _, min_text = rest.partition(":")
    min_pixels = 30
    if min_text:
        if not min_text.strip().isdigit():
            raise InvalidInputError(f"expected colour {text!r}: MIN_PIXELS must be an integer")
        min_pixels = int(min_text)
    return ExpectedColour(name.strip(), parse_colour(colour), min_pixels)


class ColourCount(NamedTuple):
    """How many pixels of the checked region match one expected colour."""

    name: str
    rgb: tuple[int, int, int]
    pixels: int
    min_pixels: int

    @property
    def ok(self) -> bool:
        return self.pixels >= self.min_pixels


def _residual(
    pixels: np.ndarray, rgb: Sequence[int], shade_min: float, shade_max: float
) -> np.ndarray:
    """Per pixel, ``|p - s c|_inf`` with the least-squares shade ``s = p.c / c.c`` clipped to
    [shade_min, shade_max]. pixels (N, 3) float -> (N,) float."""
    c = np.asarray(rgb, dtype=np.float64)
    cc = float(c @ c)
    if cc < 1.0:  # black: no shade to fit
        s = np.ones(len(pixels))
    else:
        s = np.clip(pixels @ c / cc, shade_min, shade_max)
    return np.max(np.abs(pixels - s[:, None] * c[None, :]), axis=1)


def _background_mask(image: np.ndarray, rgb: Sequence[int], tolerance: float) -> np.ndarray:
    diff = np.abs(image.astype(np.int16) - np.asarray(rgb, dtype=np.int16)[None, None, :])
    return np.max(diff, axis=2) <= tolerance


def find_view_region(
    image: np.ndarray,
    background_rgb: Sequence[int],
    *,
    fill: Sequence[Sequence[int]] = (),
    tolerance: float = 6.0,
    min_run: int = 40,
    shade_min: float = 0.45,
    shade_max: float = 1.05,
) -> tuple[int, int, int, int] | None:
    """The box ``(x0, y0, x1, y1)`` (pixels, end exclusive) of the 3D view whose solid background
    is ``background_rgb``: the rows and columns holding at least ``min_run`` pixels of the
    background or of a ``fill`` colour (what else covers large parts of the view, e.g. the
    ground; matched with shading, see :func:`count_colours`).

    Args:
        image: screenshot, shape (H, W, 3) uint8.
        background_rgb: the view's background, sRGB 0-255.
        fill: other colours that fill the view, sRGB 0-255 each.
        tolerance: largest per-channel difference [0-255] that still matches.
        min_run: matching pixels a row or column needs to belong to the view.
        shade_min, shade_max: range of the shade factor for the ``fill`` colours.

    Returns:
        The box, or ``None`` if the background covers no such rows and columns.
    """
    mask = _background_mask(image, background_rgb, tolerance)
    if not (np.any(mask.sum(axis=1) >= min_run) and np.any(mask.sum(axis=0) >= min_run)):
        return None
    if fill:
        flat = image[..., :3].reshape(-1, 3).astype(np.float64)
        for rgb in fill:
            hit = _residual(flat, rgb, shade_min, shade_max) <= tolerance
            mask |= hit.reshape(mask.shape)
    rows = np.flatnonzero(mask.sum(axis=1) >= min_run)
    cols = np.flatnonzero(mask.sum(axis=0) >= min_run)
    return (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)


def count_colours(
    image: np.ndarray,
    colours: Sequence[ExpectedColour],
    *,
    region: tuple[int, int, int, int] | None = None,
    background_rgb: Sequence[int] | None = None,
    tolerance: float = 12.0,
    shade_min: float = 0.45,
    shade_max: float = 1.05,
) -> list[ColourCount]:
    """Count the pixels of each expected colour in ``region`` of ``image``.

    A pixel counts for the colour it matches best (smallest residual, see the module docstring)
    if that residual is ``<= tolerance``; background pixels (within 6 of ``background_rgb``)
    count for none.

    Args:
        image: (H, W, 3) uint8 sRGB.
        colours: the expected colours.
        region: ``(x0, y0, x1, y1)`` [px], end exclusive; default the whole image.
        background_rgb: the view's background colour, excluded.
        tolerance: largest per-channel residual [0-255].
        shade_min, shade_max: range of the shade factor ``s``.

    Returns:
        One :class:`ColourCount` per colour, in the given order.
    """
    if image.ndim != 3 or image.shape[2] < 3:
        raise InvalidInputError(f"image must have shape (H, W, 3), got {image.shape}")
    if not 0.0 < shade_min <= shade_max:
        raise InvalidInputError(f"need 0 < shade_min <= shade_max, got {shade_min}, {shade_max}")
    img = image[..., :3]
    if region is not None:
        x0, y0, x1, y1 = region
        img = img[y0:y1, x0:x1]
    keep = np.ones(img.shape[:2], dtype=bool)
    if background_rgb is not None:
        keep &= ~_background_mask(img, background_rgb, 6.0)
    pixels = img[keep].astype(np.float64)  # (N, 3)
    if not colours:
        return []
    res = np.stack([_residual(pixels, c.rgb, shade_min, shade_max) for c in colours])  # (C, N)
    best = np.argmin(res, axis=0)
    matched = res[best, np.arange(res.shape[1])] <= tolerance
    counts = np.bincount(best[matched], minlength=len(colours))
    return [
        ColourCount(c.name, tuple(c.rgb), int(n), c.min_pixels)  # type: ignore[arg-type]
        for c, n in zip(colours, counts, strict=True)
    ]


def decode_png(data: bytes) -> np.ndarray:
    """A PNG's pixels as (H, W, 3) uint8 sRGB."""
    from PIL import Image  # noqa: PLC0415 (Pillow comes with matplotlib)

    with Image.open(io.BytesIO(data)) as im:
        return np.asarray(im.convert("RGB"))


CHROMIUM_ARGS: tuple[str, ...] = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
)
"""Chromium flags that work headless as root in a container without a GPU or internet: no sandbox
(root), no network services of its own, WebGL on the SwiftShader software rasteriser."""

_CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


class BrowserUnavailableError(NacRobotError):
    """Chromium or the ``playwright`` package is missing, so no browser check can run."""


class ViewerLoadError(NacRobotError):
    """The viewer did not start, crashed, or did not load the recording within the timeout."""


def find_chromium(explicit: str | os.PathLike[str] | None = None) -> Path | None:
    """The Chromium executable: ``explicit``, else ``$NAC_ROBOT_CHROMIUM``, else the first of
    chromium, chromium-browser, google-chrome on ``PATH``; ``None`` if there is none."""
    wanted = explicit or os.environ.get("NAC_ROBOT_CHROMIUM")
    if wanted:
        p = Path(wanted)
        return p if p.is_file() and os.access(p, os.X_OK) else None
    for name in _CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return Path(found)
    return None


def browser_unavailable_reason(chromium: str | os.PathLike[str] | None = None) -> str | None:
    """Why no browser check can run here (one line), or ``None`` if it can."""
    missing = []
    if find_chromium(chromium) is None:
        where = f" at {chromium}" if chromium else " (apt-get install chromium)"
        missing.append(f"no Chromium executable{where}")
    try:
        import playwright.sync_api  # noqa: F401, PLC0415
    except ImportError:
        missing.append("no playwright package (pip install -e '.[browser]')")
    if not missing:
        return None
    return "the browser check needs Chromium and playwright: " + "; ".join(missing)


@dataclass(frozen=True)
class ViewExpectation:
    """What the 3D view must show, and how to find it in the screenshot.

    Attributes:
        expect: Colours the 3D view must show.
        view_background: The 3D view's solid background (sRGB 0-255), to find its region.
        view_fill: Other colours filling large parts of the view (the ground), to find it too.
        region: An explicit box ``(x0, y0, x1, y1)`` [px] instead (default: the whole page).
    """

    expect: tuple[ExpectedColour, ...] = ()
    view_background: tuple[int, int, int] | None = None
    view_fill: tuple[tuple[int, int, int], ...] = ()
    region: tuple[int, int, int, int] | None = None

    def __post_init__(self) -> None:
        if self.region is not None and self.view_background is not None:
            raise InvalidInputError("give either region or view_background, not both")


@dataclass(frozen=True)
class CheckSettings:
    """How the browser check runs.

    Attributes:
        size: The page's (width, height) [px].
        timeout_s: The most seconds from opening the page to the screenshot.
        poll_s: Seconds between polls.
        settle_polls: Polls in a row with an unchanged view that count as "drawn".
        tolerance: Largest per-channel colour residual [0-255] (see ``colours``).
        shade: The range of the shade factor of a lit surface.
    """

    size: tuple[int, int] = (1280, 800)
    timeout_s: float = 180.0
    poll_s: float = 3.0
    settle_polls: int = 3
    tolerance: float = 12.0
    shade: tuple[float, float] = field(default=(0.45, 1.05))

    def __post_init__(self) -> None:
        if self.timeout_s <= 0 or self.poll_s <= 0 or self.settle_polls < 1:
            raise InvalidInputError("timeout_s and poll_s must be > 0, settle_polls >= 1")


@dataclass(frozen=True)
class ScreenshotCheck:
    """What :func:`check_recording` saw.

    Attributes:
        screenshot: The PNG written.
        size: The page's (width, height) [px].
        region: The 3D view's box ``(x0, y0, x1, y1)`` [px], or ``None`` if not found.
        counts: One per expected colour.
        recording_bytes: Size of the recording the viewer holds (``save_recording``) [bytes].
        load_s: Seconds from opening the page until the recording was loaded.
        total_s: Seconds from opening the page until the screenshot was taken.
        problems: What failed, one line each (empty when the check passes).
    """

    screenshot: Path
    size: tuple[int, int]
    region: tuple[int, int, int, int] | None
    counts: tuple[ColourCount, ...]
    recording_bytes: int
    load_s: float
    total_s: float
    problems: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.problems

    def report(self) -> str:
        """A few lines for a person: the file, the region, a line per colour, the verdict."""
        lines = [
            f"screenshot   {self.screenshot} ({self.size[0]}x{self.size[1]} px)",
            f"loaded       {self.recording_bytes} bytes in the viewer after {self.load_s:.0f} s; "
            f"screenshot at {self.total_s:.0f} s",
            f"3D view      {'not found' if self.region is None else self.region}",
        ]
        for c in self.counts:
            mark = "ok" if c.ok else "MISSING"
            rgb = ",".join(str(v) for v in c.rgb)
            lines.append(f"  {c.name:<12} ({rgb:<11}) {c.pixels:>7} px  {mark} (>= {c.min_pixels})")
        lines.extend(f"problem      {p}" for p in self.problems)
        lines.append("check        " + ("passed" if self.ok else "FAILED"))
        return "\n".join(lines)


_STATE_JS = """() => {
  const h = window._handle;
  if (!h) return {started: false, panic: null, bytes: -1};
  if (h.has_panicked()) return {started: true, panic: h.panic_message() || "?", bytes: -1};
  let n = -1;
  try { n = h.save_recording().length; } catch (e) { n = -1; }
  return {started: true, panic: null, bytes: n};
}"""


def _is_local(url: str) -> bool:
    host = urllib.parse.urlsplit(url).hostname or ""
    return host in ("127.0.0.1", "localhost", "") or url.startswith(("data:", "blob:"))


class _Page:
    """The viewer's page and the overall deadline."""

    def __init__(self, page: Any, out: Path, settings: CheckSettings, log: Callable[[], str]):
        self.page, self.out, self.settings, self.log = page, out, settings, log
        self.t0 = time.monotonic()
        self.deadline = self.t0 + settings.timeout_s

    def remaining_ms(self) -> float:
        return max(1000.0, (self.deadline - time.monotonic()) * 1000.0)

    def shot(self) -> bytes:
        return bytes(self.page.screenshot(type="png", timeout=self.remaining_ms()))

    def fail(self, message: str) -> ViewerLoadError:
        try:
            self.out.write_bytes(self.shot())
            message += f" (last screenshot: {self.out})"
        except Exception:  # noqa: BLE001 (the page may be gone; the message matters more)
            pass
        return ViewerLoadError(message + f"; server log: {self.log()[-200:]!r}")

    def wait_loaded(self) -> tuple[int, float]:
        """Stages 1-2: the recording's size in the viewer [bytes] and when it was loaded [s]."""
        last = -1
        while True:
            state = self.page.evaluate(_STATE_JS)
            if state["panic"]:
                raise self.fail(f"the rerun viewer crashed: {state['panic']}")
            n = int(state["bytes"])
            if n > 0 and n == last:
                return n, time.monotonic() - self.t0
            last = n
            if time.monotonic() > self.deadline:
                what = "did not start" if not state["started"] else "did not load the file"
                raise self.fail(f"the viewer {what} within {self.settings.timeout_s:.0f} s")
            time.sleep(self.settings.poll_s)

    def wait_drawn(self, view: ViewExpectation) -> tuple[bytes, np.ndarray, Any, list, bool]:
        """Stage 3: the last screenshot, its pixels, the view's box, the counts, whether the
        picture settled (or every colour was found) before the deadline."""
        s = self.settings
        previous: np.ndarray | None = None
        stable = 0
        while True:
            png = self.shot()
            image = decode_png(png)
            bg = view.view_background
            box = view.region if bg is None else find_view_region(image, bg, fill=view.view_fill)
            counts = count_colours(
                image,
                view.expect,
                region=box,
                background_rgb=bg,
                tolerance=s.tolerance,
                shade_min=s.shade[0],
                shade_max=s.shade[1],
            )
            found = (bg is None or box is not None) and all(c.ok for c in counts)
            part = image if box is None else image[box[1] : box[3], box[0] : box[2]]
            current = part.astype(np.int16)
            if previous is not None and previous.shape == current.shape:
                stable = stable + 1 if float(np.mean(np.abs(current - previous))) < 0.5 else 0
            previous = current
            settled = (found and bool(view.expect)) or stable >= s.settle_polls
            if settled or time.monotonic() > self.deadline:
                return png, image, box, counts, settled
            time.sleep(s.poll_s)


def check_recording(
    path: str | os.PathLike[str],
    out_png: str | os.PathLike[str],
    view: ViewExpectation,
    *,
    settings: CheckSettings | None = None,
    chromium: str | os.PathLike[str] | None = None,
) -> ScreenshotCheck:
    """Serve ``path`` to rerun's web viewer, screenshot it in headless Chromium, count colours.

    Args:
        path: The ``.rrd`` file.
        out_png: Where the screenshot goes (parent folders are created).
        view: What the 3D view must show and how to find it.
        settings: Page size, timeout and colour matching (:class:`CheckSettings`).
        chromium: The Chromium executable (default: :func:`find_chromium`).

    Returns:
        A :class:`ScreenshotCheck`; ``ok`` when the view was found and every colour is shown.

    Raises:
        BrowserUnavailableError: no Chromium or no playwright.
        ViewerLoadError: the viewer did not start, crashed, or did not load the recording in time
            (the last screenshot, if any, is saved at ``out_png`` first).
    """
    if not Path(path).is_file():
        raise InvalidInputError(f"recording {path} does not exist")
    reason = browser_unavailable_reason(chromium)
    if reason is not None:
        raise BrowserUnavailableError(reason)
    exe = find_chromium(chromium)
    assert exe is not None
    s = settings if settings is not None else CheckSettings()
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)

    from playwright.sync_api import sync_playwright  # noqa: PLC0415 (optional extra)

    with WebViewerServer(Path(path), web_port=0, grpc_port=0) as server, sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=str(exe), headless=True, args=list(CHROMIUM_ARGS)
        )
        try:
            page = browser.new_page(viewport={"width": s.size[0], "height": s.size[1]})
            page.route(lambda url: not _is_local(url), lambda route: route.abort())
            viewer = _Page(page, out, s, server.log_tail)
            page.goto(
                server.url + "&persist=0",
                wait_until="domcontentloaded",
                timeout=viewer.remaining_ms(),
            )
            n_bytes, load_s = viewer.wait_loaded()
            png, image, box, counts, settled = viewer.wait_drawn(view)
            total_s = time.monotonic() - viewer.t0
            out.write_bytes(png)
        finally:
            browser.close()

    problems = []
    if view.view_background is not None and box is None:
        problems.append(f"no 3D view with background {view.view_background} in the screenshot")
    problems += [f"{c.name}: {c.pixels} px < {c.min_pixels}" for c in counts if not c.ok]
    if not settled and problems:
        problems.append(f"the view had not settled after {s.timeout_s:.0f} s")
    return ScreenshotCheck(
        screenshot=out,
        size=(int(image.shape[1]), int(image.shape[0])),
        region=box,
        counts=tuple(counts),
        recording_bytes=n_bytes,
        load_s=float(load_s),
        total_s=total_s,
        problems=tuple(problems),
    )


def _parse_box(text: str) -> tuple[int, int, int, int]:
    try:
        x0, y0, x1, y1 = (int(v) for v in text.split(","))
    except ValueError:
        raise InvalidInputError(f"region {text!r}: expected X0,Y0,X1,Y1 in pixels") from None
    if not (0 <= x0 < x1 and 0 <= y0 < y1):
        raise InvalidInputError(f"region {text!r}: need 0 <= X0 < X1 and 0 <= Y0 < Y1")
    return (x0, y0, x1, y1)


def _parse_size(text: str) -> tuple[int, int]:
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise InvalidInputError(f"size {text!r}: expected WxH, each 200..4000 px")
    w, h = (int(p) for p in parts)
    if not (200 <= w <= 4000 and 200 <= h <= 4000):
        raise InvalidInputError(f"size {text!r}: expected WxH, each 200..4000 px")
    return (w, h)


def build_parser(prog: str = "python tests/browser_support.py") -> argparse.ArgumentParser:
    """The command line's options (also used by ``tests/browser_check.py``)."""
    ap = argparse.ArgumentParser(
        prog=prog,
        description="Serve a recording to rerun's web viewer, take a screenshot in headless "
        "Chromium and check the colours its 3D view shows.",
    )
    ap.add_argument("recording", help="the .rrd file")
    ap.add_argument("--out", required=True, help="the screenshot to write (.png)")
    ap.add_argument(
        "--expect-colour",
        action="append",
        default=[],
        metavar="NAME=COLOUR[:MIN]",
        help="a colour the 3D view must show at least MIN px of (default 30); COLOUR is #RRGGBB, "
        "R,G,B in 0..255, or R,G,B[,A] in [0, 1] with a decimal point. Repeatable.",
    )
    where = ap.add_mutually_exclusive_group()
    where.add_argument(
        "--view-background",
        metavar="COLOUR",
        help="the 3D view's solid background (from its blueprint)",
    )
    where.add_argument("--region", metavar="X0,Y0,X1,Y1", help="the region to check [px]")
    ap.add_argument(
        "--view-fill",
        action="append",
        default=[],
        metavar="COLOUR",
        help="a colour filling large parts of the 3D view (the ground). Repeatable.",
    )
    ap.add_argument("--size", default="1280x800", help="page size WxH [px] (default 1280x800)")
    ap.add_argument("--timeout", type=float, default=180.0, help="seconds (default 180)")
    ap.add_argument("--chromium", help="the Chromium executable (default: chromium on PATH)")
    return ap


def run_check(args: argparse.Namespace, view: ViewExpectation) -> int:
    """Run the check of parsed arguments; print its report. -> exit code (0 ok, 1 failed)."""
    settings = CheckSettings(size=_parse_size(args.size), timeout_s=args.timeout)
    result = check_recording(
        args.recording, args.out, view, settings=settings, chromium=args.chromium
    )
    print(result.report())
    return 0 if result.ok else 1


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (see the module docstring)."""
    args = build_parser().parse_args(argv)
    try:
        view = ViewExpectation(
            expect=tuple(parse_expected_colour(t) for t in args.expect_colour),
            view_background=parse_colour(args.view_background) if args.view_background else None,
            view_fill=tuple(parse_colour(t) for t in args.view_fill),
            region=_parse_box(args.region) if args.region else None,
        )
        return run_check(args, view)
    except NacRobotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())


__all__ = [
    "CHROMIUM_ARGS",
    "BrowserUnavailableError",
    "CheckSettings",
    "ColourCount",
    "ExpectedColour",
    "ScreenshotCheck",
    "ViewExpectation",
    "ViewerLoadError",
    "browser_unavailable_reason",
    "build_parser",
    "check_recording",
    "count_colours",
    "decode_png",
    "find_view_region",
    "find_chromium",
    "main",
    "parse_colour",
    "parse_expected_colour",
    "run_check",
]
