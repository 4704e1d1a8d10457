"""Low-level motion shared by every controller: differential-drive go-to-point and
go-to-pose, and stuck recovery.

The public functions are vectorised over robots: poses (n, 3) = (x, y, heading), targets
(n, 2), wheel commands (n, 2) = rim speeds (m/s) of the left and right wheels. The teams'
per-tick paths run the same laws compiled, robot by robot (:mod:`irss_mj.agents._kernel`;
tests check them equal).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from irss_mj.agents import _kernel
from irss_mj.agents._kernel import drive_toward


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


#: rad/s of turn per rad of heading error, and the radius inside which a robot slows
#: toward its target: the go-to-point law's defaults, shared by the compiled ticks.
TURN_GAIN = 12.0
SLOW_RADIUS_M = 0.15
#: a robot's half-size plus 5 mm: how close to a wall a drive target may lie
WALL_MARGIN_M = 0.0375 + 0.005


@dataclasses.dataclass(frozen=True)
class DriveLimits:
    """What the wheels can do (read from the model: ``RobotGeometry``)."""

    track_width_m: float = 0.055
    max_wheel_speed: float = 2.5

    @classmethod
    def from_geometry(cls, geometry) -> DriveLimits:
        return cls(geometry.track_width_m, geometry.max_wheel_speed)

    def kernel_params(self) -> tuple[float, float, float]:
        """(wheel limit, half track x :data:`TURN_GAIN`, :data:`SLOW_RADIUS_M`): the
        driving triple of the compiled ticks' parameter arrays."""
        return self.max_wheel_speed, 0.5 * self.track_width_m * TURN_GAIN, SLOW_RADIUS_M


def target_box(field) -> tuple[float, float, float, float]:
    """(lo_x, lo_y, hi_x, hi_y): where a robot's centre can be, :data:`WALL_MARGIN_M` off
    the walls."""
    lo_x = -field.half_length + WALL_MARGIN_M
    lo_y = -field.half_width + WALL_MARGIN_M
    return lo_x, lo_y, -lo_x, -lo_y


def unicycle_to_wheels(v: np.ndarray, omega: np.ndarray, limits: DriveLimits) -> np.ndarray:
    """Forward speed v (m/s) and turn rate omega (rad/s) to wheel rim speeds (n, 2).

    When a wheel would exceed the limit both are scaled by the same factor, so the
    curvature (the path) is kept and only the pace drops.
    """
    v = np.asarray(v, dtype=float)
    half = 0.5 * limits.track_width_m * np.asarray(omega, dtype=float)
    wheels = np.stack([v - half, v + half], axis=-1)
    peak = np.max(np.abs(wheels), axis=-1, keepdims=True)
    vmax = limits.max_wheel_speed
    scale = np.where(peak > vmax, vmax / np.maximum(peak, 1e-12), 1.0)
    return wheels * scale


def go_to_point(pose: np.ndarray, target: np.ndarray, limits: DriveLimits,
                speed: float | np.ndarray = 2.0, turn_gain: float = TURN_GAIN,
                slow_radius_m: float = SLOW_RADIUS_M, allow_reverse: bool = True) -> np.ndarray:
    """Wheel commands (n, 2) that drive each robot toward its target point.

    The robot turns toward the target at ``turn_gain`` rad/s per rad of heading error and
    drives at up to ``speed`` m/s, slowing linearly inside ``slow_radius_m`` and by
    cos(heading error) so it never drives away. With ``allow_reverse`` a target behind the
    robot is reached backwards (a MiroSot cube has no front in play).
    """
    pose = np.atleast_2d(pose)
    target = np.atleast_2d(target)
    delta = target - pose[:, :2]
    dist = np.hypot(delta[:, 0], delta[:, 1])
    error = wrap_angle(np.arctan2(delta[:, 1], delta[:, 0]) - pose[:, 2])
    direction = np.ones_like(error)
    if allow_reverse:
        back = np.abs(error) > np.pi / 2
        error = np.where(back, wrap_angle(error - np.pi), error)
        direction = np.where(back, -1.0, 1.0)
    v = direction * np.asarray(speed) * np.clip(dist / slow_radius_m, 0.0, 1.0) * np.maximum(
        np.cos(error), 0.0)
    return unicycle_to_wheels(v, turn_gain * error, limits)


