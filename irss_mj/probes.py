"""Physical probes: small controlled experiments that measure what the model does.

Each probe sets up a 1 vs 1 scene (the second robot parked in a corner), runs MuJoCo
directly and returns the measured figure next to the value predicted from the model's own
parameters; the game-level probes (goal detection, random play) run the 3 vs 3 task.
The tests assert on them (tests/test_physics.py, tests/test_stability.py) and
``benchmarks/physics.py`` prints them, for the model as it is or for variants of it
(timestep, solver, contact filtering: docs/physics.md).
"""

from __future__ import annotations

import dataclasses
import functools

import mujoco
import numpy as np

G = 9.81  #: m/s^2, MuJoCo's default gravity


@dataclasses.dataclass(frozen=True)
class Probe:
    name: str
    measured: float
    predicted: float
    unit: str

    @property
    def relative_error(self) -> float:
        """(measured - predicted) / predicted; the plain difference where 0 is predicted."""
        if self.predicted == 0:
            return self.measured - self.predicted
        return (self.measured - self.predicted) / self.predicted


def probe_physics(overrides: dict | None = None, timestep_s: float | None = None):
    """A fresh 1 vs 1 physics at rest: ally robot at the west end, opponent parked
    (``timestep_s``: another physics timestep than the model's)."""
    from irss_mj import tasks

    env = tasks.load("match", n_ally=1, n_opponent=1, random=0, overrides=overrides,
                     sensing="ideal", physics_timestep_s=timestep_s)
    env.reset()
    p = env.physics
    p.set_robot_poses([[-0.6, 0.45, 0.0], [0.6, -0.5, np.pi]])
    p.set_ball([0.5, 0.5])
    p.data.ctrl[:] = 0.0
    p.forward()
    return p


def _run(p, seconds: float) -> None:
    mujoco.mj_step(p.model.ptr, p.data.ptr, int(round(seconds / p.timestep())))


def top_speed(p) -> Probe:
    """Full forward command from rest along the field; the peak speed in 0.6 s."""
    vmax = p.robot_geometry.max_wheel_speed
    p.set_robot_poses([[-0.65, 0.0, 0.0], [0.6, -0.5, np.pi]])
    p.set_ball([0.0, 0.55])
    p.set_wheel_commands([[vmax, vmax], [0, 0]])
    speeds = []
    for _ in range(60):
        _run(p, 0.01)
        speeds.append(p.robot_velocity()[0, 0])
    return Probe("top speed", float(max(speeds)), vmax, "m/s")


def spin_rate(p, rim_speed: float = 1.0) -> Probe:
    """Wheels at -v and +v: the turn rate against 2 v / track width."""
    p.set_robot_poses([[-0.3, 0.0, 0.0], [0.6, -0.5, np.pi]])
    p.set_wheel_commands([[-rim_speed, rim_speed], [0, 0]])
    _run(p, 0.5)
    rates = []
    for _ in range(20):
        _run(p, 0.01)
        rates.append(p.robot_velocity()[0, 2])
    predicted = 2 * rim_speed / p.robot_geometry.track_width_m
    return Probe("spin rate", float(np.median(rates)), predicted, "rad/s")


#: Rolled balls: the fit skips the first 0.1 s and stops before 1.2 m of travel (the far
#: wall) or below 0.05 m/s (a ball about to stop), whichever comes first.
ROLL_SKIP_S, ROLL_TRAVEL_M, ROLL_MIN_SPEED = 0.1, 1.2, 0.05


