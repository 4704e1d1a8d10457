"""Gymnasium and PettingZoo views of the soccer tasks (optional extras ``gym``, ``pettingzoo``).

Both views wrap the same dm_control environment (:func:`irss_mj.tasks.load`); the robots
that no learner drives are played by named team controllers from :mod:`irss_mj.agents`.

Observation of one robot (float32, every robot sees the game turned so that its own team
attacks +x, :func:`irss_mj.agents.team_view`), in this order:

=================  =====  ===========================================================
block              size   content (units)
=================  =====  ===========================================================
self               7      x, y (m), cos heading, sin heading, vx, vy (m/s), turn (rad/s)
ball               4      x, y (m), vx, vy (m/s)
teammates          4 k    x, y, cos heading, sin heading of each other robot of its team
opponents          4 m    the same for each robot of the other team
game               2      time left / game length (0..1), goal difference (own - other)
=================  =====  ===========================================================

Action of one robot: wheel rim speeds (left, right) as fractions of the top wheel speed,
in [-1, 1] (2.5 m/s on the default model); the symmetric, normalised range RL libraries
expect.
Reward: the team's: +1 when its team scores, -1 when it concedes, 0 otherwise.
An episode is one game: ``terminated`` when the game ends (its clock runs out),
``truncated`` when the optional ``max_steps`` limit is reached first.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from irss_mj import tasks
from irss_mj.agents import DriveLimits, make_team
from irss_mj.agents.observation import TeamObservation
from irss_mj.match import Game

try:  # optional extras
    import gymnasium
    from gymnasium import spaces
except ImportError:  # pragma: no cover - exercised only without the extra
    gymnasium = None
    spaces = None

#: Gymnasium ids -> task names (:func:`gym_env`), registered when this module is imported
#: (``gymnasium.make("irss_mj.envs:irss_mj/Match-v0")`` imports it and makes the env).
GYM_IDS = {"irss_mj/Match-v0": "match", "irss_mj/Match2v2-v0": "match_2v2",
           "irss_mj/Case1-v0": "case1", "irss_mj/Case2-v0": "case2"}

#: Velocity bounds of the observation space (m/s, rad/s); sensed values are clipped to them.
MAX_SPEED = 5.0
MAX_TURN = 100.0
MAX_GOAL_DIFFERENCE = 50.0



def _require(module, extra: str):
    if module is None:
        raise ImportError(f"this needs the optional extra: pip install 'irss-mj[{extra}]'")


def observation_size(n_own: int, n_other: int) -> int:
    return 7 + 4 + 4 * (n_own - 1) + 4 * n_other + 2


def observation_bounds(n_own: int, n_other: int) -> tuple[np.ndarray, np.ndarray]:
    """Low and high bounds of one robot's observation vector (see the module docstring)."""
    pose_hi = [1.0, 0.75, 1.0, 1.0]  # field with goals: |x| <= 0.925, |y| <= 0.65
    hi = np.array(pose_hi + [MAX_SPEED, MAX_SPEED, MAX_TURN] + [1.0, 0.75, MAX_SPEED, MAX_SPEED]
                  + pose_hi * (n_own - 1 + n_other) + [1.0, MAX_GOAL_DIFFERENCE], np.float32)
    lo = -hi
    lo[-2] = 0.0
    return lo, hi


def robot_observation(view: TeamObservation, k: int, game_seconds: float,
                      out: np.ndarray | None = None) -> np.ndarray:
    """Observation vector of robot ``k`` of ``view``'s team (module docstring layout)."""
    own, other = view.own_pose, view.other_pose
    n_own, n_other = len(own), len(other)
    size = observation_size(n_own, n_other)
    out = np.empty(size, np.float32) if out is None else out
    p = own[k]
    out[0:4] = p[0], p[1], np.cos(p[2]), np.sin(p[2])
    out[4:7] = view.own_velocity[k]
    out[7:9] = view.ball_position
    out[9:11] = view.ball_velocity
    blocks = np.vstack([own[:k], own[k + 1:], other])
    i = 11 + 4 * len(blocks)
    grid = out[11:i].reshape(-1, 4)
    grid[:, :2] = blocks[:, :2]
    grid[:, 2] = np.cos(blocks[:, 2])
    grid[:, 3] = np.sin(blocks[:, 2])
    out[i] = view.time_left / game_seconds
    out[i + 1] = view.score[0] - view.score[1]
    lo, hi = _bounds_cached(n_own, n_other)
    np.clip(out, lo, hi, out=out)
    return out


