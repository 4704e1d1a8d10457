"""The simulated human operator of section 4.2 of the paper.

1. It selects and operates the robot nearest to the ball (with hysteresis, as a person
   does: another robot must be nearer by ``switch_margin_m`` for ``switch_hold_s``, and
   it never lets go of a robot that has the ball).
2. When it has the ball it dribbles toward the opponent's goal, and shoots when close.
3. When the path to the opponent's goal is not clear it passes to the nearest teammate.

Beyond these three rules (our extensions, named as such in docs/agents.md): the pass
leads the teammate (:func:`irss_mj.agents.skills.lead_point`, from its velocity as seen),
and after a pass the operator leaves the robot it passed to under autonomous control for
``pass_grace_s`` (it selects another robot meanwhile), so that robot can receive and shoot;
meanwhile it lets go of the stick of the robot that passed (strike and release:
``release_after_pass``), so the ball rolls free instead of being pushed and chased.

Operators differ (:class:`OperatorStyle`): skill (stick precision and pace), reaction
delay (it acts on what it saw ``reaction_s`` ago), aggression (shoots from farther,
through narrower gaps, dribbles faster) and a bias to pass even when it could go alone
(the Case 2 operator passes first, then plays alone: :meth:`SimulatedOperator.set_style`
or a team's ``style_schedule``). Its output is a joystick command in field coordinates,
turned into wheel commands by :func:`irss_mj.agents.teleop.stick_to_wheels` through the
robot's sensed pose, as for a person. One compiled call per tick (:func:`operator_tick`).
Positions are in the team view.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from irss_mj._jit import jit
from irss_mj.agents.motion import DriveLimits
from irss_mj.agents.records import field_fields, flat, record, record_dtype
from irss_mj.agents.skills import SkillConfig, lead_point, push_target
from irss_mj.agents.state import segment_clear
from irss_mj.agents.teleop import DEAD_ZONE, stick_to_wheels
from irss_mj.field import FIELD, FieldGeometry

#: pre-drawn random numbers per block (the operator draws one normal per tick)
BLOCK = 1024
#: the operator's intents, by code (release: the stick let go after a pass, our extension)
INTENTS = ("chase", "pass", "shoot", "dribble", "release")
CHASE, PASS, SHOOT, DRIBBLE, RELEASE = range(5)


@dataclasses.dataclass(frozen=True)
class OperatorStyle:
    """How one operator plays.

    skill: 0 to 1; the stick direction wanders by (1 - skill) x 0.5 rad (slowly varying
    noise) and the pace is (0.6 + 0.4 skill) of the intended one. reaction_s: perception
    delay. aggression: 0 to 1; shooting range 0.35 + 0.4 x aggression m, the gap it
    shoots through narrows by up to half, dribble pace + 0.6 x aggression m/s.
    pass_bias: chance, drawn once per possession, of passing even on a clear path.
    """

    skill: float = 0.8
    reaction_s: float = 0.15
    aggression: float = 0.5
    pass_bias: float = 0.0
    switch_margin_m: float = 0.05
    switch_hold_s: float = 0.3
    has_ball_m: float = 0.11
    clear_width_m: float = 0.08
    #: after a pass, the robot passed to stays autonomous this long (our extension: about
    #: the pass's travel time over 0.3-0.6 m plus a shot's start)
    pass_grace_s: float = 1.0
    #: strike and release (our extension): during the grace time the passer's stick is
    #: neutral (its robot stops), so the ball rolls free to the receiver
    release_after_pass: bool = True
    #: ... and the pass itself is a strike: once lined up it drives through for this long,
    #: then lets go: the push law's standoff plus its drive through (0.075 + 0.15 m) from
    #: rest at the robot's 5 m/s^2 (SkillConfig.robot_accel_mps2)
    pass_strike_s: float = 0.3

    def __post_init__(self) -> None:
        for name in ("skill", "aggression", "pass_bias"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if self.reaction_s < 0 or self.switch_hold_s < 0 or self.pass_grace_s < 0:
            raise ValueError("reaction_s, switch_hold_s and pass_grace_s must be >= 0")


def operator_parts(style: OperatorStyle, skills: SkillConfig, limits: DriveLimits,
                   geometry: FieldGeometry, control_dt: float = 1 / 60) -> dict:
    """The parts of the operator's record (:data:`OPERATOR`)."""
    return {"style": style, "skills": skills, "field": field_fields(geometry),
            "drive": limits.drive(), "dead_zone": DEAD_ZONE, "control_dt": control_dt}


