"""Ball skills shared by every controller: pushing the ball toward an aim point.

MiroSot robots have no kicker: a robot moves the ball by getting behind it on the line
to where the ball should go and driving through it. Every skill (shoot, pass, dribble,
clear) is that one motion, :func:`push_target`, with its own aim point and pace
(:func:`skill_aim` for the rule trees' skills); the target goes to
:func:`irss_mj.agents.motion.drive_toward` (or, for an operator, a joystick deflection).
:func:`push_targets` loops over robots. All positions are in the team view (the team
attacks +x).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from irss_mj._jit import jit
from irss_mj.field import FIELD, FieldGeometry

__all__ = ["SKILLS", "SkillConfig", "detour", "goal_aim", "lead_point", "meeting_point",
           "own_line_aim", "push_or_hold", "push_target",
           "push_targets", "reach_time", "redirect_face", "rolling_position", "rolls_in",
           "skill_aim"]

#: the rule trees' skills by code (Figs. 4 and 5; -1 in a tick's output: none); receive
#: (the attacker meets a ball coming to it, goal-side of its path) is our extension
SKILLS = ("shoot", "pass", "clear", "receive")
SHOOT, PASS, CLEAR, RECEIVE = range(4)


@dataclasses.dataclass(frozen=True)
class SkillConfig:
    """Paces (m/s) and distances (m) of the ball skills."""

    shoot_speed: float = 2.5  #: full rim speed: a strike
    pass_speed: float = 1.4  #: a pass the receiver can stop
    dribble_speed: float = 1.0  #: slow enough to keep the ball at the robot's face
    clear_speed: float = 2.5
    standoff_m: float = 0.075  #: behind the ball before pushing (robot half + ball radius)
    through_m: float = 0.15  #: how far past the ball the push aims
    clear_wing_y_m: float = 0.45  #: a clearance goes toward this |y| in the other half
    #: a pass leads the receiver: the ball rolls at the pass pace and slows at the field's
    #: rolling deceleration (models/field.xml: (5/7) g mu_roll / r = 0.33 m/s^2) ...
    ball_deceleration_mps2: float = 0.33
    lead_horizon_s: float = 1.5  #: ... for at most this long (the pass study's window)
    #: the ball's pace leaving the operator's strike and release (0.84-0.96 m/s measured
    #: just after the release in six traced passes): its lead pass reckons with it
    strike_ball_speed_mps: float = 0.9
    #: a robot from rest covers D in sqrt(2 D / a) (measured on the model: 0.10 m in
    #: 0.20 s, 0.24 m in 0.30 s, 0.43 m in 0.40 s at a 2.2 m/s command): the meeting point
    robot_accel_mps2: float = 5.0
    #: a still face returns this much of a ball's speed across it (models/field.xml's
    #: ball-robot contact, e = 0.50) and keeps the speed along it: the redirect's face
    ball_robot_restitution: float = 0.5
    #: ball centre to robot centre when the ball touches a face: half the 7.5 cm cube
    #: plus the ball's radius (21.35 mm)
    face_contact_m: float = 0.059
    #: the autonomous robots' way round a ball they are on the wrong side of
    #: (:func:`push_target` with ``round_step_rad``): waypoints on the circle of
    #: 1.2 x ``standoff_m`` (9 cm: wider than a corner contact, 7.4 cm) about the ball, this
    #: far round at a time (the chord between two then clears the ball by 7.8 cm)
    round_step_deg: float = 60.0
    #: their drive to a spot that is not a push passes the ball at least this far from
    #: its centre (:func:`detour`): the same 9 cm circle
    ball_clearance_m: float = 0.09


@jit
def detour(x, y, tx, ty, bx, by, clearance_m):
    """Where a robot at (x, y) bound for (tx, ty) drives so as not to touch the ball at
    (bx, by): the target itself unless the ball lies between them within
    ``clearance_m`` of the straight way; then the point ``clearance_m`` from the ball's
    centre, square off the way, on the side away from the ball."""
    dx, dy = tx - x, ty - y
    length2 = dx * dx + dy * dy
    if length2 < 1e-12:
        return tx, ty
    t = ((bx - x) * dx + (by - y) * dy) / length2
    if t <= 0.0 or t >= 1.0:
        return tx, ty
    length = math.sqrt(length2)
    nx, ny = -dy / length, dx / length  # left of the way
    offset = (bx - x) * nx + (by - y) * ny  # the ball's, left of the way
    if abs(offset) >= clearance_m:
        return tx, ty
    side = -1.0 if offset > 0.0 else 1.0
    return bx + side * clearance_m * nx, by + side * clearance_m * ny


@jit
def push_target(x, y, bx, by, ax, ay, standoff_m=0.075, through_m=0.15, round_step_rad=0.0):
    """Where a robot at (x, y) drives to push the ball (bx, by) toward (ax, ay).

    Behind the ball on the aim-ball line: go there first; once behind and aligned (more
    than 2 cm behind, within 2.5 cm of the line) drive ``through_m`` past the ball. A
    robot on the wrong side circles round the ball on the side it is instead of pushing
    it the wrong way: with ``round_step_rad`` 0 toward a point beside the ball (1.2
    standoffs out, half a standoff behind), whose straight way can clip the ball; with
    ``round_step_rad`` > 0 (the autonomous robots) along the circle of 1.2 standoffs
    about the ball, ``round_step_rad`` at a time (from farther out, the circle's tangent
    point, if that is farther round; from inside, half a step), and to the strike spot
    once that is within the step; their way to the strike spot from behind goes round
    the ball on that circle (:func:`detour`) where the straight way would pass nearer.
    """
    ux, uy = ax - bx, ay - by
    n = max(math.hypot(ux, uy), 1e-9)
    ux, uy = ux / n, uy / n
    rx, ry = x - bx, y - by
    along = rx * ux + ry * uy
    across = ry * ux - rx * uy
    if along < -0.02 and abs(across) < 0.025:
        return bx + through_m * ux, by + through_m * uy
    if along > -0.03 and round_step_rad > 0.0:  # round on the circle, on its side
        side = 1.0 if across >= 0 else -1.0
        radius = 1.2 * standoff_m
        at = math.atan2(ry, rx)
        left = (side * (math.atan2(-uy, -ux) - at)) % (2.0 * math.pi)  # to the strike spot
        step = round_step_rad
        d = math.hypot(rx, ry)
        if d > radius:
            step = max(step, math.acos(radius / d))
        else:  # inside: out to the circle half a step round (away from the ball at once)
            step *= 0.5
        if left > step:
            at += side * step
            return bx + radius * math.cos(at), by + radius * math.sin(at)
        return bx - standoff_m * ux, by - standoff_m * uy
    if along > -0.03:  # on the wrong side: round the ball on the side it is
        lateral = 1.2 * standoff_m * (1.0 if across >= 0 else -1.0)
        k = -0.5 * standoff_m
        return bx + k * ux - lateral * uy, by + k * uy + lateral * ux
    if round_step_rad > 0.0:  # to the strike spot, not past the ball's side
        return detour(x, y, bx - standoff_m * ux, by - standoff_m * uy, bx, by,
                      1.2 * standoff_m)
    return bx - standoff_m * ux, by - standoff_m * uy


@jit
def own_line_aim(bx, by, ax, ay, standoff_m, half_length, half_width, mouth_m):
    """(x, y, hold): the aim (ax, ay) of a push of the ball at (bx, by), hold 0; unless
    its strike spot (``standoff_m`` behind the ball on the aim line) lies behind the own
    goal line (x < -``half_length``), where the robot would have to stand in its own goal
    to push it so and would come at it from the side instead. Then, with the ball within
    ``mouth_m`` of the goal's axis (where such a touch can score), hold 1: the spot to
    stand at, 1.5 standoffs in front of the ball (outside the way-round circle: the robot
    blocks the field side and leaves the ball); farther out, along the goal line to the
    wall on the ball's side (y = +-``half_width``), hold 0."""
    ux, uy = ax - bx, ay - by
    n = max(math.hypot(ux, uy), 1e-9)
    if bx - standoff_m * ux / n >= -half_length:
        return ax, ay, 0
    if abs(by) < mouth_m:
        return bx + 1.5 * standoff_m, by, 1
    return bx, half_width if by >= 0.0 else -half_width, 0


