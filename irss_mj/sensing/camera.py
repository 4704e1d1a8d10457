"""The ball's sensor: an overhead camera at 60 Hz (an assumption; the paper does not say).

The magnetic system locates robots only; the ball carries no coil. MiroSot systems track
the orange ball with one overhead colour camera, so that is what is modelled: a centroid
measurement at the camera rate with Gaussian noise, delivered one frame late, and an
alpha-beta filter for the ball's velocity.
"""

from __future__ import annotations

import collections
import dataclasses

import numpy as np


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


class BallCamera:
    """Measures the ball once per control frame; returns (position, velocity) estimates.

    Runs in Python floats (two coordinates: numpy's per-call cost would dominate) and
    draws its pixel noise in blocks, which gives the same numbers as one draw per frame.
    """

    _BLOCK = 256  # frames of noise drawn at a time

    def __init__(self, config: BallCameraConfig | None = None, frame_s: float = 1 / 60,
                 seed: int = 0) -> None:
        self.config = config or BallCameraConfig()
        self.frame_s = float(frame_s)
        self.rng = np.random.default_rng(seed)
        self._noise: list[list[float]] = []
        self._next = 0
        self.reset(np.zeros(2))

    @property
    def position(self) -> np.ndarray:
        """The filter's position estimate (m), (2,)."""
        return np.array(self._position)

    @property
    def velocity(self) -> np.ndarray:
        """The filter's velocity estimate (m/s), (2,)."""
        return np.array(self._velocity)

    def reset(self, xy: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Start (or restart, e.g. at a kickoff) with the ball known at ``xy``."""
        x, y = (float(v) for v in np.asarray(xy, dtype=float).reshape(2))
        v = (0.0, 0.0) if velocity is None else tuple(
            float(u) for u in np.asarray(velocity, dtype=float).reshape(2))
        self._queue = collections.deque([(x, y)] * self.config.latency_frames)
        self._position = (x, y)
        self._velocity = v

    def observe(self, true_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Take this frame's image of the ball at ``true_xy``; return the delivered
        (delayed, noisy) position and the filtered velocity."""
        c = self.config
        if self._next == len(self._noise):
            self._noise = self.rng.normal(0.0, c.noise_m, (self._BLOCK, 2)).tolist()
            self._next = 0
        nx, ny = self._noise[self._next]
        self._next += 1
        self._queue.append((float(true_xy[0]) + nx, float(true_xy[1]) + ny))
        zx, zy = self._queue.popleft()
        (px, py), (vx, vy) = self._position, self._velocity
        px, py = px + vx * self.frame_s, py + vy * self.frame_s  # predicted
        rx, ry = zx - px, zy - py
        gain = c.beta / self.frame_s
        self._position = (px + c.alpha * rx, py + c.alpha * ry)
        self._velocity = (vx + gain * rx, vy + gain * ry)
        return np.array((zx, zy)), np.array(self._velocity)