#: the schemas of the operator's record and of its state (ring buffer, possession, the
#: hand's aim error, the pre-drawn numbers' next indices, the teammate of the last pass)
OPERATOR = record_dtype(**operator_parts(OperatorStyle(), SkillConfig(), DriveLimits(), FIELD))
OPERATOR_STATE_FIELDS = {"head": 0, "count": 0, "had_ball": 0, "pass_intent": 0,
                         "aim_noise": 0.0, "next_normal": 0, "next_uniform": 0,
                         "pass_mate": -1, "hold": 0, "strike_ticks": 0}
OPERATOR_STATE = record_dtype(**OPERATOR_STATE_FIELDS)


@jit
def operator_tick(own, own_velocity, other, ball, robot, seen, state, draws, params, out):
    """Wheel commands ``out`` (2,) of the operated robot ``robot``; returns the intent's
    code in :data:`INTENTS`.

    ``seen`` (cap, 2 n + j + 1, 3) holds the last ``cap`` ticks' views (a ring buffer; each
    row: the n own poses, their n velocities, the j other poses, then the ball's x, y);
    the operator acts on the oldest, ``reaction_s`` ago. ``state[0]``: the ring's head and
    fill, whether it held the ball last tick, the pass intent of this possession, the
    stick's AR(1) aim error, the next pre-drawn normal (``draws[0]``) and uniform
    (``draws[1]``; the caller refills them) and the teammate of the last pass
    (``pass_mate``) and ``hold`` (1: it has just passed with this robot and lets the stick
    go, :data:`RELEASE`, unless the ball is back at it). ``params[0]``: the style,
    skills, field and drive (:meth:`SimulatedOperator.params`). Few arguments: each one
    costs the call's dispatch from Python about 0.2 us.
    """
    c, s = params.view(OPERATOR)[0], state.view(OPERATOR_STATE)[0]
    st = c.style
    cap = seen.shape[0]
    n, j = own.shape[0], other.shape[0]
    head = s.head
    seen[head, :n] = own
    seen[head, n:2 * n] = own_velocity
    seen[head, 2 * n:2 * n + j] = other
    seen[head, 2 * n + j, 0], seen[head, 2 * n + j, 1] = ball[0], ball[1]
    count = min(s.count + 1, cap)
    s.count = count
    oldest = (head - count + 1) % cap
    s.head = (head + 1) % cap
    row = seen[oldest]
    mine, mine_v, theirs = row[:n], row[n:2 * n], row[2 * n:2 * n + j]
    bx, by = row[2 * n + j, 0], row[2 * n + j, 1]
    x, y = mine[robot, 0], mine[robot, 1]
    gx, gy = c.field.half_length + 0.05, 0.0
    aggression = st.aggression
    has_ball = math.hypot(bx - x, by - y) < st.has_ball_m
    if has_ball and s.had_ball == 0:  # a new possession: decide once to pass
        s.pass_intent = 1 if draws[1, s.next_uniform] < st.pass_bias else 0
        s.next_uniform += 1
    s.had_ball = 1 if has_ball else 0
    if s.hold == 1 and not has_ball:  # strike and release: the pass rolls free
        out[0] = out[1] = 0.0
        return RELEASE
    through = c.skills.through_m
    ax, ay = gx, gy
    if not has_ball:
        intent, speed = CHASE, 1.6 + 0.6 * aggression
    else:
        width = st.clear_width_m * (1.0 - 0.5 * aggression)
        clear = segment_clear(bx, by, gx, gy, theirs, width)
        mate, best = -1, 0.0  # the nearest teammate (first of equals)
        for i in range(mine.shape[0]):
            if i != robot:
                d = math.hypot(mine[i, 0] - x, mine[i, 1] - y)
                if mate < 0 or d < best:
                    mate, best = i, d
        if mate >= 0 and (s.pass_intent == 1 or not clear):
            intent, speed = PASS, c.skills.pass_speed
            sk = c.skills
            pace = sk.strike_ball_speed_mps if st.release_after_pass else sk.pass_speed
            ax, ay = lead_point(bx, by, mine[mate, 0], mine[mate, 1], mine_v[mate, 0],
                                mine_v[mate, 1], pace, sk.ball_deceleration_mps2,
                                sk.lead_horizon_s)
            s.pass_mate = mate
        elif math.hypot(gx - bx, gy - by) < 0.35 + 0.4 * aggression:
            intent, speed = SHOOT, c.skills.shoot_speed
        else:
            intent, speed = DRIBBLE, c.skills.dribble_speed + 0.6 * aggression
            through = 0.5 * c.skills.through_m
    tx, ty = push_target(x, y, bx, by, ax, ay, c.skills.standoff_m, through)
    if intent == PASS and st.release_after_pass:  # a strike, then the stick let go
        lined_up = (tx - bx) * (ax - bx) + (ty - by) * (ay - by) > 0
        if lined_up or s.strike_ticks > 0:
            s.strike_ticks += 1
        struck = s.strike_ticks * c.control_dt
        if struck >= st.pass_strike_s + st.pass_grace_s:  # missed: line up again
            s.strike_ticks = 0
        elif struck >= st.pass_strike_s:
            out[0] = out[1] = 0.0
            return RELEASE
    else:
        s.strike_ticks = 0
    # press the kick button once lined up for a shot (push point past the ball)
    kick = intent == SHOOT and (tx - bx) * (ax - bx) + (ty - by) * (ay - by) > 0
    # the stick a person gives: toward the target, easing off within 12 cm, with the
    # slowly varying aim error of an imperfect hand (AR(1), about 0.3 s memory)
    dx, dy = tx - x, ty - y
    d = math.hypot(dx, dy)
    skill = st.skill
    gain = speed * (0.6 + 0.4 * skill) * min(d / 0.12, 1.0) / max(d, 1e-9)
    s.aim_noise = 0.95 * s.aim_noise + 0.31 * draws[0, s.next_normal]
    s.next_normal += 1
    a = (1.0 - skill) * 0.5 * s.aim_noise
    co, si = math.cos(a), math.sin(a)
    out[0], out[1] = stick_to_wheels(own[robot, 2], gain * (co * dx - si * dy),
                                     gain * (si * dx + co * dy), kick, c.drive.max_wheel_speed,
                                     c.drive.half_track_gain, c.dead_zone)
    return intent


