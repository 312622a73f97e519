"""The browser check: colours counted in synthetic pictures, the 3D view's region, the viewer
server's free ports and its clean-up, one-line errors without Chromium; and (marked slow: they
skip, with the reason, where Chromium or playwright is absent) the real thing: recordings served to
rerun's web viewer and looked at in headless Chromium, the 3D view showing the arm and the ball in
their colours."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from _learn_swing_standin import make_imitation_dir
from browser_check import tball_view
from browser_support import (
    BrowserUnavailableError,
    ExpectedColour,
    ViewExpectation,
    browser_unavailable_reason,
    check_recording,
    count_colours,
    find_view_region,
    main,
    parse_colour,
    parse_expected_colour,
)

from nac_robot.cli import main as cli
from nac_robot.errors import InvalidInputError
from nac_robot.recording import EpisodeRecorder, Layout, RecorderOptions
from nac_robot.recording.server import WebViewerServer, free_port
from nac_robot.swing.recording import VIEW_CAMERA
from nac_robot.tball.world import build_model

SKY = (135, 184, 224)
GROUND = (57, 109, 48)
GREY = (140, 148, 158)
WHITE = (245, 245, 237)
# --- parsing -------------------------------------------------------------------------------------


def test_colours_parse_from_hex_integers_and_unit_floats() -> None:
    assert parse_colour("#8cf") == (0x88, 0xCC, 0xFF)
    assert parse_colour("#8C96A0") == (0x8C, 0x96, 0xA0)
    assert parse_colour("140,148,158") == (140, 148, 158)
    assert parse_colour("0.55, 0.58, 0.62, 1") == (140, 148, 158)  # rgba as MuJoCo writes it
    assert parse_colour("1.0,0,0") == (255, 0, 0)  # one decimal point: all in [0, 1]


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("#12345", "#RGB"),
        ("1,2", "R,G,B"),
        ("a,b,c", "numbers"),
        ("1.5,0,0", r"\[0, 1\]"),
        ("256,0,0", "0..255"),
    ],
)
def test_bad_colours_are_refused(text: str, match: str) -> None:
    with pytest.raises(InvalidInputError, match=match):
        parse_colour(text)


def test_expected_colours_parse_with_a_name_and_a_pixel_count() -> None:
    assert parse_expected_colour("ball=0.96,0.96,0.93:20") == ExpectedColour(
        "ball", (245, 245, 237), 20
    )
    assert parse_expected_colour("arm=#8c96a0").min_pixels == 30
    with pytest.raises(InvalidInputError, match="NAME=COLOUR"):
        parse_expected_colour("0.5,0.5,0.5")
    with pytest.raises(InvalidInputError, match="MIN_PIXELS"):
        parse_expected_colour("arm=1,2,3:many")


# --- colours and regions on synthetic pictures ---------------------------------------------------


def _picture() -> np.ndarray:
    """A 200 x 300 'viewer': white UI around a 3D view (sky above ground) holding a shaded grey
    box (the arm, 20 x 40 px, shades 0.6-1.0), a shaded white disc (the ball, radius 6 px) and,
    outside the view, a grey legend swatch that must not count."""
    img = np.full((200, 300, 3), 250, dtype=np.uint8)
    img[20:150, 10:250] = SKY
    img[80:150, 10:250] = GROUND
    shade = np.linspace(0.6, 1.0, 20)[None, :, None]
    img[60:100, 100:120] = np.round(shade * np.array(GREY)).astype(np.uint8)
    yy, xx = np.mgrid[0:200, 0:300]
    disc = (yy - 110) ** 2 + (xx - 60) ** 2 <= 36
    img[disc] = np.round(0.8 * np.array(WHITE)).astype(np.uint8)
    img[170:180, 270:290] = GREY  # legend swatch in the UI
    return img


def test_the_view_region_is_found_from_its_background_and_the_ground() -> None:
    img = _picture()
    assert find_view_region(img, SKY, fill=[GROUND]) == (10, 20, 250, 150)
    assert find_view_region(img, SKY) == (10, 20, 250, 80)  # the sky alone
    assert find_view_region(img, (255, 0, 255)) is None


def test_colours_are_counted_with_shading_inside_the_region_only() -> None:
    img = _picture()
    expect = [ExpectedColour("arm", GREY, 500), ExpectedColour("ball", WHITE, 50)]
    box = find_view_region(img, SKY, fill=[GROUND])
    arm, ball = count_colours(img, expect, region=box, background_rgb=SKY)
    assert arm.pixels == 20 * 40 and arm.ok  # every shade 0.6-1.0, the swatch left out
    assert ball.pixels == int((((np.mgrid[-6:7, -6:7]) ** 2).sum(axis=0) <= 36).sum())
    assert ball.ok
    whole = count_colours(img, expect)
    assert whole[0].pixels == 20 * 40 + 200  # without a region the UI's swatch counts too


def test_a_pixel_counts_for_its_closest_colour_only() -> None:
    img = np.zeros((1, 2, 3), dtype=np.uint8)
    img[0, 0] = (200, 200, 200)
    img[0, 1] = (205, 205, 195)
    near_grey = ExpectedColour("grey", (200, 200, 200), 1)
    warm = ExpectedColour("warm", (205, 205, 195), 1)
    counts = count_colours(img, [near_grey, warm])
    assert [c.pixels for c in counts] == [1, 1]


def test_colours_too_dark_or_far_do_not_match() -> None:
    img = np.zeros((2, 2, 3), dtype=np.uint8)
    img[0, 0] = np.round(0.3 * np.array(GREY))  # darker than any shade the viewer draws
    img[0, 1] = (200, 40, 40)
    (c,) = count_colours(img, [ExpectedColour("arm", GREY, 1)])
    assert c.pixels == 0 and not c.ok


# --- the server and the errors -------------------------------------------------------------------


def _tiny_recording(path: Path) -> Path:
    import rerun as rr  # noqa: PLC0415

    rec = rr.RecordingStream("nac_robot_browser_test", recording_id="tiny")
    rec.save(path)
    rec.log("world/ball", rr.Points3D([[0.0, 0.0, 0.0]]), static=True)
    rec.flush()
    rec.disconnect()
    return path


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def test_the_viewer_server_uses_free_loopback_ports_and_leaves_no_process(tmp_path: Path) -> None:
    rrd = _tiny_recording(tmp_path / "tiny.rrd")
    with WebViewerServer(rrd) as server:
        assert server.proc is not None
        pgid = server.proc.pid
        assert server.web_port != server.grpc_port
        assert server.url.startswith(f"http://127.0.0.1:{server.web_port}/?url=rerun%2Bhttp")
        with urllib.request.urlopen(f"http://127.0.0.1:{server.web_port}/", timeout=10) as r:
            assert r.status == 200
            assert b"Rerun" in r.read()
    assert not _group_alive(pgid)


def test_free_ports_are_bindable() -> None:
    port = free_port()
    with socket.socket() as s:
        s.bind(("127.0.0.1", port))


def test_without_chromium_the_check_says_so_in_one_line(tmp_path: Path) -> None:
    rrd = _tiny_recording(tmp_path / "tiny.rrd")
    missing = tmp_path / "no-chromium"
    reason = browser_unavailable_reason(missing)
    assert reason is not None and "Chromium" in reason and "\n" not in reason
    with pytest.raises(BrowserUnavailableError, match="needs Chromium"):
        check_recording(rrd, tmp_path / "shot.png", ViewExpectation(), chromium=missing)
    with pytest.raises(InvalidInputError, match="either region or view_background"):
        ViewExpectation(view_background=SKY, region=(0, 0, 10, 10))


@pytest.mark.parametrize("script", ["browser_support.py", "browser_check.py"])
def test_the_command_lines_print_one_line_and_exit_2_without_chromium(
    tmp_path: Path, script: str
) -> None:
    rrd = _tiny_recording(tmp_path / "tiny.rrd")
    proc = subprocess.run(
        [sys.executable, str(Path(__file__).parent / script), str(rrd),
         "--out", str(tmp_path / "shot.png"), "--chromium", str(tmp_path / "no-chromium")],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: the browser check needs Chromium")


def test_a_missing_recording_is_an_input_error(tmp_path: Path) -> None:
    assert main([str(tmp_path / "none.rrd"), "--out", str(tmp_path / "x.png")]) == 2


def test_the_tball_view_expects_the_model_colours() -> None:
    view = tball_view(build_model(), flight=True)
    names = [c.name for c in view.expect]
    assert names == ["arm", "bat", "ball", "trail", "marker"]
    assert dict(zip(names, (c.rgb for c in view.expect), strict=True))["arm"] == GREY
    assert view.view_background == SKY and view.view_fill[0][1] > view.view_fill[0][0]


# --- the real browser ----------------------------------------------------------------------------


def _skip_without_browser() -> None:
    reason = browser_unavailable_reason()
    if reason is not None:
        pytest.skip(reason)


@pytest.mark.slow
def test_a_fresh_tball_recording_shows_the_arm_and_the_ball_in_headless_chromium(
    tmp_path: Path,
) -> None:
    """The T-ball world in its reference pose (the ball on the tee), as the recorder writes it,
    from the scene's view camera."""
    _skip_without_browser()
    model = build_model()
    path = tmp_path / "tball.rrd"
    q = np.tile(model.qpos0, (3, 1))
    options = RecorderOptions(layout=Layout(view_camera=VIEW_CAMERA))
    with EpisodeRecorder(path, model, options=options) as rec:
        rec.log_episode(0, np.array([0.0, 0.1, 0.2]), q)
    result = check_recording(path, tmp_path / "tball.png", tball_view(model))
    assert result.ok, result.report()
    x0, y0, x1, y1 = result.region  # type: ignore[misc]
    assert (x1 - x0) * (y1 - y0) > 0.4 * result.size[0] * result.size[1]  # the view is large


@pytest.mark.slow
def test_a_learn_swing_recording_shows_the_swing_its_trail_and_landing(tmp_path: Path) -> None:
    """A short learn-swing run (from a scripted imitation that hits): the recording opens on the
    final policy's swing, with the ball's trail and its landing marker in view."""
    _skip_without_browser()
    make_imitation_dir(tmp_path / "imitation")
    out = tmp_path / "run"
    assert cli(["learn-swing", "--episodes", "4", "--batch-size", "2", "--out-dir", str(out),
                "--imitation-dir", str(tmp_path / "imitation"), "--no-progress"]) == 0  # fmt: skip
    view = tball_view(build_model(), flight=True)
    result = check_recording(out / "episodes.rrd", tmp_path / "run.png", view)
    assert result.ok, result.report()
