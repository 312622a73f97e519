"""Tests of nac_robot.recording: what is written to an .rrd is what reads back.

The recordings are read back through rerun's catalog server on 127.0.0.1 (``read_recording``) and
checked with the ``rerun rrd`` command line (verify, print). Poses are checked against the planar
arm's closed-form forward kinematics, not only against MuJoCo.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import textwrap
import time
import urllib.request
from pathlib import Path

import mujoco
import numpy as np
import pytest

from nac_robot.errors import InvalidInputError
from nac_robot.recording import (
    EpisodeRecorder,
    RecorderOptions,
    RecordingParts,
    chunk_stats,
    decimate_indices,
    merge_recordings,
    open_viewer,
    read_recording,
    rerun_executable,
    serve_instructions,
    verify_recording,
)
from nac_robot.recording.geometry import collect_geoms
from nac_robot.recording.server import serve_web_command
from nac_robot.tball import constants as C
from nac_robot.tball.world import build_model

L1, L2, H = 0.4, 0.3, 0.5  # planar arm: link lengths [m], shoulder height [m]

# A small world with every geom type the recorder maps: plane, cylinder, capsule, box, ellipsoid,
# mesh, sphere; a body welded to the world (tee), a 3-joint arm, a free-joint ball, and a
# collision-only geom (group 3) that must not be drawn.
ARM_XML = f"""
<mujoco model="recording_test">
  <asset><mesh name="tet" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/></asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" rgba="0.3 0.5 0.3 1"/>
    <body name="tee" pos="1 0 0">
      <geom name="post" type="cylinder" size="0.02 0.3" pos="0 0 0.3"/>
    </body>
    <body name="upper" pos="0 0 {H}">
      <joint name="shoulder" type="hinge" axis="0 0 1"/>
      <geom name="link1" type="capsule" fromto="0 0 0 {L1} 0 0" size="0.03"/>
      <geom name="collision" type="box" size="0.1 0.1 0.1" group="3"/>
      <body name="fore" pos="{L1} 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1"/>
        <geom name="link2" type="box" size="{L2 / 2} 0.02 0.02" pos="{L2 / 2} 0 0"/>
        <body name="hand" pos="{L2} 0 0">
          <joint name="wrist" type="hinge" axis="0 1 0"/>
          <geom name="palm" type="ellipsoid" size="0.05 0.03 0.02"/>
          <geom name="knuckle" type="mesh" mesh="tet"/>
        </body>
      </body>
    </body>
    <body name="ball" pos="1 0 0.65">
      <freejoint name="ball_free"/>
      <geom name="ball" type="sphere" size="0.037" rgba="1 1 1 1"/>
    </body>
  </worldbody>
