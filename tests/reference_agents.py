"""Independent readable forms of the agents' laws, for the tests to check the compiled ones.

Nothing here imports the code under test from ``irss_mj.agents`` (only configs and names):
each law is written again, in numpy or plainly, from its description (Table 1, Table 2,
Figs. 4 and 5, the module docstrings). Functions that can take several branches return
the branch taken, so a test can count that every branch was reached.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from irss_mj.field import FIELD

GOAL = np.array([FIELD.half_length + 0.05, 0.0])  # where shots aim
ROUND_STEP_DEG = 60.0  # the autonomous robots' way round a ball (docs/agents.md)
CLEARANCE_M = 0.09  # ... and how far from it their drive to a spot passes


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


# ---- skills ------------------------------------------------------------------------------
def push_target(robot, ball, aim, standoff_m=0.075, through_m=0.15, round_step_deg=None):
    """((x, y), branch) of pushing ``ball`` toward ``aim`` from ``robot`` (x, y): behind
    the ball on the aim line ("behind"), through it once aligned ("through"), round it from
    the wrong side ("around"). With ``round_step_deg`` (the autonomous robots) the way
    round is the circle of 1.2 standoffs about the ball: the point that many degrees
    further round on the robot's side (half as many from inside the circle), or the
    tangent point if farther ("arc"), or the strike spot once that is within that turn
    ("arc end")."""
    robot, ball, aim = (np.asarray(v, dtype=float)[:2] for v in (robot, ball, aim))
    u = aim - ball
    u = u / max(np.linalg.norm(u), 1e-9)
    normal = np.array([-u[1], u[0]])
    rel = robot - ball
    along, across = rel @ u, rel @ normal
    if along < -0.02 and abs(across) < 0.025:
        return ball + through_m * u, "through"
    if along > -0.03 and round_step_deg:
        radius = 1.2 * standoff_m
        # complex numbers: the robot's bearing from the ball, turned toward -u on its side
        z, spot = complex(*rel), complex(*-u)
        ccw = across >= 0
        left = math.degrees(np.angle(spot / z)) % 360.0 if ccw else \
            math.degrees(np.angle(z / spot)) % 360.0
        turn = round_step_deg
        if abs(z) > radius:
            turn = max(turn, math.degrees(math.acos(radius / abs(z))))
        else:
            turn = turn / 2
        if left <= turn:
            return ball - standoff_m * u, "arc end"
        w = z / abs(z) * radius * complex(math.cos(math.radians(turn)),
                                          math.sin(math.radians(turn)) * (1 if ccw else -1))
        return ball + np.array([w.real, w.imag]), "arc"
    if along > -0.03:
        side = 1.0 if across >= 0 else -1.0
        return ball - 0.5 * standoff_m * u + side * 1.2 * standoff_m * normal, "around"
    if round_step_deg:
        spot = ball - standoff_m * u
        way = detour(robot, spot, ball, 1.2 * standoff_m)
        return way, "behind" if np.array_equal(way, spot) else "behind, round"
    return ball - standoff_m * u, "behind"


def detour(robot, target, ball, clearance_m):
    """(x, y) a robot drives to for ``target`` without touching ``ball``: the target, or,
    when the ball lies between them closer than ``clearance_m`` to the straight way, the
    point that far from the ball square off the way on the side away from the ball."""
    robot, target, ball = (np.asarray(v, dtype=float)[:2] for v in (robot, target, ball))
    way = target - robot
    if way @ way < 1e-12:
        return target
    t = (ball - robot) @ way / (way @ way)
    foot = robot + t * way
    miss = foot - ball  # from the ball to the way
    if not 0 < t < 1 or np.linalg.norm(miss) >= clearance_m:
        return target
    normal = np.array([-way[1], way[0]]) / np.linalg.norm(way)
    side = normal if miss @ normal >= 0 else -normal  # the ball on the way: to its left
    return ball + clearance_m * side


def own_line_aim(ball, aim, standoff_m, geometry=FIELD):
    """((x, y), branch): the aim of a push ("aim"); when its strike spot would lie behind
    the own goal line, with the ball within a standoff of the mouth, the spot 1.5
    standoffs in front of it to stand at ("hold"), farther out along the line to the wall
    on the ball's side ("along the line")."""
    ball, aim = np.asarray(ball, dtype=float)[:2], np.asarray(aim, dtype=float)[:2]
    spot = ball - standoff_m * (aim - ball) / max(np.linalg.norm(aim - ball), 1e-9)
    if spot[0] >= -geometry.half_length:
        return aim, "aim"
    if abs(ball[1]) < geometry.half_goal_width + standoff_m:
        return ball + [1.5 * standoff_m, 0.0], "hold"
    return np.array([ball[0], geometry.half_width if ball[1] >= 0 else
                     -geometry.half_width]), "along the line"


