"""The paper's team: a (simulated) human operator and two autonomous robots that learn.

Each tick (section 3.1, Figs. 4 and 5):

* the operator selects the robot nearest the ball (R_t, :mod:`irss_mj.agents.operator`);
* of the other two, the one closer to the opponent's goal is the attacker, the other the
  defender (re-evaluated every tick, with ``role_margin_m`` of hysteresis);
* each autonomous robot runs its rule tree. Ball in front (close, and between the robot
  and the goal it attacks):
  attacker - (any ball at its feet) path to the goal clear: shoot; else pass to R_t; it
  never starts a learned action with the ball at its feet (Fig. 4).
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

from irss_mj._jit import jit
from irss_mj.agents.actions import (
    INTERCEPT,
    ROLE_ACTIONS,
    ActionConfig,
    action_reached,
    action_target,
)
from irss_mj.agents.motion import (
    RECOVERY_STATE,
    DriveLimits,
    RecoveryConfig,
    StuckRecovery,
    drive_to_face,
    recover,
)
from irss_mj.agents.observation import TeamObservation
from irss_mj.agents.operator import INTENTS, OperatorStyle, SimulatedOperator, operator_tick
from irss_mj.agents.qlearning import (
    ACTIONS,
    LearningConfig,
    LinearQ,
    QTable,
    load_qtables,
    make_q,
    save_qtables,
)
from irss_mj.agents.records import field_fields, flat, record, record_dtype
from irss_mj.agents.skills import (
    CLEAR,
    PASS,
    RECEIVE,
    SHOOT,
    SKILLS,
    SkillConfig,
    detour,
    goal_aim,
    meeting_point,
    push_or_hold,
    redirect_face,
    rolls_in,
    skill_aim,
)
from irss_mj.agents.state import StateConfig, attacker_state, defender_state, segment_clear
from irss_mj.field import FIELD, FieldGeometry

ROLE_NONE, ROLE_ATTACKER, ROLE_DEFENDER = -1, 0, 1
#: :func:`team_sense` integer outputs per robot: role, ball in front, skill (a code of
#: :data:`~irss_mj.agents.skills.SKILLS`, -1: a learned action), Table 2 state, then
#: whether each of the role's three actions meets its completion condition's geometry.
K_ROLE, K_FRONT, K_SKILL, K_STATE, K_DONE = 0, 1, 2, 3, 4
#: :func:`team_sense` float outputs per robot: (x, y, pace, face heading) of the skill,
#: then of each action; a face heading of ``NO_FACE`` (beyond pi): none to turn to.
SLOT_SKILL = 0
NO_FACE = 4.0


def team_parts(rules: RuleConfig, state: StateConfig, skills: SkillConfig,
               actions: ActionConfig, limits: DriveLimits, geometry: FieldGeometry,
               recovery: RecoveryConfig) -> dict:
    """The parts of the team's record (:data:`TEAM`): its configs by name, the field, the
    shot's aim, the cosine of the front angle and the drive."""
    gx, gy = goal_aim(geometry).tolist()
    # the shot's aim; a ball is in when its centre is one radius past the line inside
    # the mouth (irss_mj/field.py)
    goal = {"x": gx, "y": gy, "line_x": geometry.half_length + geometry.ball_radius_m,
            "mouth_m": geometry.half_goal_width - geometry.ball_radius_m}
    return {"field": field_fields(geometry), "goal": goal, "rules": rules,
            "front_cos": math.cos(math.radians(rules.front_half_angle_deg)),
            "redirect_min_turn_rad": math.radians(rules.redirect_min_turn_deg), "state": state,
            "skills": skills, "actions": actions, "drive": limits.drive(),
            "recovery": recovery}


