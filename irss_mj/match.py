"""The game loop: teams of controllers against a task, written once for every front end.

A controller drives the robots of one team. It is any object with

* ``reset(n_robots, seed)``, called at the start of every game, and
* ``act(observation: TeamObservation) -> np.ndarray`` of shape ``(n_robots, 2)``: wheel
  rim speeds (m/s) for its robots, seeing the game from its own side
  (:func:`irss_mj.agents.observation.team_view`).

An optional ``observe(observation, reward)`` is called after every step with the team's
reward (+1 for a goal scored, -1 for one conceded), and an optional ``end_game(stats)``
at the end of the game; learning controllers use these.

:class:`Game` is that loop. ``irss-mj match``, the sweeps and experiments
(:func:`play_match`), the video (:mod:`irss_mj.render`: a frame before each step), the
viewer (:mod:`irss_mj.play`), the Gymnasium and PettingZoo views (:mod:`irss_mj.envs`:
learners' actions replace some robots' commands) and the benchmark
(:mod:`irss_mj.bench`: it times ``act`` and ``observe``) all drive it.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

import numpy as np

from irss_mj.agents.observation import TeamObservation, team_views

if TYPE_CHECKING:
    from dm_control.rl import control
    from dm_env import TimeStep

TEAMS = ("ally", "opponent")


class Controller(Protocol):
    def reset(self, n_robots: int, seed: int | None = None) -> None: ...

    def act(self, observation: TeamObservation) -> np.ndarray: ...


@dataclasses.dataclass
class MatchResult:
    """Outcome of one game."""

    score: dict[str, int]
    stats: dict
    sim_seconds: float
    wall_seconds: float
    steps: int

    def as_dict(self) -> dict:
        d = {"score": dict(self.score), "sim_seconds": self.sim_seconds,
             "wall_seconds": self.wall_seconds, "steps": self.steps,
             "realtime_factor": self.sim_seconds / max(self.wall_seconds, 1e-9)}
        d.update({k: v for k, v in self.stats.items() if k != "goals"})
        return d


class Game:
    """Two team controllers playing a task's environment: reset, act, step, observe, end.

    ``reset()`` starts a game: the ally controller is reset with ``seed``, the opponent
    with ``seed + 1``, then the environment. ``step()`` asks both teams for their wheel
    commands (:meth:`act`), steps the environment and hands each team its view of the new
    observation and its reward (:meth:`observe`); ``step(action)`` steps with a given
    ``(n_robots, 2)`` command instead (the Gymnasium view puts learners' actions in).
    :meth:`play` steps to the end of the game, calling ``before_step(game)`` before each
    step; :meth:`finish` ends it (``end_game``) and returns its statistics.

    What a team observes after a step is what it acts on in the next (:attr:`views`).
    """

    def __init__(self, env: control.Environment, ally: Controller, opponent: Controller,
                 seed: int | None = None) -> None:
        self.env, self.task = env, env.task
        self.ally, self.opponent = ally, opponent
        self.seed = seed
        self.n_ally, self.n_opponent = self.task.scene.n_ally, self.task.scene.n_opponent
        self.action = np.zeros((self.n_ally + self.n_opponent, 2))
        #: each team's rows of :attr:`action` (views: ``act`` writes into them)
        self._rows = (self.action[:self.n_ally], self.action[self.n_ally:])
        self.timestep: TimeStep | None = None
        #: Each team's view of the current observation (:func:`team_view`).
        self.views: dict[str, TeamObservation] = {}
        self.steps = 0
        self._observers = [(observe, team, sign) for controller, team, sign in
                           ((ally, "ally", 1.0), (opponent, "opponent", -1.0))
                           if (observe := getattr(controller, "observe", None)) is not None]

    @property
    def over(self) -> bool:
        """The game has ended (time limit or, in a trial, termination)."""
        return self.timestep.last()

    def reset(self) -> TimeStep:
        """Start a game: both controllers (seeded), then the environment."""
        seed = self.seed
        self.ally.reset(self.n_ally, seed)
        self.opponent.reset(self.n_opponent, None if seed is None else seed + 1)
        self.timestep = ts = self.env.reset()
        ally, opponent = team_views(ts.observation, self.n_ally)
        self.views = {"ally": ally, "opponent": opponent}
        self.steps = 0
        return ts

    def act(self, teams: tuple[str, ...] = TEAMS) -> np.ndarray:
        """The wheel commands (n_robots, 2) of ``teams`` from their current views, in a
        buffer the next call reuses (the rows of a team not asked keep their values)."""
        ally, opponent = self._rows
        if "ally" in teams:
            ally[...] = self.ally.act(self.views["ally"])
        if "opponent" in teams:
            opponent[...] = self.opponent.act(self.views["opponent"])
        return self.action

    def observe(self) -> None:
        """Each team's view of the last step's observation and its reward (opponent: -reward)."""
        reward = self.timestep.reward or 0.0
        for observe, team, sign in self._observers:
            observe(self.views[team], sign * reward)

    def step(self, action: np.ndarray | None = None) -> TimeStep:
        """One control step: ``action`` (default: :meth:`act`), then :meth:`observe`."""
        self.timestep = ts = self.env.step(self.act() if action is None else action)
        self.steps += 1
        ally, opponent = team_views(ts.observation, self.n_ally)
        self.views = {"ally": ally, "opponent": opponent}
        self.observe()
        return ts

    def play(self, steps: int | None = None,
             before_step: Callable[[Game], None] | None = None,
             progress: bool = False) -> None:
        """Step until the game is over, or ``steps`` steps (it plays on from there on the
        next call); ``before_step(self)`` runs before each step (the video takes its
        frames there)."""
        bar = None
        if progress:
            from tqdm import tqdm

            total = int(round(self.task.game_seconds / self.env.control_timestep()))
            bar = tqdm(total=total if steps is None else steps, desc="match", unit="step",
                       leave=False)
        k = 0
        while not self.timestep.last() and (steps is None or k < steps):
            if before_step is not None:
                before_step(self)
            self.step()
            k += 1
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()

    def finish(self) -> dict:
        """The game's statistics (``task.stats.as_dict()``), after ``end_game(stats)`` of
        each controller that has one."""
        stats = self.task.stats.as_dict()
        for controller in (self.ally, self.opponent):
            end_game = getattr(controller, "end_game", None)
            if end_game is not None:
                end_game(stats)
        return stats


def play_match(env: control.Environment, ally: Controller, opponent: Controller,
               seed: int | None = None, progress: bool = False) -> MatchResult:
    """Play one game of ``env`` to its time limit and return the score and statistics."""
    game = Game(env, ally, opponent, seed)
    start = time.perf_counter()
    game.reset()
    game.play(progress=progress)
    wall = time.perf_counter() - start
    stats = game.finish()
    return MatchResult(score=dict(stats["goals"]), stats=stats,
                       sim_seconds=float(env.physics.data.time), wall_seconds=wall,
                       steps=game.steps)