def rolling_deceleration(p, speed: float = 1.0) -> Probe:
    """A ball rolled along the field: the fitted deceleration against (5/7) g mu_roll / r."""
    p.set_robot_poses([[-0.6, -0.55, 0.0], [0.6, -0.55, np.pi]])
    p.set_ball([-0.7, 0.3], velocity=[speed, 0.0])
    p.forward()
    t, v = [], []
    for _ in range(int(round(60 * min(1.0, ROLL_TRAVEL_M / speed)))):
        _run(p, 1 / 60)
        if p.ball_velocity()[0] < ROLL_MIN_SPEED:
            break
        t.append(p.data.time)
        v.append(p.ball_velocity()[0])
    skip = int(round(60 * ROLL_SKIP_S))
    slope = np.polyfit(t[skip:], v[skip:], 1)[0]
    mu_roll = float(p.model.pair("ball_floor").friction[3])
    r = float(p.model.geom("ball").size[0])
    return Probe(f"rolling deceleration at {speed:g} m/s", float(-slope), 5 / 7 * G * mu_roll / r,
                 "m/s^2")


def _touching(p, geom1: int, geom2: int) -> bool:
    d = p.data.ptr
    g = d.contact.geom[: d.ncon]
    return bool(np.any(((g[:, 0] == geom1) & (g[:, 1] == geom2)) |
                       ((g[:, 0] == geom2) & (g[:, 1] == geom1))))


def wall_restitution(p, speed: float = 1.0, phase: float = 0.0) -> Probe:
    """A ball rolled straight at a side wall: normal speed just after the ball-wall contact
    ends over the speed just before it starts (the contact's own restitution; the floor's
    friction on the spinning ball acts only during the ~10 ms of contact). ``phase`` in
    [0, 1) starts the ball that fraction of a timestep's travel further back, so the
    contact begins at another point of a step (see :func:`over_phases`)."""
    from irss_mj.field import FIELD

    ball, wall = p.model.geom("ball").id, p.model.geom("wall_left").id
    p.set_robot_poses([[-0.6, -0.55, 0.0], [0.6, -0.55, np.pi]])
    p.set_ball([0.0, 0.55 - phase * speed * p.timestep()], velocity=[0.0, speed])
    p.forward()
    v_in = v_out = None
    for _ in range(int(1.0 / speed / p.timestep())):  # long enough to reach the wall
        before = p.ball_velocity()[1]
        _run(p, p.timestep())
        touching = _touching(p, ball, wall)
        if touching and v_in is None:
            v_in = before
        elif v_in is not None and not touching:
            v_out = -p.ball_velocity()[1]
            break
    if v_in is None or v_out is None:
        raise RuntimeError("the ball did not bounce off the wall")
    return Probe(f"wall restitution at {speed:g} m/s", float(v_out / v_in),
                 FIELD.wall_restitution, "")


def linear_contact_restitution(stiffness: float, damping: float) -> float:
    """Restitution of a linear spring-damper contact (direct solref -k -b, per unit
    effective mass): e = exp(-zeta pi / sqrt(1 - zeta^2)), zeta = b / (2 sqrt(k))."""
    zeta = damping / (2 * np.sqrt(stiffness))
    return float(np.exp(-zeta * np.pi / np.sqrt(1 - zeta * zeta)))


def robot_restitution(p, speed: float = 1.0, phase: float = 0.0) -> Probe:
    """A ball rolled straight at the back face of a parked robot (wheels commanded to 0):
    the normal relative speed just after the ball-robot contact over the one just before,
    against the pair's linear spring-damper restitution (the wheels brake the robot during
    the contact, which the two-body formula leaves out: about 8 % more bounce). ``phase``
    as for :func:`wall_restitution`."""
    ball, chassis = p.model.geom("ball").id, p.model.geom("ally0/chassis").id
    pair = p.model.pair("ball_robot_ally0")
    predicted = linear_contact_restitution(-float(pair.solref[0]), -float(pair.solref[1]))
    p.set_robot_poses([[0.3, 0.0, 0.0], [0.6, -0.5, np.pi]])
    p.set_ball([0.3 - 0.25 - phase * speed * p.timestep(), 0.0], velocity=[speed, 0.0])
    p.forward()
    v_in = v_out = None
    for _ in range(int(1.0 / speed / p.timestep())):
        before = p.ball_velocity()[0] - p.robot_velocity()[0, 0]
        _run(p, p.timestep())
        touching = _touching(p, ball, chassis)
        if touching and v_in is None:
            v_in = before
        elif v_in is not None and not touching:
            v_out = -(p.ball_velocity()[0] - p.robot_velocity()[0, 0])
            break
    if v_in is None or v_out is None:
        raise RuntimeError("the ball did not bounce off the robot")
    return Probe(f"robot restitution at {speed:g} m/s", float(v_out / v_in), predicted, "")