@jit
def team_sense(own, own_velocity, other, ball, ball_velocity, human, roles, receiving,
               params, out_i, out_f):
    """One tick of the paper's team but its learning: situation, roles, rule trees, Table 2
    state and every Table 1 action's target.

    ``roles`` (n,): each robot's role last tick (``ROLE_*``); ``receiving`` (n,): 1 for a
    robot receiving a pass (or striking the ball it received) last tick, updated here.
    Fills, per robot, ``out_i``
    (n, 7) at ``K_*`` and ``out_f`` (n, 4, 4): the skill's and the three actions' drive
    targets and paces. The operated robot ``human`` gets ``ROLE_NONE``. ``params``: the
    team's record (:meth:`CooperativeTeam.params`).
    """
    c = params.view(TEAM)[0]
    n = own.shape[0]
    bx, by = ball[0], ball[1]
    bvx, bvy = ball_velocity[0], ball_velocity[1]
    hx, hy, hth = own[human, 0], own[human, 1], own[human, 2]
    hvx, hvy = own_velocity[human, 0], own_velocity[human, 1]
    gx, gy = c.goal.x, c.goal.y
    # O_b, O_t: the opponents nearest the ball and R_t (first of equals); with nobody to
    # mark, the stand-in is the attacked goal
    ox, oy, mx, my = gx, gy, gx, gy
    db = dt = 0.0
    for k in range(other.shape[0]):
        px, py = other[k, 0], other[k, 1]
        d = (px - bx) ** 2 + (py - by) ** 2
        if k == 0 or d < db:
            ox, oy, db = px, py, d
        d = (px - hx) ** 2 + (py - hy) ** 2
        if k == 0 or d < dt:
            mx, my, dt = px, py, d
    # roles: the autonomous robot closer to the attacked goal attacks (with hysteresis)
    a0 = a1 = -1
    for i in range(n):
        out_i[i, K_ROLE] = ROLE_NONE
        if i == human:
            receiving[i] = 0
        else:
            if a0 < 0:
                a0 = i
            else:
                a1 = i
    if a1 < 0:
        if a0 >= 0:
            out_i[a0, K_ROLE] = ROLE_ATTACKER
    else:
        d0 = math.hypot(gx - own[a0, 0], own[a0, 1])
        d1 = math.hypot(gx - own[a1, 0], own[a1, 1])
        first = d0 < d1
        margin = c.rules.role_margin_m
        if roles[a0] == ROLE_ATTACKER and roles[a1] == ROLE_DEFENDER:
            first = first or d1 + margin > d0
        elif roles[a0] == ROLE_DEFENDER and roles[a1] == ROLE_ATTACKER:
            first = first and not d0 + margin > d1
        out_i[a0, K_ROLE] = ROLE_ATTACKER if first else ROLE_DEFENDER
        out_i[a1, K_ROLE] = ROLE_DEFENDER if first else ROLE_ATTACKER
    width = c.state.clear_width_m
    round_step = c.skills.round_step_deg * math.pi / 180.0
    mouth = c.field.half_goal_width + c.skills.standoff_m  # own_line_aim's mouth band
    for i in range(n):
        role = out_i[i, K_ROLE]
        if role == ROLE_NONE:
            continue
        x, y, th = own[i, 0], own[i, 1], own[i, 2]
        attacker = role == ROLE_ATTACKER
        # the ball in front: close, and (for the defender) within the front angle of the
        # way to the goal; the attacker never leaves the ball at its feet to a learned
        # action (push_target takes it round a ball on the wrong side)
        rx, ry = bx - x, by - y
        d = math.hypot(rx, ry)
        front = d < c.rules.front_distance_m and (attacker or (
            rx * (gx - x) + ry * (gy - y) >= c.front_cos * d * math.hypot(gx - x, gy - y)))
        out_i[i, K_FRONT] = 1 if front else 0
        skill = -1
        qx = qy = 0.0
        face = NO_FACE
        coming = False
        v2 = bvx * bvx + bvy * bvy
        if attacker and v2 > c.rules.receive_min_speed ** 2:  # a pass coming to it
            t = -(rx * bvx + ry * bvy) / v2
            qx, qy = bx + bvx * t, by + bvy * t
            coming = (0.0 < t <= c.rules.receive_horizon_s
                      and math.hypot(qx - x, qy - y) < c.rules.receive_lane_m)
            if coming:  # turn it at the goal off a face where its path passes
                speed = math.sqrt(v2)
                ux, uy = gx - qx, gy - qy
                n_u = max(math.hypot(ux, uy), 1e-9)
                mx_, my_, turn = redirect_face(bvx / speed, bvy / speed, ux / n_u, uy / n_u,
                                               c.skills.ball_robot_restitution)
                if turn >= c.redirect_min_turn_rad:  # the spot square off the path
                    face = math.atan2(my_, mx_)  # from the robot: the ball meets the
                    cf = c.skills.face_contact_m  # face's centre upstream of its foot
                    back = cf * (mx_ * bvx + my_ * bvy) / speed
                    qx += back * bvx / speed - cf * mx_
                    qy += back * bvy / speed - cf * my_
                    skill = RECEIVE
        if attacker and not coming and rolls_in(bx, by, bvx, bvy,
                                                c.skills.ball_deceleration_mps2,
                                                c.goal.line_x, c.goal.mouth_m):
            skill = RECEIVE  # a ball rolling into the goal is left alone: stand
            qx, qy, face = x, y, th
        elif skill >= 0:
            pass  # a ball still rolling at its face is not yet at its feet
        elif front:  # Figs. 4 and 5
            if attacker:  # shoot if the path is clear, else pass to R_t
                skill = SHOOT if segment_clear(bx, by, gx, gy, other, width) else PASS
            else:  # pass to R_t ahead with an open lane, else clear
                human_ahead = hx > bx and segment_clear(bx, by, hx, hy, other, width)
                skill = PASS if human_ahead else CLEAR
        elif coming or (attacker and receiving[i] == 1 and
                        v2 > c.rules.receive_min_speed ** 2):  # strike it on its way
            qx, qy, tm = meeting_point(x, y, bx, by, bvx, bvy, gx, gy,
                                       c.actions.speed.intercept, c)
            if coming or tm >= 0.0:
                qx, qy = push_or_hold(x, y, qx, qy, gx, gy, bx, by, c.skills.standoff_m,
                                      c.skills.through_m, round_step, c.field.half_length,
                                      c.field.half_width, mouth, c.skills.ball_clearance_m)
                skill = RECEIVE
        out_i[i, K_SKILL] = skill
        receiving[i] = 1 if skill == RECEIVE or (attacker and receiving[i] == 1 and front) \
            else 0
        for k in range(4):
            out_f[i, k, 3] = NO_FACE
        if skill == RECEIVE:  # a one-timer: a face in its path, or a strike on its way
            out_f[i, SLOT_SKILL, 0], out_f[i, SLOT_SKILL, 1] = qx, qy
            out_f[i, SLOT_SKILL, 2] = c.actions.speed.intercept
            out_f[i, SLOT_SKILL, 3] = face
        elif skill >= 0:  # push the ball where the robot can meet it (a moving ball,
            # such as a pass just received, is struck on its way: a one-timer)
            ax, ay, speed = skill_aim(skill, bx, by, hx, hy, hvx, hvy, c)
            pbx, pby, _ = meeting_point(x, y, bx, by, bvx, bvy, ax, ay, speed, c)
            ax, ay, speed = skill_aim(skill, pbx, pby, hx, hy, hvx, hvy, c)
            tx, ty = push_or_hold(x, y, pbx, pby, ax, ay, bx, by, c.skills.standoff_m,
                                  c.skills.through_m, round_step, c.field.half_length,
                                  c.field.half_width, mouth, c.skills.ball_clearance_m)
            out_f[i, SLOT_SKILL, 0], out_f[i, SLOT_SKILL, 1] = tx, ty
            out_f[i, SLOT_SKILL, 2] = speed
        if attacker:
            out_i[i, K_STATE] = attacker_state(x, y, th, hx, hy, hth, mx, my, bx, by, bvx,
                                               other, c)
        else:
            out_i[i, K_STATE] = defender_state(x, y, th, hx, hy, ox, oy, bx, by, bvx, c)
        for k in range(3):
            action = ROLE_ACTIONS[0 if attacker else 1, k]
            tx, ty, pace = action_target(action, attacker, x, y, bx, by, bvx, bvy, hx, hy,
                                         mx, my, ox, oy, c)
            out_i[i, K_DONE + k] = 1 if action_reached(action, x, y, bx, by, tx, ty, c) else 0
            if action != INTERCEPT:  # a spot, not a push: drive round the ball
                tx, ty = detour(x, y, tx, ty, bx, by, c.skills.ball_clearance_m)
            out_f[i, 1 + k, 0], out_f[i, 1 + k, 1], out_f[i, 1 + k, 2] = tx, ty, pace


