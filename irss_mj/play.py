"""A person plays in the MuJoCo viewer: one robot by keyboard (or gamepad), the teammates
learning live (paper section 2: joystick in field coordinates, buttons to pick the
controlled robot and to change the team's strategy on-line).

The viewer runs in passive mode (``mujoco.viewer.launch_passive``): this module steps the
game at 60 Hz, paced to real time (the viewer does not pace itself), and the viewer shows
the state after each step with the score and clock on screen and a halo around the robot
the person drives.

Keys (GLFW key codes; the viewer reports presses and auto-repeats, never releases, so the
stick is *notched*: each press moves that axis one notch, -1, 0 or +1, toward the key's
direction, and it stays there until another press):

====================  ========================================================
arrows, WASD, keypad  move the stick: right/D/6 +x, left/A/4 -x, up/W/8 +y, down/S/2 -y
                      (field coordinates: the ally team attacks +x, to the right
                      in the top camera)
End, keypad 5         centre the stick (stop)
Enter, keypad 0       kick: a dash at full speed along the stick for ``kick_s``
Page Down / Page Up   drive the next / previous robot of the team
Home                  next team strategy (:data:`STRATEGIES`)
====================  ========================================================

MuJoCo's viewer also binds every letter to a display toggle (W wireframe, A auto-connect,
S shadows, D static bodies, ...). The play loop restores the viewer's visual options each
tick, which undoes A and D; W and S change the scene's render flags, which Python cannot
reach in passive mode, so the arrows are the keys to prefer.

A gamepad works where the ``gamepad`` extra (pygame) is installed: left stick to move,
button 0 (A) to kick, shoulder buttons to change robot, button 3 (Y) to change strategy.
"""

from __future__ import annotations

import dataclasses
import os
import threading
import time

import numpy as np

from irss_mj.agents.actions import ActionConfig
from irss_mj.agents.motion import DriveLimits
from irss_mj.agents.teleop import JoystickCommand, teleop_to_wheels

# GLFW key codes (glfw.KEY_*), written out so this module imports without a display.
KEY_RIGHT, KEY_LEFT, KEY_DOWN, KEY_UP = 262, 263, 264, 265
KEY_PAGE_UP, KEY_PAGE_DOWN, KEY_HOME, KEY_END = 266, 267, 268, 269
KEY_ENTER, KEY_KP_ENTER = 257, 335
KEY_A, KEY_D, KEY_S, KEY_W = 65, 68, 83, 87
KEY_KP_0, KEY_KP_2, KEY_KP_4, KEY_KP_5, KEY_KP_6, KEY_KP_8 = 320, 322, 324, 325, 326, 328

#: Key -> stick direction (axis 0 = x, 1 = y; sign).
MOVE_KEYS: dict[int, tuple[int, int]] = {
    KEY_RIGHT: (0, 1), KEY_D: (0, 1), KEY_KP_6: (0, 1),
    KEY_LEFT: (0, -1), KEY_A: (0, -1), KEY_KP_4: (0, -1),
    KEY_UP: (1, 1), KEY_W: (1, 1), KEY_KP_8: (1, 1),
    KEY_DOWN: (1, -1), KEY_S: (1, -1), KEY_KP_2: (1, -1),
}
STOP_KEYS = (KEY_END, KEY_KP_5)
KICK_KEYS = (KEY_ENTER, KEY_KP_ENTER, KEY_KP_0)
NEXT_ROBOT_KEYS, PREVIOUS_ROBOT_KEYS = (KEY_PAGE_DOWN,), (KEY_PAGE_UP,)
STRATEGY_KEYS = (KEY_HOME,)


@dataclasses.dataclass(frozen=True)
class Strategy:
    """A team strategy the person can switch to during play (paper section 2)."""

    name: str
    learning: bool  #: Q-learning chooses the support actions (else uniformly at random)
    actions: ActionConfig
    description: str


STRATEGIES: tuple[Strategy, ...] = (
    Strategy("learning", True, ActionConfig(),
             "teammates choose how to support you by Q-learning (the paper's team)"),
    Strategy("attacking", True, ActionConfig(wait_ahead_m=0.45, block_offset_m=0.08,
                                             guard_radius_m=0.25),
             "learning; teammates wait for passes further up and block tighter"),
    Strategy("defensive", True, ActionConfig(wait_ahead_m=0.15, block_offset_m=0.15,
                                             guard_radius_m=0.12),
             "learning; teammates stay nearer and guard the goal closely"),
    Strategy("random", False, ActionConfig(),
             "no learning: support actions chosen at random (the baseline)"),
)


