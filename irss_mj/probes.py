"""Physical probes: small controlled experiments that measure what the model does.

Each probe sets up a 1 vs 1 scene (the second robot parked in a corner), runs MuJoCo
directly and returns the measured figure next to the value predicted from the model's own
parameters. The tests assert on them (tests/test_physics.py) and
``benchmarks/physics.py`` prints them.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

G = 9.81  #: m/s^2, MuJoCo's default gravity


@dataclasses.dataclass(frozen=True)
class Probe:
    name: str
    measured: float
    predicted: float
    unit: str

    @property
    def relative_error(self) -> float:
        return (self.measured - self.predicted) / self.predicted


def probe_physics(overrides: dict | None = None):
    """A fresh 1 vs 1 physics at rest: ally robot at the west end, opponent parked."""
    from irss_mj import tasks

    env = tasks.load("match", n_ally=1, n_opponent=1, random=0, overrides=overrides)
    env.reset()
    p = env.physics
    p.set_robot_poses([[-0.6, 0.45, 0.0], [0.6, -0.5, np.pi]])
    p.set_ball([0.5, 0.5])
    p.data.ctrl[:] = 0.0
    p.forward()
    return p


def _run(p, seconds: float) -> None:
    mujoco.mj_step(p.model.ptr, p.data.ptr, int(round(seconds / p.timestep())))


def top_speed(p) -> Probe:
    """Full forward command from rest along the field; the peak speed in 0.6 s."""
    vmax = p.robot_geometry.max_wheel_speed
    p.set_robot_poses([[-0.65, 0.0, 0.0], [0.6, -0.5, np.pi]])
    p.set_ball([0.0, 0.55])
    p.set_wheel_commands([[vmax, vmax], [0, 0]])
    speeds = []
    for _ in range(60):
        _run(p, 0.01)
        speeds.append(p.robot_velocity()[0, 0])
    return Probe("top speed", float(max(speeds)), vmax, "m/s")


def spin_rate(p, rim_speed: float = 1.0) -> Probe:
    """Wheels at -v and +v: the turn rate against 2 v / track width."""
    p.set_robot_poses([[-0.3, 0.0, 0.0], [0.6, -0.5, np.pi]])
    p.set_wheel_commands([[-rim_speed, rim_speed], [0, 0]])
    _run(p, 0.5)
    rates = []
    for _ in range(20):
        _run(p, 0.01)
        rates.append(p.robot_velocity()[0, 2])
    predicted = 2 * rim_speed / p.robot_geometry.track_width_m
    return Probe("spin rate", float(np.median(rates)), predicted, "rad/s")


def rolling_deceleration(p, speed: float = 1.0) -> Probe:
    """A ball rolled along the field: the fitted deceleration against (5/7) g mu_roll / r."""
    p.set_robot_poses([[-0.6, -0.55, 0.0], [0.6, -0.55, np.pi]])
    p.set_ball([-0.7, 0.3], velocity=[speed, 0.0])
    p.forward()
    t, v = [], []
    for _ in range(60):
        _run(p, 1 / 60)
        t.append(p.data.time)
        v.append(p.ball_velocity()[0])
    slope = np.polyfit(t[6:], v[6:], 1)[0]
    mu_roll = float(p.model.pair("ball_floor").friction[3])
    r = float(p.model.geom("ball").size[0])
    return Probe(f"rolling deceleration at {speed:g} m/s", float(-slope), 5 / 7 * G * mu_roll / r,
                 "m/s^2")


def _touching(p, geom1: int, geom2: int) -> bool:
    d = p.data.ptr
    g = d.contact.geom[: d.ncon]
    return bool(np.any(((g[:, 0] == geom1) & (g[:, 1] == geom2)) |
                       ((g[:, 0] == geom2) & (g[:, 1] == geom1))))


def wall_restitution(p, speed: float = 1.0) -> Probe:
    """A ball rolled straight at a side wall: normal speed just after the ball-wall contact
    ends over the speed just before it starts (the contact's own restitution; the floor's
    friction on the spinning ball acts only during the ~10 ms of contact)."""
    from irss_mj.field import FIELD

    ball, wall = p.model.geom("ball").id, p.model.geom("wall_left").id
    p.set_robot_poses([[-0.6, -0.55, 0.0], [0.6, -0.55, np.pi]])
    p.set_ball([0.0, 0.55], velocity=[0.0, speed])
    p.forward()
    v_in = v_out = None
    for _ in range(int(1.0 / speed / p.timestep())):  # long enough to reach the wall
        before = p.ball_velocity()[1]
        _run(p, p.timestep())
        touching = _touching(p, ball, wall)
        if touching and v_in is None:
            v_in = before
        elif v_in is not None and not touching:
            v_out = -p.ball_velocity()[1]
            break
    if v_in is None or v_out is None:
        raise RuntimeError("the ball did not bounce off the wall")
    return Probe(f"wall restitution at {speed:g} m/s", float(v_out / v_in),
                 FIELD.wall_restitution, "")


def all_probes(overrides: dict | None = None) -> list[Probe]:
    out = [top_speed(probe_physics(overrides)), spin_rate(probe_physics(overrides))]
    out += [rolling_deceleration(probe_physics(overrides), s) for s in (0.5, 1.0, 1.5)]
    out += [wall_restitution(probe_physics(overrides), s) for s in (0.5, 1.0, 2.0)]
    return out