_BOUNDS: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}


def _bounds_cached(n_own: int, n_other: int):
    key = (n_own, n_other)
    if key not in _BOUNDS:
        _BOUNDS[key] = observation_bounds(n_own, n_other)
    return _BOUNDS[key]


class _Match:
    """The dm_control environment and the built-in team controllers in one
    :class:`irss_mj.match.Game`, shared by both views."""

    def __init__(self, task: str, ally: str, opponent: str, team_kwargs: dict | None,
                 task_kwargs: dict) -> None:
        self.task_name = task
        self.env = tasks.load(task, **task_kwargs)
        self.task = self.env.task
        self.n_ally = self.task.scene.n_ally
        self.n_opponent = self.task.scene.n_opponent
        limits = DriveLimits.from_geometry(self.env.physics.robot_geometry)
        self.vmax = limits.max_wheel_speed
        kw = team_kwargs or {}
        self.game = Game(self.env, make_team(ally, limits, **kw.get("ally", {})),
                         make_team(opponent, limits, **kw.get("opponent", {})))
        self._renderer = None

    @property
    def timestep(self):
        return self.game.timestep

    def reset(self, seed: int | None) -> None:
        if seed is not None:
            self.task._random = np.random.RandomState(seed)
            self.task.observer = None  # re-seed the sensors too
        self.game.seed = seed
        self.game.reset()

    def views(self) -> dict[str, TeamObservation]:
        """Both teams' views of the current timestep."""
        return self.game.views

    def step(self, actions: dict[tuple[str, int], np.ndarray]) -> None:
        """Step with the learners' actions; the built-in controllers play the rest (a team
        whose robots are all learners is not asked)."""
        n = {"ally": self.n_ally, "opponent": self.n_opponent}
        learned = {team: sum(t == team for t, _ in actions) for team in n}
        full = self.game.act(tuple(team for team in n if learned[team] < n[team]))
        offset = {"ally": 0, "opponent": self.n_ally}
        for (team, k), a in actions.items():  # learners act in [-1, 1]: of the top speed
            full[offset[team] + k] = np.clip(a, -1.0, 1.0) * self.vmax
        self.game.step(full)

    def render(self, width: int = 640, height: int = 480) -> np.ndarray:
        from irss_mj.render import FrameRenderer, VideoSettings

        if self._renderer is None:
            self._renderer = FrameRenderer(self.env.physics.model.ptr,
                                           VideoSettings(width=width, height=height))
        return self._renderer.image(self.env.physics.data.ptr)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class _RenderClose:
    """``render`` (``rgb_array``) and ``close`` shared by both views (``self.match``)."""

    def render(self):
        if self.render_mode == "rgb_array":
            return self.match.render()
        return None

    def close(self) -> None:
        self.match.close()


_GymBase = gymnasium.Env if gymnasium is not None else object