class KeyboardJoystick:
    """Keyboard presses -> a field-frame joystick, a kick button, robot and strategy picks.

    ``press(key, now_s)`` takes one GLFW key code; ``command(now_s)`` is the joystick now.
    Thread-safe enough for the viewer's key thread: each press updates a few attributes.
    """

    def __init__(self, n_robots: int = 3, n_strategies: int = len(STRATEGIES),
                 speed: float = 1.2, kick_s: float = 0.3) -> None:
        if n_robots < 1 or n_strategies < 1:
            raise ValueError("need at least one robot and one strategy")
        if not speed > 0 or not kick_s > 0:
            raise ValueError("speed and kick_s must be positive")
        self.n_robots, self.n_strategies = n_robots, n_strategies
        self.speed, self.kick_s = float(speed), float(kick_s)
        self.stick = [0, 0]  #: notches along x and y, each -1, 0 or +1
        self.robot = 0  #: the robot of the team being driven
        self.strategy = 0  #: index into the strategies
        self._kick_until = -np.inf
        self._last_direction = (1.0, 0.0)

    def press(self, key: int, now_s: float = 0.0) -> str | None:
        """Apply one key press; returns what it did (move, stop, kick, robot, strategy)."""
        if key in MOVE_KEYS:
            axis, sign = MOVE_KEYS[key]
            self.stick[axis] = int(np.clip(self.stick[axis] + sign, -1, 1))
            if any(self.stick):
                self._last_direction = tuple(float(v) for v in self.stick)
            return "move"
        if key in STOP_KEYS:
            self.stick = [0, 0]
            return "stop"
        if key in KICK_KEYS:
            self._kick_until = now_s + self.kick_s
            return "kick"
        if key in NEXT_ROBOT_KEYS or key in PREVIOUS_ROBOT_KEYS:
            step = 1 if key in NEXT_ROBOT_KEYS else -1
            self.robot = (self.robot + step) % self.n_robots
            return "robot"
        if key in STRATEGY_KEYS:
            self.strategy = (self.strategy + 1) % self.n_strategies
            return "strategy"
        return None

    def command(self, now_s: float = 0.0) -> JoystickCommand:
        """The stick in m/s (diagonals at the same speed as straight moves) and the kick."""
        kick = now_s < self._kick_until
        x, y = self.stick
        if kick and not (x or y):
            x, y = self._last_direction  # kick along the last direction driven
        norm = np.hypot(x, y)
        if norm == 0:
            return JoystickCommand(0.0, 0.0, kick)
        return JoystickCommand(self.speed * x / norm, self.speed * y / norm, kick)


def gamepad_command(axes, buttons, speed: float = 1.2, dead_zone: float = 0.15) -> JoystickCommand:
    """A gamepad's left stick (axes 0 and 1, y pointing down as SDL reports it) and button 0
    as a field-frame joystick; inside ``dead_zone`` the stick is at rest."""
    x, y = float(axes[0]), -float(axes[1])
    r = np.hypot(x, y)
    if r < dead_zone:
        x = y = 0.0
    elif r > 1.0:
        x, y = x / r, y / r
    return JoystickCommand(speed * x, speed * y, bool(buttons[0]) if len(buttons) else False)


class Gamepad:
    """The first gamepad through pygame (the optional ``gamepad`` extra), or None."""

    def __init__(self, joystick) -> None:
        self._js = joystick
        self._buttons = [False] * joystick.get_numbuttons()

    @classmethod
    def open(cls) -> Gamepad | None:
        try:
            os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # SDL's events, no window
            import pygame
        except ImportError:
            return None
        pygame.display.init()
        pygame.joystick.init()
        if pygame.joystick.get_count() == 0:
            return None
        js = pygame.joystick.Joystick(0)
        js.init()
        return cls(js)

    def poll(self, joystick: KeyboardJoystick, speed: float) -> JoystickCommand | None:
        """The stick, and button edges turned into robot/strategy presses; None at rest."""
        import pygame

        pygame.event.pump()
        axes = [self._js.get_axis(i) for i in range(min(2, self._js.get_numaxes()))]
        buttons = [bool(self._js.get_button(i)) for i in range(self._js.get_numbuttons())]
        edges = [b and not old for b, old in zip(buttons, self._buttons, strict=False)]
        self._buttons = buttons
        for index, key in ((4, PREVIOUS_ROBOT_KEYS[0]), (5, NEXT_ROBOT_KEYS[0]),
                           (3, STRATEGY_KEYS[0])):
            if index < len(edges) and edges[index]:
                joystick.press(key)
        if len(axes) < 2:
            return None
        command = gamepad_command(axes, buttons, speed)
        return command if (command.vx or command.vy or command.kick) else None


