"""Named physical parameters of the scene: one registry for overrides and for sysid.

Each :class:`Parameter` knows how to read and write its value on an assembled
``mujoco.MjSpec``; its nominal value is whatever ``models/*.xml`` says (read back, never
repeated here), and ``min``/``max`` bound what an override may ask for. A parameter
applies to every instance it names (``wheel.kv`` sets both wheel motors of every robot).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Iterable, Mapping

import mujoco
import numpy as np


class ParameterError(ValueError):
    """An unknown parameter name or an out-of-range value."""


@dataclasses.dataclass(frozen=True)
class Parameter:
    name: str
    unit: str
    group: str  #: "wheels" or "ball"
    min: float
    max: float
    doc: str
    get: Callable[[mujoco.MjSpec], float] = dataclasses.field(repr=False)
    set: Callable[[mujoco.MjSpec, float], None] = dataclasses.field(repr=False)

    def check(self, value: float) -> float:
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"parameter {self.name!r}: {value!r} is not a number") from None
        if not np.isfinite(v) or not (self.min <= v <= self.max):
            raise ParameterError(
                f"parameter {self.name!r}: {v:g} {self.unit} is outside "
                f"[{self.min:g}, {self.max:g}]")
        return v


# ---- accessors on an assembled spec ---------------------------------------------------------

def _actuators(spec: mujoco.MjSpec) -> list:
    acts = [a for a in spec.actuators if a.name.split("/")[-1] in ("wheel_left", "wheel_right")]
    if not acts:
        raise ParameterError("the scene has no robots, so it has no wheel parameters")
    return acts


def _wheel_joints(spec: mujoco.MjSpec) -> list:
    return [j for j in spec.joints if j.name.split("/")[-1] in ("wheel_left", "wheel_right")]


def _wheel_geoms(spec: mujoco.MjSpec) -> list:
    return [g for g in spec.geoms if g.name.split("/")[-1] in ("wheel_left", "wheel_right")]


def _chassis_bodies(spec: mujoco.MjSpec) -> list:
    return [b for b in spec.bodies if b.name.split("/")[-1] == "chassis"]


def _pairs(spec: mujoco.MjSpec, cls: str) -> list:
    """Contact pairs of default class ``cls`` (models/field.xml: ball_floor, ball_wall, ...)."""
    return [p for p in spec.pairs if p.classname.name == cls]


def _set_kv(spec: mujoco.MjSpec, v: float) -> None:
    for a in _actuators(spec):
        a.gainprm[0] = v
        a.biasprm[2] = -v


def _set_tau(spec: mujoco.MjSpec, v: float) -> None:
    for a in _actuators(spec):
        if a.dyntype != mujoco.mjtDyn.mjDYN_FILTEREXACT:
            raise ParameterError("parameter 'wheel.tau': the wheel motors have no command filter")
        a.dynprm[0] = v


def _set_force(spec: mujoco.MjSpec, v: float) -> None:
    for a in _actuators(spec):
        a.forcerange = [-v, v]


def _set_speed(spec: mujoco.MjSpec, v: float) -> None:
    for a in _actuators(spec):
        a.ctrlrange = [-v, v]


def _set_joint(attr: str) -> Callable[[mujoco.MjSpec, float], None]:
    def set_(spec: mujoco.MjSpec, v: float) -> None:
        for j in _wheel_joints(spec):
            current = getattr(j, attr)
            if np.ndim(current):  # joint damping is an array in MuJoCo 4 (linear term first)
                current[0] = v
            else:
                setattr(j, attr, v)
    return set_


def _set_wheel_friction(spec: mujoco.MjSpec, v: float) -> None:
    for g in _wheel_geoms(spec):
        g.friction[0] = v


def _robot_mass(spec: mujoco.MjSpec) -> float:
    chassis = _chassis_bodies(spec)[0]
    wheels = [g for g in _wheel_geoms(spec) if g.name.startswith(chassis.name[:-len("chassis")])]
    return float(chassis.mass + sum(g.mass for g in wheels))


def _set_robot_mass(spec: mujoco.MjSpec, v: float) -> None:
    for chassis in _chassis_bodies(spec):
        prefix = chassis.name[: -len("chassis")]
        wheels = sum(g.mass for g in _wheel_geoms(spec) if g.name.startswith(prefix))
        body_mass = v - wheels
        if body_mass <= 0:
            raise ParameterError(f"parameter 'robot.mass': {v:g} kg is less than the wheels")
        scale = body_mass / chassis.mass  # a uniform scale keeps the inertia consistent
        chassis.mass = body_mass
        chassis.inertia = np.asarray(chassis.inertia) * scale


def _pair_get(prefix: str, attr: str, index: int, sign: float = 1.0):
    def get(spec: mujoco.MjSpec) -> float:
        pairs = _pairs(spec, prefix)
        if not pairs:
            raise ParameterError(f"the scene has no contact pair of class {prefix!r}")
        return sign * float(getattr(pairs[0], attr)[index])
    return get


def _pair_set(prefix: str, attr: str, indices: Iterable[int], sign: float = 1.0):
    indices = tuple(indices)

    def set_(spec: mujoco.MjSpec, v: float) -> None:
        for p in _pairs(spec, prefix):
            arr = getattr(p, attr)
            for i in indices:
                arr[i] = sign * v
    return set_


def _ball_mass_set(spec: mujoco.MjSpec, v: float) -> None:
    spec.geom("ball").mass = v


def _ball_radius_set(spec: mujoco.MjSpec, v: float) -> None:
    spec.geom("ball").size[0] = v


@functools.cache
def registry() -> dict[str, Parameter]:
    """All identifiable parameters by name."""
    P = Parameter
    params = [
        P("wheel.kv", "N s/m", "wheels", 0.1, 500.0,
          "velocity-servo gain of each wheel motor (rim force per rim-speed error)",
          lambda s: float(_actuators(s)[0].gainprm[0]), _set_kv),
        P("wheel.tau", "s", "wheels", 1e-4, 0.2,
          "time constant of the first-order filter between command and servo (actuator lag)",
          lambda s: float(_actuators(s)[0].dynprm[0]), _set_tau),
        P("wheel.force_limit", "N", "wheels", 0.05, 20.0,
          "largest rim force of one wheel motor",
          lambda s: float(_actuators(s)[0].forcerange[1]), _set_force),
        P("wheel.speed_limit", "m/s", "wheels", 0.1, 6.0,
          "largest commanded rim speed (the top speed)",
          lambda s: float(_actuators(s)[0].ctrlrange[1]), _set_speed),
        P("wheel.damping", "N m s/rad", "wheels", 0.0, 1e-2,
          "viscous loss in each wheel's gearbox",
          lambda s: float(_wheel_joints(s)[0].damping[0]), _set_joint("damping")),
        P("wheel.armature", "kg m^2", "wheels", 0.0, 1e-3,
          "rotor inertia reflected to each wheel",
          lambda s: float(_wheel_joints(s)[0].armature), _set_joint("armature")),
        P("wheel.friction", "", "wheels", 0.05, 3.0,
          "sliding friction of tyre on floor (the wheel's priority makes it the contact's)",
          lambda s: float(_wheel_geoms(s)[0].friction[0]), _set_wheel_friction),
        P("robot.mass", "kg", "wheels", 0.1, 2.0,
          "total mass of one robot, wheels included",
          _robot_mass, _set_robot_mass),
        P("ball.mass", "kg", "ball", 0.005, 0.5, "mass of the ball",
          lambda s: float(s.geom("ball").mass), _ball_mass_set),
        P("ball.radius", "m", "ball", 0.01, 0.05, "radius of the ball",
          lambda s: float(s.geom("ball").size[0]), _ball_radius_set),
        P("ball.rolling_friction", "m", "ball", 0.0, 0.02,
          "rolling friction of ball on floor; deceleration (5/7) g mu_roll / r",
          _pair_get("ball_floor", "friction", 3), _pair_set("ball_floor", "friction", (3, 4))),
        P("ball.sliding_friction", "", "ball", 0.01, 2.0,
          "sliding friction of ball on floor (acts only while the ball slips)",
          _pair_get("ball_floor", "friction", 0), _pair_set("ball_floor", "friction", (0, 1))),
        P("ball.wall_stiffness", "1/s^2", "ball", 1e3, 1e7,
          "ball-wall contact stiffness (direct solref)",
          _pair_get("ball_wall", "solref", 0, -1.0),
          _pair_set("ball_wall", "solref", (0,), -1.0)),
        P("ball.wall_damping", "1/s", "ball", 0.0, 5e3,
          "ball-wall contact damping (sets the restitution at fixed stiffness)",
          _pair_get("ball_wall", "solref", 1, -1.0),
          _pair_set("ball_wall", "solref", (1,), -1.0)),
        P("ball.robot_stiffness", "1/s^2", "ball", 1e3, 1e7,
          "ball-robot contact stiffness (direct solref)",
          _pair_get("ball_robot", "solref", 0, -1.0),
          _pair_set("ball_robot", "solref", (0,), -1.0)),
        P("ball.robot_damping", "1/s", "ball", 0.0, 5e3,
          "ball-robot contact damping (sets the restitution at fixed stiffness)",
          _pair_get("ball_robot", "solref", 1, -1.0),
          _pair_set("ball_robot", "solref", (1,), -1.0)),
    ]
    return {p.name: p for p in params}


#: The parameters system identification fits (``python -m sysid params``), by group. The
#: others (limits, ball size and mass, contact stiffness) are measured directly or fixed:
#: stiffness shows only in contact duration, so restitution is fitted as damping at fixed
#: stiffness (docs/sysid.md).
SYSID_PARAMETERS: dict[str, tuple[str, ...]] = {
    "wheels": ("wheel.kv", "wheel.tau", "wheel.damping", "wheel.armature", "wheel.friction",
               "robot.mass"),
    "ball": ("ball.rolling_friction", "ball.sliding_friction", "ball.wall_damping",
             "ball.robot_damping"),
}


def sysid_parameters(group: str | None = None) -> list[Parameter]:
    """The identifiable parameters of one group (``"wheels"`` or ``"ball"``), or of both."""
    if group is not None and group not in SYSID_PARAMETERS:
        raise ParameterError(f"unknown group {group!r}; known: {', '.join(SYSID_PARAMETERS)}")
    groups = [group] if group else list(SYSID_PARAMETERS)
    return [registry()[n] for g in groups for n in SYSID_PARAMETERS[g]]


def get_parameter(name: str) -> Parameter:
    try:
        return registry()[name]
    except KeyError:
        known = ", ".join(sorted(registry()))
        raise ParameterError(f"unknown parameter {name!r}; known: {known}") from None


def apply_overrides(spec: mujoco.MjSpec, overrides: Mapping[str, float] | None) -> None:
    """Check every override first, then write them all onto ``spec``."""
    if not overrides:
        return
    checked = [(get_parameter(name), get_parameter(name).check(v)) for name, v in overrides.items()]
    for param, value in checked:
        param.set(spec, value)


def read_parameters(spec: mujoco.MjSpec) -> dict[str, float]:
    """Current value of every parameter on an assembled spec."""
    return {name: p.get(spec) for name, p in registry().items()}
