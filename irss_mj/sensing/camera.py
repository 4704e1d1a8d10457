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
    """Measures the ball once per control frame; returns (position, velocity) estimates."""

    def __init__(self, config: BallCameraConfig | None = None, frame_s: float = 1 / 60,
                 seed: int = 0) -> None:
        self.config = config or BallCameraConfig()
        self.frame_s = float(frame_s)
        self.rng = np.random.default_rng(seed)
        self.reset(np.zeros(2))

    def reset(self, xy: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Start (or restart, e.g. at a kickoff) with the ball known at ``xy``."""
        xy = np.asarray(xy, dtype=float)
        v = np.zeros(2) if velocity is None else np.asarray(velocity, dtype=float)
        self._queue = collections.deque([xy.copy()] * self.config.latency_frames)
        self.position = xy.copy()
        self.velocity = v.copy()

    def observe(self, true_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Take this frame's image of the ball at ``true_xy``; return the delivered
        (delayed, noisy) position and the filtered velocity."""
        c = self.config
        measured = np.asarray(true_xy, dtype=float) + self.rng.normal(0.0, c.noise_m, 2)
        self._queue.append(measured)
        z = self._queue.popleft()
        predicted = self.position + self.velocity * self.frame_s
        residual = z - predicted
        self.position = predicted + c.alpha * residual
        self.velocity = self.velocity + c.beta / self.frame_s * residual
        return z.copy(), self.velocity.copy()
