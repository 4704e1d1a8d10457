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

import dataclasses

import numpy as np

from irss_mj.agents import _kernel
from irss_mj.agents.motion import DriveLimits
from irss_mj.agents.skills import SkillConfig
from irss_mj.agents.teleop import DEAD_ZONE
from irss_mj.field import FIELD, FieldGeometry

#: pre-drawn random numbers per block (the operator draws one normal per tick)
BLOCK = 1024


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
        self._seen = None  # the delayed view restarts (allocated on the next act)

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        # Two streams: the hand's aim noise (one normal per tick) and the pass decisions
        # (one uniform per possession), drawn ahead in blocks for the compiled tick.
        self._noise_rng, self._choice_rng = rng.spawn(2)
        self._normals = np.empty(0)
        self._uniforms = np.empty(0)
        self.robot = -1  #: index of the operated robot in the team (R_t)
        self._challenger, self._challenge_s = -1, 0.0
        self._seen = None
        #: ring head and fill, ball held, pass intent, next normal, next uniform
        self._istate = np.zeros(6, dtype=np.int64)
        self._noise = np.zeros(1)
        self._packed = None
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
    def _params(self) -> np.ndarray:
        st, sk = self.style, self.skills
        return np.array([st.skill, st.aggression, st.pass_bias, st.has_ball_m, st.clear_width_m,
                         sk.shoot_speed, sk.pass_speed, sk.dribble_speed, sk.standoff_m,
                         sk.through_m, self.field.half_length,
                         *self.limits.kernel_params()[:2], DEAD_ZONE], dtype=float)

    def act(self, own: np.ndarray, other: np.ndarray, ball: np.ndarray) -> np.ndarray:
        """Wheel commands (left, right) for the operated robot (call :meth:`select` first).

        One compiled call per tick (:func:`irss_mj.agents._kernel.operator_tick`).
        """
        if self._packed is None or self._packed[0] is not self.style:
            self._packed = (self.style, self._params())
        seen = self._seen
        if seen is None or seen[0].shape[1:] != own.shape or seen[1].shape[1:] != other.shape:
            cap = self._delay + 1
            seen = self._seen = (np.empty((cap, *own.shape)), np.empty((cap, *other.shape)),
                                 np.empty((cap, 2)))
            self._istate[_kernel.I_HEAD] = self._istate[_kernel.I_COUNT] = 0
        ist = self._istate
        if ist[_kernel.I_NORMAL] >= len(self._normals):
            self._normals = self._noise_rng.standard_normal(BLOCK)
            ist[_kernel.I_NORMAL] = 0
        if ist[_kernel.I_UNIFORM] >= len(self._uniforms):
            self._uniforms = self._choice_rng.random(BLOCK)
            ist[_kernel.I_UNIFORM] = 0
        out = np.empty(2)
        code = _kernel.operator_tick(own, other, ball[:2], self.robot, *seen, ist, self._noise,
                                     self._normals, self._uniforms, self._packed[1], out)
        self.intent = _kernel.INTENTS[code]
        return out
