"""The paper's team: a (simulated) human operator and two autonomous robots that learn.

Each tick (section 3.1, Figs. 4 and 5):

* the operator selects the robot nearest the ball (R_t, :mod:`irss_mj.agents.operator`);
* of the other two, the one closer to the opponent's goal is the attacker, the other the
  defender (re-evaluated every tick, with ``role_margin_m`` of hysteresis);
* each autonomous robot runs its rule tree. Ball in front (close, and between the robot
  and the goal it attacks):
  attacker - path to the goal clear: shoot; else R_t in front (nearer the attacked goal
  than the ball) and the lane to it clear: pass to R_t; else a learned action.
  defender - R_t in front with a clear lane: pass to R_t; else kick the ball clear.
  Otherwise: a Table 1 action chosen by Boltzmann selection on Q (``learning=True``) or
  uniformly (``learning=False``: the non-learning baseline), kept until its completion
  condition holds or its time limit runs out (:mod:`irss_mj.agents.actions`), then
  evaluated by eq. (1) with g = 0 and the state reached. When the ball comes in front the
  action in progress is evaluated at once.
* a goal (``observe`` with reward +1 / -1, section 3.3) credits its fitness to each robot's
  action in progress, or to the action it evaluated within the last ``credit_window_s``
  (the one that led to its shot or pass), as a terminal update.

One Q-table per role, shared by whichever robot holds the role; the tables live on the team
object, so they carry over from game to game (``reset`` starts a game, not a learner).
With two robots (2 vs 2) the team is the operator and an attacker.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence

import numpy as np

from irss_mj.agents.actions import ActionConfig, Situation, action_complete, action_target
from irss_mj.agents.motion import DriveLimits, StuckRecovery, wheels_toward
from irss_mj.agents.observation import TeamObservation
from irss_mj.agents.operator import OperatorStyle, SimulatedOperator
from irss_mj.agents.qlearning import ACTIONS, LearningConfig, QTable, load_qtables, save_qtables
from irss_mj.agents.skills import SkillConfig, goal_aim, push_target
from irss_mj.agents.state import (
    StateConfig,
    attacker_levels,
    defender_levels,
    encode,
    segment_clear,
)
from irss_mj.field import FIELD, FieldGeometry


@dataclasses.dataclass(frozen=True)
class RuleConfig:
    """The rule trees' conditions (metres, degrees, seconds)."""

    front_distance_m: float = 0.12  #: the ball is "in front" this close ...
    front_half_angle_deg: float = 45.0  #: ... within this angle of the way to the goal
    role_margin_m: float = 0.05  #: the defender must be this much closer to take over
    credit_window_s: float = 3.0  #: a goal also credits an action evaluated this recently


@dataclasses.dataclass
class _Robot:
    """Decision state of one autonomous robot slot."""

    role: str | None = None
    action: int = -1  #: index into ACTIONS[role]; -1: none in progress
    state: int = -1
    started_s: float = 0.0
    front: bool = False
    skill: str | None = None  #: the rule-tree skill this tick: shoot, pass, clear
    last: tuple | None = None  #: (role, state, action, time) of the last evaluation


