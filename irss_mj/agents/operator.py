"""The simulated human operator of section 4.2 of the paper.

1. It selects and operates the robot nearest to the ball (with hysteresis, as a person
   does: another robot must be nearer by ``switch_margin_m`` for ``switch_hold_s``, and
   it never lets go of a robot that has the ball).
2. When it has the ball it dribbles toward the opponent's goal, and shoots when close.
3. When the path to the opponent's goal is not clear it passes to the nearest teammate.

Operators differ (:class:`OperatorStyle`): skill (stick precision and pace), reaction
delay (it acts on what it saw ``reaction_s`` ago), aggression (shoots from farther,
through narrower gaps, dribbles faster) and a bias to pass even when it could go alone
(the Case 2 operator passes first, then plays alone: :meth:`SimulatedOperator.set_style`
or a team's ``style_schedule``). Its output is a joystick command in field coordinates,
turned into wheel commands by :func:`irss_mj.agents.teleop.teleop_to_wheels` through
the robot's sensed pose, as for a person. Positions are in the team view.
"""

from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np

from irss_mj.agents.motion import DriveLimits
from irss_mj.agents.skills import SkillConfig, push_target
from irss_mj.agents.state import segment_clear
from irss_mj.agents.teleop import stick_wheels
from irss_mj.field import FIELD, FieldGeometry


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

    def __post_init__(self) -> None:
        for name in ("skill", "aggression", "pass_bias"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if self.reaction_s < 0 or self.switch_hold_s < 0:
            raise ValueError("reaction_s and switch_hold_s must be >= 0")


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
        self._seen = collections.deque(maxlen=self._delay + 1)

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.robot = -1  #: index of the operated robot in the team (R_t)
        self._challenger, self._challenge_s = -1, 0.0
        self._seen.clear()
        self._had_ball = False
        self._pass_intent = False
        self._noise = 0.0
        self.intent = "chase"  #: what it is doing: chase, dribble, shoot or pass

    # ---- selection ---------------------------------------------------------------------
    def select(self, ball_distance) -> int:
        """The robot it operates, given each own robot's distance to the ball (now)."""
        nearest = min(range(len(ball_distance)), key=ball_distance.__getitem__)
        st = self.style
        if self.robot < 0 or self.robot >= len(ball_distance):
            self.robot = nearest
        elif nearest != self.robot and ball_distance[self.robot] >= st.has_ball_m and (
                ball_distance[nearest] + st.switch_margin_m < ball_distance[self.robot]):
            if nearest != self._challenger:
                self._challenger, self._challenge_s = nearest, 0.0
            self._challenge_s += self.dt
            if self._challenge_s >= st.switch_hold_s:
                self.robot = nearest
                self._challenger = -1
        else:
            self._challenger = -1
        return self.robot

    # ---- play --------------------------------------------------------------------------
    def act(self, own: np.ndarray, other: np.ndarray, ball: np.ndarray) -> tuple[float, float]:
        """Wheel commands (left, right) for the operated robot (call :meth:`select` first).

        Per tick in Python floats (one robot: numpy's call overhead would dominate).
        """
        own_list = own.tolist()
        self._seen.append((own_list, other.tolist(), (float(ball[0]), float(ball[1]))))
        seen_own, seen_other, (bx, by) = self._seen[0]  # what it saw reaction_s ago
        st, sk, h = self.style, self.skills, self.robot
        x, y, _ = seen_own[h]
        gx, gy = self.field.half_length + 0.05, 0.0
        has_ball = math.hypot(bx - x, by - y) < st.has_ball_m
        if has_ball and not self._had_ball:  # a new possession: decide once to pass or not
            self._pass_intent = bool(self.rng.random() < st.pass_bias)
        self._had_ball = has_ball
        kick = False
        through = sk.through_m
        if not has_ball:
            self.intent = "chase"
            aim = (gx, gy)
            speed = 1.6 + 0.6 * st.aggression
        else:
            width = st.clear_width_m * (1.0 - 0.5 * st.aggression)
            clear = segment_clear(bx, by, gx, gy, seen_other, width)
            mates = [p for i, p in enumerate(seen_own) if i != h]
            if mates and (self._pass_intent or not clear):
                self.intent = "pass"
                aim = min(mates, key=lambda p: math.hypot(p[0] - x, p[1] - y))[:2]
                speed = sk.pass_speed
            elif math.hypot(gx - bx, gy - by) < 0.35 + 0.4 * st.aggression:
                self.intent = "shoot"
                aim = (gx, gy)
                speed = sk.shoot_speed
            else:
                self.intent = "dribble"
                aim = (gx, gy)
                through = 0.5 * sk.through_m
                speed = sk.dribble_speed + 0.6 * st.aggression
        tx, ty = push_target(x, y, bx, by, aim[0], aim[1], sk.standoff_m, through)
        if self.intent == "shoot":  # press the kick button once lined up (push point past ball)
            kick = (tx - bx) * (aim[0] - bx) + (ty - by) * (aim[1] - by) > 0
        # the stick a person gives: toward the target, easing off within 12 cm
        dx, dy = tx - x, ty - y
        d = math.hypot(dx, dy)
        gain = speed * (0.6 + 0.4 * st.skill) * min(d / 0.12, 1.0) / max(d, 1e-9)
        # slowly varying aim error of an imperfect hand (AR(1), about 0.3 s memory)
        self._noise = 0.95 * self._noise + 0.31 * float(self.rng.standard_normal())
        a = (1.0 - st.skill) * 0.5 * self._noise
        c, s = math.cos(a), math.sin(a)
        vx, vy = gain * (c * dx - s * dy), gain * (s * dx + c * dy)
        return stick_wheels(own_list[h], vx, vy, self.limits, kick=kick)
