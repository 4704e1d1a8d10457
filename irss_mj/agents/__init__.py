"""Controllers: low-level motion, skills, the paper's rule trees, Table 1 actions, Table 2
states, Q-learning by eq. (1), ground-frame teleoperation, the simulated human operator and
pre-programmed opponents; and teams by name.

``make_team(name, limits)`` builds a team controller (see :mod:`irss_mj.match` for the
controller protocol); ``team_names()`` lists the names. Modules that add teams call
``register_team``. Registered: ``learning`` (operator + Q-learning attacker and defender),
``baseline`` (the same with uniform random actions), ``scripted`` and the opponent
variants ``opponent_balanced``, ``opponent_defensive``, ``opponent_aggressive``.
"""

from __future__ import annotations

from collections.abc import Callable

from irss_mj.agents.actions import ActionConfig
from irss_mj.agents.cooperative import CooperativeTeam, RuleConfig, baseline_team, learning_team
from irss_mj.agents.motion import DriveLimits, go_to_point, go_to_pose
from irss_mj.agents.observation import TeamObservation, team_view
from irss_mj.agents.operator import OperatorStyle, SimulatedOperator
from irss_mj.agents.opponent import OPPONENT_STYLES, OpponentStyle, OpponentTeam, opponent_factory
from irss_mj.agents.qlearning import (
    ACTIONS,
    LearningConfig,
    QTable,
    QTableFormatError,
    boltzmann_probabilities,
    load_qtables,
    save_qtables,
)
from irss_mj.agents.scripted import ScriptedTeam
from irss_mj.agents.state import STATE_VARIABLES, StateConfig, state_labels, state_space_size
from irss_mj.agents.teleop import JoystickCommand, teleop_to_wheels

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
register_team("learning", learning_team)
register_team("baseline", baseline_team)
for _name in OPPONENT_STYLES:
    register_team(_name, opponent_factory(_name))

#: Names of the opponent variants (pre-programmed, no learning).
OPPONENT_NAMES: tuple[str, ...] = ("scripted", *OPPONENT_STYLES)

__all__ = ["ACTIONS", "ActionConfig", "CooperativeTeam", "DriveLimits", "JoystickCommand",
           "LearningConfig", "OPPONENT_NAMES", "OPPONENT_STYLES", "OperatorStyle",
           "OpponentStyle", "OpponentTeam", "QTable", "QTableFormatError", "RuleConfig",
           "STATE_VARIABLES", "ScriptedTeam", "SimulatedOperator", "StateConfig",
           "TeamObservation", "baseline_team", "boltzmann_probabilities", "go_to_point",
           "go_to_pose", "learning_team", "load_qtables", "make_team", "register_team",
           "save_qtables", "state_labels", "state_space_size", "team_names", "team_view",
           "teleop_to_wheels"]