@dataclasses.dataclass(frozen=True)
class Bounce:
    """One bounce probe over impact phases: the contact starts at ``n`` evenly spaced
    points of a timestep. A contact resolved in few timesteps returns a speed that depends
    on where in a step it began; the spread (``low`` to ``high``) shows how much."""

    name: str
    mean: float
    low: float
    high: float
    predicted: float
    n: int


def over_phases(probe, speed: float, overrides: dict | None = None, n: int = 8,
                timestep_s: float | None = None) -> Bounce:
    """``probe`` (:func:`wall_restitution` or :func:`robot_restitution`) at ``speed`` from
    ``n`` impact phases, each on a fresh physics."""
    runs = [probe(probe_physics(overrides, timestep_s), speed, k / n) for k in range(n)]
    e = [r.measured for r in runs]
    return Bounce(runs[0].name, float(np.mean(e)), min(e), max(e), runs[0].predicted, n)


def _deepest(p, geom1: int, geom2: int) -> float:
    """Deepest penetration (m, >= 0) between two geoms in the current contacts."""
    d = p.data.ptr
    g, dist = d.contact.geom[: d.ncon], d.contact.dist[: d.ncon]
    hit = ((g[:, 0] == geom1) & (g[:, 1] == geom2)) | ((g[:, 0] == geom2) & (g[:, 1] == geom1))
    return float(max(0.0, -dist[hit].min())) if hit.any() else 0.0


def wall_push(p, pin_ball: bool = False, seconds: float = 2.0) -> Probe:
    """A robot driven at full speed into the side wall for ``seconds`` (with ``pin_ball``,
    pressing the ball against it): the deepest penetration of the robot (or the ball) into
    the wall, predicted 0. Raises if the state goes bad: a warning, the robot tipping
    (uprightness < 0.9) or the ball or robot leaving the field."""
    vmax = p.robot_geometry.max_wheel_speed
    wall = p.model.geom("wall_left").id
    body = p.model.geom("ball" if pin_ball else "ally0/chassis").id
    p.set_robot_poses([[0.0, 0.45, np.pi / 2], [0.6, -0.5, np.pi]])
    half, r = p.robot_geometry.half_size_m, p.field.ball_radius_m
    p.set_ball([0.0, 0.45 + half + r + 0.01] if pin_ball else [-0.4, -0.3])
    p.set_wheel_commands([[vmax, vmax], [0, 0]])
    p.forward()
    warnings0 = p.data.ptr.warning.number.copy()
    deepest = 0.0
    for _ in range(int(round(seconds / p.timestep()))):
        _run(p, p.timestep())
        deepest = max(deepest, _deepest(p, body, wall))
    if not np.all(p.data.ptr.warning.number == warnings0):
        raise RuntimeError("MuJoCo raised a warning while a robot pushed against the wall")
    if p.robot_uprightness()[0] < 0.9:
        raise RuntimeError("the robot pushed against the wall tipped")
    if not (p.field.inside(p.ball_position(), margin_m=-0.005)
            and p.field.inside(p.robot_pose()[:, :2], margin_m=-0.03).all()):
        raise RuntimeError("the ball or the robot went through the wall")
    what = "ball pinned by a robot" if pin_ball else "robot pushed"
    return Probe(f"{what} into the wall: depth", deepest, 0.0, "m")