@jit
def push_or_hold(x, y, px, py, ax, ay, bx, by, standoff_m, through_m, round_step_rad,
                 half_length, half_width, mouth_m, clearance_m):
    """Where an autonomous robot at (x, y) drives to push the ball, met at (px, py),
    toward (ax, ay): :func:`push_target` with the aim of :func:`own_line_aim`, unless that
    holds; then its spot, reached by the :func:`detour` round the ball where it is now
    (bx, by)."""
    ax, ay, hold = own_line_aim(px, py, ax, ay, standoff_m, half_length, half_width, mouth_m)
    if hold:
        return detour(x, y, ax, ay, bx, by, clearance_m)
    return push_target(x, y, px, py, ax, ay, standoff_m, through_m, round_step_rad)


def push_targets(pose: np.ndarray, ball: np.ndarray, aim: np.ndarray,
                 standoff_m: float = 0.075, through_m: float = 0.15) -> np.ndarray:
    """:func:`push_target` for each robot (poses (n, 3), aims (2,) or (n, 2)): (n, 2)."""
    pose = np.atleast_2d(np.asarray(pose, dtype=float))
    aim = np.broadcast_to(np.asarray(aim, dtype=float), (len(pose), 2))
    bx, by = float(ball[0]), float(ball[1])
    out = np.empty((len(pose), 2))
    for i, (p, (ax, ay)) in enumerate(zip(pose.tolist(), aim.tolist(), strict=True)):
        out[i] = push_target(p[0], p[1], bx, by, ax, ay, standoff_m, through_m)
    return out