class HumanOperator:
    """Stands in for the team's simulated operator: the person picks and drives R_t.

    Same interface as :class:`irss_mj.agents.operator.SimulatedOperator` (``select``,
    ``act``, ``reset``, ``set_style``, ``robot``), so the learning teammates treat the
    person's robot exactly as they treat the simulated human's.
    """

    def __init__(self, joystick: KeyboardJoystick, limits: DriveLimits,
                 clock=time.monotonic) -> None:
        self.joystick, self.limits, self.clock = joystick, limits, clock
        self.robot = 0
        self.intent = "human"
        self.override: JoystickCommand | None = None  #: a gamepad's command, when active

    def set_style(self, style) -> None:  # a person's style is their own
        pass

    def reset(self, rng=None) -> None:
        self.robot = self.joystick.robot

    def select(self, ball_distance: np.ndarray) -> int:
        self.robot = self.joystick.robot % len(ball_distance)
        return self.robot

    def act(self, own: np.ndarray, other: np.ndarray, ball: np.ndarray,
            own_velocity: np.ndarray | None = None) -> np.ndarray:
        """Wheel commands (2,) for the driven robot, through ground-frame teleoperation
        (``own_velocity``, which the simulated operator leads its passes with, is not
        needed: the person aims)."""
        c = self.override or self.joystick.command(self.clock())
        return teleop_to_wheels(own[self.robot], np.array([c.vx, c.vy]), self.limits,
                                kick=c.kick)[0]


class HumanOnTeam:
    """Any team controller with one robot driven by a person (for teams without an
    ``operator``, e.g. ``scripted``): the team acts, then the person's robot is overridden."""

    def __init__(self, team, operator: HumanOperator) -> None:
        self.team, self.operator = team, operator

    @property
    def controlled_robot(self) -> int:
        return self.operator.robot

    def reset(self, n_robots: int, seed: int | None = None) -> None:
        self.team.reset(n_robots, seed)
        self.operator.reset()

    def act(self, obs) -> np.ndarray:
        wheels = np.array(self.team.act(obs), dtype=float)
        i = self.operator.select(np.zeros(len(obs.own_pose)))
        wheels[i] = self.operator.act(obs.own_pose, obs.other_pose, obs.ball_position)
        return wheels

    def __getattr__(self, name):  # observe, end_game, ... of the wrapped team
        return getattr(self.team, name)


def human_team(team, operator: HumanOperator):
    """``team`` with its operated robot driven by ``operator``."""
    if hasattr(team, "operator"):  # the paper's team: the person replaces the simulated one
        team.operator = operator
        return team
    return HumanOnTeam(team, operator)


def apply_strategy(team, strategy: Strategy) -> bool:
    """Switch a cooperative team to ``strategy`` on-line; False when the team has none."""
    if not (hasattr(team, "learning") and hasattr(team, "actions")):
        return False
    team.learning = strategy.learning
    team.actions = strategy.actions
    return True


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


@dataclasses.dataclass
class PlayResult:
    """How a session went."""

    wall_seconds: float
    sim_seconds: float
    games: int
    goals: dict[str, int]
    keys: int  #: key presses received
    late_steps: int  #: control steps that ran behind real time