def wheels_toward(poses, targets, speeds, limits: DriveLimits, turn_gain: float = TURN_GAIN,
                  slow_radius_m: float = SLOW_RADIUS_M) -> list:
    """:func:`go_to_point` (with reverse) robot by robot, through the compiled scalar law
    the teams use (:func:`irss_mj.agents._kernel.drive_toward`).

    ``poses`` [(x, y, heading)], ``targets`` [(x, y)], ``speeds`` [m/s]; returns
    [(left, right)] rim speeds within the wheel limit.
    """
    vmax, half_track = limits.max_wheel_speed, 0.5 * limits.track_width_m * turn_gain
    return [drive_toward(float(x), float(y), float(th), float(tx), float(ty), float(v), vmax,
                         half_track, slow_radius_m)
            for (x, y, th), (tx, ty), v in zip(poses, targets, speeds, strict=True)]


class StuckRecovery:
    """Backs a robot off when it pushes without moving (a cube wedged against a wall
    cannot turn in place). One per team; the state is kept per robot.

    A robot is stuck when its wheels are commanded above ``min_command`` m/s while its
    body moves slower than ``min_speed`` m/s and turns slower than ``min_turn`` rad/s for
    ``patience_s``; it then drives straight for ``backoff_s`` toward the field centre.
    The teams run it inside their compiled ticks (:func:`irss_mj.agents._kernel.recover`)
    on :attr:`state` and :attr:`params`.
    """

    def __init__(self, n_robots: int, control_dt: float = 1 / 60, patience_s: float = 0.5,
                 backoff_s: float = 0.3, min_command: float = 0.3, min_speed: float = 0.03,
                 min_turn: float = 0.3, backoff_speed: float = 1.0) -> None:
        #: in the order of ``_kernel.R_*``
        self.params = np.array([control_dt, patience_s, backoff_s, min_command, min_speed,
                                min_turn, backoff_speed], dtype=float)
        #: per robot (``_kernel.S_*``): time pushing without moving, back-off left, direction
        self.state = np.zeros((n_robots, 3))

    @property
    def backing_off(self) -> np.ndarray:
        """Which robots are backing off now (n,)."""
        return self.state[:, _kernel.S_LEFT] > 0

    def apply(self, pose: np.ndarray, velocity: np.ndarray, command) -> np.ndarray:
        """The commands to send (n, 2): ``command`` (n, 2) except for robots that are
        backing off."""
        out = np.array(command, dtype=float).reshape(-1, 2)
        _kernel.recover(np.ascontiguousarray(pose, dtype=float),
                        np.ascontiguousarray(velocity, dtype=float), out, self.state,
                        self.params)
        return out


def go_to_pose(pose: np.ndarray, target: np.ndarray, limits: DriveLimits,
               speed: float | np.ndarray = 2.0, approach_m: float = 0.08,
               arrive_m: float = 0.02, turn_gain: float = TURN_GAIN) -> np.ndarray:
    """Wheel commands (n, 2) that bring each robot to a pose ``target`` (n, 3).

    Far from the target the robot drives to a point ``approach_m`` behind it along the
    target heading, so it arrives moving that way; within ``arrive_m`` of the target it
    turns in place to the heading (either face: a cube pushes with both).
    """
    pose = np.atleast_2d(pose)
    target = np.atleast_2d(target)
    delta = target[:, :2] - pose[:, :2]
    dist = np.hypot(delta[:, 0], delta[:, 1])
    u = np.stack([np.cos(target[:, 2]), np.sin(target[:, 2])], axis=1)
    lead = np.clip(dist - arrive_m, 0.0, approach_m)[:, None]
    waypoint = target[:, :2] - lead * u
    wheels = go_to_point(pose, waypoint, limits, speed=speed, turn_gain=turn_gain)
    arrived = dist < arrive_m
    if arrived.any():
        error = wrap_angle(target[:, 2] - pose[:, 2])
        error = np.where(np.abs(error) > np.pi / 2, wrap_angle(error - np.pi), error)
        turn = unicycle_to_wheels(np.zeros_like(error), turn_gain * error, limits)
        wheels = np.where(arrived[:, None], turn, wheels)
    return wheels