def push_or_hold(me, ball, aim, standoff_m, through_m, clearance_m, geometry=FIELD,
                 stay_clear_of=None):
    """The autonomous robots' drive for a push of ``ball`` toward ``aim``: the push
    (round the ball on the circle), or, where :func:`own_line_aim` holds, its spot
    reached without touching the ball at ``stay_clear_of`` (default ``ball``)."""
    target, branch = own_line_aim(ball, aim, standoff_m, geometry)
    if branch == "hold":
        return detour(me, target, ball if stay_clear_of is None else stay_clear_of,
                      clearance_m)
    return push_target(me, ball, target, standoff_m, through_m, ROUND_STEP_DEG)[0]


def lead_point(ball, receiver, velocity, ball_speed, deceleration, horizon_s):
    """Where the receiver will be when the pass first reaches it: the smallest t in
    [0, horizon] where the rolling ball's distance covered, ball_speed t - deceleration
    t^2 / 2 (it stops at ball_speed / deceleration), reaches the receiver's distance
    (a fine scan of 1 ms, then bisection); the horizon's position if never."""
    ball, receiver, velocity = (np.asarray(v, dtype=float)[:2] for v in (ball, receiver,
                                                                       velocity))
    stop = ball_speed / deceleration

    def gap(t):
        s = np.minimum(t, stop)
        return np.linalg.norm(receiver + np.multiply.outer(t, velocity) - ball, axis=-1) - (
            ball_speed * s - deceleration * s * s / 2)

    hi = min(horizon_s, stop)
    ts = np.linspace(0.0, hi, int(np.ceil(hi / 1e-3)) + 1)
    inside = np.nonzero(gap(ts) <= 0)[0]
    if len(inside) == 0:
        return receiver + velocity * hi
    lo, hi = ts[max(inside[0] - 1, 0)], ts[inside[0]]
    for _ in range(50):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if gap(np.array(mid)) > 0 else (lo, mid)
    return receiver + velocity * hi


# ---- the rolling ball and the reception (our extensions) --------------------------------
def rolling_position(ball, velocity, t, deceleration):
    """The ball after t seconds: straight on, its speed falling by ``deceleration`` per
    second until it stops (covering v s - a s^2 / 2, s = min(t, v / a))."""
    ball, v = np.asarray(ball, dtype=float)[:2], np.asarray(velocity, dtype=float)[:2]
    speed = np.linalg.norm(v)
    if speed == 0:
        return ball.copy()
    s = min(t, speed / deceleration)
    return ball + v / speed * (speed * s - deceleration * s * s / 2)


def reach_time(distance, accel, pace):
    """Time to cover ``distance`` from rest: uniform acceleration until ``pace`` (reached
    after pace / accel s, having covered pace^2 / (2 accel)), then uniform motion."""
    t_pace = pace / accel
    covered = pace * t_pace / 2
    if distance <= covered:
        return math.sqrt(2 * distance / accel)
    return t_pace + (distance - covered) / pace


def meeting_point(robot, ball, velocity, aim, pace, skills, horizon_s):
    """((x, y), t): the ball's position at the first 20 ms step t (0 to the horizon) at
    which the robot, from rest at ``pace``, can reach the spot ``standoff`` behind it on
    its line to ``aim``; ((x, y) at the horizon, -1) if none; (ball, 0) for a still ball."""
    ball = np.asarray(ball, dtype=float)[:2]
    if np.linalg.norm(velocity) == 0:
        return ball.copy(), 0.0
    t = 0.0
    for k in range(int(round(horizon_s / 0.02)) + 1):
        t = 0.02 * k
        p = rolling_position(ball, velocity, t, skills.ball_deceleration_mps2)
        u = (np.asarray(aim, dtype=float) - p) / np.linalg.norm(np.asarray(aim) - p)
        spot = p - skills.standoff_m * u
        if reach_time(np.linalg.norm(spot - robot[:2]), skills.robot_accel_mps2, pace) <= t:
            return p, t
    return rolling_position(ball, velocity, t, skills.ball_deceleration_mps2), -1.0


