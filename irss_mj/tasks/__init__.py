"""dm_control tasks of irss-mj: ``load(name, **kwargs)`` like ``dm_control.suite.load``.

>>> from irss_mj import tasks
>>> env = tasks.load("match", random=0)
>>> timestep = env.reset()
>>> timestep.observation["robot_pose"].shape
(6, 3)
"""

from __future__ import annotations

from collections.abc import Callable

from dm_control.rl import control

from irss_mj.tasks import soccer
from irss_mj.tasks.soccer import CONTROL_TIMESTEP_S, Physics, RobotGeometry, Soccer

#: Task name -> factory returning a ``dm_control.rl.control.Environment``.
_FACTORIES: dict[str, Callable[..., control.Environment]] = {
    "match": soccer.match,
    "match_2v2": soccer.match_2v2,
}

#: The names ``load`` accepts.
TASKS: tuple[str, ...] = tuple(_FACTORIES)


def load(name: str, **kwargs) -> control.Environment:
    """The environment of task ``name`` (see :data:`TASKS`); kwargs go to its factory."""
    try:
        factory = _FACTORIES[name]
    except KeyError:
        raise ValueError(f"unknown task {name!r}; known tasks: {', '.join(TASKS)}") from None
    return factory(**kwargs)


def register(name: str, factory: Callable[..., control.Environment]) -> None:
    """Add a task (used by the experiments' regulated situations)."""
    global TASKS
    _FACTORIES[name] = factory
    TASKS = tuple(_FACTORIES)


__all__ = ["CONTROL_TIMESTEP_S", "Physics", "RobotGeometry", "Soccer", "TASKS", "load",
           "register"]
from irss_mj.tasks import cases  # noqa: E402, F401  (registers case1, case2)