</mujoco>
"""
MOVING = ("world/upper", "world/fore", "world/hand", "world/ball")
JOINTS = ("joints/shoulder", "joints/elbow", "joints/wrist")


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(ARM_XML)


def episode_path(model: mujoco.MjModel, episode: int, n: int = 301, dt: float = 0.01):
    """A made-up episode: the arm swings, the ball flies a parabola. -> time (N,), qpos (N, nq)."""
    t = np.arange(n) * dt
    q = np.tile(model.qpos0, (n, 1))
    q[:, 0] = 0.8 * np.sin(2.0 * t + episode)  # shoulder [rad]
    q[:, 1] = 0.5 * t - 0.2 * episode  # elbow [rad]
    q[:, 2] = 0.3 * np.cos(t)  # wrist [rad]
    q[:, 3] = 1.0 + 3.0 * t  # ball x [m]
    q[:, 5] = 0.65 + 2.0 * t - 0.5 * 9.81 * t**2  # ball z [m]
    return t, q


def write_episodes(path: Path, model, episodes, *, max_frames=None, **kwargs) -> EpisodeRecorder:
    with EpisodeRecorder(path, model, **kwargs) as rec:
        for e in episodes:
            t, q = episode_path(model, e)
            slot = rec.log_episode(e, t, q, max_frames=max_frames)
            rec.log_scalars(slot, {"return": -0.5 * e, "distance_m": 1.25 * e})
    return rec


def rerun_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(rerun_executable()), *args],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


# ------------------------------------------------------------------------------------------------


def test_decimate_indices_keeps_ends_spacing_and_required_frames():
    idx = decimate_indices(1000, 50)
    assert idx.size == 50 and idx[0] == 0 and idx[-1] == 999
    gaps = np.diff(idx)
    assert gaps.min() >= 20 and gaps.max() <= 21  # evenly spaced: 999 / 49 = 20.4
    np.testing.assert_array_equal(decimate_indices(10, None), np.arange(10))
    np.testing.assert_array_equal(decimate_indices(10, 50), np.arange(10))
    with_contact = decimate_indices(1000, 50, keep=[333])
    assert 333 in with_contact and with_contact.size == 51
    with pytest.raises(InvalidInputError, match="max_frames must be >= 2"):
        decimate_indices(100, 1)
    with pytest.raises(InvalidInputError, match="keep_frames"):
        decimate_indices(100, 10, keep=[100])


def test_static_geometry_once_and_one_entry_per_episode(tmp_path, model):
    path = tmp_path / "episodes.rrd"
    n_episodes, max_frames = 4, 40
    rec = write_episodes(path, model, range(n_episodes), max_frames=max_frames)
    verify_recording(path)  # closed file: footer present, loads

    contents = read_recording(path)
    assert len(contents.recording_ids) == 1
    assert set(contents.timelines) == {"episode", "sim_time"}
    geoms = {
        "world/static/floor",
        "world/tee/post",
        "world/upper/link1",
        "world/fore/link2",
        "world/hand/palm",
        "world/hand/knuckle",
        "world/ball/ball",
    }
    assert geoms <= contents.static_entities
    assert not (geoms & contents.temporal_entities)  # geometry only static, never per frame
    assert "world/upper/collision" not in contents.entity_paths  # group 3: not drawn
    assert "world/tee" in contents.static_entities  # welded to the world: one static pose
    assert "world/tee" not in contents.temporal_entities
    assert set(rec.body_entities.values()) >= set(MOVING)

    for entity in (*MOVING, *JOINTS, "metrics/return", "metrics/distance_m"):
        np.testing.assert_array_equal(contents.episodes[entity], np.arange(n_episodes))
    for entity in (*MOVING, *JOINTS):
        assert contents.rows[entity] == n_episodes * max_frames  # decimated: 301 -> 40 frames
    for entity in ("metrics/return", "metrics/distance_m"):
        assert contents.rows[entity] == n_episodes

    # The geometry is written once: one static chunk per geom entity in the whole file.
    printed = rerun_cli("rrd", "print", str(path)).stdout
    assert printed.count("- /world/hand/palm - ") == 2  # its local pose and its shape
    # The blueprint travels with the file: 3D view, metrics plot, joints plot.
    assert "BlueprintActivationCommand" in printed
    assert printed.count("ViewBlueprint:class_identifier") == 3


def test_read_back_equals_logged_values_and_closed_form_kinematics(tmp_path, model):
    path = tmp_path / "episodes.rrd"
    gap = RecorderOptions().gap_s
    write_episodes(path, model, range(3), max_frames=None)
    contents = read_recording(path)

    # back to back on sim_time: each episode lasts 3 s (301 frames 10 ms apart), then the gap
    starts = np.arange(3) * (3.0 + gap)
    ret = contents.scalars["metrics/return"]
    np.testing.assert_array_equal(ret.episode, [0, 1, 2])
    np.testing.assert_allclose(ret.values, [0.0, -0.5, -1.0])
    np.testing.assert_allclose(ret.sim_time_s, starts)  # at each episode's start
    np.testing.assert_allclose(contents.scalars["metrics/distance_m"].values, [0.0, 1.25, 2.5])

    t, q = episode_path(model, 2)
    e2 = contents.scalars["joints/elbow"].episode == 2
    np.testing.assert_allclose(contents.scalars["joints/elbow"].values[e2], q[:, 1], atol=1e-12)
    np.testing.assert_allclose(contents.scalars["joints/elbow"].sim_time_s[e2], starts[2] + t)

    # Hand origin of the planar 2-link arm: (L1 cos q1 + L2 cos(q1 + q2), L1 sin q1 + ..., H).
    hand = contents.poses["world/hand"]
    sel = hand.episode == 2
    expected = np.stack(
        [
            L1 * np.cos(q[:, 0]) + L2 * np.cos(q[:, 0] + q[:, 1]),
            L1 * np.sin(q[:, 0]) + L2 * np.sin(q[:, 0] + q[:, 1]),
            np.full(len(t), H),
        ],
        axis=1,
    )
    np.testing.assert_allclose(hand.translation_m[sel], expected, atol=1e-6)  # float32 storage
    # The hand's orientation: rotation q1 + q2 about z, then q3 about y. Rotate the x axis.
    qx, qy, qz, qw = hand.quaternion_xyzw[sel].T
    x_axis = np.stack(
        [1 - 2 * (qy**2 + qz**2), 2 * (qx * qy + qw * qz), 2 * (qx * qz - qw * qy)], axis=1
    )
    yaw, pitch = q[:, 0] + q[:, 1], q[:, 2]
    expected_x = np.stack(
        [np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), -np.sin(pitch)], axis=1
    )
    np.testing.assert_allclose(x_axis, expected_x, atol=1e-6)
    # The free ball: its pose is its qpos (a parabola).
    ball = contents.poses["world/ball"]
    np.testing.assert_allclose(ball.translation_m[ball.episode == 2], q[:, 3:6], atol=1e-6)


def test_rows_gathered_until_the_flush_read_back_the_same_in_one_chunk_per_entity(tmp_path, model):
    """Without flush_each (a learn-swing part), the rollouts' poses, joint angles and scalars are
    the same rows as written call by call, in one chunk per entity and set of timelines."""
    paths = {}
    for flush_each in (True, False):
        paths[flush_each] = tmp_path / f"flush_{flush_each}.rrd"
        options = RecorderOptions(flush_each=flush_each)
        with EpisodeRecorder(paths[flush_each], model, options=options) as rec:
            for e in range(5):
                t, q = episode_path(model, e)
                slot = rec.log_episode(e, t, q, max_frames=20, update=e // 2)
                rec.log_scalars(slot, {"return": -0.5 * e, "curves/episode/distance_m": 1.25 * e})
            t, q = episode_path(model, 9)
            mean = rec.log_episode(None, t, q, max_frames=20, update=3)  # no episode timeline
            rec.log_scalars(mean._replace(episode=5), {"curves/update/mean_m": 9.5})
    each, gathered = read_recording(paths[True]), read_recording(paths[False])
    assert set(gathered.scalars) == set(each.scalars)
    assert {"metrics/return", "curves/episode/distance_m", "curves/update/mean_m"} <= set(
        each.scalars
    )
    for name, series in each.scalars.items():
        for a, b in zip(series, gathered.scalars[name], strict=True):
            np.testing.assert_array_equal(a, b)
    assert set(gathered.poses) == set(each.poses) and each.poses
    for name, poses in each.poses.items():
        for a, b in zip(poses, gathered.poses[name], strict=True):
            np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(gathered.scalars["metrics/return"].values, -0.5 * np.arange(5))
    np.testing.assert_array_equal(gathered.scalars["metrics/return"].update, [0, 0, 1, 1, 2])
    n_each, n_gathered = chunk_stats(paths[True]).effective, chunk_stats(paths[False]).effective
    # per entity 5 episodes + the mean policy's rollout in 2 chunks (two sets of timelines)
    assert n_gathered < n_each / 2, (n_each, n_gathered)


def test_bad_inputs_get_clear_errors(tmp_path, model):
    with EpisodeRecorder(tmp_path / "bad.rrd", model) as rec:
        t, q = episode_path(model, 0, n=101)
        with pytest.raises(InvalidInputError, match=r"qpos must have shape \(N, nq\)"):
            rec.log_episode(0, t, q[:, :5])
        with pytest.raises(InvalidInputError, match="must increase; row 3"):
            rec.log_episode(0, np.r_[t[:3], t[2], t[4:]], q)
        with pytest.raises(InvalidInputError, match="must start at >= 0"):
            rec.log_episode(0, t - 0.5, q)
        with pytest.raises(InvalidInputError, match="finite"):
            rec.log_episode(0, t, np.where(q == q[5, 0], np.nan, q))
        with pytest.raises(InvalidInputError, match="episode must be an integer >= 0"):
            rec.log_episode(-1, t, q)
        with pytest.raises(InvalidInputError, match="update must be an integer >= 0"):
            rec.slot(update=True)
        with pytest.raises(InvalidInputError, match="not finite"):
            rec.log_scalars(rec.slot(0), {"return": float("nan")})
        with pytest.raises(InvalidInputError, match=r"shape \(P, 3\)"):
            rec.log_path("world/demo", np.zeros((5, 2)))
        assert rec.clock_s == 0.0  # nothing was logged
    with pytest.raises(InvalidInputError, match="not a hinge or slide joint"):
        EpisodeRecorder(
            tmp_path / "b1.rrd", model, options=RecorderOptions(joint_names=("ball_free",))
        )
    with pytest.raises(InvalidInputError, match="does not have"):
        EpisodeRecorder(tmp_path / "b2.rrd", model, body_filter=["no_such_body"])
    with pytest.raises(InvalidInputError, match="does not exist"):
        read_recording(tmp_path / "missing.rrd")


def test_body_filter_and_paths(tmp_path, model):
    path = tmp_path / "filtered.rrd"
    demo = np.stack([np.linspace(0, 1, 20), np.zeros(20), np.full(20, 0.7)], axis=1)
    options = RecorderOptions(joint_names=())
    with EpisodeRecorder(path, model, body_filter={"ball", "tee"}, options=options) as rec:
        t, q = episode_path(model, 0, n=50)
        slot = rec.log_episode(0, t, q)
        rec.log_path("world/demonstration", demo, color=(1.0, 0.5, 0.0))
        rec.log_path("world/executed", demo + 0.01, at=slot)
    contents = read_recording(path)
    assert "world/upper" not in contents.entity_paths
    assert not any(e.startswith("joints/") for e in contents.temporal_entities)
    assert contents.rows["world/ball"] == 50
    assert "world/demonstration" in contents.static_entities
    np.testing.assert_array_equal(contents.episodes["world/executed"], [0])


WRITER = textwrap.dedent(
    """
    import time
    import mujoco
    import numpy as np
    from nac_robot.recording import EpisodeRecorder
    model = mujoco.MjModel.from_xml_string({xml!r})
    rec = EpisodeRecorder({path!r}, model)
    t = np.arange(301) * 0.01
    for e in range(1000):
        q = np.tile(model.qpos0, (t.size, 1))
        q[:, 0] = 0.8 * np.sin(2.0 * t + e)
        slot = rec.log_episode(e, t, q, max_frames=30)
        rec.log_scalars(slot, {{"return": float(e)}})
        print("done", e, flush=True)
        if e == {last}:
            time.sleep(600)  # killed here, mid-run, with the file still open
    """
)


def test_killed_writer_leaves_a_readable_file_with_the_completed_episodes(tmp_path):
    path = tmp_path / "killed.rrd"
    last = 2
    script = WRITER.format(xml=ARM_XML, path=str(path), last=last)
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 60.0
        done = -1
        while done < last and time.monotonic() < deadline:
            line = proc.stdout.readline()  # type: ignore[union-attr]
            if not line:
                break
            if line.startswith("done"):
                done = int(line.split()[1])
        assert done == last, f"writer did not get to episode {last}: {proc.stderr.read()}"  # type: ignore[union-attr]
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL

    # No footer, so the strict check fails; the file itself loads.
    with pytest.raises(InvalidInputError, match="does not verify"):
        verify_recording(path, require_footer=True)
    verify_recording(path, require_footer=False)
    contents = read_recording(path)
    for entity in (*MOVING, "metrics/return"):
        np.testing.assert_array_equal(contents.episodes[entity], np.arange(last + 1))
    assert contents.rows["world/ball"] == (last + 1) * 30
    np.testing.assert_allclose(contents.scalars["metrics/return"].values, [0.0, 1.0, 2.0])

    # A kill in the middle of writing a chunk cuts the file short: the chunks before survive.
    cut = tmp_path / "cut.rrd"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) - 300])
    short = read_recording(cut)
    np.testing.assert_array_equal(short.episodes["metrics/return"][:last], np.arange(last))
    # merge repairs it into a file with a footer
    repaired = merge_recordings([cut], tmp_path / "repaired.rrd")
    verify_recording(repaired, require_footer=True)


def _log(rec: EpisodeRecorder, model, e: int, value: float) -> None:
    t, q = episode_path(model, e, n=60)
    rec.log_scalars(rec.log_episode(e, t, q), {"return": value})


def test_parts_resume_keeps_each_episode_once(tmp_path, model):
    folder = tmp_path / "episodes.parts"
    parts = RecordingParts(folder)
    for update in range(2):  # updates 0 and 1 complete: episodes 0-1 and 2-3
        with parts.open(update, model) as rec:
            for e in (2 * update, 2 * update + 1):
                _log(rec, model, e, float(e))
    # update 2 is cut short (episode 4 logged, then the process "dies": the file stays open)
    cut = parts.open(2, model)
    _log(cut, model, 4, 99.0)
    cut.close()  # (a killed writer's file is the same minus the footer: see the test above)

    # A resumed process: same folder -> same recording id; update 2 is re-run from scratch.
    resumed = RecordingParts(folder)
    assert resumed.recording_id == parts.recording_id
    resumed.discard_from(3)
    assert resumed.indices() == [0, 1, 2]
    with resumed.open(2, model) as rec:
        for e in (4, 5):
            _log(rec, model, e, float(e))
    cut.close()

    merged = resumed.merge(tmp_path / "episodes.rrd")
    verify_recording(merged)
    contents = read_recording(merged)
    assert contents.recording_ids == (parts.recording_id,)
    np.testing.assert_array_equal(contents.episodes["world/ball"], np.arange(6))
    assert contents.rows["world/ball"] == 6 * 60  # no duplicate frames from the cut update
    np.testing.assert_allclose(contents.scalars["metrics/return"].values, np.arange(6.0))
    # the parts continue one clock: six episodes of 0.59 s back to back, a gap after each
    step = 0.59 + RecorderOptions().gap_s
    np.testing.assert_allclose(contents.scalars["metrics/return"].sim_time_s, step * np.arange(6))
    # reading the folder of parts directly gives the same
    assert read_recording(folder).rows == contents.rows
    # the geometry and the layout are in the merged file once (written by the first part only)
    assert "world/hand/palm" in contents.static_entities
    printed = rerun_cli("rrd", "print", str(merged)).stdout
    assert printed.count("- /world/hand/palm - ") == 2  # its local pose and its shape
    assert printed.count("BlueprintActivationCommand") == 1


def test_file_size_per_episode(tmp_path):
    """MB per 500 episodes for a ~12-body model, a 3 s episode at 500 Hz logged at 100 frames."""
    chain = ""
    for i in range(10):
        axis = "0 1 0" if i % 2 else "0 0 1"
        pos = "0 0 0.5" if i == 0 else "0.1 0 0"
        chain += (
            f'<body name="link{i}" pos="{pos}"><joint name="j{i}" axis="{axis}"/>'
            f'<geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.02"/>'
        )
    chain += "</body>" * 10
    xml = f"""<mujoco><worldbody><geom type="plane" size="0 0 1"/>{chain}
      <body name="bat_tip" pos="1 0 1"><freejoint/><geom type="box" size=".1 .02 .02"/></body>
      <body name="ball" pos="1 0 0.6"><freejoint/><geom type="sphere" size="0.037"/></body>
      </worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.nbody - 1 == 12
    rng = np.random.default_rng(0)
    n_episodes, frames = 20, 100
    t = np.arange(1500) * 0.002  # 3 s at 500 Hz
    path = tmp_path / "size.rrd"
    with EpisodeRecorder(path, m) as rec:
        for e in range(n_episodes):
            q = np.tile(m.qpos0, (t.size, 1))
            q[:, :10] = np.sin(np.outer(t, 1.0 + rng.random(10)))
            slot = rec.log_episode(e, t, q, max_frames=frames)
            rec.log_scalars(slot, {k: rng.random() for k in ("return", "distance_m", "effort")})
    mb_per_500 = path.stat().st_size / n_episodes * 500 / 1e6
    print(f"\nrecording size: {mb_per_500:.1f} MB per 500 episodes (12 bodies, {frames} frames)")
    assert 5.0 < mb_per_500 < 80.0  # "tens of MB"

    # The T-ball world itself: 7 moving bodies (arm links, bat, ball), 7 arm joints.
    tball = build_model()
    arm = [int(tball.joint(j).qposadr[0]) for j in C.ARM_JOINTS]
    s = np.linspace(0.0, 1.0, t.size)[:, None]
    q = np.tile(tball.qpos0, (t.size, 1))
    q[:, arm] = (1 - s) * C.READY_POSE_RAD + s * C.CONTACT_POSE_RAD
    path = tmp_path / "tball.rrd"
    with EpisodeRecorder(path, tball) as rec:
        for e in range(n_episodes):
            slot = rec.log_episode(e, t, q, max_frames=frames)
            rec.log_scalars(slot, {k: rng.random() for k in ("return", "distance_m", "effort")})
    mb_per_500 = path.stat().st_size / n_episodes * 500 / 1e6
    print(f"recording size: {mb_per_500:.1f} MB per 500 episodes (T-ball world, {frames} frames)")
    assert 5.0 < mb_per_500 < 80.0