def play(seconds: float | None = None, ally: str = "learning", opponent: str = "scripted",
         seed: int = 0, game_seconds: float = 120.0, speed: float = 1.2) -> PlayResult:
    """Open the viewer and play until the window closes or ``seconds`` of wall time pass.

    Games of ``game_seconds`` follow one another; the ally team (its Q-tables) carries
    over, so the teammates keep learning. Raises ``RuntimeError`` without a display.
    """
    import mujoco

    from irss_mj import render, tasks
    from irss_mj.agents import make_team
    from irss_mj.match import Game

    if not has_display():
        raise RuntimeError("no display (DISPLAY is not set): play needs a window; "
                           "run it under xvfb-run to try it headless")
    import mujoco.viewer

    env = tasks.load("match", random=seed, game_seconds=game_seconds)
    physics = env.physics
    limits = DriveLimits.from_geometry(physics.robot_geometry)
    n_ally = env.task.scene.n_ally
    joystick = KeyboardJoystick(n_robots=n_ally, speed=speed)
    operator = HumanOperator(joystick, limits)
    team = human_team(make_team(ally, limits), operator)
    game = Game(env, team, make_team(opponent, limits), seed)
    gamepad = Gamepad.open()
    keys = []

    def on_key(key: int) -> None:
        what = joystick.press(key, time.monotonic())
        if what is not None:
            keys.append(what)

    strategy = -1
    game.reset()
    games, goals = 0, {"ally": 0, "opponent": 0}
    model, data = physics.model.ptr, physics.data.ptr
    dt = env.control_timestep()
    late = 0
    threads_before = set(threading.enumerate())
    with mujoco.viewer.launch_passive(model, data, key_callback=on_key,
                                      show_left_ui=False, show_right_ui=False) as viewer:
        viewer_threads = set(threading.enumerate()) - threads_before
        viewer.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        viewer.cam.fixedcamid = model.camera("top").id
        options = viewer.opt.flags.copy()
        session_start = start = time.monotonic()
        tick = 0
        shown = None
        while viewer.is_running():
            now = time.monotonic()
            if seconds is not None and now - session_start >= seconds:
                break
            if joystick.strategy != strategy:
                strategy = joystick.strategy
                apply_strategy(getattr(team, "team", team), STRATEGIES[strategy])
            operator.override = gamepad.poll(joystick, speed) if gamepad else None
            if game.over:
                game.finish()
                games += 1
                for side in goals:
                    goals[side] += env.task.stats.goals[side]
                game.reset()
            game.step()
            tick += 1
            with viewer.lock():
                viewer.opt.flags[:] = options  # undo the viewer's letter toggles (A, D, ...)
                scene = viewer.user_scn
                scene.ngeom = 0
                render.add_operator_marker(scene, physics.robot_pose()[operator.robot, :2])
            stats = env.task.stats.goals
            c = joystick.command(now)
            texts = [
                (None, mujoco.mjtGridPos.mjGRID_TOPLEFT,
                 f"ally {stats['ally']} - {stats['opponent']} opponent",
                 f"{render.clock_text(data.time)} / {render.clock_text(game_seconds)}"),
                (None, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT,
                 f"you: ally{operator.robot}  stick ({c.vx:+.1f}, {c.vy:+.1f}) m/s"
                 + ("  KICK" if c.kick else ""),
                 f"strategy: {STRATEGIES[strategy].name}"),
            ]
            if texts != shown:  # set_texts waits for the viewer's next frame: only on change
                viewer.set_texts(texts)
                shown = texts
            viewer.sync()
            # Real-time pacing: the viewer does not pace the loop. A step that runs more
            # than 0.25 s behind restarts the schedule instead of racing to catch up.
            behind = time.monotonic() - (start + tick * dt)
            if behind < 0:
                time.sleep(-behind)
            elif behind > 0.25:
                late += 1
                start += behind
    # Leaving the block asks the viewer to close, but its render thread (a daemon the
    # handle does not expose) tears the window down on its own time. Wait for it: a process
    # exiting meanwhile runs glfw.terminate against the live window, which deadlocks or
    # dies with GLXBadDrawable (both seen under Xvfb).
    for thread in viewer_threads:
        thread.join(timeout=10.0)
    wall = time.monotonic() - session_start
    for side in goals:
        goals[side] += env.task.stats.goals[side]
    return PlayResult(wall, float(data.time) + games * game_seconds, games, goals, len(keys),
                      late)


__all__ = ["STRATEGIES", "Gamepad", "HumanOnTeam", "HumanOperator", "KeyboardJoystick",
           "PlayResult", "Strategy", "apply_strategy", "gamepad_command", "has_display",
           "human_team", "play"]
