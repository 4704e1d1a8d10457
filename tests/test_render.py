"""Offscreen match video: a valid H.264 MP4 with the right frames, upright, not blank,
moving; overlay and markers drawn where they belong; clear errors on bad settings."""

from __future__ import annotations

import argparse

import imageio_ffmpeg
import numpy as np
import pytest

from irss_mj import cli, render, tasks
from irss_mj.agents import make_team, team_view
from irss_mj.agents.motion import DriveLimits
from irss_mj.commands import render as render_command


@pytest.fixture(scope="module")
def backend() -> str:
    try:
        return render.gl_backend()
    except render.GLBackendError as e:
        pytest.skip(f"no offscreen OpenGL backend works here: {e}")


def read_video(path):
    """(frames (n, h, w, 3), metadata) of an MP4, decoded by imageio's ffmpeg."""
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = reader.__next__()
    w, h = meta["size"]
    frames = [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader]
    return np.stack(frames), meta


def field_colours(image: np.ndarray) -> dict[str, int]:
    """Pixel counts of the dark wooden floor, the orange ball and the white walls/lines."""
    r, g, b = (image[..., k].astype(int) for k in range(3))
    return {
        "wood": int(np.sum((r < 90) & (r > g) & (g > b) & (r - b < 60) & (r > 15))),
        "ball": int(np.sum((r > 180) & (g > 60) & (g < 170) & (b < 80))),
        "white": int(np.sum((r > 200) & (g > 200) & (b > 200))),
    }


@pytest.fixture(scope="module")
def short_video(backend, tmp_path_factory):
    path = tmp_path_factory.mktemp("video") / "match.mp4"
    env = tasks.load("match", random=3, game_seconds=1.5)
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    settings = render.VideoSettings(width=192, height=144, fps=20)
    result = render.render_match(env, make_team("scripted", limits), make_team("scripted", limits),
                                 path, settings, seed=3)
    # The state frame 0 shows: the kickoff of the same seed, rendered as a still image.
    still_env = tasks.load("match", random=3, game_seconds=1.5)
    still_env.reset()
    with render.FrameRenderer(still_env.physics.model.ptr, settings) as renderer:
        first = renderer.image(still_env.physics.data.ptr,
                               overlay=render.match_overlay((0, 0), 0.0, 1.5))
    return path, result, first


def test_video_is_h264_with_the_right_frame_count_and_size(short_video):
    path, result, _ = short_video
    frames, meta = read_video(path)
    assert result.frames == 30 == render.frame_count(1.5, 20, 1 / 60)
    assert frames.shape == (30, 144, 192, 3)
    assert meta["codec"].startswith("h264")
    assert meta["fps"] == pytest.approx(20)
    assert meta["duration"] == pytest.approx(1.5, abs=0.06)


def test_video_is_upright_and_shows_the_field(short_video):
    path, _, first = short_video
    frames, _ = read_video(path)
    # The first frame is the kickoff still, the right way up (ffmpeg flips the GL rows).
    assert np.abs(frames[0].astype(int) - first).mean() < 6
    assert np.abs(frames[0].astype(int) - first[::-1]).mean() > 3 * np.abs(
        frames[0].astype(int) - first).mean()
    colours = field_colours(frames[0])
    pixels = 192 * 144
    assert colours["wood"] > 0.3 * pixels
    assert colours["ball"] >= 3
    assert colours["white"] > 0.02 * pixels


def test_video_changes_over_time(short_video):
    path, _, _ = short_video
    frames, _ = read_video(path)
    change = np.abs(frames[-1].astype(int) - frames[0]).mean(axis=2)
    assert np.mean(change > 30) > 0.002  # robots and ball have moved
    assert np.abs(frames[1].astype(int) - frames[0]).mean() < 5  # neighbouring frames agree


@pytest.fixture(scope="module")
def still(backend):
    env = tasks.load("match", random=0, game_seconds=5)
    env.reset()
    renderer = render.FrameRenderer(env.physics.model.ptr,
                                    render.VideoSettings(width=320, height=240))
    yield env, renderer
    renderer.close()


def test_sensed_pose_markers_show_a_synthetic_offset(still):
    env, renderer = still
    data = env.physics.data.ptr
    truth = env.physics.robot_pose()
    plain = renderer.image(data).astype(int)
    exact = renderer.image(data, sensed_pose=truth, n_ally=3).astype(int)
    shifted = truth.copy()
    shifted[:, 1] += 0.15  # 15 cm off in y: the plates float beside the robots
    offset = renderer.image(data, sensed_pose=shifted, n_ally=3).astype(int)

    def tinted(image):  # pixels pulled toward the ally plate colour (cyan)
        return (image[..., 2] - image[..., 0]) - (plain[..., 2] - plain[..., 0]) > 40

    assert tinted(exact).sum() > 50 and tinted(offset).sum() > 50
    rows_exact = np.nonzero(tinted(exact))[0].mean()
    rows_offset = np.nonzero(tinted(offset))[0].mean()
    # +y is up in the top camera (image rows grow downward): about 0.15 m x 130 px/m.
    assert rows_exact - rows_offset > 12