class CooperativeTeam:
    """Operator + attacker + defender; Q-learning (``learning=True``) or uniform choice."""

    def __init__(self, limits: DriveLimits | None = None, learning: bool = True,
                 operator_style: OperatorStyle | None = None,
                 style_schedule: Sequence[tuple[int, OperatorStyle]] = (),
                 state_config: StateConfig | None = None,
                 learning_config: LearningConfig | None = None,
                 action_config: ActionConfig | None = None,
                 rule_config: RuleConfig | None = None,
                 skills: SkillConfig | None = None,
                 geometry: FieldGeometry = FIELD,
                 qtable: str | os.PathLike | None = None) -> None:
        self.limits = limits or DriveLimits()
        self.learning = learning
        self.field = geometry
        self.state_config = state_config or StateConfig()
        self.learning_config = learning_config or LearningConfig()
        self.actions = action_config or ActionConfig()
        self.rules = rule_config or RuleConfig()
        self.skills = skills or SkillConfig(shoot_speed=self.limits.max_wheel_speed,
                                            clear_speed=self.limits.max_wheel_speed)
        self.style_schedule = sorted(style_schedule, key=lambda p: p[0])
        self.operator = SimulatedOperator(operator_style, self.limits, self.skills, geometry)
        self.tables: dict[str, QTable] = {
            role: QTable(role, self.learning_config) for role in ACTIONS}
        self.games_played = 0
        self.dt = 1 / 60
        self._front_cos = math.cos(math.radians(self.rules.front_half_angle_deg))
        self._goal = goal_aim(geometry)
        self._goal_xy = (float(self._goal[0]), float(self._goal[1]))
        self._own_goal = np.array([-geometry.half_length, 0.0])
        #: per game: counts of actions started per role, evaluations, rule-tree skills.
        self.game_log: list[dict] = []
        if qtable is not None:
            self.load(qtable)

    # ---- persistence -------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> None:
        save_qtables(path, self.tables, self.state_config)

    def load(self, path: str | os.PathLike) -> None:
        self.tables = load_qtables(path, self.state_config,
                                   {role: self.learning_config for role in ACTIONS})

    def memory_bytes(self) -> int:
        """Memory held by the Q-tables (both roles)."""
        return sum(t.memory_bytes() for t in self.tables.values())

    # ---- controller protocol -----------------------------------------------------------
    def reset(self, n_robots: int, seed: int | None = None) -> None:
        self.n_robots = n_robots
        rng = np.random.default_rng(seed)
        self.rng, operator_rng = rng.spawn(2)
        for start, style in self.style_schedule:
            if self.games_played >= start:
                self.operator.set_style(style)
        self.operator.reset(operator_rng)
        self.recovery = StuckRecovery(n_robots)
        self.robots = [_Robot() for _ in range(n_robots)]
        self.time_s = 0.0
        self._log = {"started": {r: [0] * len(a) for r, a in ACTIONS.items()},
                     "evaluated": 0, "skills": {"shoot": 0, "pass": 0, "clear": 0},
                     "credited": 0}

    def act(self, obs: TeamObservation) -> np.ndarray:
        own, other, ball = obs.own_pose, obs.other_pose, obs.ball_position
        self.time_s += self.dt
        own_list = own.tolist()
        bx, by = float(ball[0]), float(ball[1])
        human = self.operator.select([math.hypot(p[0] - bx, p[1] - by) for p in own_list])
        taken = self.robots[human]
        if taken.role is not None:  # the operator took this robot: its action is dropped
            taken.role, taken.action, taken.front = None, -1, False
        wheels = [(0.0, 0.0)] * len(own_list)
        wheels[human] = self.operator.act(own, other, ball)
        auto = [i for i in range(len(own_list)) if i != human]
        if auto:
            s = self._situation(own, other, ball, obs.ball_velocity, human)
            roles = self._roles(own_list, auto)
            targets, speeds = [], []
            for i, role in zip(auto, roles, strict=True):
                target, speed = self._decide(i, role, s)
                targets.append(target)
                speeds.append(speed)
            drive = wheels_toward([own_list[i] for i in auto], targets, speeds, self.limits)
            for i, w in zip(auto, drive, strict=True):
                wheels[i] = w
        return self.recovery.apply(own, obs.own_velocity, wheels)

    def observe(self, obs: TeamObservation, reward: float) -> None:
        if not reward:
            return
        for r in self.robots:
            if r.action >= 0:
                self._update(r.role, r.state, r.action, reward, None)
            elif r.last is not None and self.time_s - r.last[3] <= self.rules.credit_window_s:
                self._update(r.last[0], r.last[1], r.last[2], reward, None)
            else:
                continue
            self._log["credited"] += 1
            r.action, r.last = -1, None  # kickoff: every robot starts afresh

    def end_game(self, stats: dict) -> None:
        self.games_played += 1
        self._log["q_states"] = {role: len(t) for role, t in self.tables.items()}
        self.game_log.append(self._log)

    # ---- decisions ---------------------------------------------------------------------
    def _situation(self, own, other, ball, ball_velocity, human) -> Situation:
        if len(other):
            other_list = other.tolist()
            bx, by = float(ball[0]), float(ball[1])
            hx, hy = float(own[human, 0]), float(own[human, 1])
            ob = ot = other_list[0]  # the nearest to the ball, to R_t (first of equals)
            db = (ob[0] - bx) ** 2 + (ob[1] - by) ** 2
            dt = (ot[0] - hx) ** 2 + (ot[1] - hy) ** 2
            for p in other_list[1:]:
                d = (p[0] - bx) ** 2 + (p[1] - by) ** 2
                if d < db:
                    ob, db = p, d
                d = (p[0] - hx) ** 2 + (p[1] - hy) ** 2
                if d < dt:
                    ot, dt = p, d
            ob, ot = ob[:2], ot[:2]
        else:  # nobody to mark: the opponents' stand-in is their empty goal
            ob = ot = (float(self._goal[0]), float(self._goal[1]))
        return Situation(own, other, ball, ball_velocity, human, tuple(ob), tuple(ot))

    def _roles(self, own: list, auto: list[int]) -> list[str]:
        if len(auto) == 1:
            return ["attacker"]
        gx = float(self._goal[0])
        d = [math.hypot(gx - own[i][0], own[i][1]) for i in auto]
        current = [self.robots[i].role for i in auto]
        a = 0 if d[0] < d[1] else 1
        if current == ["attacker", "defender"] and d[1] + self.rules.role_margin_m > d[0]:
            a = 0
        elif current == ["defender", "attacker"] and d[0] + self.rules.role_margin_m > d[1]:
            a = 1
        return ["attacker", "defender"] if a == 0 else ["defender", "attacker"]

    def _ball_in_front(self, me: list, ball: tuple[float, float]) -> bool:
        bx, by = ball[0] - me[0], ball[1] - me[1]
        d = math.hypot(bx, by)
        if d >= self.rules.front_distance_m:
            return False
        gx, gy = self._goal_xy[0] - me[0], self._goal_xy[1] - me[1]
        return bx * gx + by * gy >= self._front_cos * d * math.hypot(gx, gy)

    def _state(self, role: str, i: int, s: Situation) -> int:
        cfg = self.state_config
        if role == "attacker":
            levels = attacker_levels(s.own[i], s.own[s.human], s.human_marker, s.ball,
                                     s.ball_velocity, s.other[:, :2], cfg, self.field)
        else:
            levels = defender_levels(s.own[i], s.own[s.human], s.ball_opponent, s.ball,
                                     s.ball_velocity, cfg, self.field)
        return encode(role, levels)

    def _update(self, role, state, action, reward, next_state) -> None:
        if self.learning:
            self.tables[role].update(state, action, reward, next_state)

    def _select(self, role: str, state: int) -> int:
        if self.learning:
            return self.tables[role].select(state, self.rng)
        return int(self.rng.integers(len(ACTIONS[role])))

    def _start(self, r: _Robot, role: str, state: int) -> None:
        r.state, r.action, r.started_s = state, self._select(role, state), self.time_s
        self._log["started"][role][r.action] += 1

    def _evaluate(self, r: _Robot, next_state: int) -> None:
        self._update(r.role, r.state, r.action, 0.0, next_state)
        r.last = (r.role, r.state, r.action, self.time_s)
        r.action = -1
        self._log["evaluated"] += 1

    def _rule_skill(self, role: str, i: int, s: Situation) -> str | None:
        """Figs. 4 and 5 with the ball in front: shoot, pass, clear, or None (learned)."""
        width = self.state_config.clear_width_m
        bx, by = s.ball_xy
        hx, hy, _ = s.own_list[s.human]
        human_ahead = hx > bx and segment_clear(bx, by, hx, hy, s.other_list, width)
        if role == "attacker":
            if segment_clear(bx, by, self._goal_xy[0], self._goal_xy[1], s.other_list, width):
                return "shoot"
            return "pass" if human_ahead else None
        return "pass" if human_ahead else "clear"

    def _decide(self, i: int, role: str, s: Situation) -> tuple[tuple[float, float], float]:
        r = self.robots[i]
        me = s.own_list[i]
        if r.role != role:  # a new role: the action in progress is dropped, not evaluated
            r.role, r.action, r.last = role, -1, None
        front = self._ball_in_front(me, s.ball_xy)
        if front and not r.front and r.action >= 0:  # the ball came in front: evaluate now
            self._evaluate(r, self._state(role, i, s))
        r.front = front
        skill = self._rule_skill(role, i, s) if front else None
        if skill is not None:
            if skill != r.skill:
                self._log["skills"][skill] += 1
            r.skill = skill
            sk = self.skills
            bx, by = s.ball_xy
            if skill == "shoot":
                aim, speed = self._goal_xy, sk.shoot_speed
            elif skill == "pass":
                aim, speed = s.own_list[s.human][:2], sk.pass_speed
            else:  # clear: toward the wing of the other half on the ball's side
                aim = (self.field.half_length, sk.clear_wing_y_m if by >= 0 else
                       -sk.clear_wing_y_m)
                speed = sk.clear_speed
            target = push_target(me[0], me[1], bx, by, aim[0], aim[1], sk.standoff_m,
                                 sk.through_m)
            return target, speed
        r.skill = None
        if r.action < 0:
            self._start(r, role, self._state(role, i, s))
        name = ACTIONS[role][r.action]
        target, speed = action_target(role, name, i, s, self.actions, self.field)
        elapsed = self.time_s - r.started_s
        if (action_complete(role, name, i, s, target, elapsed, self.actions)
                or elapsed >= self.actions.limit(name)):
            state = self._state(role, i, s)
            self._evaluate(r, state)
            self._start(r, role, state)
            name = ACTIONS[role][r.action]
            target, speed = action_target(role, name, i, s, self.actions, self.field)
        return target, speed


def learning_team(limits: DriveLimits | None = None, **kwargs) -> CooperativeTeam:
    """The paper's learning team (Q-learning autonomous robots)."""
    return CooperativeTeam(limits, learning=True, **kwargs)


def baseline_team(limits: DriveLimits | None = None, **kwargs) -> CooperativeTeam:
    """The same rule trees and operator, actions chosen uniformly at random, no learning."""
    return CooperativeTeam(limits, learning=False, **kwargs)