@jit
def team_think(own, own_velocity, other, ball, ball_velocity, human, seen, operator_state,
               draws, operator_params, human_wheels, roles, receiving, params, out_i, out_f):
    """The simulated operator's tick (:func:`irss_mj.agents.operator.operator_tick`, its
    wheels into ``human_wheels``) and, with teammates, :func:`team_sense`, in one compiled
    call (each call from Python costs its dispatch); returns the operator's intent code."""
    code = operator_tick(own, own_velocity, other, ball[:2], human, seen, operator_state,
                         draws, operator_params, human_wheels)
    if own.shape[0] > 1:
        team_sense(own, own_velocity, other, ball, ball_velocity, human, roles, receiving,
                   params, out_i, out_f)
    return code


@jit
def team_drive(own, velocity, targets, slot, human, human_wheels, recovery_state, params,
               out):
    """Wheel commands ``out`` (n, 2): each autonomous robot toward ``targets[i, slot[i]]``,
    the operated one ``human_wheels``, then stuck recovery for all."""
    c = params.view(TEAM)[0]
    d = c.drive
    for i in range(own.shape[0]):
        if i == human:
            out[i, 0], out[i, 1] = human_wheels[0], human_wheels[1]
        else:
            k = slot[i]
            out[i, 0], out[i, 1] = drive_to_face(own[i, 0], own[i, 1], own[i, 2],
                                                 targets[i, k, 0], targets[i, k, 1],
                                                 targets[i, k, 3], targets[i, k, 2],
                                                 d.max_wheel_speed, d.half_track_gain,
                                                 d.slow_radius_m, c.rules.face_arrive_m
                                                 if targets[i, k, 3] < NO_FACE else -1.0)
    recover(own, velocity, out, recovery_state.view(RECOVERY_STATE), c.recovery)