def test_operator_halo_marks_only_the_operated_robot(still):
    env, renderer = still
    data = env.physics.data.ptr
    pose = env.physics.robot_pose()
    plain = renderer.image(data).astype(int)
    marked = renderer.image(data, operator_xy=pose[1, :2]).astype(int)
    brighter = (marked.sum(axis=2) - plain.sum(axis=2)) > 120
    rows, cols = np.nonzero(brighter)
    assert len(rows) > 30
    # The halo sits on robot 1 only: the top camera (1.8 m up, fovy 45 degrees) maps the
    # floor at 120 / (1.8 tan 22.5 deg) = 161 px/m, +y up the image.
    px_per_m = 120 / (1.8 * np.tan(np.radians(22.5)))
    x_px, y_px = 160 + pose[:, 0] * px_per_m, 120 - pose[:, 1] * px_per_m
    assert abs(cols.mean() - x_px[1]) < 6 and abs(rows.mean() - y_px[1]) < 6
    assert np.hypot(cols - x_px[1], rows - y_px[1]).max() < 20  # nothing elsewhere


def test_overlay_draws_score_and_clock_in_the_top_corners(still):
    env, renderer = still
    data = env.physics.data.ptr
    plain = renderer.image(data).astype(int)
    over = renderer.image(data, overlay=render.match_overlay((2, 1), 61.0, 120.0)).astype(int)
    changed = np.abs(over - plain).sum(axis=2) > 60
    top, bottom = changed[:40], changed[-40:]
    assert top[:, :120].sum() > 50 and top[:, -80:].sum() > 50
    assert bottom.sum() == 0  # no operator: nothing at the bottom
    text = render.match_overlay((2, 1), 61.0, 120.0, "ally1").entries
    assert text[0][1] == "ally 2 - 1 opponent"
    assert text[1][1] == "1:01 / 2:00"
    assert "ally1" in text[2][1]


def test_corners_draw_nothing_beyond_the_walls(still):
    """The corner pieces collide as 45-degree squares centred on the corners; only their
    triangles inside the field are drawn (before, white diamonds poked out of every corner
    of the top view)."""
    env, renderer = still
    white = (renderer.image(env.physics.data.ptr) > 200).all(axis=2)
    px_per_m = 120 / (1.8 * np.tan(np.radians(22.5)))  # the floor in the 320x240 top view

    def pixels(x0, x1, y0, y1):  # the image of a floor rectangle (m), +y up the image
        return white[int(120 - y1 * px_per_m):int(np.ceil(120 - y0 * px_per_m)),
                     int(160 + x0 * px_per_m):int(np.ceil(160 + x1 * px_per_m))]

    for sx in (1, -1):
        for sy in (1, -1):
            def box(x0, x1, y0, y1, sx=sx, sy=sy):
                xs, ys = sorted((sx * x0, sx * x1)), sorted((sy * y0, sy * y1))
                return pixels(*xs, *ys)

            # past the end wall (outer face x = 0.775, its top seen out to 0.797) and past
            # the side wall (y = 0.675, top seen to 0.694): floor only
            assert box(0.81, 0.86, 0.55, 0.70).sum() == 0
            assert box(0.65, 0.80, 0.705, 0.74).sum() == 0
            assert box(0.775, 0.795, 0.30, 0.50).all()  # the end wall's top is there


def test_cameras_differ(still):
    env, _ = still
    data = env.physics.data.ptr
    images = {}
    for camera in render.CAMERAS:
        with render.FrameRenderer(env.physics.model.ptr, render.VideoSettings(
                width=160, height=120, camera=camera)) as r:
            images[camera] = r.image(data).astype(int)
    for a, b in (("top", "broadcast"), ("top", "follow"), ("broadcast", "follow")):
        assert np.abs(images[a] - images[b]).mean() > 10


def test_frames_larger_than_the_model_framebuffer_grow_it(backend):
    env = tasks.load("match", random=0, game_seconds=1)
    env.reset()
    model = env.physics.model.ptr
    with render.FrameRenderer(model, render.VideoSettings(width=1600, height=900)) as r:
        assert r.render(env.physics.data.ptr).shape == (900, 1600, 3)
    assert model.vis.global_.offwidth >= 1600