def bounce(direction, normal, restitution):
    """A ball's direction of motion after meeting a still face with outward ``normal``:
    the part along the face kept, the part across reversed and scaled by the restitution."""
    d, m = np.asarray(direction, dtype=float), np.asarray(normal, dtype=float)
    return d - (1 + restitution) * (d @ m) * m


def redirect_face(direction, goal_direction, restitution):
    """(normal, theta): the outward normal of the still face that bounces a ball moving
    along ``direction`` off along ``goal_direction`` (found by root-finding the bounced
    direction's angle to the goal over the face's angle, facing the ball), and theta, the
    angle between the two directions."""
    from scipy.optimize import brentq

    d = np.asarray(direction, dtype=float)
    n = np.asarray(goal_direction, dtype=float)
    theta = math.acos(float(np.clip(d @ n, -1, 1)))
    back = math.atan2(-d[1], -d[0])
    side = 1.0 if (-d[0]) * n[1] - (-d[1]) * n[0] >= 0 else -1.0

    def miss(phi):  # signed angle from the goal direction to the bounced ball
        m = np.array([math.cos(back + side * phi), math.sin(back + side * phi)])
        out = bounce(d, m, restitution)
        return math.atan2(n[0] * out[1] - n[1] * out[0], n @ out)

    if theta < 1e-9:
        phi = math.pi / 2
    else:
        phi = brentq(miss, 1e-9, math.pi / 2 - 1e-9, xtol=1e-13)
    return np.array([math.cos(back + side * phi), math.sin(back + side * phi)]), theta


def rolls_in(ball, velocity, deceleration, geometry=FIELD):
    """Whether the ball, rolling straight on and slowing, stops beyond the point where its
    centre is one radius past the attacked goal line inside the mouth (a goal)."""
    ball, v = np.asarray(ball, dtype=float)[:2], np.asarray(velocity, dtype=float)[:2]
    line = geometry.half_length + geometry.ball_radius_m
    if v[0] <= 0 or ball[0] >= line:
        return False
    crossing = ball + v * (line - ball[0]) / v[0]
    stops_after = np.linalg.norm(v) ** 2 / (2 * deceleration)
    return bool(stops_after >= np.linalg.norm(crossing - ball)
                and abs(crossing[1]) < geometry.half_goal_width - geometry.ball_radius_m)


# ---- motion ------------------------------------------------------------------------------
def wheels(v, omega, track_width_m, vmax):
    """Unicycle (v, omega) to rim speeds, both scaled by one factor within ``vmax``."""
    left, right = v - 0.5 * track_width_m * omega, v + 0.5 * track_width_m * omega
    peak = max(abs(left), abs(right))
    k = vmax / peak if peak > vmax else 1.0
    return np.array([left * k, right * k])


def go_to_point(pose, target, speed, track_width_m=0.055, vmax=2.5, turn_gain=12.0,
                slow_radius_m=0.15):
    """((left, right), branch) driving toward ``target``, forwards or backwards
    ("forward", "backward"), slowing inside the slow radius."""
    d = np.asarray(target, dtype=float) - np.asarray(pose[:2], dtype=float)
    error = float(wrap(math.atan2(d[1], d[0]) - pose[2]))
    direction = 1.0
    if abs(error) > np.pi / 2:
        error, direction = float(wrap(error - np.pi)), -1.0
    v = direction * speed * min(np.linalg.norm(d) / slow_radius_m, 1.0) * max(math.cos(error), 0)
    return (wheels(v, turn_gain * error, track_width_m, vmax),
            "forward" if direction > 0 else "backward")


def drive_to_face(pose, target, face, speed, arrive_m, track_width_m=0.055, vmax=2.5,
                  turn_gain=12.0):
    """((left, right), branch): "drive" toward ``target`` as :func:`go_to_point`; within
    ``arrive_m`` of it "turn" in place, by the least turn that brings one of the cube's four
    faces to point along ``face``."""
    if np.linalg.norm(np.asarray(target) - pose[:2]) > arrive_m:
        return go_to_point(pose, target, speed, track_width_m, vmax, turn_gain)[0], "drive"
    error = min((float(wrap(face + k * np.pi / 2 - pose[2])) for k in range(4)), key=abs)
    return wheels(0.0, turn_gain * error, track_width_m, vmax), "turn"


