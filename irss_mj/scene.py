"""Assemble the field, the robots of both teams and the ball into one ``MjSpec``.

Robots are attached with ``MjSpec.attach`` under the prefixes ``ally0/``, ``ally1/``, ...,
``opponent0/``, ...; ally robots come first in every per-robot array of the package.
Parameter overrides (see :mod:`irss_mj.params`) are applied to the spec before compiling.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

import mujoco
import numpy as np

from irss_mj.field import TEAMS, Team, kickoff_positions
from irss_mj.params import apply_overrides

#: The MJCF files: models/ at the top of the repository, reached from the package through
#: the link irss_mj/models (a wheel carries the files themselves, as package data).
MODELS_DIR = Path(__file__).resolve().parent / "models"
FIELD_XML = MODELS_DIR / "field.xml"
ROBOT_XML = MODELS_DIR / "robot.xml"

MAX_ROBOTS_PER_TEAM = 3

#: Team patch colours (MiroSot: one team blue, the other yellow).
TEAM_COLOURS: dict[Team, tuple[float, float, float, float]] = {
    "ally": (0.10, 0.30, 0.95, 1.0),
    "opponent": (0.95, 0.85, 0.10, 1.0),
}
#: Robot identification patches, one colour per robot index.
ID_COLOURS = ((0.1, 0.85, 0.2, 1.0), (0.9, 0.2, 0.8, 1.0), (0.2, 0.85, 0.85, 1.0))


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """What the scene holds: robots per team, parameter overrides and, where given, a
    physics timestep replacing models/field.xml's (for measurements across timesteps)."""

    n_ally: int = 3
    n_opponent: int = 3
    overrides: Mapping[str, float] = dataclasses.field(default_factory=dict)
    timestep_s: float | None = None

    def __post_init__(self) -> None:
        for name, n in (("n_ally", self.n_ally), ("n_opponent", self.n_opponent)):
            if isinstance(n, bool) or not isinstance(n, int | np.integer):
                raise ValueError(f"{name} must be an integer, got {n!r}")
            if not 1 <= n <= MAX_ROBOTS_PER_TEAM:
                raise ValueError(f"{name} must be 1 to {MAX_ROBOTS_PER_TEAM}, got {n}")
        if self.timestep_s is not None and not (np.isfinite(self.timestep_s)
                                                and self.timestep_s > 0):
            raise ValueError(f"timestep_s must be a positive number, got {self.timestep_s!r}")

    def robot_names(self) -> list[str]:
        """Robot prefixes without the slash, ally robots first: ally0, ..., opponent0, ..."""
        return robot_names(self.n_ally, self.n_opponent)


def robot_names(n_ally: int, n_opponent: int) -> list[str]:
    return [f"ally{i}" for i in range(n_ally)] + [f"opponent{i}" for i in range(n_opponent)]


def build_spec(config: SceneConfig | None = None) -> mujoco.MjSpec:
    """The scene as an ``MjSpec``: field, ball, robots at their kickoff spots, overrides."""
    config = config or SceneConfig()
    spec = mujoco.MjSpec.from_file(str(FIELD_XML))
    ball_robot = spec.find_default("ball_robot")
    start = kickoff_positions(max(config.n_ally, config.n_opponent), "ally")
    counts = {"ally": config.n_ally, "opponent": config.n_opponent}
    for team in TEAMS:
        for i in range(counts[team]):
            prefix = f"{team}{i}/"
            robot = mujoco.MjSpec.from_file(str(ROBOT_XML))  # a fresh child per attach
            robot.geom("team_patch").rgba = TEAM_COLOURS[team]
            robot.geom("id_patch").rgba = ID_COLOURS[i]
            x, y, heading = start[team][i]
            frame = spec.worldbody.add_frame(
                pos=[x, y, 0.0], quat=[np.cos(heading / 2), 0, 0, np.sin(heading / 2)])
            spec.attach(robot, prefix=prefix, frame=frame)
            spec.add_pair(default=ball_robot, name=f"ball_robot_{team}{i}",
                          geomname1="ball", geomname2=f"{prefix}chassis")
    apply_overrides(spec, config.overrides)
    if config.timestep_s is not None:
        spec.option.timestep = config.timestep_s
    return spec


def build_model(config: SceneConfig | None = None) -> mujoco.MjModel:
    """The compiled scene."""
    return build_spec(config).compile()
