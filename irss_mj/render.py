"""Offscreen video of a match (any task of :data:`irss_mj.tasks.TASKS`) on a headless machine.

One :class:`FrameRenderer` owns an offscreen OpenGL context (EGL, or OSMesa where EGL does
not work: :func:`gl_backend`), a ``MjvScene`` and a ``MjrContext``, and renders a frame the
way a bare ``mujoco.Renderer`` does (``mjv_updateScene``, ``mjr_render``,
``mjr_readPixels``) plus, at almost no cost:

* the score and the game clock, drawn by MuJoCo's own text overlay (``mjr_overlay``) into
  the frame before it is read back;
* a halo on the floor around the human-operated robot, when the team exposes one
  (``controlled_robot`` or ``operator_index``; a scripted team has no operator and nothing
  is marked);
* optional sensed-pose markers: a translucent plate with a heading dot at each sensed pose
  (n, 3), drawn above the true robot, so a sensing error shows as an offset plate.

Frames are read bottom row first, as OpenGL stores them, and streamed unflipped into
ffmpeg (imageio-ffmpeg's ``write_frames``), which flips them (``-vf vflip``) while
encoding H.264 in its own process. Memory stays constant whatever the length: one frame
buffer, no list of frames. The game is played by :class:`irss_mj.match.Game`, the loop
every front end drives; :class:`FrameGrabber`, its ``before_step`` hook, takes the frames.

>>> from irss_mj import render, tasks
>>> from irss_mj.agents import make_team
>>> env = tasks.load("match", random=0, game_seconds=10)
>>> render.render_match(env, make_team("scripted"), make_team("scripted"),
...                     "outputs/match.mp4")                       # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import mujoco

# mujoco (with its OpenGL renderer) is imported where a frame is made, not with this module:
# irss-mj's argument parsing reads CAMERAS without starting the simulation stack.

#: Offscreen backends, in the order they are tried.
BACKENDS = ("egl", "osmesa")
#: Camera names: two fixed cameras of models/field.xml and a ball-tracking free camera.
CAMERAS = ("top", "broadcast", "follow")
#: Highest frame rate: one frame per 60 Hz control step.
MAX_FPS = 60.0

OPERATOR_RGBA = (1.0, 1.0, 1.0, 0.6)  #: halo around the human-operated robot
SENSED_RGBA = ((0.3, 0.9, 1.0, 0.45), (1.0, 0.4, 0.9, 0.45))  #: ally, opponent plates

_INSTALL_HINT = ("install Mesa: `make sysdeps` as root, or apt-get install libegl-mesa0 "
                 "libgl1-mesa-dri (EGL) or libosmesa6 (OSMesa)")


class GLBackendError(RuntimeError):
    """No offscreen OpenGL backend works in this process.

    ``fallback`` names a backend that works in a fresh process (PyOpenGL fixes its platform
    at first import, so a process that has imported it for EGL cannot switch to OSMesa).
    """

    def __init__(self, message: str, fallback: str | None = None) -> None:
        super().__init__(message)
        self.fallback = fallback


# ---- choosing the OpenGL backend ---------------------------------------------------------
_chosen_backend: str | None = None

_PROBE = """
import os, sys
b = sys.argv[1]
os.environ["MUJOCO_GL"] = os.environ["PYOPENGL_PLATFORM"] = b
if b == "egl":
    from mujoco.egl import GLContext
else:
    from mujoco.osmesa import GLContext
