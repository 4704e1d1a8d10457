"""What the tasks observe: the true state (``"ideal"``) or the sensed one (``"physical"``).

Physical sensing, as on the real system:

* robots: the magnetic pose system of :mod:`irss_mj.sensing`. The host switches one MFG
  coil on per 1 ms slot; each slot's fix is taken at the slot's true time, so the true
  robot pose is interpolated inside the control step (cubic Hermite between the poses and
  velocities at its two ends, which is exact to well under a micrometre for these
  robots), and the per-robot Kalman filters run at each fix's own time. The coil
  geometry is read from the model's ``coil_left``/``coil_right`` sites.
* the ball: an overhead camera at 60 Hz with 1 mm noise and one frame of latency
  (:mod:`irss_mj.sensing.camera`; the paper does not say how the ball was tracked).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from irss_mj._jit import jit
from irss_mj.sensing import FrontEnd, MagneticPoseSensor, TrackerConfig
from irss_mj.sensing.camera import BallCamera, BallCameraConfig, camera_frame

SENSING_MODES = ("physical", "ideal")


@jit
def _observed_motion(x, tracked, pose, velocity, pose_out, velocity_out):
    """Poses (n, 3) and field-frame velocities (vx, vy, turn rate) from filter states
    ``x`` (n, 5); a robot not ``tracked`` (or with a non-finite state) keeps ``pose``,
    ``velocity``. ``pose_out`` may be ``pose`` and ``velocity_out`` ``velocity`` (each
    row is read before it is written)."""
    for i in range(x.shape[0]):
        if tracked[i] and math.isfinite(x[i, 0]):
            th, v = x[i, 2], x[i, 3]
            pose_out[i, 0], pose_out[i, 1], pose_out[i, 2] = x[i, 0], x[i, 1], th
            velocity_out[i, 0] = v * math.cos(th)
            velocity_out[i, 1] = v * math.sin(th)
            velocity_out[i, 2] = x[i, 4]
        else:
            for a in range(3):
                pose_out[i, a] = pose[i, a]
                velocity_out[i, a] = velocity[i, a]


@jit
def _observe(x, tracked, pose, velocity, bx, by, noise, index, queue, state, frame_s, alpha,
             beta, ball_position, ball_velocity):
    """The observer's end of a control step in one compiled call: the robots' observed
    motion from the filter states (:func:`_observed_motion`, in place) and the ball
    camera's frame of the ball at ``(bx, by)`` (:func:`camera_frame`)."""
    _observed_motion(x, tracked, pose, velocity, pose, velocity)
    camera_frame(bx, by, noise, index, queue, state, frame_s, alpha, beta, ball_position,
                 ball_velocity)


def observed_motion(x: np.ndarray, tracked: np.ndarray, pose: np.ndarray,
                    velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_observed_motion` into new arrays: ``(pose, velocity)``, each (n, 3)."""
    pose_out, velocity_out = np.empty((x.shape[0], 3)), np.empty((x.shape[0], 3))
    _observed_motion(x, tracked, pose, velocity, pose_out, velocity_out)
    return pose_out, velocity_out


@dataclasses.dataclass(frozen=True)
class SensingConfig:
    """Sensing of a task. ``frontend`` defaults to :class:`FrontEnd` with the number of
    robots and the coil geometry taken from the model."""

    mode: str = "physical"
    frontend: FrontEnd | None = None
    tracker: TrackerConfig | None = None
    camera: BallCameraConfig | None = None

    def __post_init__(self) -> None:
        if self.mode not in SENSING_MODES:
            raise ValueError(f"unknown sensing {self.mode!r}; choose one of "
                             f"{', '.join(SENSING_MODES)}")



class Observer:
    """Turns the physics state into the observed robot and ball state, once per step."""

    def __init__(self, physics, config: SensingConfig, seed: int) -> None:
        self.config = config
        self.ideal = config.mode == "ideal"
        if self.ideal:
            return
        m = physics.model.ptr
        prefix = physics.layout.names[0] + "/"
        left, right = m.site(prefix + "coil_left").pos, m.site(prefix + "coil_right").pos
        base = config.frontend or FrontEnd()
        frontend = dataclasses.replace(
            base, n_robots=physics.n_robots,
            coil_spacing_m=float(abs(left[1] - right[1])), coil_height_m=float(left[2]))
        rng = np.random.default_rng(seed)
        self.sensor = MagneticPoseSensor(frontend=frontend, tracker=config.tracker,
                                         seed=int(rng.integers(2**31)))
        self.coil_offsets = frontend.coil_offsets  # (2, 3) body frame, left then right
        self.camera = BallCamera(config.camera, frame_s=1 / 60, seed=int(rng.integers(2**31)))
        self._alpha, self._beta = self.camera.config.alpha, self.camera.config.beta
        self._start = False

    # ---- called by the task ------------------------------------------------------------
    def reset(self, physics) -> None:
        """The robots and the ball were placed (kickoff, free ball): start from there."""
        if self.ideal:
            return
        t = float(physics.data.time)
        pose = physics.robot_pose()
        self.sensor.reset(pose, t)
        self.camera.reset(physics.ball_position())
        self.robot_pose = pose
        self.robot_velocity = np.zeros_like(pose)
        self.ball_position = physics.ball_position()
        self.ball_velocity = np.zeros(2)
        self._start = False

    def begin_step(self, physics) -> None:
        """A control step starts: :meth:`end_step` measures it from the state that
        ``physics.step`` reads at its start (``step_start``, ``step_start_time``)."""
        self._start = True

    def end_step(self, physics, pose: np.ndarray | None = None,
                 velocity: np.ndarray | None = None, ball: np.ndarray | None = None) -> None:
        """Measure every slot of the control step just taken; update the estimates.

        ``pose``, ``velocity``, ``ball``: the true robot poses, velocities and ball position
        now, where the caller has them (else read from ``physics``).
        """
        if self.ideal or not self._start:
            return
        p0, v0, _ = physics.step_start
        p1 = physics.robot_pose() if pose is None else pose
        v1 = physics.robot_velocity() if velocity is None else velocity  # world vx, vy, turn
        sensor = self.sensor
        x = sensor.track_interval(physics.step_start_time, float(physics._d.time), p0, v0,
                                  p1, v1, self.coil_offsets)
        b = physics.ball_position() if ball is None else ball
        cam = self.camera
        if cam.index[0] == len(cam.noise):
            cam.ready()
        # A robot whose track is (re)starting keeps its last estimate (every estimate is
        # updated in place: the task's observation copies these arrays).
        _observe(x, sensor.tracker.initialized, self.robot_pose, self.robot_velocity,
                 float(b[0]), float(b[1]), cam.noise, cam.index, cam.queue, cam.state,
                 cam.frame_s, self._alpha, self._beta, self.ball_position,
                 self.ball_velocity)

    @property
    def counters(self) -> dict:
        """Slots measured, slots with no usable fix, and filter restarts."""
        if self.ideal:
            return {}
        return {"slots": self.sensor.n_slots, "lost_slots": self.sensor.n_lost,
                "restarts": self.sensor.n_restarts}
