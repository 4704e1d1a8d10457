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


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


# ---- skills ------------------------------------------------------------------------------
def push_target(robot, ball, aim, standoff_m=0.075, through_m=0.15):
    """((x, y), branch) of pushing ``ball`` toward ``aim`` from ``robot`` (x, y): behind
    the ball on the aim line ("behind"), through it once aligned ("through"), round it from
    the wrong side ("around")."""
    robot, ball, aim = (np.asarray(v, dtype=float)[:2] for v in (robot, ball, aim))
    u = aim - ball
    u = u / max(np.linalg.norm(u), 1e-9)
    normal = np.array([-u[1], u[0]])
    rel = robot - ball
    along, across = rel @ u, rel @ normal
    if along < -0.02 and abs(across) < 0.025:
        return ball + through_m * u, "through"
    if along > -0.03:
        side = 1.0 if across >= 0 else -1.0
        return ball - 0.5 * standoff_m * u + side * 1.2 * standoff_m * normal, "around"
    return ball - standoff_m * u, "behind"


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
        return tuple(push_target(me, ahead, GOAL)[0]), pace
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


def rule_tree(role, me, human_xy, other, ball, rules, clear_width_m, ball_velocity=(0, 0)):
    """The skill the tree picks ("shoot", "pass", "clear", "receive"), or "not in front".

    Attacker (Fig. 4): the ball at its feet (within the front distance, any side): shoot
    when the way to the goal is clear, else pass to R_t; otherwise, a ball moving faster
    than the receive speed whose path passes within the receive lane of it within the
    receive horizon: receive (our extension). Defender (Fig. 5): the ball in front (close
    and within the front angle of the way to the goal): R_t ahead of the ball with an open
    lane: pass; else clear.
    """
    if role == "attacker":
        if np.linalg.norm(ball - me[:2]) >= rules.front_distance_m:
            return "receive" if receive_point(me, ball, ball_velocity, rules) is not None \
                else "not in front"
        return "shoot" if path_clear(ball, GOAL, other[:, :2], clear_width_m) else "pass"
    if not ball_in_front(me, ball, rules):
        return "not in front"
    lane_to_human = human_xy[0] > ball[0] and path_clear(ball, human_xy, other[:, :2],
                                                         clear_width_m)
    return "pass" if lane_to_human else "clear"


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
