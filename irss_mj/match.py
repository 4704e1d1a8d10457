"""The game loop: teams of controllers against a task.

A controller drives the robots of one team. It is any object with

* ``reset(n_robots, seed)``, called at the start of every game, and
* ``act(observation: TeamObservation) -> np.ndarray`` of shape ``(n_robots, 2)``: wheel
  rim speeds (m/s) for its robots, seeing the game from its own side
  (:func:`irss_mj.agents.observation.team_view`).

An optional ``observe(observation, reward)`` is called after every step with the team's
reward (+1 for a goal scored, -1 for one conceded), and an optional ``end_game(stats)``
at the end of the game; learning controllers use these.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Protocol

import numpy as np
from dm_control.rl import control
from tqdm import tqdm

from irss_mj.agents.observation import TeamObservation, team_view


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


def play_match(env: control.Environment, ally: Controller, opponent: Controller,
               seed: int | None = None, progress: bool = False) -> MatchResult:
    """Play one game of ``env`` to its time limit and return the score and statistics."""
    task = env.task
    n_ally = task.scene.n_ally
    n_opp = task.scene.n_opponent
    ally.reset(n_ally, seed)
    opponent.reset(n_opp, None if seed is None else seed + 1)
    start = time.perf_counter()
    ts = env.reset()
    steps = 0
    total = int(round(task.game_seconds / env.control_timestep()))
    bar = tqdm(total=total, desc="match", unit="step", disable=not progress, leave=False)
    action = np.zeros((n_ally + n_opp, 2))
    observers = [(observe, team, sign) for controller, team, sign in
                 ((ally, "ally", 1.0), (opponent, "opponent", -1.0))
                 if (observe := getattr(controller, "observe", None)) is not None]
    views = {team: team_view(ts.observation, team, n_ally) for team in ("ally", "opponent")}
    while not ts.last():
        action[:n_ally] = ally.act(views["ally"])
        action[n_ally:] = opponent.act(views["opponent"])
        ts = env.step(action)
        steps += 1
        bar.update(1)
        # one view per team of each observation: what a team observes after this step is
        # what it acts on in the next
        views = {team: team_view(ts.observation, team, n_ally) for team in ("ally", "opponent")}
        for observe, team, sign in observers:
            observe(views[team], sign * (ts.reward or 0.0))
    bar.close()
    wall = time.perf_counter() - start
    stats = task.stats.as_dict()
    for controller in (ally, opponent):
        end_game = getattr(controller, "end_game", None)
        if end_game is not None:
            end_game(stats)
    return MatchResult(score=dict(stats["goals"]), stats=stats,
                       sim_seconds=float(env.physics.data.time), wall_seconds=wall, steps=steps)
