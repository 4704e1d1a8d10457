"""The 3 vs 3 game that several experiments play: teams from a config, one row per game.

Config keys: ``sensing``, ``game_seconds``, ``ally`` (team name), ``opponent`` (team name),
``operator`` (the ally's :class:`OperatorStyle` fields), ``learning`` (the ally's
:class:`LearningConfig` fields), ``dropped`` (state variables removed, per role; see
:class:`ReducedStateTeam`), and for two operators ``operators`` (two styles), ``swap_every``
(games) and ``opponent_operated`` (the opponent is an :class:`OperatedTeam`). ``ally`` is
``learning``, ``baseline`` (uniform choice) or ``fixed`` (``fixed_policy``: {attacker,
defender} Table 1 actions, :class:`FixedPolicyTeam`).

``evaluation`` ({after: G, games: N}) appends N *evaluation games* to a run of G learning
games: the learned policy frozen (no eq. (1) update, the greedy action,
:func:`irss_mj.agents.qlearning.greedy_action`), game j seeded
:func:`irss_mj.runs.evaluation_seed` (j), the same for every arm and run (paired) and
apart from the learning games' seeds. Such a run's rows carry ``phase`` (``learning`` or
``evaluation``) and the evaluation game's index ``evaluation_game``.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from irss_mj.agents import (
    ACTIONS,
    STATE_VARIABLES,
    CooperativeTeam,
    LearningConfig,
    OperatorStyle,
    SimulatedOperator,
    make_team,
)
from irss_mj.agents.motion import DriveLimits
from irss_mj.agents.qlearning import QTableFormatError
from irss_mj.agents.state import decode, encode
from irss_mj.match import play_match
from irss_mj.runs import environment, evaluation_seed, prepare_env
from irss_mj.tasks.observers import SensingConfig


def sensing_config(name: str):
    """``ideal``, ``physical`` or ``noisy`` (physical with 5x the wire noise and a 5 mm
    ball camera)."""
    if name != "noisy":
        return name
    from irss_mj.sensing import FrontEnd
    from irss_mj.sensing.camera import BallCameraConfig

    return SensingConfig("physical", frontend=FrontEnd(noise_sigma_V=0.10),
                         camera=BallCameraConfig(noise_m=0.005))


def env_for(config: dict):
    sensing = config["sensing"]
    if sensing == "noisy":
        from irss_mj.tasks import soccer

        key = ("noisy", config["game_seconds"])
        env = _NOISY.get(key)
        if env is None:
            env = _NOISY[key] = soccer.match(game_seconds=config["game_seconds"], random=0,
                                             sensing=sensing_config("noisy"))
        return env
    return environment("match", sensing=sensing, game_seconds=config["game_seconds"])


_NOISY: dict = {}


class ReducedStateTeam(CooperativeTeam):
    """The cooperative team with some Table 2 variables removed from the state.

    A removed variable is held at its first level, so the states that differed only in it
    share one Q row: the table shrinks by the product of the removed variables' levels."""

    def __init__(self, *args, dropped: dict[str, list[str]] | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.dropped = {role: [i for i, (name, _) in enumerate(STATE_VARIABLES[role])
                               if name in (dropped or {}).get(role, [])]
                        for role in STATE_VARIABLES}
        #: evaluation games: no update, the greedy action (set by :func:`play`)
        self.frozen = False

    def _update(self, role, state, action, reward, next_state) -> None:  # noqa: D102
        if not self.frozen:
            super()._update(role, state, action, reward, next_state)

    def _select(self, role: str, state: int) -> int:  # noqa: D102 (the team's hook)
        if self.frozen and self.learning:
            return self.tables[role].greedy(state, self.rng)
        return super()._select(role, state)

    def state_index(self, role: str, index: int) -> int:  # noqa: D102 (the team's hook)
        drop = self.dropped[role]
        if not drop:
            return index
        levels = list(decode(role, index))
        for k in drop:
            levels[k] = 0
        return encode(role, tuple(levels))


class FixedPolicyTeam(ReducedStateTeam):
    """The paper's team, but each role always chooses the same Table 1 action (no
    learning: the Q-tables stay empty). The headroom control's policies."""

    def __init__(self, limits: DriveLimits | None = None, attacker: str = "intercept",
                 defender: str = "guard_the_goal", **kwargs) -> None:
        for role, action in (("attacker", attacker), ("defender", defender)):
            if action not in ACTIONS[role]:
                raise ValueError(f"unknown {role} action {action!r}; Table 1: "
                                 f"{', '.join(ACTIONS[role])}")
        super().__init__(limits, learning=False, **kwargs)
        self.fixed = {"attacker": ACTIONS["attacker"].index(attacker),
                      "defender": ACTIONS["defender"].index(defender)}

    def _select(self, role: str, state: int) -> int:
        return self.fixed[role]


def reduced_state_count(role: str, dropped: list[str]) -> int:
    return math.prod(len(levels) for name, levels in STATE_VARIABLES[role]
                     if name not in dropped)


class OperatedTeam:
    """A pre-programmed team with a (simulated) operator: the operator drives the robot
    nearest the ball, the other robots play the named opponent strategy's jobs."""

    def __init__(self, limits: DriveLimits, strategy: str, style: OperatorStyle) -> None:
        self.strategy = make_team(strategy, limits)
        self.operator = SimulatedOperator(style, limits)

    def reset(self, n_robots: int, seed: int | None = None) -> None:
        a, b = np.random.default_rng(seed).spawn(2)
        self.strategy.reset(n_robots, int(a.integers(2**31)))
        self.operator.reset(b)

    def act(self, obs) -> np.ndarray:
        wheels = np.array(self.strategy.act(obs), dtype=float)
        ball = obs.ball_position
        d = [math.hypot(p[0] - ball[0], p[1] - ball[1]) for p in obs.own_pose.tolist()]
        human = self.operator.select(d)
        wheels[human] = self.operator.act(obs.own_pose, obs.other_pose, ball)
        return wheels


def setup(config: dict, seed: int) -> dict:
    env = env_for(config)
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    kwargs = {"operator_style": OperatorStyle(**config.get("operator", {})),
              "learning_config": LearningConfig(**config.get("learning", {}))}
    if config["ally"] == "fixed":
        fixed = config["fixed_policy"]
        ally = FixedPolicyTeam(limits, fixed["attacker"], fixed["defender"],
                               dropped=config.get("dropped"), **kwargs)
    else:
        ally = ReducedStateTeam(limits, learning=config["ally"] == "learning",
                                dropped=config.get("dropped"), **kwargs)
    if config.get("opponent_operated"):
        opponent = OperatedTeam(limits, config["opponent"], OperatorStyle())
    else:
        opponent = make_team(config["opponent"], limits)
    return {"ally": ally, "opponent": opponent}


#: The state's parts that learn, and so persist from game to game (the opponents do not).
LEARNERS = ("ally",)


def team_state(team: CooperativeTeam) -> tuple[dict, dict[str, np.ndarray]]:
    """What a cooperative team carries from game to game: its Q-tables, as the bytes of
    its own Q-table file (:meth:`CooperativeTeam.save`, the npz of
    :func:`irss_mj.agents.qlearning.save_qtables`), the games it has played (the operator's
    style schedule counts them) and its per-game log of counts."""
    with tempfile.TemporaryDirectory(prefix="irss-mj-qtable-") as tmp:
        path = Path(tmp) / "qtables.npz"
        team.save(path)
        qtables = np.frombuffer(path.read_bytes(), dtype=np.uint8)
    return {"games_played": team.games_played, "game_log": team.game_log}, {"qtables": qtables}


def restore_team(team: CooperativeTeam, data: dict, arrays: dict[str, np.ndarray]) -> None:
    """Put what :func:`team_state` returned back into ``team`` (one fresh from ``setup``):
    the Q-tables through :meth:`CooperativeTeam.load`, which checks them against the team
    (format version, state layout, thresholds, backup) and reads them with
    ``allow_pickle=False``."""
    games, log = data["games_played"], data["game_log"]
    if type(games) is not int or games < 0 or not isinstance(log, list):
        raise ValueError("games_played must be a count and game_log a list")
    blob = arrays["qtables"]
    if blob.dtype != np.uint8 or blob.ndim != 1:
        raise ValueError("the Q-tables must be the bytes of a Q-table file")
    with tempfile.TemporaryDirectory(prefix="irss-mj-qtable-") as tmp:
        path = Path(tmp) / "qtables.npz"
        path.write_bytes(blob.tobytes())
        try:
            team.load(path)
        except QTableFormatError as e:  # its message names the temporary file
            raise ValueError(str(e).replace(str(path), "its Q-tables")) from None
    team.games_played, team.game_log = games, log


def teams_state(state: dict, names: tuple[str, ...]) -> tuple[dict, dict[str, np.ndarray]]:
    """:func:`team_state` of the teams ``state[name]``; arrays named ``NAME.ARRAY``."""
    data, arrays = {}, {}
    for name in names:
        data[name], team_arrays = team_state(state[name])
        arrays.update({f"{name}.{k}": v for k, v in team_arrays.items()})
    return data, arrays


def restore_teams(state: dict, names: tuple[str, ...], data: dict,
                  arrays: dict[str, np.ndarray]) -> None:
    """Undo :func:`teams_state` into a state fresh from ``setup``."""
    for name in names:
        prefix = f"{name}."
        restore_team(state[name], data[name],
                     {k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)})


