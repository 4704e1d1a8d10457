"""Low-level motion shared by every controller: differential-drive go-to-point and
go-to-pose, and stuck recovery.

The public functions are vectorised over robots: poses (n, 3) = (x, y, heading), targets
(n, 2), wheel commands (n, 2) = rim speeds (m/s) of the left and right wheels.
:func:`wheels_toward` is the same law as :func:`go_to_point` in plain Python floats: for
the three robots of a team it is about five times cheaper than the numpy version (numpy's
per-call overhead dominates arrays of three), so the per-tick paths of the teams use it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

_PI = math.pi
_TWO_PI = 2 * math.pi
_HALF_PI = 0.5 * math.pi


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@dataclasses.dataclass(frozen=True)
class DriveLimits:
    """What the wheels can do (read from the model: ``RobotGeometry``)."""

    track_width_m: float = 0.055
    max_wheel_speed: float = 2.5

    @classmethod
    def from_geometry(cls, geometry) -> DriveLimits:
        return cls(geometry.track_width_m, geometry.max_wheel_speed)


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
                speed: float | np.ndarray = 2.0, turn_gain: float = 12.0,
                slow_radius_m: float = 0.15, allow_reverse: bool = True) -> np.ndarray:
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


def wheels_toward(poses: list, targets: list, speeds: list, limits: DriveLimits,
                  turn_gain: float = 12.0, slow_radius_m: float = 0.15) -> list:
    """:func:`go_to_point` (with reverse) for a few robots in Python floats.

    ``poses`` [(x, y, heading)], ``targets`` [(x, y)], ``speeds`` [m/s]; returns
    [(left, right)] rim speeds within the wheel limit.
    """
    vmax, half_track = limits.max_wheel_speed, 0.5 * limits.track_width_m * turn_gain
    out = []
    # (clamps as conditional expressions: builtin min/max calls cost more than the law)
    for (x, y, th), (tx, ty), speed in zip(poses, targets, speeds, strict=True):
        dx, dy = tx - x, ty - y
        e = (math.atan2(dy, dx) - th + _PI) % _TWO_PI - _PI
        sign = 1.0
        if e > _HALF_PI:
            e, sign = e - _PI, -1.0
        elif e < -_HALF_PI:
            e, sign = e + _PI, -1.0
        near = math.hypot(dx, dy) / slow_radius_m
        cos_e = math.cos(e)
        v = sign * speed * (near if near < 1.0 else 1.0) * (cos_e if cos_e > 0.0 else 0.0)
        left, right = v - half_track * e, v + half_track * e
        if -vmax <= left <= vmax and -vmax <= right <= vmax:
            out.append((left, right))
        else:
            out.append(_limit(left, right, vmax))
    return out


def _limit(left: float, right: float, vmax: float) -> tuple[float, float]:
    """Scale both wheels by one factor so neither exceeds ``vmax`` (the path is kept)."""
    peak = max(abs(left), abs(right))
    if peak > vmax:
        k = vmax / peak
        return left * k, right * k
    return left, right


class StuckRecovery:
    """Backs a robot off when it pushes without moving (a cube wedged against a wall
    cannot turn in place). One per team; the state is kept per robot.

    A robot is stuck when its wheels are commanded above ``min_command`` m/s while its
    body moves slower than ``min_speed`` m/s and turns slower than ``min_turn`` rad/s for
    ``patience_s``; it then drives straight for ``backoff_s`` toward the field centre.
    """

    def __init__(self, n_robots: int, control_dt: float = 1 / 60, patience_s: float = 0.5,
                 backoff_s: float = 0.3, min_command: float = 0.3, min_speed: float = 0.03,
                 min_turn: float = 0.3, backoff_speed: float = 1.0) -> None:
        self.dt = control_dt
        self.patience_s, self.backoff_s = patience_s, backoff_s
        self.min_command, self.min_speed, self.min_turn = min_command, min_speed, min_turn
        self.backoff_speed = backoff_speed
        self.stuck_time = [0.0] * n_robots
        self.backoff_left = [0.0] * n_robots
        self.backoff_dir = [0.0] * n_robots

    def apply(self, pose: np.ndarray, velocity: np.ndarray, command) -> np.ndarray:
        """The commands to send (n, 2): ``command`` (an array or a list of (left, right))
        except for robots that are backing off."""
        # Per robot in Python floats: a team has at most three robots (see module doc).
        rows = command.tolist() if isinstance(command, np.ndarray) else list(command)
        flat = []  # (a flat list builds the array twice as fast as rows of tuples)
        min_command, min_turn = self.min_command, self.min_turn
        stuck_time, backoff_left = self.stuck_time, self.backoff_left
        for i, (vx, vy, turn) in enumerate(velocity.tolist()):
            left, right = rows[i]
            if backoff_left[i] > 0:
                stuck_time[i] = 0.0
            elif ((left > min_command or left < -min_command or right > min_command
                   or right < -min_command) and -min_turn < turn < min_turn
                  and math.hypot(vx, vy) < self.min_speed):
                stuck_time[i] += self.dt
                if stuck_time[i] >= self.patience_s:
                    x, y, th = pose[i].tolist()
                    toward_centre = -(x * math.cos(th) + y * math.sin(th))
                    self.backoff_dir[i] = 1.0 if toward_centre >= 0 else -1.0
                    backoff_left[i] = self.backoff_s
                    stuck_time[i] = 0.0
            else:
                stuck_time[i] = 0.0
            if backoff_left[i] > 0:
                left = right = self.backoff_dir[i] * self.backoff_speed
                backoff_left[i] = max(backoff_left[i] - self.dt, 0.0)
            flat += (left, right)
        return np.array(flat, dtype=float).reshape(-1, 2)


def go_to_pose(pose: np.ndarray, target: np.ndarray, limits: DriveLimits,
               speed: float | np.ndarray = 2.0, approach_m: float = 0.08,
               arrive_m: float = 0.02, turn_gain: float = 12.0) -> np.ndarray:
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