@dataclasses.dataclass(frozen=True)
class RuleConfig:
    """The rule trees' conditions (metres, degrees, seconds)."""

    front_distance_m: float = 0.12  #: the ball is "in front" this close ...
    front_half_angle_deg: float = 45.0  #: ... within this angle of the way to the goal
    role_margin_m: float = 0.05  #: the defender must be this much closer to take over
    credit_window_s: float = 3.0  #: a goal also credits an action evaluated this recently
    #: receive (our extension): the attacker meets a ball moving faster than this (m/s)
    #: whose path passes within ``receive_lane_m`` of it within ``receive_horizon_s``
    receive_min_speed: float = 0.3
    receive_lane_m: float = 0.15
    receive_horizon_s: float = 1.5
    #: a pass coming to it that must turn at least this much to go at the goal is turned
    #: off a still face (a redirect); less, and the face would be near grazing: struck
    redirect_min_turn_deg: float = 5.0
    face_arrive_m: float = 0.02  #: at the redirect spot within this: turn the face


#: the schema of the team's record (its configs' defaults fix the names and types)
TEAM = record_dtype(**team_parts(RuleConfig(), StateConfig(), SkillConfig(), ActionConfig(),
                                 DriveLimits(), FIELD, RecoveryConfig()))


@dataclasses.dataclass(slots=True)
class _Robot:
    """Decision state of one autonomous robot slot."""

    role: str | None = None
    action: int = -1  #: index into ACTIONS[role]; -1: none in progress
    state: int = -1
    started_s: float = 0.0
    front: bool = False
    skill: str | None = None  #: the rule-tree skill this tick: shoot, pass, clear
    last: tuple | None = None  #: (role, state, action, time) of the last evaluation
    seen: int = -1  #: its Table 2 state on the last tick it had a role (raw index)


#: How a learned action can end; each is an eq. (1) update (``goal``: terminal, with the
#: goal's fitness; the others g = 0 and the bootstrap of the state reached).
ENDINGS = ("completed", "time_limit", "ball_at_feet", "takeover", "role_change", "goal",
           "game_end")
