"""Controllers: low-level motion, the team view, and teams by name.

``make_team(name, limits)`` builds a team controller (see :mod:`irss_mj.match` for the
controller protocol); ``TEAM_NAMES`` lists the names. Modules that add teams call
``register_team``.
"""

from __future__ import annotations

from collections.abc import Callable

from irss_mj.agents.motion import DriveLimits
from irss_mj.agents.observation import TeamObservation, team_view
from irss_mj.agents.scripted import ScriptedTeam

_TEAMS: dict[str, Callable[..., object]] = {}


def register_team(name: str, factory: Callable[..., object]) -> None:
    """Make ``make_team(name, ...)`` call ``factory(limits=..., **kwargs)``."""
    _TEAMS[name] = factory


def team_names() -> tuple[str, ...]:
    return tuple(_TEAMS)


def make_team(name: str, limits: DriveLimits | None = None, **kwargs) -> object:
    """A team controller by name; ``ValueError`` naming the known teams otherwise."""
    try:
        factory = _TEAMS[name]
    except KeyError:
        raise ValueError(f"unknown team {name!r}; known teams: {', '.join(_TEAMS)}") from None
    return factory(limits=limits or DriveLimits(), **kwargs)


register_team("scripted", ScriptedTeam)

__all__ = ["DriveLimits", "ScriptedTeam", "TeamObservation", "make_team", "register_team",
           "team_names", "team_view"]
