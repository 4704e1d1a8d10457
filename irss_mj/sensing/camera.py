"""The ball's sensor: an overhead camera at 60 Hz (an assumption; the paper does not say).

The magnetic system locates robots only; the ball carries no coil. MiroSot systems track
the orange ball with one overhead colour camera, so that is what is modelled: a centroid
measurement at the camera rate with Gaussian noise, delivered one frame late, and an
alpha-beta filter for the ball's velocity.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from irss_mj._jit import jit


@dataclasses.dataclass(frozen=True)
class BallCameraConfig:
    """Overhead ball camera.

    noise_m: 1 mm RMS per axis. A 640-pixel image of the 1.85 m field is 2.9 mm per
      pixel; the centroid of a ~15-pixel orange blob is good to about a third of a pixel.
    latency_frames: 1 frame (16.7 ms at 60 Hz): exposure plus image processing.
    alpha, beta: the alpha-beta velocity filter's gains (position and velocity
      corrections per frame); 0.5 / 0.15 settles in about 6 frames with a velocity noise
      of a few cm/s for 1 mm position noise.
    """

    noise_m: float = 0.001
    latency_frames: int = 1
    alpha: float = 0.5
    beta: float = 0.15

    def __post_init__(self) -> None:
        if not (np.isfinite(self.noise_m) and self.noise_m >= 0):
            raise ValueError(f"noise_m must be >= 0, got {self.noise_m!r}")
        if self.latency_frames < 0 or int(self.latency_frames) != self.latency_frames:
            raise ValueError(f"latency_frames must be an integer >= 0, got {self.latency_frames!r}")
        if not (0 < self.alpha <= 1 and 0 <= self.beta < 2):
            raise ValueError("alpha must be in (0, 1] and beta in [0, 2)")


@jit
def camera_frame(x, y, noise, index, queue, state, frame_s, alpha, beta, z_out, v_out):
    """One camera frame of the ball at ``(x, y)``: the frame's pixel noise ``noise[index[0]]``
    added, the measurement queued ``queue.shape[0]`` frames (a ring whose oldest entry is
    ``queue[index[1]]``), the delivered one fed to the alpha-beta filter ``state`` (x, y,
    vx, vy). Writes the delivered position into ``z_out`` and the filtered velocity into
    ``v_out``; advances ``index``."""
    k = index[0]
    mx, my = x + noise[k, 0], y + noise[k, 1]
    index[0] = k + 1
    n = queue.shape[0]
    if n > 0:
        h = index[1]
        zx, zy = queue[h, 0], queue[h, 1]
        queue[h, 0], queue[h, 1] = mx, my
        index[1] = h + 1 if h + 1 < n else 0
    else:
        zx, zy = mx, my
    px, py = state[0] + state[2] * frame_s, state[1] + state[3] * frame_s  # predicted
    rx, ry = zx - px, zy - py
    gain = beta / frame_s
    state[0], state[1] = px + alpha * rx, py + alpha * ry
    state[2], state[3] = state[2] + gain * rx, state[3] + gain * ry
    z_out[0], z_out[1] = zx, zy
    v_out[0], v_out[1] = state[2], state[3]


class BallCamera:
    """Measures the ball once per control frame; returns (position, velocity) estimates.

    One compiled call per frame (:func:`camera_frame`, which the task's observer also calls
    inside its own per-step kernel); the pixel noise is drawn in blocks, which gives the
    same numbers as one draw per frame.
    """

    _BLOCK = 256  # frames of noise drawn at a time

    def __init__(self, config: BallCameraConfig | None = None, frame_s: float = 1 / 60,
                 seed: int = 0) -> None:
        self.config = config or BallCameraConfig()
        self.frame_s = float(frame_s)
        self.rng = np.random.default_rng(seed)
        #: the noise block, and [next frame's row in it, oldest queue entry]
        self.noise = np.empty((0, 2))
        self.index = np.zeros(2, np.int64)
        self.queue = np.empty((self.config.latency_frames, 2))
        self.state = np.zeros(4)  #: the filter: x, y, vx, vy
        self.reset(np.zeros(2))

    @property
    def position(self) -> np.ndarray:
        """The filter's position estimate (m), (2,)."""
        return self.state[:2].copy()

    @property
    def velocity(self) -> np.ndarray:
        """The filter's velocity estimate (m/s), (2,)."""
        return self.state[2:].copy()

    def reset(self, xy: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Start (or restart, e.g. at a kickoff) with the ball known at ``xy``."""
        x, y = (float(v) for v in np.asarray(xy, dtype=float).reshape(2))
        v = (0.0, 0.0) if velocity is None else tuple(
            float(u) for u in np.asarray(velocity, dtype=float).reshape(2))
        self.queue[:] = (x, y)
        self.index[1] = 0
        self.state[:] = (x, y, *v)

    def ready(self) -> None:
        """Draw the next block of pixel noise when this one is used up (before a frame)."""
        if self.index[0] == len(self.noise):
            self.noise = self.rng.normal(0.0, self.config.noise_m, (self._BLOCK, 2))
            self.index[0] = 0

    def observe(self, true_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Take this frame's image of the ball at ``true_xy``; return the delivered
        (delayed, noisy) position and the filtered velocity."""
        c = self.config
        self.ready()
        z, v = np.empty(2), np.empty(2)
        camera_frame(float(true_xy[0]), float(true_xy[1]), self.noise, self.index,
                     self.queue, self.state, self.frame_s, c.alpha, c.beta, z, v)
        return z, v