def test_frame_count():
    assert render.frame_count(2.0, 30, 1 / 60) == 60
    assert render.frame_count(2.0, 25, 1 / 60) == 50
    assert render.frame_count(1.0, 60, 1 / 60) == 60
    assert render.frame_count(1.0, 7, 1 / 60) == 7
    assert render.clock_text(125.9) == "2:05"


@pytest.mark.parametrize("kwargs, message", [
    ({"width": 641}, "even"), ({"height": 8}, ">= 16"), ({"fps": 61}, "control rate"),
    ({"fps": 0}, "fps"), ({"camera": "sky"}, "known cameras"), ({"quality": 11}, "quality"),
])
def test_bad_video_settings_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        render.VideoSettings(**kwargs)


@pytest.mark.parametrize("argv, message", [
    (["--out", "x.avi"], ".mp4"), (["--out", "x.mp4", "--width", "641"], "even"),
    (["--out", "x.mp4", "--fps", "90"], "control rate"),
    (["--out", "x.mp4", "--ally", "nobody"], "known teams"),
    (["--out", "x.mp4", "--camera", "sky"], "invalid choice"), ([], "--out"),
])
def test_render_cli_rejects_bad_arguments(argv, message, capsys):
    assert cli.main(["render", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and message in err


def test_render_cli_writes_a_video(backend, tmp_path, capsys):
    out = tmp_path / "cli.mp4"
    assert cli.main(["render", "--seconds", "0.5", "--out", str(out), "--width", "96",
                     "--height", "64", "--fps", "10", "--quiet", "--sensed-markers"]) == 0
    frames, _ = read_video(out)
    assert frames.shape == (5, 64, 96, 3)
    assert "5 frames" in capsys.readouterr().out


def test_restart_command_line_round_trips():
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    render_command.add_parser(sub)
    args = parser.parse_args(["render", "--out", "a.mp4", "--seconds", "3.5", "--fps", "24",
                              "--camera", "follow", "--no-shadows", "--sensed-markers"])
    again = parser.parse_args(render_command._argv(args))
    assert vars(again) == vars(args)


def test_operated_robot_comes_from_the_team():
    class Driven:
        controlled_robot = 2

    assert render._operator_index(Driven()) == 2
    assert render._operator_index(make_team("scripted")) is None  # no operator: no halo
    env = tasks.load("match", random=0, game_seconds=1)
    ts = env.reset()
    team = make_team("learning")
    team.reset(3, 0)
    team.act(team_view(ts.observation, "ally", 3))
    assert render._operator_index(team) == team.operator.robot in (0, 1, 2)


def test_no_working_backend_names_both_failures(monkeypatch):
    monkeypatch.setattr(render, "_chosen_backend", None)
    monkeypatch.setattr(render, "_bound_platform", lambda: None)
    monkeypatch.setattr(render, "_probe", lambda b: f"no {b} here")
    with pytest.raises(render.GLBackendError, match="egl: no egl here; osmesa: no osmesa") as e:
        render.gl_backend()
    assert "make sysdeps" in str(e.value) and e.value.fallback is None


def test_failing_bound_backend_names_the_fallback(monkeypatch):
    def broken(backend):
        raise ImportError("libEGL.so.1: cannot open shared object file")

    monkeypatch.setattr(render, "_chosen_backend", None)
    monkeypatch.setattr(render, "_bound_platform", lambda: "egl")
    monkeypatch.setattr(render, "_context_class", broken)
    monkeypatch.setattr(render, "_probe", lambda b: None if b == "osmesa" else "broken")
    with pytest.raises(render.GLBackendError, match="libEGL") as e:
        render.gl_backend()
    assert e.value.fallback == "osmesa"


def test_render_cli_restarts_once_with_the_fallback(monkeypatch, tmp_path, capsys):
    def fails():
        raise render.GLBackendError("offscreen rendering with egl failed (x)", "osmesa")

    calls = []
    monkeypatch.setattr(render, "gl_backend", fails)
    monkeypatch.setattr(render_command.subprocess, "call",
                        lambda argv, env: calls.append((argv, env)) or 0)
    monkeypatch.delenv(render_command.FALLBACK_ENV, raising=False)
    out = str(tmp_path / "x.mp4")
    assert cli.main(["render", "--out", out, "--seconds", "2"]) == 0
    (argv, env), = calls
    assert env["MUJOCO_GL"] == env["PYOPENGL_PLATFORM"] == "osmesa"
    assert argv[1:4] == ["-m", "irss_mj.cli", "render"] and out in argv
    assert "restarting with MUJOCO_GL=osmesa" in capsys.readouterr().err
    monkeypatch.setenv(render_command.FALLBACK_ENV, "1")  # the restarted process: no loop
    assert cli.main(["render", "--out", out]) == 1 and len(calls) == 1
    assert capsys.readouterr().err.strip().count("\n") == 0