@jit
def _pass_gap(t, bx, by, rx, ry, rvx, rvy, ball_speed, deceleration):
    """Receiver's distance from the passer's spot at time t minus the ball's roll by then."""
    s = min(t, ball_speed / deceleration)  # the ball stops at ball_speed / deceleration
    roll = ball_speed * s - 0.5 * deceleration * s * s
    return math.hypot(rx + rvx * t - bx, ry + rvy * t - by) - roll


@jit
def lead_point(bx, by, rx, ry, rvx, rvy, ball_speed, deceleration, horizon_s):
    """Where a receiver at (rx, ry) moving at (rvx, rvy) will be when a ball passed from
    (bx, by) at ``ball_speed`` (m/s), slowing at ``deceleration`` (m/s^2), first reaches
    it: the first t with |r + v t - b| = roll(t), found in 20 ms steps and refined by
    bisection; a ball that does not get there within ``horizon_s`` (or before it stops)
    is aimed where the receiver will be then."""
    hi = min(horizon_s, ball_speed / deceleration)
    step = 0.02
    lo, t = 0.0, -1.0
    while lo < hi:
        nxt = min(lo + step, hi)
        if _pass_gap(nxt, bx, by, rx, ry, rvx, rvy, ball_speed, deceleration) <= 0.0:
            t = nxt
            break
        lo = nxt
    if t < 0.0:
        return rx + rvx * hi, ry + rvy * hi
    for _ in range(30):
        mid = 0.5 * (lo + t)
        if _pass_gap(mid, bx, by, rx, ry, rvx, rvy, ball_speed, deceleration) > 0.0:
            lo = mid
        else:
            t = mid
    return rx + rvx * t, ry + rvy * t


@jit
def rolling_position(bx, by, bvx, bvy, t, deceleration):
    """Where a ball at (bx, by) rolling at (bvx, bvy) is after t seconds: straight on,
    slowing at ``deceleration`` (m/s^2) until it stops."""
    speed = math.hypot(bvx, bvy)
    if speed < 1e-9:
        return bx, by
    s = min(t, speed / deceleration)
    roll = (speed * s - 0.5 * deceleration * s * s) / speed
    return bx + bvx * roll, by + bvy * roll


@jit
def reach_time(distance, accel, pace):
    """Seconds a robot from rest takes to cover ``distance`` (m): accelerating at
    ``accel`` (m/s^2) up to ``pace`` (m/s), then at that pace."""
    if distance <= 0.5 * pace * pace / accel:
        return math.sqrt(2.0 * distance / accel)
    return distance / pace + 0.5 * pace / accel


