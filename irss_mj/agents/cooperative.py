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

from irss_mj.agents import _kernel
from irss_mj.agents.actions import ActionConfig
from irss_mj.agents.motion import DriveLimits, StuckRecovery
from irss_mj.agents.observation import TeamObservation
from irss_mj.agents.operator import OperatorStyle, SimulatedOperator
from irss_mj.agents.qlearning import ACTIONS, LearningConfig, QTable, load_qtables, save_qtables
from irss_mj.agents.skills import SkillConfig, goal_aim
from irss_mj.agents.state import StateConfig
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
        self._goal_xy = tuple(goal_aim(geometry).tolist())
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
        if not 1 <= n_robots <= 3:
            raise ValueError(f"the cooperative team plays 1 to 3 robots, got {n_robots}")
        self.n_robots = n_robots
        rng = np.random.default_rng(seed)
        self.rng, operator_rng = rng.spawn(2)
        for start, style in self.style_schedule:
            if self.games_played >= start:
                self.operator.set_style(style)
        self.operator.reset(operator_rng)
        self.recovery = StuckRecovery(n_robots)
        self.robots = [_Robot() for _ in range(n_robots)]
        self._params = self._pack()
        self._packed_from = (self.rules, self.state_config, self.skills, self.actions,
                             self.limits)
        self._roles = np.full(n_robots, _kernel.ROLE_NONE, dtype=np.int64)
        self._sense_i = np.zeros((n_robots, _kernel.K_DONE + 3), dtype=np.int64)
        self._sense_f = np.zeros((n_robots, 4, 3))
        self._slot = np.zeros(n_robots, dtype=np.int64)
        self.time_s = 0.0
        self._log = {"started": {r: [0] * len(a) for r, a in ACTIONS.items()},
                     "evaluated": 0, "skills": {"shoot": 0, "pass": 0, "clear": 0},
                     "credited": 0}

    def act(self, obs: TeamObservation) -> np.ndarray:
        own, ball = obs.own_pose, obs.ball_position
        self.time_s += self.dt
        n = len(self.robots)
        if len(own) != n:
            raise ValueError(f"the team was reset for {n} robots, the view has {len(own)}")
        pf = self._packed_from  # (identity tests: a config replaced on-line, irss_mj.play)
        if (pf[0] is not self.rules or pf[1] is not self.state_config
                or pf[2] is not self.skills or pf[3] is not self.actions
                or pf[4] is not self.limits):
            self._params = self._pack()
            self._packed_from = (self.rules, self.state_config, self.skills, self.actions,
                                 self.limits)
        bx, by = float(ball[0]), float(ball[1])
        human = self.operator.select([math.hypot(p[0] - bx, p[1] - by) for p in own.tolist()])
        taken = self.robots[human]
        if taken.role is not None:  # the operator took this robot: its action is dropped
            taken.role, taken.action, taken.front = None, -1, False
            self._roles[human] = _kernel.ROLE_NONE
        human_wheels = self.operator.act(own, obs.other_pose, ball)
        if n > 1:
            _kernel.team_sense(own, obs.other_pose, ball, obs.ball_velocity, human,
                               self._roles, self._params, self._sense_i, self._sense_f)
            for i in range(n):
                if i != human:
                    self._slot[i] = self._decide(i)
        out = np.empty((n, 2))
        _kernel.team_drive(own, obs.own_velocity, self._sense_f, self._slot, human,
                           np.asarray(human_wheels, dtype=float), self.recovery.state,
                           self.recovery.params, self._params, out)
        return out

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
    def _pack(self) -> np.ndarray:
        """The team's parameters in the layout of ``_kernel.C_*``."""
        k, rules, st, sk, ac, f = _kernel, self.rules, self.state_config, self.skills, \
            self.actions, self.field
        c = np.zeros(k.C_SIZE)
        c[k.C_HALF_LENGTH], c[k.C_HALF_WIDTH] = f.half_length, f.half_width
        c[k.C_GOAL_X], c[k.C_GOAL_Y] = self._goal_xy
        c[k.C_FRONT_M], c[k.C_FRONT_COS] = rules.front_distance_m, self._front_cos
        c[k.C_ROLE_MARGIN] = rules.role_margin_m
        c[k.C_OBJECT_CLOSE], c[k.C_OBJECT_FAR] = st.object_distance.close_m, \
            st.object_distance.far_m
        c[k.C_GOAL_CLOSE], c[k.C_GOAL_FAR] = st.goal_distance.close_m, st.goal_distance.far_m
        c[k.C_FRONT_DEG], c[k.C_BEHIND_DEG] = st.front_half_angle_deg, st.behind_half_angle_deg
        c[k.C_WING], c[k.C_CLEAR_WIDTH] = st.wing_boundary_m, st.clear_width_m
        c[k.C_SHOOT_SPEED], c[k.C_PASS_SPEED] = sk.shoot_speed, sk.pass_speed
        c[k.C_CLEAR_SPEED], c[k.C_STANDOFF], c[k.C_THROUGH] = sk.clear_speed, sk.standoff_m, \
            sk.through_m
        c[k.C_CLEAR_WING] = sk.clear_wing_y_m
        c[k.C_LEAD_S], c[k.C_BLOCK_OFFSET] = ac.intercept_lead_s, ac.block_offset_m
        c[k.C_WAIT_AHEAD], c[k.C_WAIT_LANE] = ac.wait_ahead_m, ac.wait_lane_y_m
        c[k.C_GUARD_RADIUS], c[k.C_POSSESSION] = ac.guard_radius_m, ac.possession_m
        c[k.C_RECEIVE], c[k.C_REACH] = ac.receive_radius_m, ac.reach_m
        c[k.C_PACE_BLOCKING], c[k.C_PACE_WAIT] = ac.pace("blocking"), ac.pace("wait_for_pass")
        c[k.C_PACE_INTERCEPT], c[k.C_PACE_GUARD] = ac.pace("intercept"), \
            ac.pace("guard_the_goal")
        c[k.C_VMAX], c[k.C_TURN], c[k.C_SLOW] = self.limits.kernel_params()
        return c

    def state_index(self, role: str, index: int) -> int:
        """The state the learner sees for Table 2 state ``index`` (a hook: the identity
        here; e.g. the ablation's team drops variables)."""
        return index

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

    def _decide(self, i: int) -> int:
        """Figs. 4 and 5 for autonomous robot ``i`` on this tick's ``team_sense``; returns
        the slot of ``_sense_f`` it drives to (the skill's or its action's)."""
        r = self.robots[i]
        flags = self._sense_i[i].tolist()
        role = _ROLE_NAMES[flags[_kernel.K_ROLE]]
        self._roles[i] = flags[_kernel.K_ROLE]
        if r.role != role:  # a new role: the action in progress is dropped, not evaluated
            r.role, r.action, r.last = role, -1, None
        front = flags[_kernel.K_FRONT] == 1
        state = flags[_kernel.K_STATE]  # Table 2, as the learner sees it: state_index
        if front and not r.front and r.action >= 0:  # the ball came in front: evaluate now
            self._evaluate(r, self.state_index(role, state))
        r.front = front
        code = flags[_kernel.K_SKILL]
        if code >= 0:
            skill = _kernel.SKILLS[code]
            if skill != r.skill:
                self._log["skills"][skill] += 1
            r.skill = skill
            return _kernel.SLOT_SKILL
        r.skill = None
        if r.action < 0:
            self._start(r, role, self.state_index(role, state))
        elapsed = self.time_s - r.started_s
        if (elapsed >= self.actions.min_duration_s and flags[_kernel.K_DONE + r.action] == 1
                or elapsed >= self.actions.limit(ACTIONS[role][r.action])):
            state = self.state_index(role, state)
            self._evaluate(r, state)
            self._start(r, role, state)
        return 1 + r.action


_ROLE_NAMES = {_kernel.ROLE_NONE: None, _kernel.ROLE_ATTACKER: "attacker",
               _kernel.ROLE_DEFENDER: "defender"}


def learning_team(limits: DriveLimits | None = None, **kwargs) -> CooperativeTeam:
    """The paper's learning team (Q-learning autonomous robots)."""
    return CooperativeTeam(limits, learning=True, **kwargs)


def baseline_team(limits: DriveLimits | None = None, **kwargs) -> CooperativeTeam:
    """The same rule trees and operator, actions chosen uniformly at random, no learning."""
    return CooperativeTeam(limits, learning=False, **kwargs)