class SimulatedOperator:
    """Drives one robot of a team (the one it selects) through ground-frame teleoperation."""

    def __init__(self, style: OperatorStyle | None = None, limits: DriveLimits | None = None,
                 skills: SkillConfig | None = None, geometry: FieldGeometry = FIELD,
                 control_dt: float = 1 / 60) -> None:
        self.limits = limits or DriveLimits()
        self.skills = skills or SkillConfig()
        self.field = geometry
        self.dt = control_dt
        self.set_style(style or OperatorStyle())
        self.reset(np.random.default_rng(0))

    def set_style(self, style: OperatorStyle) -> None:
        """Change how the operator plays, from the next tick on."""
        self.style = style
        self._delay = int(round(style.reaction_s / self.dt))
        self._seen = None  # the delayed view restarts (allocated on the next act)

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        # Two streams: the hand's aim noise (one normal per tick) and the pass decisions
        # (one uniform per possession), drawn ahead in blocks for the compiled tick.
        self._noise_rng, self._choice_rng = rng.spawn(2)
        self._draws = np.zeros((2, BLOCK))  #: the aim noise's normals, the pass uniforms
        self.robot = -1  #: index of the operated robot in the team (R_t)
        self._challenger, self._challenge_s = -1, 0.0
        #: the delayed views (allocated on the next act) and the team shapes they are for
        self._seen = self._seen_own = self._seen_other = None
        self._state = record(dtype=OPERATOR_STATE, **OPERATOR_STATE_FIELDS)
        self._state_flat = flat(self._state)
        #: the draw counters as plain array views of the record's fields (a field looked
        #: up by name from Python costs about a microsecond; these are read every tick)
        self._next_draw = (self._state["next_normal"], self._state["next_uniform"])
        self._next_draw[0][0] = self._next_draw[1][0] = BLOCK  # none drawn yet
        self._hold, self._pass_mate = self._state["hold"], self._state["pass_mate"]
        self._grace_robot, self._grace_left_s = -1, 0.0
        self._passer = -1  #: the robot that made the last pass
        self._packed = None
        self.intent = "chase"  #: what it is doing: chase, dribble, shoot, pass or release

    # ---- selection ---------------------------------------------------------------------
    def select(self, ball_distance) -> int:
        """The robot it operates, given each own robot's distance to the ball (now); a robot
        it has just passed to is not taken while its grace time runs."""
        st = self.style
        grace = self._grace_left_s - self.dt
        grace = self._grace_left_s = grace if grace >= 0.0 else 0.0
        robot, n = self.robot, len(ball_distance)
        intent = self.intent  # the pass, or the strike's release (not the hold)
        if ((intent == "pass" or intent == "release" and self._hold[0] == 0)
                and grace <= 0 and 0 <= robot < n
                and ball_distance[robot] >= st.has_ball_m):  # the pass is away
            self._grace_robot = int(self._pass_mate[0])
            grace = self._grace_left_s = st.pass_grace_s
            self._passer = robot
        spare = self._grace_robot if grace > 0 else -1
        nearest, best = robot, None  # the nearest but the spare one (first of equals)
        for i, d in enumerate(ball_distance):
            if i != spare and (best is None or d < best):
                nearest, best = i, d
        if robot < 0 or robot >= n:
            self.robot = nearest
        elif nearest != robot and ball_distance[robot] >= st.has_ball_m and (
                ball_distance[nearest] + st.switch_margin_m < ball_distance[robot]):
            if nearest != self._challenger:
                self._challenger, self._challenge_s = nearest, 0.0
            self._challenge_s += self.dt
            if self._challenge_s >= st.switch_hold_s:
                self.robot = nearest
                self._challenger = -1
        else:
            self._challenger = -1
        self._hold[0] = st.release_after_pass and grace > 0 and self.robot == self._passer
        return self.robot

    # ---- play --------------------------------------------------------------------------
    def params(self) -> np.ndarray:
        """The record of :func:`operator_tick`: style, skills, field and drive by name."""
        return flat(record(dtype=OPERATOR, **operator_parts(self.style, self.skills,
                                                            self.limits, self.field,
                                                            self.dt)))

    def tick_arguments(self, own: np.ndarray, other: np.ndarray) -> tuple:
        """The arguments of :func:`operator_tick` between the robot and ``out``: the
        delayed views' ring buffer (for views of ``own``'s and ``other``'s shapes), the
        state, the pre-drawn numbers (refilled when used up) and the record."""
        packed = self._packed
        if packed is None or packed[0] is not self.style:
            packed = self._packed = (self.style, self.params())
        seen = self._seen
        if seen is None or own.shape != self._seen_own or other.shape != self._seen_other:
            seen = self._seen = np.empty((self._delay + 1, 2 * len(own) + len(other) + 1, 3))
            self._seen_own, self._seen_other = own.shape, other.shape
            self._state["head"] = self._state["count"] = 0
        next_normal, next_uniform = self._next_draw
        if next_normal[0] >= BLOCK:
            self._draws[0] = self._noise_rng.standard_normal(BLOCK)
            next_normal[0] = 0
        if next_uniform[0] >= BLOCK:
            self._draws[1] = self._choice_rng.random(BLOCK)
            next_uniform[0] = 0
        return seen, self._state_flat, self._draws, packed[1]

    def act(self, own: np.ndarray, other: np.ndarray, ball: np.ndarray,
            own_velocity: np.ndarray | None = None) -> np.ndarray:
        """Wheel commands (left, right) for the operated robot (call :meth:`select` first);
        ``own_velocity`` (k, 3) lets a pass lead its receiver (zeros: aim at it)."""
        if own_velocity is None:
            own_velocity = np.zeros_like(own)
        out = np.empty(2)
        code = operator_tick(own, own_velocity, other, ball[:2], self.robot,
                             *self.tick_arguments(own, other), out)
        self.intent = INTENTS[code]
        return out
