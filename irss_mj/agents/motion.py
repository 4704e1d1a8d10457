"""Low-level motion shared by every controller: differential-drive go-to-point and
go-to-pose, and stuck recovery.

The laws are compiled scalar functions (:func:`limit_pair`, :func:`heading_error`,
:func:`drive_toward`, :func:`recover`) that the teams' ticks call robot by robot; the
public helpers :func:`go_to_point` and :func:`go_to_pose` loop over them for arrays of
robots: poses (n, 3) = (x, y, heading), targets (n, 2), wheel commands (n, 2) = rim
speeds (m/s) of the left and right wheels.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from irss_mj._jit import jit
from irss_mj.agents.records import flat, record, record_dtype

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi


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

    def drive(self) -> dict[str, float]:
        """The driving part of a tick's record: wheel limit, half track x
        :data:`TURN_GAIN` (the go-to-point law's wheel difference per rad of error) and
        :data:`SLOW_RADIUS_M`."""
        return {"max_wheel_speed": self.max_wheel_speed,
                "half_track_gain": 0.5 * self.track_width_m * TURN_GAIN,
                "slow_radius_m": SLOW_RADIUS_M}


def target_box(field) -> dict[str, float]:
    """Where a robot's centre can be, :data:`WALL_MARGIN_M` off the walls (lo_x, lo_y,
    hi_x, hi_y in metres)."""
    lo_x = -field.half_length + WALL_MARGIN_M
    lo_y = -field.half_width + WALL_MARGIN_M
    return {"lo_x": lo_x, "lo_y": lo_y, "hi_x": -lo_x, "hi_y": -lo_y}


@jit
def limit_pair(left, right, vmax):
    """Scale both wheels by one factor so neither exceeds ``vmax`` (the path is kept)."""
    peak = max(abs(left), abs(right))
    if peak > vmax:
        k = vmax / peak
        return left * k, right * k
    return left, right


@jit
def heading_error(dx, dy, th):
    """(error, direction) of driving along (dx, dy) with heading ``th``: the error of the
    nearer face (|error| <= pi/2), direction -1 when that face is the back (a MiroSot
    cube has no front in play)."""
    e = (math.atan2(dy, dx) - th + _PI) % _TWO_PI - _PI
    if e > _HALF_PI:
        return e - _PI, -1.0
    if e < -_HALF_PI:
        return e + _PI, -1.0
    return e, 1.0


@jit
def drive_toward(x, y, th, tx, ty, speed, vmax, half_track_gain, slow_radius_m):
    """(left, right) rim speeds driving a robot at (x, y, th) toward (tx, ty), forwards
    or backwards: it turns at the turn gain per rad of heading error and drives at up to
    ``speed`` m/s, slower inside ``slow_radius_m`` and by cos(heading error) so it never
    drives away (``half_track_gain`` = track width / 2 x turn gain)."""
    dx, dy = tx - x, ty - y
    e, sign = heading_error(dx, dy, th)
    near = min(math.hypot(dx, dy) / slow_radius_m, 1.0)
    v = sign * speed * near * max(math.cos(e), 0.0)
    return limit_pair(v - half_track_gain * e, v + half_track_gain * e, vmax)


@jit
def drive_to_face(x, y, th, tx, ty, face, speed, vmax, half_track_gain, slow_radius_m,
                  arrive_m):
    """(left, right): :func:`drive_toward` (tx, ty); within ``arrive_m`` of it, turn in
    place until a face points along ``face`` (rad; a cube has four, so the nearest one
    turns, at most 45 degrees)."""
    if math.hypot(tx - x, ty - y) > arrive_m:
        return drive_toward(x, y, th, tx, ty, speed, vmax, half_track_gain, slow_radius_m)
    e = (face - th + 0.25 * _PI) % _HALF_PI - 0.25 * _PI
    return limit_pair(-half_track_gain * e, half_track_gain * e, vmax)


def go_to_point(pose: np.ndarray, target: np.ndarray, limits: DriveLimits,
                speed: float | np.ndarray = 2.0, turn_gain: float = TURN_GAIN,
                slow_radius_m: float = SLOW_RADIUS_M) -> np.ndarray:
    """Wheel commands (n, 2) that drive each robot toward its target point
    (:func:`drive_toward` robot by robot)."""
    pose = np.atleast_2d(np.asarray(pose, dtype=float))
    target = np.atleast_2d(np.asarray(target, dtype=float))
    speed = np.broadcast_to(np.asarray(speed, dtype=float), (len(pose),))
    vmax, half_track = limits.max_wheel_speed, 0.5 * limits.track_width_m * turn_gain
    out = np.empty((len(pose), 2))
    for i, ((x, y, th), (tx, ty), v) in enumerate(zip(pose.tolist(), target.tolist(),
                                                      speed.tolist(), strict=True)):
        out[i] = drive_toward(x, y, th, tx, ty, v, vmax, half_track, slow_radius_m)
    return out


@dataclasses.dataclass(frozen=True)
class RecoveryConfig:
    """When a robot counts as stuck and how it backs off (seconds, m/s, rad/s).

    Stuck: wheels commanded above ``min_command`` while the body moves slower than
    ``min_speed`` and turns slower than ``min_turn`` for ``patience_s``; it then drives
    straight for ``backoff_s`` at ``backoff_speed`` toward the field centre.
    """

    control_dt: float = 1 / 60
    patience_s: float = 0.5
    backoff_s: float = 0.3
    min_command: float = 0.3
    min_speed: float = 0.03
    min_turn: float = 0.3
    backoff_speed: float = 1.0


#: per robot: time pushing without moving, back-off time left, its direction
RECOVERY_STATE_FIELDS = {"stuck_s": 0.0, "left_s": 0.0, "direction": 0.0}
RECOVERY_STATE = record_dtype(**RECOVERY_STATE_FIELDS)
RECOVERY = record_dtype(recovery=RecoveryConfig())


@jit
def recover(pose, velocity, command, state, r):
    """Overwrite ``command`` (n, 2) of robots that push without moving with a straight
    back-off toward the field centre; ``state`` holds per robot the time pushing without
    moving, the back-off time left and its direction; ``r`` a :class:`RecoveryConfig`
    record."""
    for i in range(command.shape[0]):
        s = state[i]
        left, right = command[i, 0], command[i, 1]
        if s.left_s > 0:
            s.stuck_s = 0.0
        elif ((abs(left) > r.min_command or abs(right) > r.min_command)
              and abs(velocity[i, 2]) < r.min_turn
              and math.hypot(velocity[i, 0], velocity[i, 1]) < r.min_speed):
            s.stuck_s += r.control_dt
            if s.stuck_s >= r.patience_s:
                x, y, th = pose[i, 0], pose[i, 1], pose[i, 2]
                toward_centre = -(x * math.cos(th) + y * math.sin(th))
                s.direction = 1.0 if toward_centre >= 0 else -1.0
                s.left_s = r.backoff_s
                s.stuck_s = 0.0
        else:
            s.stuck_s = 0.0
        if s.left_s > 0:
            command[i, 0] = command[i, 1] = s.direction * r.backoff_speed
            s.left_s = max(s.left_s - r.control_dt, 0.0)


@jit
def _recover_tick(pose, velocity, command, state, params):
    recover(pose, velocity, command, state.view(RECOVERY_STATE),
            params.view(RECOVERY)[0].recovery)


class StuckRecovery:
    """Backs a robot off when it pushes without moving (a cube wedged against a wall
    cannot turn in place). One per team; the state is kept per robot.

    The teams run :func:`recover` inside their compiled ticks on :attr:`state_flat`
    (viewed as :data:`RECOVERY_STATE`) with the :class:`RecoveryConfig` part of their
    record; :meth:`apply` runs it alone.
    """

    def __init__(self, n_robots: int, config: RecoveryConfig | None = None) -> None:
        self.config = config or RecoveryConfig()
        self.params = flat(record(dtype=RECOVERY, recovery=self.config))
        #: per robot (:data:`RECOVERY_STATE_FIELDS`); :attr:`state_flat` is its float view
        self.state = record(n_robots, dtype=RECOVERY_STATE, **RECOVERY_STATE_FIELDS)
        self.state_flat = flat(self.state)

    @property
    def backing_off(self) -> np.ndarray:
        """Which robots are backing off now (n,)."""
        return self.state["left_s"] > 0

    def apply(self, pose: np.ndarray, velocity: np.ndarray, command) -> np.ndarray:
        """The commands to send (n, 2): ``command`` (n, 2) except for robots that are
        backing off."""
        out = np.array(command, dtype=float).reshape(-1, 2)
        _recover_tick(np.ascontiguousarray(pose, dtype=float),
                      np.ascontiguousarray(velocity, dtype=float), out, self.state_flat,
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
    pose = np.atleast_2d(np.asarray(pose, dtype=float))
    target = np.atleast_2d(np.asarray(target, dtype=float))
    speed = np.broadcast_to(np.asarray(speed, dtype=float), (len(pose),))
    vmax, half_track = limits.max_wheel_speed, 0.5 * limits.track_width_m * turn_gain
    out = np.empty((len(pose), 2))
    for i, ((x, y, th), (tx, ty, tth), v) in enumerate(zip(pose.tolist(), target.tolist(),
                                                          speed.tolist(), strict=True)):
        dist = math.hypot(tx - x, ty - y)
        if dist < arrive_m:
            e, _ = heading_error(math.cos(tth), math.sin(tth), th)
            out[i] = limit_pair(-half_track * e, half_track * e, vmax)
        else:
            lead = min(dist - arrive_m, approach_m)
            out[i] = drive_toward(x, y, th, tx - lead * math.cos(tth), ty - lead * math.sin(tth),
                                  v, vmax, half_track, SLOW_RADIUS_M)
    return out