def goal_detection(speed: float = 1.2, beside_post: bool = False,
                   overrides: dict | None = None) -> Probe:
    """The 3 vs 3 task, robots parked along a side wall, the ball rolled at the east goal
    (or beside its post, into the end wall): goals counted in 2 s against 1 (or 0)."""
    from irss_mj import tasks

    env = tasks.load("match", random=0, overrides=overrides, sensing="ideal")
    env.reset()
    p = env.physics
    p.set_robot_poses([[x, 0.55, 0.0] for x in np.linspace(-0.5, 0.5, 6)])
    p.set_ball([0.5, 0.35 if beside_post else 0.05], velocity=[speed, 0.0])
    p.forward()
    for _ in range(120):
        env.step(np.zeros((6, 2)))
    goals = sum(env.task.stats.goals.values())
    where = "beside the post" if beside_post else "into the goal"
    return Probe(f"goals, ball at {speed:g} m/s {where}", float(goals),
                 0.0 if beside_post else 1.0, "")


@dataclasses.dataclass(frozen=True)
class RandomPlay:
    """The worst of a game of random wheel commands (a new command every half second)."""

    steps: int
    finite: bool  #: qpos and qvel finite at every control step
    min_uprightness: float  #: of any robot at any control step
    ball_left_field: int  #: control steps with the ball more than 5 mm past a wall
    robot_left_field: int  #: control steps with a robot centre within 3 cm of a wall
    max_ball_lift_m: float  #: the ball's height above resting, at worst
    new_warnings: int  #: MuJoCo warnings raised during the game

    @property
    def stable(self) -> bool:
        return (self.finite and self.min_uprightness > 0.9 and self.ball_left_field == 0
                and self.robot_left_field == 0 and self.max_ball_lift_m < 0.01
                and self.new_warnings == 0)


def random_play(seconds: float = 120.0, seed: int = 3, overrides: dict | None = None
                ) -> RandomPlay:
    """A 3 vs 3 game of uniform random wheel commands, each held 0.5 s, to its end."""
    from irss_mj import tasks

    env = tasks.load("match", random=seed, game_seconds=seconds, sensing="ideal",
                     overrides=overrides)
    rng = np.random.default_rng(seed)
    ts = env.reset()
    p = env.physics
    spec = env.action_spec()
    action = np.zeros(spec.shape)
    warnings0 = p.data.ptr.warning.number.copy()
    steps = ball_out = robot_out = 0
    finite, upright, lift = True, 1.0, 0.0
    while not ts.last():
        if steps % 30 == 0:
            action = rng.uniform(spec.minimum, spec.maximum, size=spec.shape)
        ts = env.step(action)
        steps += 1
        finite &= bool(np.all(np.isfinite(p.data.qpos)) and np.all(np.isfinite(p.data.qvel)))
        upright = min(upright, float(p.robot_uprightness().min()))
        ball_out += int(not p.field.inside(p.ball_position(), margin_m=-0.005))
        robot_out += int(not p.field.inside(p.robot_pose()[:, :2], margin_m=-0.03).all())
        lift = max(lift, abs(p.ball_height() - p.field.ball_radius_m))
    warnings = int((p.data.ptr.warning.number - warnings0).sum())
    return RandomPlay(steps, finite, upright, ball_out, robot_out, lift, warnings)


ROLL_SPEEDS = (0.3, 0.5, 1.0, 1.5, 2.0)  #: m/s
BOUNCE_SPEEDS = (0.5, 1.0, 2.0)  #: m/s


def all_probes(overrides: dict | None = None) -> list[Probe]:
    """Every single-figure probe on a fresh physics each (random play is separate)."""
    fresh = functools.partial(probe_physics, overrides)
    out = [top_speed(fresh()), spin_rate(fresh())]
    out += [rolling_deceleration(fresh(), s) for s in ROLL_SPEEDS]
    out += [wall_restitution(fresh(), s) for s in BOUNCE_SPEEDS]
    out += [robot_restitution(fresh(), s) for s in BOUNCE_SPEEDS]
    out += [wall_push(fresh()), wall_push(fresh(), pin_ball=True)]
    out += [goal_detection(s, overrides=overrides) for s in (1.2, 2.0)]
    out += [goal_detection(1.2, beside_post=True, overrides=overrides)]
    return out
