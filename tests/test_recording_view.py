"""What a recording tells the viewer to draw: material colours it can show, the 3D view's eye from
a MuJoCo camera, the background, named plots; a flying ball's trail and landing marker, the
contact frame kept, the rollout cut where the ball lands, rollouts back to back on ``sim_time``;
and compact files (chunks against the lower bound ``rerun rrd stats`` reports)."""

from __future__ import annotations

import subprocess

import mujoco
import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.recording import (
    VIEW_BACKGROUND_RGB,
    EpisodeRecorder,
    Flight,
    Layout,
    Plot,
    RecorderOptions,
    RecordingParts,
    Series,
    chunk_stats,
    eye_from_camera,
    parse_chunk_stats,
    read_recording,
    rerun_executable,
)
from nac_robot.recording.flight import cut_at_landing, departure, flight_frames
from nac_robot.recording.geometry import material_rgba
from nac_robot.recording.layout import Tab, blueprint
from nac_robot.swing.loop import update_diagnostics
from nac_robot.swing.recording import LEARNER, VIEW_CAMERA, learn_swing_layout
from nac_robot.swing.records import CriticRecord, UpdateRecord
from nac_robot.tball import constants as C
from nac_robot.tball.world import build_model

SCENE = """
<mujoco>
  <asset>
    <texture name="grass" type="2d" builtin="checker" rgb1="0.2 0.4 0.2" rgb2="0.4 0.6 0.0"
             width="64" height="64"/>
    <material name="grass" texture="grass" rgba="1 1 1 1"/>
    <material name="half" texture="grass" rgba="0.5 0.5 0.5 1"/>
    <material name="plain" rgba="0.1 0.2 0.3 1"/>
  </asset>
  <worldbody>
    <camera name="eye" pos="0 -3 1" xyaxes="1 0 0 0 0 1"/>
    <geom name="ground" type="plane" size="5 5 0.1" material="grass"/>
    <body name="stick" pos="0 0 0.5">
      <joint name="hinge" type="hinge" axis="0 0 1"/>
      <geom name="stick" type="capsule" fromto="0 0 0 0.5 0 0" size="0.02" material="plain"/>
    </body>
    <body name="ball" pos="0.5 0 0.3">
      <freejoint/>
      <geom name="ball" type="sphere" size="0.04" rgba="1 1 1 1"/>
    </body>
  </worldbody>
</mujoco>
"""
R = 0.04  # the ball's radius [m]


@pytest.fixture(scope="module")
def scene() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(SCENE)


def struck(scene: mujoco.MjModel, n: int = 1401, dt: float = 0.001, hit_at: int = 300):
    """A made-up swing: the stick turns, the ball rests until frame ``hit_at``, then flies a
    vacuum parabola from (0.5, 0, 0.3) at (6, 0, 4) m/s, through the ground and on (the frames do
    not stop at the landing, as a swing phase's do not). -> t (N,), qpos (N, nq), landing (3,)"""
    t = np.arange(n) * dt
    q = np.tile(scene.qpos0, (n, 1))
    q[:, 0] = np.minimum(t, t[hit_at] + 0.05) * 3.0  # the stick stops 50 ms after the hit
    s = np.clip(t - t[hit_at], 0.0, None)
    q[:, 1] = 0.5 + 6.0 * s
    q[:, 3] = 0.3 + 4.0 * s - 0.5 * 9.81 * s**2
    t_land = t[hit_at] + (4.0 + np.sqrt(16.0 + 2 * 9.81 * (0.3 - R))) / 9.81  # z = R
    landing = np.array([0.5 + 6.0 * (t_land - t[hit_at]), 0.0, R])
    return t, q, landing, t_land


def _print(path, *flags: str) -> str:
    return subprocess.run(
        [str(rerun_executable()), "rrd", "print", *flags, str(path)],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    ).stdout


# --- colours and the eye -------------------------------------------------------------------------


