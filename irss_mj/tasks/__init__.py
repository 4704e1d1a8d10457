"""dm_control tasks of irss-mj: ``load(name, **kwargs)`` like ``dm_control.suite.load``.

>>> from irss_mj import tasks
>>> env = tasks.load("match", random=0)
>>> timestep = env.reset()
>>> timestep.observation["robot_pose"].shape
(6, 3)

Each task module keeps its factories in a ``SUITE`` (``dm_control.utils.containers.
TaggedTasks``, as a suite domain does): :mod:`irss_mj.tasks.soccer` the games (tag
``game``: ``match``, ``match_2v2``), :mod:`irss_mj.tasks.cases` the regulated trials of the
paper's section 4.1 (tag ``trial``: ``case1``, ``case2``). Importing this package imports
neither; :func:`load` imports the one module a task needs.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from dm_control.rl import control

#: Task name -> the module of this package whose ``SUITE`` holds its factory
#: (tests/test_tasks.py checks it against the modules' ``SUITE``s).
_MODULES: dict[str, str] = {"match": "soccer", "match_2v2": "soccer",
                            "case1": "cases", "case2": "cases"}

#: The names ``load`` accepts.
TASKS: tuple[str, ...] = tuple(_MODULES)


def load(name: str, **kwargs) -> control.Environment:
    """The environment of task ``name`` (see :data:`TASKS`); kwargs go to its factory."""
    try:
        module = _MODULES[name]
    except KeyError:
        raise ValueError(f"unknown task {name!r}; known tasks: {', '.join(TASKS)}") from None
    return importlib.import_module(f"{__name__}.{module}").SUITE[name](**kwargs)


__all__ = ["TASKS", "load"]