def test_viewer_without_display_prints_how_to_serve(tmp_path, model, monkeypatch, capsys):
    path = tmp_path / "v.rrd"
    write_episodes(path, model, [0], max_frames=10)
    text = serve_instructions(path)
    assert "--serve-web" in text and "--bind 127.0.0.1" in text and str(path.resolve()) in text
    assert "ssh -N -L 9090:localhost:9090" in text
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    assert open_viewer(path) == 0
    assert "--serve-web" in capsys.readouterr().out
    with pytest.raises(InvalidInputError, match="does not exist"):
        open_viewer(tmp_path / "none.rrd")


def _rotate(quat_xyzw: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vector(s) v (..., 3) by unit quaternion(s) (x, y, z, w) (..., 4)."""
    xyz, w = quat_xyzw[..., :3], quat_xyzw[..., 3:]
    t = 2.0 * np.cross(xyz, v)
    return v + w * t + np.cross(xyz, t)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions in (x, y, z, w) order."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def test_tball_world_geoms_compose_to_mujoco_geom_poses(tmp_path):
    """On the real arm + bat + ball world: body pose (per frame) composed with the geom's static
    local pose, as read back, is where MuJoCo puts each geom (geom_xpos, geom_xmat)."""
    m = build_model()
    d = mujoco.MjData(m)
    arm = [int(m.joint(j).qposadr[0]) for j in C.ARM_JOINTS]
    s = np.linspace(0.0, 1.0, 7)
    qpos = np.tile(m.qpos0, (s.size, 1))
    qpos[:, arm] = (1 - s)[:, None] * C.READY_POSE_RAD + s[:, None] * C.CONTACT_POSE_RAD
    ball = int(m.joint(C.BALL_JOINT).qposadr[0])
    qpos[:, ball : ball + 3] = C.BALL_REST_POSITION_M + np.outer(s, [1.0, 0.2, 0.5])
    path = tmp_path / "tball.rrd"
    with EpisodeRecorder(path, m) as rec:
        rec.log_episode(0, 0.1 * np.arange(s.size), qpos)
        geom_entities, body_entities = rec.geom_entities, rec.body_entities
    contents = read_recording(path)

    for name in (*C.BAT_GEOMS, *C.ARM_GEOMS, *C.TEE_GEOMS, C.BALL_GEOM, C.GROUND_GEOM):
        assert int(m.geom(name).id) in geom_entities, f"geom {name} not drawn"
    assert {f"joints/{j}" for j in C.ARM_JOINTS} <= contents.temporal_entities
    for k in range(s.size):
        d.qpos[:] = qpos[k]
        mujoco.mj_kinematics(m, d)
        for g, entity in geom_entities.items():
            body_entity = body_entities[int(m.geom_bodyid[g])]
            if body_entity in contents.poses:
                body = contents.poses[body_entity]
                p_body, q_body = body.translation_m[k], body.quaternion_xyzw[k]
            elif body_entity in contents.static_poses:
                p_body, q_body = contents.static_poses[body_entity]
            else:  # the world body
                p_body, q_body = np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])
            local = contents.static_poses[entity]
            pos = p_body + _rotate(q_body, local.translation_m)
            np.testing.assert_allclose(pos, d.geom_xpos[g], atol=2e-6, err_msg=entity)
            quat = _quat_mul(q_body, local.quaternion_xyzw)
            xmat = d.geom_xmat[g].reshape(3, 3)
            for axis in range(3):
                np.testing.assert_allclose(
                    _rotate(quat, np.eye(3)[axis]), xmat[:, axis], atol=2e-6, err_msg=entity
                )


def test_web_viewer_serves_the_recording_on_loopback_only(tmp_path, model):
    """What `make replay` tells a user without a display to run does serve a page, on 127.0.0.1."""
    path = tmp_path / "served.rrd"
    write_episodes(path, model, [0], max_frames=10)
    cmd = serve_web_command(path, web_port=0, grpc_port=0)  # OS-chosen free ports
    # `rerun` is a Python wrapper that starts the viewer binary as its child: run it in its own
    # process group and kill the whole group, or the binary outlives the test (and the CI run).
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True
    )
    try:
        grpc = web = None
        deadline = time.monotonic() + 30.0
        while (grpc is None or web is None) and time.monotonic() < deadline:
            line = proc.stdout.readline()  # type: ignore[union-attr]
            if not line:
                break
            if m := re.search(r"gRPC connections on ([\d.]+):(\d+)", line):
                grpc = m.groups()
            if m := re.search(r"Hosting a web-viewer at http://([\d.]+):(\d+)", line):
                web = m.groups()
        assert grpc is not None and web is not None, "rerun did not report its servers"
        assert grpc[0] == "127.0.0.1" and web[0] == "127.0.0.1"
        with urllib.request.urlopen(f"http://127.0.0.1:{web[1]}/", timeout=10) as response:
            assert response.status == 200
            assert "rerun" in response.read().decode("utf-8", "replace").lower()
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:  # the whole group has already exited
            pass
        proc.wait(timeout=10)


def test_entities_without_archetypes_are_the_same_geoms(model):
    """A part that logs poses only collects the same geoms and entities without their shapes."""
    full = collect_geoms(model, None, {0, 1, 2}, 30.0)
    light = collect_geoms(model, None, {0, 1, 2}, 30.0, archetypes=False)
    assert light.body_entities == full.body_entities and light.skipped == full.skipped
    assert [(g.entity, g.geom_id, g.body_id) for g in light.visuals] == [
        (g.entity, g.geom_id, g.body_id) for g in full.visuals
    ]
    assert all(g.archetype is not None for g in full.visuals) and full.visuals
    assert all(g.archetype is None for g in light.visuals)