def test_a_textured_material_is_drawn_in_its_texture_mean_colour(scene) -> None:
    grass = scene.material("grass").id
    # the checker's two colours cover half the texture each
    np.testing.assert_allclose(material_rgba(scene, grass)[:3], [0.3, 0.5, 0.1], atol=2 / 255)
    half = scene.material("half").id
    np.testing.assert_allclose(material_rgba(scene, half)[:3], [0.15, 0.25, 0.05], atol=2 / 255)
    plain = scene.material("plain").id
    np.testing.assert_allclose(material_rgba(scene, plain), [0.1, 0.2, 0.3, 1.0])


def test_the_tball_ground_is_green_not_white() -> None:
    model = build_model()
    mat = int(model.geom_matid[model.geom(C.GROUND_GEOM).id])
    r, g, b, _ = material_rgba(model, mat)
    assert g > 0.35 and r < 0.3 and b < 0.25  # grass: the mean of scene.xml's checker


def _eye(eye) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return tuple(  # type: ignore[return-value]
        np.asarray(getattr(eye, k).as_arrow_array().to_pylist()[0])
        for k in ("position", "look_target", "eye_up")
    )


def test_the_eye_sits_at_the_camera_and_looks_along_its_axis(scene) -> None:
    position, target, up = _eye(eye_from_camera(scene, "eye"))
    np.testing.assert_allclose(position, [0.0, -3.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(up, [0.0, 0.0, 1.0], atol=1e-6)
    view = (target - position) / np.linalg.norm(target - position)
    np.testing.assert_allclose(view, [0.0, 1.0, 0.0], atol=1e-6)  # -z of the camera frame
    assert target[1] == pytest.approx(0.0, abs=1e-6)  # nearest to the bodies (at y = 0)
    with pytest.raises(InvalidInputError, match="no camera 'nope'.*eye"):
        eye_from_camera(scene, "nope")


def test_the_tball_view_camera_frames_the_arm_the_tee_and_the_landings() -> None:
    """rerun's 3D eye is 55 deg tall, the view about 1.2 times as wide as tall: the shoulder,
    the tee and landings from 8 m to 32 m out (up to 30 deg towards -y) and a flight's apex all
    lie inside, with a margin."""
    position, target, up = _eye(eye_from_camera(build_model(), VIEW_CAMERA))
    forward = (target - position) / np.linalg.norm(target - position)
    right = np.cross(forward, up)
    tan_half = np.tan(np.radians(55.0 / 2.0))
    landings = [(8.0, -1.0, 0.0), (28.0, -11.0, 0.0), (32.0, -14.0, 0.0), (20.0, -11.5, 0.0)]
    points = [C.SHOULDER_POSITION_M, C.BALL_REST_POSITION_M, C.TEE_POSITION_M, *landings]
    for point in [*points, (14.0, -5.5, 4.0)]:
        d = np.asarray(point) - position
        depth = d @ forward
        assert depth > 1.0, point
        assert abs(d @ up) / depth < 0.9 * tan_half, point
        assert abs(d @ right) / depth < 0.9 * 1.2 * tan_half, point


def test_the_blueprint_opens_from_the_camera_with_named_plots(tmp_path, scene) -> None:
    path = tmp_path / "view.rrd"
    plots = (
        Plot("distance [m]", (Series("curves/distance_m", "episode", (1, 2, 3), True),)),
        Plot("costs [m]", subtree="curves/costs"),
    )
    options = RecorderOptions(layout=Layout(plots=plots, timeline="update", view_camera="eye"))
    with EpisodeRecorder(path, scene, options=options):
        pass
    printed = _print(path, "-vvv")  # with the data: the views' names and contents
    for part in ("EyeControls3D:position", "EyeControls3D:look_target", "Background:color",
                 "LineGrid3D:visible", "distance [m]", "costs [m]", "joint angles [rad]",
                 "/curves/costs/**", "SeriesPoints:names"):  # fmt: skip
        assert part in printed, part
    assert len(VIEW_BACKGROUND_RGB) == 3
    plain = tmp_path / "plain.rrd"
    with EpisodeRecorder(plain, scene):
        pass
    assert "EyeControls3D" not in _print(plain)  # no camera named: rerun frames the scene
    with pytest.raises(InvalidInputError, match="no camera"):
        EpisodeRecorder(tmp_path / "bad.rrd", scene, options=RecorderOptions(layout=Layout(
            view_camera="nope")))  # fmt: skip


def _leaf_tabs(tabs: tuple[Tab, ...]) -> list[Tab]:
    return [leaf for t in tabs for leaf in (_leaf_tabs(t.tabs) if t.tabs else [t])]


def _every_figure(condition: float | None = 100.0) -> UpdateRecord:
    """An update record with every figure a learner can report (a second update: angles too)."""
    critic = CriticRecord(stepped=True, actor_steps=2, critic_batches=1, ess=9.0,
                          ess_after_step=8.0, memory_size=20, critic_angle_deg=20.0,
                          effective_dof=5.0, ridge=0.1)  # fmt: skip
    return UpdateRecord(update=1, episodes=20, mean_return=1.0, max_return=2.0,
                        mean_distance_m=10.0, max_distance_m=20.0, hit_fraction=0.5,
                        mean_policy_return=1.5, mean_policy_distance_m=15.0, J=1.2,
                        gradient_norm=3.0, step_norm=0.2, kl_step=0.05,
                        condition_number=condition, regularised=False, step_angle_deg=30.0,
                        critic=critic, sigma=(50.0, 40.0), duration_sigma=0.1)  # fmt: skip


def test_the_learner_figures_are_in_tabs_of_a_few_plots_each() -> None:
    names = list(update_diagnostics(_every_figure()))
    layout = learn_swing_layout([*names, "new_figure"], reference=True)
    (learner,) = (t for t in layout.tabs if t.name == "learner")
    leaves = _leaf_tabs(learner.tabs)
    assert len(leaves) >= 4 and all(1 <= len(t.plots) <= 4 for t in leaves), leaves
    # every figure is drawn: the return's in the return plot, the others in the learner's tabs
    drawn = {s.entity for s in layout.series()}
    assert {f"{LEARNER}/{n}" for n in names} | {f"{LEARNER}/new_figure"} <= drawn
    in_tabs = {s.entity for p in learner.every_plot() for s in p.series}
    assert f"{LEARNER}/J" not in in_tabs and f"{LEARNER}/new_figure" in in_tabs
    assert leaves[-1].name == "more"  # a figure no tab names gets a plot of its own
    # several series share a plot only where they share a unit: the angles, the memory's counts
    angles = next(p for p in learner.every_plot() if p.title.endswith("[deg]"))
    assert {s.entity for s in angles.series} == {
        f"{LEARNER}/step_angle_deg", f"{LEARNER}/critic/critic_angle_deg"}  # fmt: skip
    blueprint(layout, None, None)  # rerun takes the nested tabs


def test_the_first_update_lays_out_the_figures_that_come_later() -> None:
    """The recording's layout is its first update's: the angles (which need a previous estimate)
    and the ESS after a step are drawn from it on, and a learner without them gets no tab."""
    first = update_diagnostics(_every_figure(condition=None))
    for later in ("step_angle_deg", "critic/critic_angle_deg", "critic/ess_after_step"):
        first.pop(later)
    layout = learn_swing_layout(list(first), reference=False)
    drawn = {s.entity for s in layout.series()}
    assert f"{LEARNER}/step_angle_deg" in drawn and f"{LEARNER}/critic/ess_after_step" in drawn
    assert f"{LEARNER}/log10_condition_number" not in drawn  # never finite: no empty plot
    (learner,) = (t for t in layout.tabs if t.name == "learner")
    assert "regression" not in [t.name for t in learner.tabs]
    black_box = learn_swing_layout(["hit_fraction", "J", "step_norm"], reference=False)
    assert [t.name for t in black_box.tabs[0].tabs] == ["step", "exploration"]
    assert f"{LEARNER}/step_angle_deg" not in {s.entity for s in black_box.series()}
    assert [t.name for t in learn_swing_layout(["J"], False).tabs] == ["costs and penalties"]


def test_a_tab_holds_plots_or_tabs() -> None:
    plot = Plot("x [m]", (Series("x", "x"),))
    with pytest.raises(InvalidInputError, match="either plots or tabs"):
        Tab("empty")
    with pytest.raises(InvalidInputError, match="either plots or tabs"):
        Tab("both", (plot,), tabs=(Tab("inner", (plot,)),))
    assert Tab("outer", tabs=(Tab("inner", (plot, plot)),)).every_plot() == (plot, plot)


def test_capsules_are_drawn_solid(tmp_path, scene) -> None:
    EpisodeRecorder(tmp_path / "c.rrd", scene, options=RecorderOptions(blueprint=False)).close()
    contents = read_recording(tmp_path / "c.rrd")
    assert "Capsules3D:fill_mode" in contents.components["world/stick/stick"]


# --- a flying ball -------------------------------------------------------------------------------


def test_departure_and_landing_cut_on_a_parabola(scene) -> None:
    t, q, landing, t_land = struck(scene)
    path = q[:, 1:4]
    assert departure(path) == 301  # 1 mm from rest one frame after the hit (6 mm/ms)
    assert departure(path[:300]) is None
    tc, qc = cut_at_landing(t, q, 1, landing, 301)
    assert tc[-1] == pytest.approx(t_land, abs=1e-6)  # interpolated in height, 1 ms frames
    np.testing.assert_allclose(qc[-1, 1:4], landing)
    assert np.all(qc[:-1, 3] > R) and np.all(np.diff(tc) > 0)
    np.testing.assert_array_equal(qc[:-1], q[: tc.size - 1])


def test_kept_frames_hold_the_contact_and_spread_over_swing_and_flight(scene) -> None:
    t, q, landing, _ = struck(scene)
    idx = flight_frames(t, q, 1, 40, 301)
    assert {0, 300, 301, t.size - 1} <= set(idx.tolist())
    swing_end = 350  # the stick stops 50 ms after the hit
    assert 20 <= np.sum(idx <= swing_end) <= 28  # about 60 % of 40 on the swing
    assert 14 <= np.sum(idx > swing_end) <= 20
    np.testing.assert_array_equal(flight_frames(t, q, 1, None, 301), np.arange(t.size))


def test_a_rollout_ends_where_the_ball_lands_with_trail_and_marker(tmp_path, scene) -> None:
    t, q, landing, t_land = struck(scene)
    path = tmp_path / "flight.rrd"
    gap = RecorderOptions().gap_s
    with EpisodeRecorder(path, scene) as rec:
        first = rec.log_episode(0, t, q, max_frames=40, flight=Flight("ball", landing, "6.2 m"))
        missed = rec.log_episode(1, t[:300], q[:300], max_frames=40, flight=Flight("ball"))
        assert first.start_s == 0.0 and missed.start_s == pytest.approx(t_land + gap)
        assert rec.clock_s == pytest.approx(t_land + gap + t[299] + gap)
    c = read_recording(path)
    ball = c.poses["world/ball"]
    e0 = ball.episode == 0
    np.testing.assert_allclose(ball.translation_m[e0][-1], landing, atol=1e-6)  # ends on it
    np.testing.assert_allclose(ball.sim_time_s[e0][-1], t_land, atol=1e-6)
    np.testing.assert_allclose(ball.translation_m[e0][:2, 0], 0.5)  # at rest, then the contact
    assert np.any(np.isclose(ball.sim_time_s[e0], t[300])) and np.any(
        np.isclose(ball.sim_time_s[e0], t[301])
    )
    # the trail: empty at each rollout's start, then a row per kept frame from the contact on;
    # the marker: none at the start of each rollout, then the disc where the first one landed
    moving = int(np.sum(ball.sim_time_s[e0] >= t[301] - 1e-9))
    assert c.rows["world/ball_trail"] == 1 + moving + 1
    assert moving > 10
    assert c.rows["world/ball_landing"] == 3
    assert "Cylinders3D:labels" in c.components["world/ball_landing"]
    with pytest.raises(InvalidInputError, match="no free joint"):
        EpisodeRecorder(tmp_path / "x.rrd", scene).log_episode(0, t, q, flight=Flight("stick"))


def test_a_full_rate_trail_is_capped(tmp_path, scene) -> None:
    t, q, landing, _ = struck(scene, n=4001, dt=0.00025, hit_at=1200)
    with EpisodeRecorder(tmp_path / "full.rrd", scene) as rec:
        rec.log_episode(0, t, q, flight=Flight("ball", landing))  # every frame
    c = read_recording(tmp_path / "full.rrd")
    assert c.rows["world/ball"] > 3000 and c.rows["world/ball_trail"] == 1 + 60


def test_rollouts_sit_on_the_episode_or_the_update_timeline(tmp_path, scene) -> None:
    t, q, landing, _ = struck(scene, n=400)
    path = tmp_path / "timelines.rrd"
    with EpisodeRecorder(path, scene) as rec:
        explored = rec.log_episode(4, t, q, max_frames=20)
        mean = rec.log_episode(None, t, q, update=2, max_frames=20)
        rec.log_scalars(explored._replace(update=2), {"curves/episode/distance_m": 1.5})
        rec.log_scalars(mean._replace(episode=3), {"curves/update/mean_m": 2.5})
    c = read_recording(path)
    ball = c.poses["world/ball"]
    assert set(ball.episode.tolist()) == {4, -1} and set(ball.update.tolist()) == {-1, 2}
    assert np.all((ball.episode == -1) == (ball.update == 2))  # each rollout on one of them
    d = c.scalars["curves/episode/distance_m"]
    assert (d.episode[0], d.update[0]) == (4, 2)
    m = c.scalars["curves/update/mean_m"]
    assert (m.episode[0], m.update[0], m.sim_time_s[0]) == (3, 2, pytest.approx(mean.start_s))


# --- compact files -------------------------------------------------------------------------------

STATS_TEXT = """\
Overview
  - chunks: 6\u2009955
Optimization check based on a 2.0 MiB chunk size target (`--profile object-store`)
  - theoretical lower bound:    23 chunks
  - effective:               6\u2009900 chunks (300.0\u00d7)
  - excess:                  6\u2009877 chunks
"""


def test_chunk_figures_parse_from_rerun_rrd_stats() -> None:
    stats = parse_chunk_stats(STATS_TEXT)
    assert (stats.lower_bound, stats.effective, stats.ratio) == (23, 6900, 300.0)
    assert stats.excess_factor == pytest.approx(300.0)
    with pytest.raises(Exception, match="no chunk figures"):
        parse_chunk_stats("nothing here")


def test_merged_parts_are_within_twice_the_chunk_lower_bound(tmp_path, scene) -> None:
    t, q, landing, _ = struck(scene, n=600)
    parts = RecordingParts(tmp_path / "parts")
    for update in range(4):
        with parts.open(update, scene) as rec:
            for e in range(5):
                slot = rec.log_episode(5 * update + e, t, q, max_frames=30,
                                       flight=Flight("ball", landing, "x"))  # fmt: skip
                rec.log_scalars(slot, {"return": float(e), "distance_m": 2.0 * e})
    raw = chunk_stats(parts.part_path(0))
    assert raw.effective > 2 * raw.lower_bound  # one chunk per call: over-chunked as written
    merged = chunk_stats(parts.merge(tmp_path / "episodes.rrd"))
    assert merged.effective <= 2 * merged.lower_bound, merged
    c = read_recording(tmp_path / "episodes.rrd")
    np.testing.assert_array_equal(c.episodes["world/ball"], np.arange(20))