def teleop(pose, stick, kick=False, track_width_m=0.055, vmax=2.5, turn_gain=12.0,
           dead_zone=0.02):
    """((left, right), branch) of a field-frame stick: "dead zone", "kick" or "drive"."""
    speed = vmax if kick else min(float(np.hypot(*stick)), vmax)
    if speed <= dead_zone:
        return np.zeros(2), "dead zone"
    error = float(wrap(math.atan2(stick[1], stick[0]) - pose[2]))
    direction = 1.0
    if abs(error) > np.pi / 2:
        error, direction = float(wrap(error - np.pi)), -1.0
    v = direction * speed * max(math.cos(error), 0.0) ** 2
    return wheels(v, turn_gain * error, track_width_m, vmax), "kick" if kick else "drive"


# ---- Table 2 -----------------------------------------------------------------------------
def distance_level(d, bands):
    return 2 if d < bands.close_m else (1 if d < bands.far_m else 0)


def bearing(pose, xy):
    return float(wrap(math.atan2(xy[1] - pose[1], xy[0] - pose[0]) - pose[2]))


def angle_level(b, config):
    deg = math.degrees(b)
    if abs(deg) <= config.front_half_angle_deg:
        return 0
    if abs(deg) >= 180.0 - config.behind_half_angle_deg:
        return 3
    return 1 if deg > 0 else 2


def lateral_level(y, config):
    b = config.wing_boundary_m
    return 0 if y > b else (2 if y < -b else 1)


def path_clear(start, end, obstacles, width_m):
    """No obstacle centre within ``width_m`` of the segment (projection, clipped)."""
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 2)
    if len(obstacles) == 0:
        return True
    d = np.asarray(end, dtype=float) - start
    rel = obstacles - start
    length2 = float(d @ d)
    t = np.clip(rel @ d / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(rel))
    gap = rel - t[:, None] * d
    return bool(np.all(gap[:, 0] ** 2 + gap[:, 1] ** 2 >= width_m * width_m))


def attacker_levels(robot, human, marker, ball, ball_velocity, opponents, config,
                    geometry=FIELD):
    near, goals = config.object_distance, config.goal_distance
    goal = np.array([geometry.half_length, 0.0])
    return (
        distance_level(math.dist(ball[:2], robot[:2]), near),
        angle_level(bearing(robot, ball), config),
        distance_level(math.dist(goal, robot[:2]), goals),
        distance_level(math.dist(human[:2], robot[:2]), near),
        angle_level(bearing(robot, human), config),
        0 if path_clear(robot[:2], goal, opponents, config.clear_width_m) else 1,
        distance_level(math.dist(marker[:2], human[:2]), near),
        angle_level(bearing(human, marker), config),
        0 if ball_velocity[0] >= 0 else 1,
    )


def defender_levels(robot, human, ball_opponent, ball, ball_velocity, config,
                    geometry=FIELD):
    near, goals = config.object_distance, config.goal_distance
    own_goal = (-geometry.half_length, 0.0)
    return (
        distance_level(math.dist(ball[:2], robot[:2]), near),
        angle_level(bearing(robot, ball), config),
        distance_level(math.dist(robot[:2], own_goal), goals),
        lateral_level(robot[1], config),
        distance_level(math.dist(ball_opponent[:2], own_goal), goals),
        lateral_level(ball_opponent[1], config),
        distance_level(math.dist(ball_opponent[:2], robot[:2]), near),
        angle_level(bearing(robot, ball_opponent), config),
        distance_level(math.dist(human[:2], own_goal), goals),
        lateral_level(human[1], config),
        0 if ball_velocity[0] >= 0 else 1,
    )


def encode(levels, sizes):
    index = 0
    for level, size in zip(levels, sizes, strict=True):
        index = index * size + level
    return index


# ---- Table 1 -----------------------------------------------------------------------------
@dataclasses.dataclass
class Situation:
    """One tick seen by a team: poses, ball, R_t's index, O_b and O_t."""

    own: np.ndarray
    other: np.ndarray
    ball: np.ndarray
    ball_velocity: np.ndarray
    human: int
    ball_opponent: np.ndarray
    human_marker: np.ndarray

    @classmethod
    def of(cls, own, other, ball, ball_velocity, human):
        """O_b and O_t are the opponents nearest the ball and R_t (the attacked goal's
        aim point when there is none)."""
        if len(other) == 0:
            ob = ot = GOAL
        else:
            ob = other[np.argmin(np.hypot(*(other[:, :2] - ball).T)), :2]
            ot = other[np.argmin(np.hypot(*(other[:, :2] - own[human, :2]).T)), :2]
        return cls(own, other, ball, ball_velocity, human, ob, ot)