class SoccerGymEnv(_RenderClose, _GymBase):
    """One learning robot of the ally team (see the module docstring for the spaces)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 60}

    def __init__(self, task: str = "match", robot: int = 0, teammates: str = "scripted",
                 opponent: str = "scripted", max_steps: int | None = None,
                 render_mode: str | None = None, team_kwargs: dict | None = None,
                 **task_kwargs: Any) -> None:
        _require(gymnasium, "gym")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.match = _Match(task, teammates, opponent, team_kwargs, task_kwargs)
        if not 0 <= robot < self.match.n_ally:
            raise ValueError(f"robot must be 0..{self.match.n_ally - 1}, got {robot!r}")
        self.robot = robot
        self.max_steps = max_steps
        self.render_mode = render_mode
        lo, hi = observation_bounds(self.match.n_ally, self.match.n_opponent)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._steps = 0

    def _obs(self) -> np.ndarray:
        return robot_observation(self.match.views()["ally"], self.robot,
                                 self.match.task.game_seconds)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(2**31))
        self.match.reset(seed)
        self._steps = 0
        return self._obs(), {}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(2)
        self.match.step({("ally", self.robot): a})
        self._steps += 1
        ts = self.match.timestep
        terminated = bool(ts.last())
        truncated = (not terminated and self.max_steps is not None
                     and self._steps >= self.max_steps)
        info = {"score": dict(self.match.task.stats.goals)}
        return self._obs(), float(ts.reward or 0.0), terminated, bool(truncated), info



def gym_env(task: str = "match", **kwargs: Any) -> SoccerGymEnv:
    """A ``gymnasium.Env`` for one learning ally robot; see :class:`SoccerGymEnv`."""
    return SoccerGymEnv(task=task, **kwargs)


if gymnasium is not None:
    for _env_id, _task in GYM_IDS.items():
        if _env_id not in gymnasium.registry:
            gymnasium.register(_env_id, entry_point="irss_mj.envs:gym_env",
                               kwargs={"task": _task})




# ---- PettingZoo -----------------------------------------------------------------------------
try:
    from pettingzoo import ParallelEnv
except ImportError:  # pragma: no cover - exercised only without the extra
    ParallelEnv = None

_ParallelBase = ParallelEnv if ParallelEnv is not None else object


def agent_name(team: str, k: int) -> str:
    return f"{team}_{k}"


class SoccerParallelEnv(_RenderClose, _ParallelBase):
    """One PettingZoo agent per robot (``ally_0`` ... ``opponent_2``); team rewards.

    ``agents`` selects which robots are learners (default: all); the others are played by
    the named built-in ``ally``/``opponent`` teams.
    """

    metadata = {"name": "irss_mj_soccer_v0", "render_modes": ["rgb_array"], "render_fps": 60}

    def __init__(self, task: str = "match", agents: list[str] | None = None,
                 ally: str = "scripted", opponent: str = "scripted",
                 max_steps: int | None = None, render_mode: str | None = None,
                 team_kwargs: dict | None = None, **task_kwargs: Any) -> None:
        _require(ParallelEnv, "pettingzoo")
        self.match = _Match(task, ally, opponent, team_kwargs, task_kwargs)
        m = self.match
        every = [agent_name("ally", k) for k in range(m.n_ally)] + [
            agent_name("opponent", k) for k in range(m.n_opponent)]
        chosen = every if agents is None else list(agents)
        unknown = sorted(set(chosen) - set(every))
        if unknown:
            raise ValueError(f"unknown agents {unknown}; this task has {every}")
        self.possible_agents = [a for a in every if a in chosen]
        self.agents: list[str] = []
        self.max_steps = max_steps
        self.render_mode = render_mode
        self._obs_spaces, self._act_spaces = {}, {}
        for a in self.possible_agents:
            team = a.split("_")[0]
            n_own = m.n_ally if team == "ally" else m.n_opponent
            lo, hi = observation_bounds(n_own, m.n_ally + m.n_opponent - n_own)
            self._obs_spaces[a] = spaces.Box(lo, hi, dtype=np.float32)
            self._act_spaces[a] = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._steps = 0

    def observation_space(self, agent: str):
        return self._obs_spaces[agent]

    def action_space(self, agent: str):
        return self._act_spaces[agent]

    def _observations(self) -> dict[str, np.ndarray]:
        views = self.match.views()
        g = self.match.task.game_seconds
        return {a: robot_observation(views[a.split("_")[0]], int(a.split("_")[1]), g)
                for a in self.agents}

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is None:
            seed = int(np.random.default_rng().integers(2**31))
        self.match.reset(seed)
        self.agents = list(self.possible_agents)
        self._steps = 0
        obs = self._observations()
        return obs, {a: {} for a in self.agents}

    def step(self, actions: dict[str, np.ndarray]):
        acts = {}
        for a, act in actions.items():
            team, k = a.split("_")
            acts[(team, int(k))] = np.asarray(act, dtype=np.float64).reshape(2)
        self.match.step(acts)
        self._steps += 1
        ts = self.match.timestep
        r = float(ts.reward or 0.0)
        rewards = {a: (r if a.startswith("ally") else -r) for a in self.agents}
        done = bool(ts.last())
        cut = not done and self.max_steps is not None and self._steps >= self.max_steps
        obs = self._observations()
        terminations = {a: done for a in self.agents}
        truncations = {a: bool(cut) for a in self.agents}
        infos = {a: {} for a in self.agents}
        if done or cut:
            self.agents = []
        return obs, rewards, terminations, truncations, infos



def parallel_env(task: str = "match", **kwargs: Any) -> SoccerParallelEnv:
    """A PettingZoo ``ParallelEnv`` with one agent per robot; see :class:`SoccerParallelEnv`."""
    return SoccerParallelEnv(task=task, **kwargs)
