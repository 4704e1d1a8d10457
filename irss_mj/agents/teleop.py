"""Teleoperation with respect to ground-based coordinates (paper section 2).

The joystick gives a velocity in *field* coordinates, (vx, vy) in m/s, and a kick button;
the host turns it into wheel commands through the robot's sensed pose, so pushing the
stick "up" moves the robot up the field whatever its heading. A MiroSot cube has no
preferred face, so the robot drives forwards or backwards, whichever needs less turning,
and turns toward the commanded direction while it moves (slower when badly aligned).
Kick: a dash at full rim speed in the commanded direction while the button is held (the
robots have no kicker; they strike the ball with their face).

:func:`teleop_to_wheels` is vectorised over robots: poses (n, 3), commands (n, 2), kick
(n,); :func:`stick_wheels` is the same mapping for one robot, compiled (the simulated
operator's per-tick path).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from irss_mj.agents._kernel import stick_to_wheels
from irss_mj.agents.motion import TURN_GAIN, DriveLimits, unicycle_to_wheels, wrap_angle

#: a stick deflection below this (m/s) stops the robot
DEAD_ZONE = 0.02


@dataclasses.dataclass(frozen=True)
class JoystickCommand:
    """One operator input: field-frame velocity (m/s) and the kick button."""

    vx: float = 0.0
    vy: float = 0.0
    kick: bool = False


def teleop_to_wheels(pose: np.ndarray, velocity: np.ndarray, limits: DriveLimits,
                     kick: np.ndarray | bool = False, turn_gain: float = TURN_GAIN,
                     dead_zone: float = DEAD_ZONE) -> np.ndarray:
    """Wheel rim speeds (n, 2) that move each robot along a field-frame velocity (n, 2).

    A stick inside ``dead_zone`` m/s stops the robot; the speed is capped by the wheels.
    """
    pose = np.atleast_2d(np.asarray(pose, dtype=float))
    velocity = np.atleast_2d(np.asarray(velocity, dtype=float))
    speed = np.hypot(velocity[:, 0], velocity[:, 1])
    speed = np.where(np.asarray(kick, dtype=bool), limits.max_wheel_speed,
                     np.minimum(speed, limits.max_wheel_speed))
    error = wrap_angle(np.arctan2(velocity[:, 1], velocity[:, 0]) - pose[:, 2])
    back = np.abs(error) > np.pi / 2
    error = np.where(back, wrap_angle(error - np.pi), error)
    v = np.where(back, -1.0, 1.0) * speed * np.maximum(np.cos(error), 0.0) ** 2
    active = speed > dead_zone
    return unicycle_to_wheels(np.where(active, v, 0.0),
                              np.where(active, turn_gain * error, 0.0), limits)


def stick_toward(pose: np.ndarray, target: np.ndarray, speed: np.ndarray | float,
                 slow_radius_m: float = 0.12) -> np.ndarray:
    """The field-frame stick deflection (n, 2) a person would give to reach ``target``:
    toward it at ``speed`` m/s, easing off inside ``slow_radius_m``."""
    delta = np.atleast_2d(target) - np.atleast_2d(pose)[:, :2]
    dist = np.hypot(delta[:, 0], delta[:, 1])
    gain = np.asarray(speed) * np.clip(dist / slow_radius_m, 0.0, 1.0) / np.maximum(dist, 1e-9)
    return delta * gain[:, None]


def stick_wheels(pose: tuple[float, float, float], vx: float, vy: float, limits: DriveLimits,
                 kick: bool = False, turn_gain: float = TURN_GAIN,
                 dead_zone: float = DEAD_ZONE) -> tuple[float, float]:
    """:func:`teleop_to_wheels` for one robot: (left, right) rim speeds (the compiled law
    of the operator's tick, :func:`irss_mj.agents._kernel.stick_to_wheels`)."""
    return stick_to_wheels(float(pose[2]), float(vx), float(vy), bool(kick),
                        limits.max_wheel_speed, 0.5 * limits.track_width_m * turn_gain,
                        dead_zone)
