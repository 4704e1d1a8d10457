"""Teleoperation with respect to ground-based coordinates (paper section 2).

The joystick gives a velocity in *field* coordinates, (vx, vy) in m/s, and a kick button;
the host turns it into wheel commands through the robot's sensed pose, so pushing the
stick "up" moves the robot up the field whatever its heading. A MiroSot cube has no
preferred face, so the robot drives forwards or backwards, whichever needs less turning,
and turns toward the commanded direction while it moves (slower when badly aligned).
Kick: a dash at full rim speed in the commanded direction while the button is held (the
robots have no kicker; they strike the ball with their face).

:func:`stick_to_wheels` is the law for one robot, compiled (the simulated operator's
tick calls it); :func:`teleop_to_wheels` loops over it for arrays of robots.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from irss_mj._jit import jit
from irss_mj.agents.motion import TURN_GAIN, DriveLimits, heading_error, limit_pair

#: a stick deflection below this (m/s) stops the robot
DEAD_ZONE = 0.02


@dataclasses.dataclass(frozen=True)
class JoystickCommand:
    """One operator input: field-frame velocity (m/s) and the kick button."""

    vx: float = 0.0
    vy: float = 0.0
    kick: bool = False


@jit
def stick_to_wheels(th, vx, vy, kick, vmax, half_track_gain, dead_zone):
    """(left, right) rim speeds for a field-frame stick (vx, vy) on a robot heading
    ``th``: a stick inside ``dead_zone`` m/s stops the robot, the speed is capped by the
    wheels (full speed while ``kick`` is held), the forward part falls as cos^2 of the
    heading error (``half_track_gain`` = track width / 2 x turn gain)."""
    speed = vmax if kick else min(math.hypot(vx, vy), vmax)
    if speed <= dead_zone:
        return 0.0, 0.0
    e, sign = heading_error(vx, vy, th)
    v = sign * speed * max(math.cos(e), 0.0) ** 2
    return limit_pair(v - half_track_gain * e, v + half_track_gain * e, vmax)


def teleop_to_wheels(pose: np.ndarray, velocity: np.ndarray, limits: DriveLimits,
                     kick: np.ndarray | bool = False, turn_gain: float = TURN_GAIN,
                     dead_zone: float = DEAD_ZONE) -> np.ndarray:
    """Wheel rim speeds (n, 2) that move each robot along a field-frame velocity (n, 2)
    (:func:`stick_to_wheels` robot by robot)."""
    pose = np.atleast_2d(np.asarray(pose, dtype=float))
    velocity = np.atleast_2d(np.asarray(velocity, dtype=float))
    kick = np.broadcast_to(np.asarray(kick, dtype=bool), (len(pose),))
    vmax, half_track = limits.max_wheel_speed, 0.5 * limits.track_width_m * turn_gain
    out = np.empty((len(pose), 2))
    for i, (p, (vx, vy), k) in enumerate(zip(pose.tolist(), velocity.tolist(), kick.tolist(),
                                             strict=True)):
        out[i] = stick_to_wheels(p[2], vx, vy, k, vmax, half_track, dead_zone)
    return out