@jit
def meeting_point(x, y, bx, by, bvx, bvy, ax, ay, pace, c):
    """(x, y, t) of the rolling ball (:func:`rolling_position`) at the first time t, in
    20 ms steps up to ``c.rules.receive_horizon_s``, at which a robot at (x, y) can stand
    at its strike spot (``c.skills.standoff_m`` behind the ball on the line to the aim
    (ax, ay)), moving at up to ``pace`` (:func:`reach_time`); never: the ball then, t = -1.
    A ball at rest is its own meeting point (t = 0)."""
    sk = c.skills
    if bvx * bvx + bvy * bvy < 1e-12:
        return bx, by, 0.0
    horizon = c.rules.receive_horizon_s
    steps = int(horizon / 0.02 + 0.5)
    px, py = bx, by
    for k in range(steps + 1):
        t = 0.02 * k
        px, py = rolling_position(bx, by, bvx, bvy, t, sk.ball_deceleration_mps2)
        ux, uy = ax - px, ay - py
        n = max(math.hypot(ux, uy), 1e-9)
        d = math.hypot(px - sk.standoff_m * ux / n - x, py - sk.standoff_m * uy / n - y)
        if reach_time(d, sk.robot_accel_mps2, pace) <= t:
            return px, py, t
    return px, py, -1.0


@jit
def rolls_in(bx, by, bvx, bvy, deceleration, line_x, mouth_m):
    """Whether a ball at (bx, by) rolling at (bvx, bvy), slowing at ``deceleration``, gets
    wholly past the goal line (its centre to ``line_x``) within ``mouth_m`` of the goal's
    axis before it stops: a goal on its way (no wall or robot in between is checked)."""
    if bvx <= 0.0 or bx >= line_x:
        return False
    speed = math.hypot(bvx, bvy)
    path = (line_x - bx) * speed / bvx  # along the path to the line
    return (speed * speed / (2.0 * deceleration) >= path
            and abs(by + bvy / bvx * (line_x - bx)) < mouth_m)


@jit
def redirect_face(dx, dy, nx, ny, restitution):
    """(mx, my, theta): the outward normal of a still face that sends a ball rolling along
    the unit (dx, dy) off along the unit (nx, ny), and the turn theta (rad) between them.

    The ball keeps its speed along the face and returns ``restitution`` of it across, so
    its incidence phi from the normal solves phi + atan(tan(phi) / e) = pi - theta
    (bisection; the left side grows from 0 to pi); the normal is -d turned by phi toward n.
    """
    cos_t = min(max(dx * nx + dy * ny, -1.0), 1.0)
    theta = math.acos(cos_t)
    goal = math.pi - theta
    lo, hi = 0.0, 0.5 * math.pi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if mid + math.atan(math.tan(mid) / restitution) < goal:
            lo = mid
        else:
            hi = mid
    phi = 0.5 * (lo + hi)
    if dx * ny - dy * nx > 0.0:  # n lies clockwise of -d: turn -d clockwise
        phi = -phi
    co, si = math.cos(phi), math.sin(phi)
    return -(co * dx - si * dy), -(si * dx + co * dy), theta


@jit
def skill_aim(skill, bx, by, hx, hy, hvx, hvy, c):
    """(aim x, aim y, pace) of a rule-tree skill: shoot at the attacked goal, pass to the
    operated robot R_t at (hx, hy) moving at (hvx, hvy) where it will be
    (:func:`lead_point`), clear toward the wing of the other half on the ball's side (away
    from the middle, where the opponents come from). ``c``: a tick's record (``c.goal``,
    ``c.field``, ``c.skills``)."""
    sk = c.skills
    if skill == SHOOT:
        return c.goal.x, c.goal.y, sk.shoot_speed
    if skill == PASS:
        ax, ay = lead_point(bx, by, hx, hy, hvx, hvy, sk.pass_speed,
                            sk.ball_deceleration_mps2, sk.lead_horizon_s)
        return ax, ay, sk.pass_speed
    wing = c.skills.clear_wing_y_m
    return c.field.half_length, wing if by >= 0 else -wing, c.skills.clear_speed


def goal_aim(geometry: FieldGeometry = FIELD) -> np.ndarray:
    """The aim point of a shot: the centre of the attacked goal, a little inside it."""
    return np.array([geometry.half_length + 0.05, 0.0])
