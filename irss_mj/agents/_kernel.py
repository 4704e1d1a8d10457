"""Compiled (numba) per-tick paths of the teams.

A team's tick was about 150 small Python calls (pushing targets, go-to-point, stuck
recovery, the rule trees' geometry, the operator's stick); after MuJoCo's step each ran
several times slower than in a tight loop, so their number, not their work, set the cost.
Here each team's tick is one or two compiled calls on arrays:

* :func:`opponent_tick`: a pre-programmed team's jobs, targets, wheels and recovery;
* :func:`operator_tick`: the simulated operator's delayed view, intent and stick;
* :func:`team_sense` and :func:`team_drive`: the paper's team around its Q-learning, which
  stays in Python (it runs only when an action ends). ``team_sense`` does the situation,
  roles, rule trees, Table 2 state and every Table 1 action's target; ``team_drive`` the
  wheels and recovery of the chosen targets.

The scalar helpers (:func:`push_target`, :func:`drive_toward`, :func:`stick_to_wheels`,
:func:`segment_clear`) are the laws of :mod:`~irss_mj.agents.skills`,
:mod:`~irss_mj.agents.motion`, :mod:`~irss_mj.agents.teleop` in plain floats; tests check
them against the vectorised numpy forms, and every kernel against the Python reference it
replaced. Without numba the same functions run as plain Python.

Parameters travel as float arrays packed once per team (the ``*_params`` builders); the
index names below are their layouts.
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a dependency; this keeps imports working
    njit = None

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi


def _jit(f):
    return njit(cache=True, nogil=True)(f) if njit is not None else f


# ---- scalar laws -----------------------------------------------------------------------
def limit_pair(left, right, vmax):
    """Scale both wheels by one factor so neither exceeds ``vmax`` (the path is kept)."""
    peak = max(abs(left), abs(right))
    if peak > vmax:
        k = vmax / peak
        return left * k, right * k
    return left, right


def push_target(x, y, bx, by, ax, ay, standoff_m=0.075, through_m=0.15):
    """Where a robot at (x, y) drives to push the ball (bx, by) toward (ax, ay): behind
    the ball on the aim line, through it once aligned, round it from the wrong side
    (:func:`irss_mj.agents.skills.push_targets` for one robot)."""
    ux, uy = ax - bx, ay - by
    n = max(math.hypot(ux, uy), 1e-9)
    ux, uy = ux / n, uy / n
    rx, ry = x - bx, y - by
    along = rx * ux + ry * uy
    across = ry * ux - rx * uy
    if along < -0.02 and abs(across) < 0.025:
        return bx + through_m * ux, by + through_m * uy
    if along > -0.03:  # on the wrong side: round the ball on the side it is
        lateral = 1.2 * standoff_m * (1.0 if across >= 0 else -1.0)
        k = -0.5 * standoff_m
        return bx + k * ux - lateral * uy, by + k * uy + lateral * ux
    return bx - standoff_m * ux, by - standoff_m * uy


def heading_error(dx, dy, th):
    """(error, direction) of driving along (dx, dy) with heading ``th``: the error of the
    nearer face (|error| <= pi/2), direction -1 when that face is the back."""
    e = (math.atan2(dy, dx) - th + _PI) % _TWO_PI - _PI
    if e > _HALF_PI:
        return e - _PI, -1.0
    if e < -_HALF_PI:
        return e + _PI, -1.0
    return e, 1.0


heading_error = _jit(heading_error)


def drive_toward(x, y, th, tx, ty, speed, vmax, half_track_gain, slow_radius_m):
    """(left, right) rim speeds driving a robot at (x, y, th) toward (tx, ty), forwards
    or backwards (:func:`irss_mj.agents.motion.go_to_point` for one robot;
    ``half_track_gain`` = track width / 2 x turn gain)."""
    dx, dy = tx - x, ty - y
    e, sign = heading_error(dx, dy, th)
    near = min(math.hypot(dx, dy) / slow_radius_m, 1.0)
    v = sign * speed * near * max(math.cos(e), 0.0)
    return limit_pair(v - half_track_gain * e, v + half_track_gain * e, vmax)


def stick_to_wheels(th, vx, vy, kick, vmax, half_track_gain, dead_zone):
    """(left, right) for a field-frame stick (vx, vy) on a robot heading ``th``
    (:func:`irss_mj.agents.teleop.teleop_to_wheels` for one robot)."""
    speed = vmax if kick else min(math.hypot(vx, vy), vmax)
    if speed <= dead_zone:
        return 0.0, 0.0
    e, sign = heading_error(vx, vy, th)
    v = sign * speed * max(math.cos(e), 0.0) ** 2
    return limit_pair(v - half_track_gain * e, v + half_track_gain * e, vmax)


def segment_clear(sx, sy, ex, ey, obstacles, width_m):
    """True when no obstacle centre (rows of ``obstacles``, x and y first) is within
    ``width_m`` of the segment (sx, sy)-(ex, ey)
    (:func:`irss_mj.agents.state.path_clear` on an array)."""
    dx, dy = ex - sx, ey - sy
    length2 = dx * dx + dy * dy
    w2 = width_m * width_m
    for k in range(obstacles.shape[0]):
        rx, ry = obstacles[k, 0] - sx, obstacles[k, 1] - sy
        t = min(max((rx * dx + ry * dy) / length2, 0.0), 1.0) if length2 > 0 else 0.0
        gx, gy = rx - t * dx, ry - t * dy
        if gx * gx + gy * gy < w2:
            return False
    return True


limit_pair = _jit(limit_pair)
push_target = _jit(push_target)
drive_toward = _jit(drive_toward)
stick_to_wheels = _jit(stick_to_wheels)
segment_clear = _jit(segment_clear)


# ---- stuck recovery --------------------------------------------------------------------
#: StuckRecovery parameters: control step, patience, back-off time, |command| that counts
#: as pushing, speed and turn rate below which the body is still, back-off speed.
R_DT, R_PATIENCE, R_BACKOFF, R_MIN_COMMAND, R_MIN_SPEED, R_MIN_TURN, R_SPEED = range(7)
#: per-robot state columns: time pushing without moving, back-off time left, its direction.
S_STUCK, S_LEFT, S_DIR = range(3)


def recover(pose, velocity, command, state, p):
    """Overwrite ``command`` (n, 2) of robots that push without moving with a straight
    back-off toward the field centre (:class:`irss_mj.agents.motion.StuckRecovery`)."""
    for i in range(command.shape[0]):
        left, right = command[i, 0], command[i, 1]
        if state[i, S_LEFT] > 0:
            state[i, S_STUCK] = 0.0
        elif ((abs(left) > p[R_MIN_COMMAND] or abs(right) > p[R_MIN_COMMAND])
              and abs(velocity[i, 2]) < p[R_MIN_TURN]
              and math.hypot(velocity[i, 0], velocity[i, 1]) < p[R_MIN_SPEED]):
            state[i, S_STUCK] += p[R_DT]
            if state[i, S_STUCK] >= p[R_PATIENCE]:
                x, y, th = pose[i, 0], pose[i, 1], pose[i, 2]
                toward_centre = -(x * math.cos(th) + y * math.sin(th))
                state[i, S_DIR] = 1.0 if toward_centre >= 0 else -1.0
                state[i, S_LEFT] = p[R_BACKOFF]
                state[i, S_STUCK] = 0.0
        else:
            state[i, S_STUCK] = 0.0
        if state[i, S_LEFT] > 0:
            command[i, 0] = command[i, 1] = state[i, S_DIR] * p[R_SPEED]
            state[i, S_LEFT] = max(state[i, S_LEFT] - p[R_DT], 0.0)


recover = _jit(recover)


# ---- pre-programmed opponent -----------------------------------------------------------
#: opponent parameters: field, aim of the chaser's push, jobs, the targets' box, driving.
(O_HALF_LENGTH, O_HALF_GOAL, O_AIM_X, O_AIM_Y, O_KEEPER, O_SUPPORT, O_SUPPORT_OFFSET,
 O_LO_X, O_LO_Y, O_HI_X, O_HI_Y, O_VMAX, O_TURN, O_SLOW) = range(14)
SUPPORT_CODES = {"trail": 0, "defend": 1, "rebound": 2}


def opponent_tick(pose, velocity, ball, p, speeds, recovery_state, recovery_params, out):
    """Wheel commands ``out`` (n, 2) of a pre-programmed team
    (:class:`irss_mj.agents.opponent.OpponentTeam` documents the jobs)."""
    n = pose.shape[0]
    bx, by = ball[0], ball[1]
    half_length = p[O_HALF_LENGTH]
    d = np.empty(n)
    for i in range(n):
        d[i] = math.hypot(pose[i, 0] - bx, pose[i, 1] - by)
    order = np.argsort(d, kind="mergesort")  # stable: first of equals
    ranking = order.copy()
    keeper_job = n > 1 and p[O_KEEPER] > 0
    if keeper_job:  # job order: chaser, keeper (deepest in its half), the rest
        keeper = 0
        for i in range(1, n):
            if pose[i, 0] < pose[keeper, 0]:
                keeper = i
        if keeper == order[0] and pose[keeper, 0] > -half_length + 0.25:
            keeper = order[1]  # out of its area and nearest the ball: it chases
        j = 0
        for i in order:
            if i != keeper:
                ranking[j] = i
                j += 1 if j != 0 else 2
        ranking[1] = keeper
    lane = -0.3 if by > 0 else 0.3
    support, offset = p[O_SUPPORT], p[O_SUPPORT_OFFSET]
    if support == 0:  # trail
        sx, sy = min(max(bx - offset, -0.5), 0.4), lane
    elif support == 1:  # defend: on the ball-goal line
        ux, uy = bx + half_length, by
        k = 0.35 / max(math.hypot(ux, uy), 1e-9)
        sx, sy = -half_length + k * ux, k * uy
    else:  # rebound: ahead of the ball
        sx, sy = min(max(bx + offset, -0.2), half_length - 0.2), 0.5 * lane
    if p[O_KEEPER] > 0:
        gw = p[O_HALF_GOAL]
        second_x, second_y = -half_length + 0.06, min(max(by, -gw), gw)
        third_x, third_y = sx, sy
    else:  # the third robot of a keeper-less team trails instead of doubling up
        second_x, second_y = sx, sy
        third_x, third_y = min(max(bx - offset, -0.5), 0.4), -lane
    last = speeds.shape[0] - 1
    for job in range(n):
        i = ranking[job]
        if job == 0:
            tx, ty = push_target(pose[i, 0], pose[i, 1], bx, by, p[O_AIM_X], p[O_AIM_Y])
        elif job == 1:
            tx, ty = second_x, second_y
        else:
            tx, ty = third_x, third_y
        tx = min(max(tx, p[O_LO_X]), p[O_HI_X])  # inside the walls
        ty = min(max(ty, p[O_LO_Y]), p[O_HI_Y])
        out[i, 0], out[i, 1] = drive_toward(pose[i, 0], pose[i, 1], pose[i, 2], tx, ty,
                                            speeds[min(job, last)], p[O_VMAX], p[O_TURN],
                                            p[O_SLOW])
    recover(pose, velocity, out, recovery_state, recovery_params)


opponent_tick = _jit(opponent_tick)


# ---- simulated operator ----------------------------------------------------------------
#: operator parameters: style, skills, field and wheels.
(P_SKILL, P_AGGRESSION, P_PASS_BIAS, P_HAS_BALL, P_CLEAR_WIDTH, P_SHOOT_SPEED, P_PASS_SPEED,
 P_DRIBBLE_SPEED, P_STANDOFF, P_THROUGH, P_HALF_LENGTH, P_VMAX, P_TURN, P_DEAD_ZONE) = range(14)
#: operator state (int64): ring-buffer head and fill, ball held last tick, pass intent,
#: next pre-drawn normal and uniform.
I_HEAD, I_COUNT, I_HAD_BALL, I_PASS, I_NORMAL, I_UNIFORM = range(6)
#: the operator's intents, by code.
INTENTS = ("chase", "pass", "shoot", "dribble")


def operator_tick(own, other, ball, robot, seen_own, seen_other, seen_ball, istate, noise,
                  normals, uniforms, p, out):
    """Wheel commands ``out`` (2,) of the operated robot ``robot``; returns the intent's
    code in :data:`INTENTS` (:class:`irss_mj.agents.operator.SimulatedOperator`).

    ``seen_*`` hold the last ``len(seen_ball)`` ticks (a ring buffer); the operator acts on
    the oldest, ``reaction_s`` ago. ``noise`` (1,) is the stick's AR(1) aim error;
    ``normals`` and ``uniforms`` are pre-drawn, consumed from ``istate``'s indices (the
    caller refills them).
    """
    cap = seen_ball.shape[0]
    head = istate[I_HEAD]
    seen_own[head] = own
    seen_other[head] = other
    seen_ball[head] = ball
    count = min(istate[I_COUNT] + 1, cap)
    istate[I_COUNT] = count
    oldest = (head - count + 1) % cap
    istate[I_HEAD] = (head + 1) % cap
    mine, theirs = seen_own[oldest], seen_other[oldest]
    bx, by = seen_ball[oldest, 0], seen_ball[oldest, 1]
    x, y = mine[robot, 0], mine[robot, 1]
    gx, gy = p[P_HALF_LENGTH] + 0.05, 0.0
    aggression = p[P_AGGRESSION]
    has_ball = math.hypot(bx - x, by - y) < p[P_HAS_BALL]
    if has_ball and istate[I_HAD_BALL] == 0:  # a new possession: decide once to pass
        istate[I_PASS] = 1 if uniforms[istate[I_UNIFORM]] < p[P_PASS_BIAS] else 0
        istate[I_UNIFORM] += 1
    istate[I_HAD_BALL] = 1 if has_ball else 0
    through = p[P_THROUGH]
    ax, ay = gx, gy
    if not has_ball:
        intent, speed = 0, 1.6 + 0.6 * aggression
    else:
        width = p[P_CLEAR_WIDTH] * (1.0 - 0.5 * aggression)
        clear = segment_clear(bx, by, gx, gy, theirs, width)
        mate, best = -1, 0.0  # the nearest teammate (first of equals)
        for i in range(mine.shape[0]):
            if i != robot:
                d = math.hypot(mine[i, 0] - x, mine[i, 1] - y)
                if mate < 0 or d < best:
                    mate, best = i, d
        if mate >= 0 and (istate[I_PASS] == 1 or not clear):
            intent, speed = 1, p[P_PASS_SPEED]
            ax, ay = mine[mate, 0], mine[mate, 1]
        elif math.hypot(gx - bx, gy - by) < 0.35 + 0.4 * aggression:
            intent, speed = 2, p[P_SHOOT_SPEED]
        else:
            intent, speed = 3, p[P_DRIBBLE_SPEED] + 0.6 * aggression
            through = 0.5 * p[P_THROUGH]
    tx, ty = push_target(x, y, bx, by, ax, ay, p[P_STANDOFF], through)
    # press the kick button once lined up for a shot (push point past the ball)
    kick = intent == 2 and (tx - bx) * (ax - bx) + (ty - by) * (ay - by) > 0
    # the stick a person gives: toward the target, easing off within 12 cm, with the
    # slowly varying aim error of an imperfect hand (AR(1), about 0.3 s memory)
    dx, dy = tx - x, ty - y
    d = math.hypot(dx, dy)
    skill = p[P_SKILL]
    gain = speed * (0.6 + 0.4 * skill) * min(d / 0.12, 1.0) / max(d, 1e-9)
    noise[0] = 0.95 * noise[0] + 0.31 * normals[istate[I_NORMAL]]
    istate[I_NORMAL] += 1
    a = (1.0 - skill) * 0.5 * noise[0]
    c, s = math.cos(a), math.sin(a)
    out[0], out[1] = stick_to_wheels(own[robot, 2], gain * (c * dx - s * dy),
                                  gain * (s * dx + c * dy), kick, p[P_VMAX], p[P_TURN],
                                  p[P_DEAD_ZONE])
    return intent


operator_tick = _jit(operator_tick)


# ---- the paper's team: situation, roles, rule trees, Table 2 states, Table 1 targets ---
#: team parameters: field, shot aim, rule trees, Table 2 thresholds, skills, actions, wheels.
(C_HALF_LENGTH, C_HALF_WIDTH, C_GOAL_X, C_GOAL_Y, C_FRONT_M, C_FRONT_COS, C_ROLE_MARGIN,
 C_OBJECT_CLOSE, C_OBJECT_FAR, C_GOAL_CLOSE, C_GOAL_FAR, C_FRONT_DEG, C_BEHIND_DEG, C_WING,
 C_CLEAR_WIDTH, C_SHOOT_SPEED, C_PASS_SPEED, C_CLEAR_SPEED, C_STANDOFF, C_THROUGH,
 C_CLEAR_WING, C_LEAD_S, C_BLOCK_OFFSET, C_WAIT_AHEAD, C_WAIT_LANE, C_GUARD_RADIUS,
 C_POSSESSION, C_RECEIVE, C_REACH, C_PACE_BLOCKING, C_PACE_WAIT, C_PACE_INTERCEPT,
 C_PACE_GUARD, C_VMAX, C_TURN, C_SLOW, C_SIZE) = range(37)
#: Table 1 actions by code, and each role's actions (ACTIONS' order) as codes.
A_BLOCKING, A_WAIT_FOR_PASS, A_INTERCEPT, A_GUARD_THE_GOAL = range(4)
ACTION_CODES = {"blocking": A_BLOCKING, "wait_for_pass": A_WAIT_FOR_PASS,
                "intercept": A_INTERCEPT, "guard_the_goal": A_GUARD_THE_GOAL}
ROLE_ACTIONS = np.array([[A_BLOCKING, A_WAIT_FOR_PASS, A_INTERCEPT],  # attacker
                         [A_BLOCKING, A_INTERCEPT, A_GUARD_THE_GOAL]])  # defender
ROLE_NONE, ROLE_ATTACKER, ROLE_DEFENDER = -1, 0, 1
#: rule-tree skills by code (-1: none, a learned action)
SKILLS = ("shoot", "pass", "clear")
#: :func:`team_sense` integer outputs per robot: role, ball in front, skill, Table 2 state,
#: then whether each of the role's three actions meets its completion condition's geometry.
K_ROLE, K_FRONT, K_SKILL, K_STATE, K_DONE = 0, 1, 2, 3, 4
#: :func:`team_sense` float outputs per robot: (x, y, pace) of the skill, then of each action.
SLOT_SKILL = 0


def _band(d, close, far):
    """Table 2 distance level: 0 = F, 1 = M, 2 = C."""
    return 2 if d < close else (1 if d < far else 0)


def _sector(x, y, th, px, py, front_deg, behind_deg):
    """Table 2 angle level of (px, py) seen from (x, y, th): 0 Fr, 1 Le, 2 Ri, 3 Be."""
    b = (math.atan2(py - y, px - x) - th + _PI) % _TWO_PI - _PI
    deg = math.degrees(b)
    if abs(deg) <= front_deg:
        return 0
    if abs(deg) >= 180.0 - behind_deg:
        return 3
    return 1 if deg > 0 else 2


def _wing(y, boundary):
    """Table 2 lateral level: 0 LW, 1 Mid, 2 RW."""
    return 0 if y > boundary else (2 if y < -boundary else 1)


def attacker_state(x, y, th, hx, hy, hth, mx, my, bx, by, bvx, other, c):
    """Table 2 attacker state index (:func:`irss_mj.agents.state.attacker_levels`, encoded)."""
    close, far = c[C_OBJECT_CLOSE], c[C_OBJECT_FAR]
    front, behind = c[C_FRONT_DEG], c[C_BEHIND_DEG]
    hl = c[C_HALF_LENGTH]
    s = _band(math.hypot(bx - x, by - y), close, far)
    s = s * 4 + _sector(x, y, th, bx, by, front, behind)
    s = s * 3 + _band(math.hypot(hl - x, -y), c[C_GOAL_CLOSE], c[C_GOAL_FAR])
    s = s * 3 + _band(math.hypot(hx - x, hy - y), close, far)
    s = s * 4 + _sector(x, y, th, hx, hy, front, behind)
    s = s * 2 + (0 if segment_clear(x, y, hl, 0.0, other, c[C_CLEAR_WIDTH]) else 1)
    s = s * 3 + _band(math.hypot(mx - hx, my - hy), close, far)
    s = s * 4 + _sector(hx, hy, hth, mx, my, front, behind)
    return s * 2 + (0 if bvx >= 0 else 1)


def defender_state(x, y, th, hx, hy, ox, oy, bx, by, bvx, c):
    """Table 2 defender state index (:func:`irss_mj.agents.state.defender_levels`, encoded)."""
    close, far = c[C_OBJECT_CLOSE], c[C_OBJECT_FAR]
    gclose, gfar = c[C_GOAL_CLOSE], c[C_GOAL_FAR]
    front, behind, wing = c[C_FRONT_DEG], c[C_BEHIND_DEG], c[C_WING]
    gx = -c[C_HALF_LENGTH]
    s = _band(math.hypot(bx - x, by - y), close, far)
    s = s * 4 + _sector(x, y, th, bx, by, front, behind)
    s = s * 3 + _band(math.hypot(x - gx, y), gclose, gfar)
    s = s * 3 + _wing(y, wing)
    s = s * 3 + _band(math.hypot(ox - gx, oy), gclose, gfar)
    s = s * 3 + _wing(oy, wing)
    s = s * 3 + _band(math.hypot(ox - x, oy - y), close, far)
    s = s * 4 + _sector(x, y, th, ox, oy, front, behind)
    s = s * 3 + _band(math.hypot(hx - gx, hy), gclose, gfar)
    s = s * 3 + _wing(hy, wing)
    return s * 2 + (0 if bvx >= 0 else 1)


def action_target(action, attacker, x, y, bx, by, bvx, bvy, hx, hy, mx, my, ox, oy, c):
    """(x, y, pace) of a robot at (x, y) doing Table 1 ``action`` (a code); R_t at
    (hx, hy), O_t at (mx, my), O_b at (ox, oy)
    (:func:`irss_mj.agents.actions.action_target` documents the geometry)."""
    hl = c[C_HALF_LENGTH]
    if action == A_INTERCEPT:
        lead = min(math.hypot(bx - x, by - y) / 2.0, c[C_LEAD_S])
        px = min(max(bx + bvx * lead, -hl), hl)
        py = min(max(by + bvy * lead, -c[C_HALF_WIDTH]), c[C_HALF_WIDTH])
        tx, ty = push_target(x, y, px, py, hl + 0.05, 0.0)
        return tx, ty, c[C_PACE_INTERCEPT]
    if action == A_BLOCKING:
        if attacker:  # O_t on its way to R_t
            sx, sy, gx, gy = mx, my, hx, hy
        else:  # O_b on its way to the own goal
            sx, sy, gx, gy = ox, oy, -hl, 0.0
        ux, uy = gx - sx, gy - sy
        n = math.hypot(ux, uy)
        step = min(c[C_BLOCK_OFFSET], 0.5 * n) / max(n, 1e-9)
        return sx + step * ux, sy + step * uy, c[C_PACE_BLOCKING]
    if action == A_WAIT_FOR_PASS:
        tx = min(max(hx + c[C_WAIT_AHEAD], -0.3), hl - 0.2)
        side = hy if abs(hy) > 0.05 else my
        ty = -c[C_WAIT_LANE] if side > 0 else c[C_WAIT_LANE]
        return tx, ty, c[C_PACE_WAIT]
    ux, uy = bx + hl, by  # guard the goal
    n = max(math.hypot(ux, uy), 1e-9)
    tx = max(-hl + c[C_GUARD_RADIUS] * ux / n, -hl + 0.06)
    return tx, c[C_GUARD_RADIUS] * uy / n, c[C_PACE_GUARD]


def action_reached(action, x, y, bx, by, tx, ty, c):
    """The geometry of ``action``'s completion condition (the time part is the caller's)."""
    if action == A_INTERCEPT:
        return math.hypot(bx - x, by - y) < c[C_POSSESSION]
    if action == A_WAIT_FOR_PASS:
        return math.hypot(bx - x, by - y) < c[C_RECEIVE]
    return math.hypot(tx - x, ty - y) < c[C_REACH]


_band = _jit(_band)
_sector = _jit(_sector)
_wing = _jit(_wing)
attacker_state = _jit(attacker_state)
defender_state = _jit(defender_state)
action_target = _jit(action_target)
action_reached = _jit(action_reached)


def team_sense(own, other, ball, ball_velocity, human, roles, c, out_i, out_f):
    """One tick of the paper's team but its learning (:mod:`irss_mj.agents.cooperative`).

    ``roles`` (n,): each robot's role last tick (``ROLE_*``). Fills, per robot, ``out_i``
    (n, 7) at ``K_*`` and ``out_f`` (n, 4, 3): the skill's and the three actions' drive
    targets and paces. The operated robot ``human`` gets ``ROLE_NONE``.
    """
    n = own.shape[0]
    bx, by = ball[0], ball[1]
    bvx, bvy = ball_velocity[0], ball_velocity[1]
    hx, hy, hth = own[human, 0], own[human, 1], own[human, 2]
    gx, gy = c[C_GOAL_X], c[C_GOAL_Y]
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
        if i != human:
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
        if roles[a0] == ROLE_ATTACKER and roles[a1] == ROLE_DEFENDER:
            first = first or d1 + c[C_ROLE_MARGIN] > d0
        elif roles[a0] == ROLE_DEFENDER and roles[a1] == ROLE_ATTACKER:
            first = first and not d0 + c[C_ROLE_MARGIN] > d1
        out_i[a0, K_ROLE] = ROLE_ATTACKER if first else ROLE_DEFENDER
        out_i[a1, K_ROLE] = ROLE_DEFENDER if first else ROLE_ATTACKER
    width = c[C_CLEAR_WIDTH]
    for i in range(n):
        role = out_i[i, K_ROLE]
        if role == ROLE_NONE:
            continue
        x, y, th = own[i, 0], own[i, 1], own[i, 2]
        attacker = role == ROLE_ATTACKER
        # the ball in front: close, and within the front angle of the way to the goal
        rx, ry = bx - x, by - y
        d = math.hypot(rx, ry)
        front = d < c[C_FRONT_M] and (
            rx * (gx - x) + ry * (gy - y) >= c[C_FRONT_COS] * d * math.hypot(gx - x, gy - y))
        out_i[i, K_FRONT] = 1 if front else 0
        skill = -1
        if front:  # Figs. 4 and 5
            human_ahead = hx > bx and segment_clear(bx, by, hx, hy, other, width)
            if attacker:
                if segment_clear(bx, by, gx, gy, other, width):
                    skill = 0
                elif human_ahead:
                    skill = 1
            else:
                skill = 1 if human_ahead else 2
        out_i[i, K_SKILL] = skill
        if skill >= 0:
            if skill == 0:
                ax, ay, speed = gx, gy, c[C_SHOOT_SPEED]
            elif skill == 1:
                ax, ay, speed = hx, hy, c[C_PASS_SPEED]
            else:  # clear: toward the wing of the other half on the ball's side
                ax = c[C_HALF_LENGTH]
                ay = c[C_CLEAR_WING] if by >= 0 else -c[C_CLEAR_WING]
                speed = c[C_CLEAR_SPEED]
            tx, ty = push_target(x, y, bx, by, ax, ay, c[C_STANDOFF], c[C_THROUGH])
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
            out_f[i, 1 + k, 0], out_f[i, 1 + k, 1], out_f[i, 1 + k, 2] = tx, ty, pace
            out_i[i, K_DONE + k] = 1 if action_reached(action, x, y, bx, by, tx, ty, c) else 0


def team_drive(own, velocity, targets, slot, human, human_wheels, recovery_state,
               recovery_params, c, out):
    """Wheel commands ``out`` (n, 2): each autonomous robot toward ``targets[i, slot[i]]``,
    the operated one ``human_wheels``, then stuck recovery for all."""
    for i in range(own.shape[0]):
        if i == human:
            out[i, 0], out[i, 1] = human_wheels[0], human_wheels[1]
        else:
            k = slot[i]
            out[i, 0], out[i, 1] = drive_toward(own[i, 0], own[i, 1], own[i, 2],
                                                targets[i, k, 0], targets[i, k, 1],
                                                targets[i, k, 2], c[C_VMAX], c[C_TURN],
                                                c[C_SLOW])
    recover(own, velocity, out, recovery_state, recovery_params)


team_sense = _jit(team_sense)
team_drive = _jit(team_drive)


# ---- the scripted team -----------------------------------------------------------------
#: scripted-team parameters: field, paces, the targets' box, driving.
(T_HALF_LENGTH, T_HALF_GOAL, T_SPEED, T_KEEPER_SPEED, T_LO_X, T_LO_Y, T_HI_X, T_HI_Y,
 T_VMAX, T_TURN, T_SLOW) = range(11)


def scripted_tick(pose, velocity, ball, p, recovery_state, recovery_params, out):
    """Wheel commands ``out`` (n, 2) of :class:`irss_mj.agents.scripted.ScriptedTeam`:
    the robot nearest its own goal keeps goal, the nearest other to the ball chases and
    pushes it at the goal, the rest support in alternating lanes."""
    n = pose.shape[0]
    bx, by = ball[0], ball[1]
    hl = p[T_HALF_LENGTH]
    keeper = -1
    if n > 1:
        best = 0.0
        for i in range(n):
            d = math.hypot(pose[i, 0] + hl, pose[i, 1])
            if keeper < 0 or d < best:
                keeper, best = i, d
    d = np.empty(n)
    for i in range(n):
        d[i] = math.hypot(pose[i, 0] - bx, pose[i, 1] - by)
    job = 0
    for i in np.argsort(d, kind="mergesort"):
        if i == keeper:
            tx, ty = -hl + 0.06, min(max(by, -p[T_HALF_GOAL]), p[T_HALF_GOAL])
            speed = p[T_KEEPER_SPEED]
        else:
            if job == 0:  # the chaser
                tx, ty = push_target(pose[i, 0], pose[i, 1], bx, by, hl + 0.05, 0.0)
            else:
                lane = 0.3 if (job - 1) % 2 else -0.3
                tx, ty = min(max(bx - 0.3, -0.5), 0.4), lane - 0.3 * by
            job += 1
            speed = p[T_SPEED]
        tx = min(max(tx, p[T_LO_X]), p[T_HI_X])  # where the robot's centre can be
        ty = min(max(ty, p[T_LO_Y]), p[T_HI_Y])
        out[i, 0], out[i, 1] = drive_toward(pose[i, 0], pose[i, 1], pose[i, 2], tx, ty, speed,
                                            p[T_VMAX], p[T_TURN], p[T_SLOW])
    recover(pose, velocity, out, recovery_state, recovery_params)


scripted_tick = _jit(scripted_tick)