import mujoco
c = GLContext(16, 16)
c.make_current()
m = mujoco.MjModel.from_xml_string("<mujoco/>")
mujoco.MjrContext(m, 100).free()
c.free()
"""


def _probe(backend: str) -> str | None:
    """None when ``backend`` renders in a fresh process, else the reason it does not."""
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE, backend], capture_output=True,
                              text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as e:
        return str(e)
    if proc.returncode == 0:
        return None
    lines = [line for line in proc.stderr.strip().splitlines() if line.strip()]
    return lines[-1] if lines else f"exit status {proc.returncode}"


def _context_class(backend: str):
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        raise GLBackendError(f"unknown offscreen backend {backend!r}; use one of {BACKENDS}")
    return GLContext


def _bound_platform() -> str | None:
    """The platform PyOpenGL is fixed to in this process (None before its first import)."""
    if "OpenGL" not in sys.modules:
        return None
    return (os.environ.get("PYOPENGL_PLATFORM") or "").lower() or None


def gl_backend() -> str:
    """The offscreen backend this process renders with: ``"egl"`` or ``"osmesa"``.

    The first that works, starting with ``MUJOCO_GL`` when it names one. Once PyOpenGL is
    imported (dm_control imports it with ``irss_mj.tasks``) its platform is fixed; if that
    one fails, :class:`GLBackendError` says so and names a backend that would work in a
    fresh process (``irss-mj render`` restarts itself with it).
    """
    global _chosen_backend
    if _chosen_backend is not None:
        return _chosen_backend
    requested = os.environ.get("MUJOCO_GL", "").lower()
    bound = _bound_platform()
    if bound is not None:
        if bound not in BACKENDS:
            raise GLBackendError(f"PyOpenGL is set up for {bound!r}; offscreen video needs "
                                 f"one of {BACKENDS} (set MUJOCO_GL=egl before importing)")
        try:
            context = _context_class(bound)(16, 16)
            context.make_current()
            context.free()
        except Exception as e:  # noqa: BLE001 - any failure means this backend is unusable
            reason = f"{type(e).__name__}: {e}".splitlines()[0]
            others = [b for b in BACKENDS if b != bound]
            fallback = next((b for b in others if _probe(b) is None), None)
            hint = (f"{fallback} works: run with MUJOCO_GL={fallback}" if fallback
                    else _INSTALL_HINT)
            raise GLBackendError(f"offscreen rendering with {bound} failed ({reason}); {hint}",
                                 fallback=fallback) from e
        _chosen_backend = bound
        return bound
    order = ([requested] if requested in BACKENDS else []) + [
        b for b in BACKENDS if b != requested]
    reasons = []
    for backend in order:
        reason = _probe(backend)
        if reason is None:
            os.environ["MUJOCO_GL"] = os.environ["PYOPENGL_PLATFORM"] = backend
            _chosen_backend = backend
            return backend
        reasons.append(f"{backend}: {reason}")
    raise GLBackendError(f"no offscreen OpenGL works ({'; '.join(reasons)}); {_INSTALL_HINT}")


# ---- one frame ---------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class VideoSettings:
    """What a video looks like. Width and height must be even (H.264 in yuv420p)."""

    width: int = 640
    height: int = 480
    fps: float = 30.0
    camera: str = "top"
    shadows: bool = True  #: the model's shadows (about half the frame cost on CPU Mesa)
    quality: float = 7.0  #: imageio-ffmpeg quality, 1 to 10 (7 -> x264 crf 15)

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 16:
                raise ValueError(f"{name} must be an integer >= 16, got {value!r}")
            if value % 2:
                raise ValueError(f"{name} must be even for H.264 video, got {value}")
        if not (np.isfinite(self.fps) and 0 < self.fps <= MAX_FPS):
            raise ValueError(f"fps must be in (0, {MAX_FPS:g}] (the control rate), "
                             f"got {self.fps!r}")
        if self.camera not in CAMERAS:
            raise ValueError(f"unknown camera {self.camera!r}; known cameras: "
                             f"{', '.join(CAMERAS)}")
        if not 1 <= self.quality <= 10:
            raise ValueError(f"quality must be 1 to 10, got {self.quality!r}")


def make_camera(model: mujoco.MjModel, name: str) -> mujoco.MjvCamera:
    """A fixed camera of the model by name, or ``"follow"``: a free camera tracking the ball."""
    import mujoco

    camera = mujoco.MjvCamera()
    if name == "follow":
        camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        camera.trackbodyid = model.body("ball").id
        camera.distance = 0.9  # m: about a third of the field in view
        camera.elevation = -40.0  # degrees, looking down
        camera.azimuth = 90.0  # from the -y side, like the broadcast camera
        return camera
    camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    if camera_id < 0:
        raise ValueError(f"the model has no camera {name!r}; known cameras: {', '.join(CAMERAS)}")
    camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
    camera.fixedcamid = camera_id
    return camera


def font_scale(height: int) -> mujoco.mjtFontScale:
    """MuJoCo font scale that keeps the overlay about the same share of the frame."""
    import mujoco

    if height < 400:
        return mujoco.mjtFontScale.mjFONTSCALE_100
    if height < 700:
        return mujoco.mjtFontScale.mjFONTSCALE_150
    return mujoco.mjtFontScale.mjFONTSCALE_200


_IDENTITY = np.eye(3).ravel()
_NO_SIZE = np.zeros(3)


def _add_geom(scene: mujoco.MjvScene, geom_type: int, size, pos, mat, rgba) -> None:
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return  # the scene is full: skip the decoration rather than fail the video
    mujoco.mjv_initGeom(scene.geoms[scene.ngeom], geom_type, np.asarray(size, float),
                        np.asarray(pos, float), np.asarray(mat, float),
                        np.asarray(rgba, np.float32))
    scene.ngeom += 1


def add_operator_marker(scene: mujoco.MjvScene, xy: Sequence[float],
                        radius_m: float = 0.075) -> None:
    """A white halo on the floor around the human-operated robot at ``xy``."""
    import mujoco

    # A flat disc 1.5 mm above the floor (clear of z-fighting) that sticks out about 2 cm
    # around the 7.5 cm cube.
    _add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, (radius_m, 0.001, 0.0),
              (xy[0], xy[1], 0.0015), _IDENTITY, OPERATOR_RGBA)


def add_pose_markers(scene: mujoco.MjvScene, poses: np.ndarray, n_ally: int,
                     half_size_m: float = 0.0375, height_m: float = 0.085) -> None:
    """A translucent plate (the robot's footprint) and a heading mark at each pose (n, 3).

    Plates float just above the robots' lids (about 8 cm), tinted per team, so a sensed
    pose that matches the truth covers its robot and an error shows as an offset.
    """
    import mujoco

    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    for i, (x, y, _) in enumerate(poses):
        rgba = SENSED_RGBA[0 if i < n_ally else 1]
        mat = (c[i], -s[i], 0.0, s[i], c[i], 0.0, 0.0, 0.0, 1.0)
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, (half_size_m, half_size_m, 0.0015),
                  (x, y, height_m), mat, rgba)
        front = 0.75 * half_size_m
        # A box, not a sphere: a dozen triangles instead of hundreds, in every pass.
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, (0.008, 0.008, 0.0015),
                  (x + front * c[i], y + front * s[i], height_m + 0.002), mat,
                  rgba[:3] + (0.9,))


@dataclasses.dataclass(frozen=True)
class Overlay:
    """Text drawn over the frame: (grid position, left column, right column) entries."""

    entries: tuple[tuple[int, str, str], ...] = ()


def match_overlay(score: tuple[int, int] | None, clock_s: float, length_s: float | None,
                  operator: str | None = None) -> Overlay:
    """Score top left, game clock top right, the operated robot bottom left."""
    import mujoco

    entries = []
    if score is not None:
        entries.append((int(mujoco.mjtGridPos.mjGRID_TOPLEFT),
                        f"ally {score[0]} - {score[1]} opponent", ""))
    clock = clock_text(clock_s) + (f" / {clock_text(length_s)}" if length_s else "")
    entries.append((int(mujoco.mjtGridPos.mjGRID_TOPRIGHT), clock, ""))
    if operator is not None:
        entries.append((int(mujoco.mjtGridPos.mjGRID_BOTTOMLEFT), f"human: {operator}", ""))
    return Overlay(tuple(entries))


def clock_text(seconds: float) -> str:
    """A game clock: whole minutes and seconds, ``m:ss``."""
    whole = int(max(seconds, 0.0) + 1e-6)
    return f"{whole // 60}:{whole % 60:02d}"


class FrameRenderer:
    """Offscreen frames of a model: a bare renderer plus overlay text and marker geoms.

    ``render`` returns the frame bottom row first (OpenGL order) in a buffer reused by the
    next call; ``image`` returns a top-down copy.
    """

    def __init__(self, model: mujoco.MjModel, settings: VideoSettings | None = None,
                 max_geom: int = 2000) -> None:
        import mujoco

        self.settings = settings or VideoSettings()
        self.model = model
        width, height = self.settings.width, self.settings.height
        self._context = None
        self._gl = None
        self.backend = gl_backend()
        # The offscreen framebuffer is sized from the model's <visual><global>; grow it
        # (a visual setting only, physics is untouched) instead of refusing large frames.
        vis = model.vis.global_
        vis.offwidth, vis.offheight = max(vis.offwidth, width), max(vis.offheight, height)
        self._gl = _context_class(self.backend)(width, height)
        self._gl.make_current()
        self.scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.settings.shadows
        self.option = mujoco.MjvOption()
        self.camera = make_camera(model, self.settings.camera)
        self._context = mujoco.MjrContext(model, font_scale(height).value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)
        self._font = int(mujoco.mjtFont.mjFONT_NORMAL)

    def render(self, data: mujoco.MjData, overlay: Overlay | None = None,
               operator_xy: Sequence[float] | None = None, sensed_pose: np.ndarray | None = None,
               n_ally: int = 0) -> np.ndarray:
        """The frame of ``data`` (H, W, 3) uint8, bottom row first, with its decorations.

        The positions drawn are recomputed from ``data``'s state first (``mj_forward``:
        after a plain ``mj_step`` they are those of the start of the last substep); that
        changes nothing of the state or of the steps that follow.
        """
        import mujoco

        if self._context is None:
            raise RuntimeError("render called after close")
        self._gl.make_current()
        mujoco.mj_forward(self.model, data)
        mujoco.mjv_updateScene(self.model, data, self.option, None, self.camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        if operator_xy is not None:
            add_operator_marker(self.scene, operator_xy)
        if sensed_pose is not None:
            add_pose_markers(self.scene, sensed_pose, n_ally)
        mujoco.mjr_render(self._rect, self.scene, self._context)
        if overlay is not None:
            for gridpos, left, right in overlay.entries:
                mujoco.mjr_overlay(self._font, gridpos, self._rect, left, right, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._context)
        return self._pixels

    def image(self, data: mujoco.MjData, **kwargs) -> np.ndarray:
        """Like :meth:`render`, but top row first and a new array."""
        return np.flipud(self.render(data, **kwargs)).copy()

    def close(self) -> None:
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._context = None
        if self._gl is not None:
            self._gl.free()
            self._gl = None

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass


# ---- video -------------------------------------------------------------------------------
class VideoWriter:
    """H.264 MP4 through imageio-ffmpeg; takes frames bottom row first (ffmpeg flips them)."""

    def __init__(self, path: str | Path, settings: VideoSettings) -> None:
        import imageio_ffmpeg

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.frames = 0
        self._gen = imageio_ffmpeg.write_frames(
            str(self.path), (settings.width, settings.height), fps=settings.fps,
            codec="libx264", pix_fmt_in="rgb24", pix_fmt_out="yuv420p",
            quality=settings.quality, macro_block_size=1, ffmpeg_log_level="error",
            output_params=["-vf", "vflip", "-preset", "veryfast", "-movflags", "+faststart"])
        self._gen.send(None)

    def write(self, frame_bottom_up: np.ndarray) -> None:
        self._gen.send(frame_bottom_up)
        self.frames += 1

    def close(self) -> None:
        if self._gen is not None:
            self._gen.close()
            self._gen = None

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclasses.dataclass
class RenderResult:
    """What was written."""

    path: Path
    frames: int
    width: int
    height: int
    fps: float
    sim_seconds: float
    wall_seconds: float
    backend: str
    score: dict[str, int] | None = None

    @property
    def frames_per_second(self) -> float:
        """Rendering throughput (frames per wall-clock second, physics and agents included)."""
        return self.frames / max(self.wall_seconds, 1e-9)

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["path"] = str(self.path)
        d["frames_per_second"] = self.frames_per_second
        return d


def _operator_index(controller) -> int | None:
    """The robot a person (or the simulated human) drives, if the team says so:
    ``controlled_robot`` or ``operator_index`` on the team, else its ``operator.robot``
    (the paper's team); None for teams without an operator (a scripted team)."""
    for name in ("controlled_robot", "operator_index"):
        value = getattr(controller, name, None)
        if value is not None:
            return int(value)
    robot = getattr(getattr(controller, "operator", None), "robot", None)
    if isinstance(robot, int | np.integer) and robot >= 0:
        return int(robot)
    return None


def frame_count(seconds: float, fps: float, control_dt: float) -> int:
    """Frames in a video of an episode of ``seconds``: one at the first control step at or
    after each k / fps, the final state excluded (``seconds * fps`` when fps divides the
    control rate)."""
    t = np.arange(int(round(seconds / control_dt))) * control_dt
    return len(np.unique(np.floor(t * fps + 1e-6)))


class FrameGrabber:
    """The video's ``before_step`` hook of a :class:`irss_mj.match.Game`: writes a frame
    when its time comes.

    Frame k shows the state at the first control step at or after k / fps; the game's
    final state (when the clock has run out) is not shown, so a game of T seconds gives
    T * fps frames (:func:`frame_count`). A frame carries the score and clock, a halo
    around the ally team's human-operated robot (:func:`_operator_index`) and, with
    ``show_sensed``, the poses the controllers see (``observation["robot_pose"]``).
    """

    def __init__(self, renderer: FrameRenderer, video: VideoWriter, show_sensed: bool = False,
                 bar=None) -> None:
        self.renderer, self.video, self.show_sensed, self.bar = renderer, video, show_sensed, bar
        self.next_frame = 0

    def __call__(self, game) -> None:
        data, fps = game.env.physics.data.ptr, self.renderer.settings.fps
        if data.time * fps < self.next_frame - 1e-6:
            return
        task = game.task
        goals = task.stats.goals
        who = _operator_index(game.ally)
        label = None if who is None else task.names[who]
        frame = self.renderer.render(
            data, match_overlay((goals["ally"], goals["opponent"]), data.time,
                                task.game_seconds, label),
            operator_xy=None if who is None else game.env.physics.robot_pose()[who, :2],
            sensed_pose=game.timestep.observation["robot_pose"] if self.show_sensed else None,
            n_ally=game.n_ally)
        self.video.write(frame)
        if self.bar is not None:
            self.bar.update(1)
        self.next_frame = int(np.floor(data.time * fps + 1e-6)) + 1


def render_match(env, ally, opponent, out: str | Path, settings: VideoSettings | None = None,
                 *, seed: int | None = None, show_sensed: bool = False,
                 progress: bool = False) -> RenderResult:
    """Play one game of ``env`` between two team controllers (:class:`irss_mj.match.Game`)
    and write its video; every task of :data:`irss_mj.tasks.TASKS` renders this way.

    The ally team's human-operated robot (if it has one) is marked; with ``show_sensed``
    the poses the controllers see (``observation["robot_pose"]``) are marked over the true
    robots.
    """
    from tqdm import tqdm

    from irss_mj.match import Game

    settings = settings or VideoSettings()
    game = Game(env, ally, opponent, seed)
    start = time.perf_counter()
    renderer = FrameRenderer(env.physics.model.ptr, settings)
    try:
        with VideoWriter(out, settings) as video:
            bar = tqdm(total=frame_count(env.task.game_seconds, settings.fps,
                                         env.control_timestep()),
                       desc="render", unit="frame", disable=not progress, leave=False)
            game.reset()
            game.play(before_step=FrameGrabber(renderer, video, show_sensed, bar))
            stats = game.finish()
            bar.close()
            frames = video.frames
    finally:
        renderer.close()
    return RenderResult(Path(out), frames, settings.width, settings.height, settings.fps,
                        float(env.physics.data.time), time.perf_counter() - start,
                        renderer.backend, dict(stats["goals"]))


__all__ = ["BACKENDS", "CAMERAS", "FrameGrabber", "FrameRenderer", "GLBackendError", "Overlay",
           "RenderResult", "VideoSettings", "VideoWriter", "add_operator_marker",
           "add_pose_markers", "clock_text", "frame_count", "gl_backend", "make_camera",
           "match_overlay", "render_match"]