def action_target(role, action, robot, s, config, geometry=FIELD):
    """((x, y), pace) of ``robot`` doing ``action`` (the table in docs/agents.md)."""
    me = s.own[robot, :2]
    hl = geometry.half_length
    pace = config.pace(action)
    if action == "intercept":
        lead = min(np.linalg.norm(s.ball - me) / 2.0, config.intercept_lead_s)
        ahead = np.clip(s.ball + s.ball_velocity * lead, [-hl, -geometry.half_width],
                        [hl, geometry.half_width])
        return tuple(push_or_hold(me, ahead, GOAL, 0.075, 0.15, CLEARANCE_M, geometry,
                                  s.ball)), pace
    if action == "blocking":
        if role == "attacker":
            start, goal = np.asarray(s.human_marker), s.own[s.human, :2]
        else:
            start, goal = np.asarray(s.ball_opponent), np.array([-hl, 0.0])
        u = goal - start
        n = np.linalg.norm(u)
        return tuple(start + min(config.block_offset_m, 0.5 * n) / max(n, 1e-9) * u), pace
    if action == "wait_for_pass":  # toward a point before the goal, across its axis
        human = s.own[s.human, :2]
        side = human[1] if abs(human[1]) > 0.05 else s.human_marker[1]
        point = np.array([hl - config.wait_goal_offset_m,
                          -config.wait_lane_y_m if side > 0 else config.wait_lane_y_m])
        u = point - human
        n = np.linalg.norm(u)
        return tuple(human + min(config.wait_ahead_m, n) / max(n, 1e-9) * u), pace
    assert action == "guard_the_goal"
    u = s.ball - np.array([-hl, 0.0])
    u = u / max(np.linalg.norm(u), 1e-9)
    spot = np.array([-hl, 0.0]) + config.guard_radius_m * u
    return (max(spot[0], -hl + 0.06), spot[1]), pace


def action_complete(action, robot, s, target, elapsed_s, config):
    if elapsed_s < config.min_duration_s:
        return False
    me = s.own[robot, :2]
    if action == "intercept":
        return np.linalg.norm(s.ball - me) < config.possession_m
    if action == "wait_for_pass":
        return np.linalg.norm(s.ball - me) < config.receive_radius_m
    return np.linalg.norm(np.asarray(target) - me) < config.reach_m


# ---- Figs. 4 and 5 -----------------------------------------------------------------------
def ball_in_front(me, ball, rules):
    """Close, and within the front angle of the way to the attacked goal."""
    to_ball, to_goal = ball - me[:2], GOAL - me[:2]
    d = np.linalg.norm(to_ball)
    return bool(d < rules.front_distance_m and to_ball @ to_goal >= math.cos(
        math.radians(rules.front_half_angle_deg)) * d * np.linalg.norm(to_goal))