#: Who touched the ball last before a goal, in the team's goal log: the robot last in
#: contact with the ball (the simulator's contacts, :attr:`TeamObservation.ball_contact`)
#: with its role when it touched it.
TOUCHERS = ("operator", "attacker", "defender", "opponent", "none")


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
        self.tables: dict[str, QTable | LinearQ] = {
            role: make_q(role, self.learning_config) for role in ACTIONS}
        self.games_played = 0
        self.dt = 1 / 60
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
        self._pack()
        self._roles = np.full(n_robots, ROLE_NONE, dtype=np.int64)
        self._receiving = np.zeros(n_robots, dtype=np.int64)
        self._sense_i = np.zeros((n_robots, K_DONE + 3), dtype=np.int64)
        self._sense_f = np.zeros((n_robots, 4, 4))
        self._slot = np.zeros(n_robots, dtype=np.int64)
        self._human_wheels = np.zeros(2)  #: the simulated operator's wheels (team_think)
        self.time_s = 0.0
        self._log = {"started": {r: [0] * len(a) for r, a in ACTIONS.items()},
                     "learning": {r: {"evaluations": 0, "dropped": 0, "states": 0,
                                      "ended": dict.fromkeys(ENDINGS, 0)} for r in ACTIONS},
                     "skills": dict.fromkeys(SKILLS, 0), "credited": 0,
                     "goal_log": []}
        self._last_touch = "none"
        self._human = -1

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
            self._pack()
        bx, by = float(ball[0]), float(ball[1])
        human = self.operator.select([math.hypot(x - bx, y - by) for x, y, _ in own.tolist()])
        taken = self.robots[human]
        if taken.role is not None:  # the operator takes this robot over
            if taken.action >= 0:
                self._evaluate(taken, self.state_index(taken.role, taken.seen),
                               self._takeover_ending(taken, own[human], bx, by))
            taken.role, taken.front = None, False
            self._roles[human] = ROLE_NONE
        operator = self.operator
        if isinstance(operator, SimulatedOperator):  # its pass leads the teammate
            other = obs.other_pose
            code = team_think(own, obs.own_velocity, other, ball, obs.ball_velocity, human,
                              *operator.tick_arguments(own, other), self._human_wheels,
                              self._roles, self._receiving, self._params, self._sense_i,
                              self._sense_f)
            operator.intent = INTENTS[code]
            human_wheels = self._human_wheels
        else:  # an operator with the plain protocol (a person: irss_mj.play)
            human_wheels = np.asarray(operator.act(own, obs.other_pose, ball), dtype=float)
            if n > 1:
                team_sense(own, obs.own_velocity, obs.other_pose, ball, obs.ball_velocity,
                           human, self._roles, self._receiving, self._params, self._sense_i,
                           self._sense_f)
        if n > 1:
            slot = self._slot
            for i, flags in enumerate(self._sense_i.tolist()):
                if i != human:
                    slot[i] = self._decide(i, flags)
        out = np.empty((n, 2))
        team_drive(own, obs.own_velocity, self._sense_f, self._slot, human, human_wheels,
                   self.recovery.state_flat, self._params, out)
        self._human = human
        return out

    def observe(self, obs: TeamObservation, reward: float) -> None:
        who = obs.ball_contact  # in contact during the step just played
        if who >= 0:  # with the roles of the tick that commanded the step
            self._last_touch = ("operator" if who == self._human
                                else self.robots[who].role or "none")
        elif who == -1:
            self._last_touch = "opponent"
        if not reward:
            return
        other_team = "opponent" if obs.team == "ally" else "ally"
        self._log["goal_log"].append({"time_s": round(self.time_s, 4),
                                      "team": obs.team if reward > 0 else other_team,
                                      "last_touch": self._last_touch})
        self._last_touch = "none"  # kickoff
        for r in self.robots:
            if r.action >= 0:  # section 3.3: the action in progress, a terminal update
                self._update(r.role, r.state, r.action, reward, None)
                self._count_end(r.role, "goal")
            elif r.last is not None and self.time_s - r.last[3] <= self.rules.credit_window_s:
                self._update(r.last[0], r.last[1], r.last[2], reward, None)
            else:
                continue
            self._log["credited"] += 1
            r.action, r.last = -1, None  # kickoff: every robot starts afresh

    def end_game(self, stats: dict) -> None:
        """The game's end also ends the actions in progress (g = 0, the state reached);
        the game's log gets each role's counts."""
        for r in self.robots:
            if r.role is not None and r.action >= 0:
                self._evaluate(r, self.state_index(r.role, r.seen), "game_end")
        self.games_played += 1
        self._log["q_states"] = {role: len(t) for role, t in self.tables.items()}
        for role, counts in self._log["learning"].items():
            counts["states"] = len(self.tables[role])
            counts["dropped"] = sum(self._log["started"][role]) - counts["evaluations"]
        self.game_log.append(self._log)

    def _takeover_ending(self, r: _Robot, pose, bx: float, by: float) -> str:
        """Table 1: an intercept that got the ball or a wait that received it is complete
        when the operator takes the robot over; any other action ends by the takeover."""
        action = ACTIONS[r.role][r.action]
        d = math.hypot(bx - float(pose[0]), by - float(pose[1]))
        if (action == "intercept" and d < self.actions.possession_m
                or action == "wait_for_pass" and d < self.actions.receive_radius_m):
            return "completed"
        return "takeover"

    def params(self) -> np.ndarray:
        """The team's record for :func:`team_sense` and :func:`team_drive`, as the float
        view they take (:func:`irss_mj.agents.records.flat`)."""
        return flat(record(dtype=TEAM, **team_parts(
            self.rules, self.state_config, self.skills, self.actions, self.limits,
            self.field, self.recovery.config)))

    def _pack(self) -> None:
        """The record and the actions' timing from the configs as they are now."""
        self._params = self.params()
        self._packed_from = (self.rules, self.state_config, self.skills, self.actions,
                             self.limits)
        #: per role, each action's time limit (s), and the shortest duration (s)
        self._limit_s = {role: tuple(self.actions.limit(a) for a in names)
                         for role, names in ACTIONS.items()}
        self._min_duration_s = self.actions.min_duration_s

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

    def _count_end(self, role: str, ending: str) -> None:
        counts = self._log["learning"][role]
        counts["evaluations"] += 1
        counts["ended"][ending] += 1

    def _evaluate(self, r: _Robot, next_state: int, ending: str) -> None:
        """Eq. (1) for the action in progress: g = 0, J of ``next_state``."""
        self._update(r.role, r.state, r.action, 0.0, next_state)
        r.last = (r.role, r.state, r.action, self.time_s)
        r.action = -1
        self._count_end(r.role, ending)

    def _decide(self, i: int, flags: list[int]) -> int:
        """Figs. 4 and 5 for autonomous robot ``i`` on this tick's ``team_sense`` (its row
        ``flags``); returns the slot of ``_sense_f`` it drives to (the skill's or its
        action's)."""
        r = self.robots[i]
        role = _ROLE_NAMES[flags[K_ROLE]]
        self._roles[i] = flags[K_ROLE]
        if r.role != role:  # a new role ends the old role's action at the state it reached
            if r.role is not None and r.action >= 0:
                self._evaluate(r, self.state_index(r.role, r.seen), "role_change")
            r.role, r.action = role, -1
        front = flags[K_FRONT] == 1
        state = flags[K_STATE]  # Table 2, as the learner sees it: state_index
        r.seen = state
        if front and not r.front and r.action >= 0:  # the ball came to its feet: evaluate
            got = ACTIONS[role][r.action] in ("intercept", "wait_for_pass")  # Table 1
            self._evaluate(r, self.state_index(role, state),
                           "completed" if got else "ball_at_feet")
        r.front = front
        code = flags[K_SKILL]
        if code >= 0:
            skill = SKILLS[code]
            if skill != r.skill:
                self._log["skills"][skill] += 1
            r.skill = skill
            return SLOT_SKILL
        r.skill = None
        if r.action < 0:
            self._start(r, role, self.state_index(role, state))
        elapsed = self.time_s - r.started_s
        done = elapsed >= self._min_duration_s and flags[K_DONE + r.action] == 1
        if done or elapsed >= self._limit_s[role][r.action]:
            state = self.state_index(role, state)
            self._evaluate(r, state, "completed" if done else "time_limit")
            self._start(r, role, state)
        return 1 + r.action


_ROLE_NAMES = {ROLE_NONE: None, ROLE_ATTACKER: "attacker",
               ROLE_DEFENDER: "defender"}


def learning_team(limits: DriveLimits | None = None, **kwargs) -> CooperativeTeam:
    """The paper's learning team (Q-learning autonomous robots)."""
    return CooperativeTeam(limits, learning=True, **kwargs)


def baseline_team(limits: DriveLimits | None = None, **kwargs) -> CooperativeTeam:
    """The same rule trees and operator, actions chosen uniformly at random, no learning."""
    return CooperativeTeam(limits, learning=False, **kwargs)