def state_arrays(state: dict) -> tuple[dict, dict[str, np.ndarray]]:
    """What a checkpoint keeps of a game state (:class:`irss_mj.runs.RunSpec`)."""
    return teams_state(state, LEARNERS)


def restore(state: dict, data: dict, arrays: dict[str, np.ndarray]) -> None:
    """Put a checkpoint's :func:`state_arrays` back into a state fresh from :func:`setup`."""
    restore_teams(state, LEARNERS, data, arrays)


def play(state: dict, config: dict, index: int, seed: int) -> dict:
    ally, opponent = state["ally"], state["opponent"]
    row = {}
    evaluation = config.get("evaluation")
    if evaluation is not None:  # games after the learning ones: frozen, paired seeds
        j = index - evaluation["after"]
        ally.frozen = j >= 0
        row["phase"] = "evaluation" if j >= 0 else "learning"
        if j >= 0:
            row["evaluation_game"] = j
            seed = evaluation_seed(j)
    env = env_for(config)
    prepare_env(env, seed)
    if "operators" in config:  # two operators, swapping teams every swap_every games
        styles = [OperatorStyle(**s) for s in config["operators"]]
        k = (index // config["swap_every"]) % 2
        ally.operator.set_style(styles[k])
        opponent.operator.set_style(styles[1 - k])
        row["ally_operator"] = "AB"[k]
    result = play_match(env, ally, opponent, seed=seed)
    st = result.stats
    row.update({
        "ally_goals": st["goals"]["ally"], "opponent_goals": st["goals"]["opponent"],
        "ball_time_ally_half_s": round(st["ball_time"]["ally_half"], 6),
        "ball_time_opponent_half_s": round(st["ball_time"]["opponent_half"], 6),
        "possession_ally_s": round(st["possession"]["ally"], 6),
        "possession_opponent_s": round(st["possession"]["opponent"], 6),
        "shots_ally": st["shots"]["ally"], "shots_opponent": st["shots"]["opponent"],
        "passes_ally": st["passes"]["ally"], "free_balls": st["free_balls"],
        "incidents": sum(st["incidents"].values()),
        "q_states_attacker": len(ally.tables["attacker"]),
        "q_states_defender": len(ally.tables["defender"]),
        "q_memory_bytes": ally.memory_bytes(),
        "sim_seconds": round(result.sim_seconds, 6),
    })
    return row