def rule_tree(role, me, human_xy, other, ball, rules, clear_width_m, ball_velocity=(0, 0),
              skills=None, receiving=False):
    """The skill the tree picks, or "not in front".

    Attacker: a pass coming to it (faster than the receive speed, its straight path
    passing within the receive lane of it within the receive horizon) that must turn at
    least the redirect's least turn to go at the goal: "redirect" (our extension); else a
    ball rolling into the goal whose path does not come to it: "leave"; else Fig. 4: the
    ball at its feet (within the front distance, any side): "shoot" when the way to the
    goal is clear, else "pass" to R_t; else a pass coming to it, or a ball it was
    receiving still moving faster than the receive speed that it can meet within the
    horizon: "strike" it on its way (our extension). Defender (Fig. 5): the ball in front
    (close and within the front angle of the way to the goal): R_t ahead of the ball with
    an open lane: "pass"; else "clear".
    """
    if role == "attacker":
        v = np.asarray(ball_velocity, dtype=float)
        fast = np.linalg.norm(v) > rules.receive_min_speed
        point = receive_point(me, ball, v, rules)
        if point is not None:
            _, theta = redirect_face(v / np.linalg.norm(v), unit(GOAL - point),
                                     skills.ball_robot_restitution)
            if theta >= math.radians(rules.redirect_min_turn_deg):
                return "redirect"
        elif rolls_in(ball, v, skills.ball_deceleration_mps2):
            return "leave"
        if np.linalg.norm(ball - me[:2]) < rules.front_distance_m:
            return "shoot" if path_clear(ball, GOAL, other[:, :2], clear_width_m) else "pass"
        if point is not None:
            return "strike"
        if receiving and fast:
            _, t = meeting_point(me, ball, v, GOAL, 2.2, skills, rules.receive_horizon_s)
            if t >= 0:
                return "strike"
        return "not in front"
    if not ball_in_front(me, ball, rules):
        return "not in front"
    lane_to_human = human_xy[0] > ball[0] and path_clear(ball, human_xy, other[:, :2],
                                                         clear_width_m)
    return "pass" if lane_to_human else "clear"


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def skill_drive(skill, me, human, human_velocity, ball, ball_velocity, rules, skills,
                intercept_pace=2.2, geometry=FIELD):
    """(x, y, pace, face) the robot drives to for a rule-tree skill (face None: no face to
    turn). redirect: square off the ball's path from the robot, the face's centre where the
    ball meets it; leave: where it stands, the face it has; strike: pushing its meeting
    point at the goal; shoot, pass, clear: pushing the meeting point toward the skill's
    aim (the pass leading R_t from that point, the clearance to the wing on its side)."""
    ball, v = np.asarray(ball, dtype=float)[:2], np.asarray(ball_velocity, dtype=float)[:2]
    if skill == "redirect":
        d = unit(v)
        foot = ball + d * ((me[:2] - ball) @ d)  # the path's point nearest the robot
        m, _ = redirect_face(d, unit(GOAL - foot), skills.ball_robot_restitution)
        contact = foot + skills.face_contact_m * (m @ d) * d  # centre square off the path
        return (*(contact - skills.face_contact_m * m), intercept_pace,
                math.atan2(m[1], m[0]))
    if skill == "leave":
        return me[0], me[1], intercept_pace, me[2]
    if skill == "strike":
        p, _ = meeting_point(me, ball, v, GOAL, intercept_pace, skills,
                             rules.receive_horizon_s)
        return (*push_or_hold(me, p, GOAL, skills.standoff_m, skills.through_m,
                              skills.ball_clearance_m, geometry, ball), intercept_pace, None)

    def aim_of(at):
        if skill == "shoot":
            return GOAL, skills.shoot_speed
        if skill == "pass":
            return lead_point(at, human, human_velocity, skills.pass_speed,
                              skills.ball_deceleration_mps2, skills.lead_horizon_s), \
                skills.pass_speed
        wing = skills.clear_wing_y_m if at[1] >= 0 else -skills.clear_wing_y_m
        return np.array([geometry.half_length, wing]), skills.clear_speed

    aim, pace = aim_of(ball)
    p, _ = meeting_point(me, ball, v, aim, pace, skills, rules.receive_horizon_s)
    aim, pace = aim_of(p)
    return (*push_or_hold(me, p, aim, skills.standoff_m, skills.through_m,
                          skills.ball_clearance_m, geometry, ball), pace, None)


def receive_point(me, ball, ball_velocity, rules):
    """The point of the ball's straight path nearest the robot, if the ball gets there
    within the horizon, moving fast enough, and passes within the lane; else None."""
    v = np.asarray(ball_velocity, dtype=float)
    speed = np.linalg.norm(v)
    if speed <= rules.receive_min_speed:
        return None
    t = (me[:2] - ball) @ v / speed**2
    if not 0 < t <= rules.receive_horizon_s:
        return None
    point = ball + v * t
    return point if np.linalg.norm(point - me[:2]) < rules.receive_lane_m else None


# ---- team view ---------------------------------------------------------------------------
def turn(pose, vel, ball, ball_v):
    """The opponent's view: a 180-degree rotation about the centre spot."""
    pose = np.array(pose, dtype=float) * [-1, -1, 1]
    pose[:, 2] = np.where(pose[:, 2] > 0, pose[:, 2] - np.pi, pose[:, 2] + np.pi)
    return pose, np.array(vel, dtype=float) * [-1, -1, 1], -np.asarray(ball), -np.asarray(ball_v)
