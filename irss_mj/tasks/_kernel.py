"""Compiled (numba) per-control-step work of the soccer task: the physics step with its
state reads and the ball's contacts (:func:`physics_step`), the game's rules
(:func:`play_rules`), the observation (:func:`fill_observation`), and the reads and the
one cheap test of the whole state that :meth:`Soccer.check_faults` runs every step. Each
is one call instead of a dozen numpy operations on arrays of six robots or a Python loop
over substeps (their per-call costs dominated the work). Compiled by
:func:`irss_mj._jit.jit`; tests check them against numpy forms and rule trees written in
the tests.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from irss_mj._jit import jit

#: The C type of MuJoCo's ``void mj_step(const mjModel*, mjData*)``.
_MJ_STEP_TYPE = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)


def call_mj_step(address, model, data):
    """Call the C function ``void f(void*, void*)`` at ``address`` (MuJoCo's ``mj_step``)
    on the raw ``model`` and ``data`` addresses (integers).

    The function travels as its address, an integer, because numba turns a ctypes
    function argument back into its pointer on every call of the kernel that takes it
    (a ``ctypes.cast`` and an unpickling: about 2 % of a control step's physics in
    docs/results/performance-2026-12-17.md); compiled, this is one indirect call
    (:func:`_call_void_pp`)."""
    _MJ_STEP_TYPE(address)(model, data)


try:  # the compiled form of call_mj_step (numba is a dependency; see irss_mj._jit)
    from llvmlite import ir as _ir
    from numba.core import types as _types
    from numba.extending import intrinsic as _intrinsic
    from numba.extending import overload as _overload
except ImportError:  # pragma: no cover
    _overload = None

if _overload is not None:
    @_intrinsic
    def _call_void_pp(typingctx, address, model, data):
        """``((void (*)(void*, void*)) address)(model, data)`` in the kernel's code."""
        if not all(isinstance(a, _types.Integer) for a in (address, model, data)):
            return None

        def codegen(context, builder, signature, args):
            pointer = _ir.IntType(8).as_pointer()
            fnty = _ir.FunctionType(_ir.VoidType(), [pointer, pointer])
            function = builder.inttoptr(args[0], fnty.as_pointer())
            builder.call(function, [builder.inttoptr(args[1], pointer),
                                    builder.inttoptr(args[2], pointer)])
            return context.get_dummy_value()

        return _types.void(address, model, data), codegen

    @_overload(call_mj_step, jit_options={"nogil": True})
    def _call_mj_step_compiled(address, model, data):
        return lambda address, model, data: _call_void_pp(address, model, data)

#: Codes returned by :func:`snapshot`.
#: STATE_BAD: a qpos or qvel entry non-finite or beyond ``limits[7]`` (MuJoCo's mjMAXVAL,
#: the bound of its own position and velocity checks).
STATE_OK, STATE_BAD, STATE_SUSPECT = 0, 1, 2


@jit
def goal_side(x, y, half_length_m, half_goal_width_m, ball_radius_m):
    """+1 when the ball centred at ``(x, y)`` is a goal for the ally team (wholly past the
    goal line at +x, inside the mouth), -1 for the opponent team (at -x), 0 otherwise; the
    goal rule of :meth:`irss_mj.field.FieldGeometry.goal_scored` and of :func:`play_rules`."""
    if abs(y) >= half_goal_width_m:
        return 0
    if x > half_length_m + ball_radius_m:
        return 1
    if x < -half_length_m - ball_radius_m:
        return -1
    return 0


@jit
def snapshot(qpos, qvel, roots, vroots, ball_q, ball_v, limits, pose, velocity, ball):
    """Fill ``pose`` (n, 3), ``velocity`` (n, 3: vx, vy, body turn rate) and ``ball``
    (4: x, y, vx, vy) from ``qpos``/``qvel`` (free joints at ``roots``/``vroots``,
    the ball's at ``ball_q``/``ball_v``) and test the whole state. The heading is libm's
    ``atan2`` (numpy's ``arctan2`` may differ from it in the last bit, by CPU: it uses
    vector code where the CPU has AVX-512).

    ``limits``: (x inside a goal, y inside a goal, |y| on the field, |x| on the field,
    highest ball or robot, highest |robot height|, largest qx^2 + qy^2, largest |qpos| or
    |qvel|). Returns STATE_BAD when any qpos or qvel is not finite or beyond the last,
    STATE_SUSPECT when a robot or the ball is beyond a limit (the caller then names the
    fault), STATE_OK otherwise.
    """
    total, largest, bound = 0.0, 0.0, limits[7]
    for k in range(qpos.shape[0]):
        total += qpos[k]
        largest = max(largest, abs(qpos[k]))
    for k in range(qvel.shape[0]):
        total += qvel[k]
        largest = max(largest, abs(qvel[k]))
    status = STATE_OK if math.isfinite(total) and largest <= bound else STATE_BAD
    x_goal, y_goal, y_field, x_field, z_top, z_robot, tilt_max = (
        limits[0], limits[1], limits[2], limits[3], limits[4], limits[5], limits[6])
    n = roots.shape[0]
    for i in range(n + 1):
        a = roots[i] if i < n else ball_q
        ax, ay, z = abs(qpos[a]), abs(qpos[a + 1]), qpos[a + 2]
        in_goal = ax <= x_goal and ay <= y_goal
        inside = ay <= y_field and (ax <= x_field or in_goal)
        if status == STATE_OK and not (inside and z <= z_top):
            status = STATE_SUSPECT
        if i == n:
            break
        w, qx, qy, qz = qpos[a + 3], qpos[a + 4], qpos[a + 5], qpos[a + 6]
        if status == STATE_OK and not (abs(z) <= z_robot and qx * qx + qy * qy < tilt_max):
            status = STATE_SUSPECT
        pose[i, 0] = qpos[a]
        pose[i, 1] = qpos[a + 1]
        pose[i, 2] = math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        d = vroots[i]
        velocity[i, 0] = qvel[d]
        velocity[i, 1] = qvel[d + 1]
        velocity[i, 2] = qvel[d + 5]
    ball[0], ball[1] = qpos[ball_q], qpos[ball_q + 1]
    ball[2], ball[3] = qvel[ball_v], qvel[ball_v + 1]
    return status


@jit
def set_wheels(ctrl, index, commands, vmax):
    """``ctrl[index[i, j]] = commands[i, j]`` clipped to [-vmax, vmax] (NaN stays NaN, as
    with ``np.clip``)."""
    for i in range(index.shape[0]):
        for j in range(2):
            c = commands[i, j]
            if c > vmax:
                c = vmax
            elif c < -vmax:
                c = -vmax
            ctrl[index[i, j]] = c


#: Returned by :func:`step_state` after a step whose MuJoCo warning counters grew.
STATE_WARNED = -1


@jit
def step_state(after, warnings, before, new, qpos, qvel, roots, vroots, ball_q, ball_v,
               limits, pose, velocity, ball):
    """The state at one end of a physics step, in the one compiled call made there.

    Before the step (``after`` 0): ``before[:] = warnings`` (MuJoCo's warning counters)
    and :func:`snapshot` into ``pose``, ``velocity``, ``ball``; returns its status. After
    it (``after`` 1): marks in ``new`` the counters that grew and returns STATE_WARNED when
    any did (MuJoCo has then reset the state), else the snapshot's status.
    """
    grew = False
    for k in range(warnings.shape[0]):
        if after:
            new[k] = warnings[k] > before[k]
            grew = grew or new[k]
        else:
            before[k] = warnings[k]
    status = snapshot(qpos, qvel, roots, vroots, ball_q, ball_v, limits, pose, velocity, ball)
    return STATE_WARNED if grew else status


#: :func:`ball_touch` state (an int64 array): the last robot in contact with the ball
#: (-1: none since the record was cleared), the robots in contact at the last substep
#: read (a bit mask), the last robot in contact during the current control step (-1: none),
#: and whether :func:`physics_step` read the contacts in the last step (1) or not (0).
TOUCH_LAST, TOUCH_MASK, TOUCH_STEP, TOUCH_WATCHED = 0, 1, 2, 3

#: :func:`physics_step`'s ``watch``: read the ball's contacts after no substep, after
#: every one, or after every one where :func:`touch_possible` says that a robot can reach
#: the ball in the step (the gate, decided on the state at the step's start).
WATCH_NONE, WATCH_ALL, WATCH_GATED = 0, 1, 2


@jit
def ball_touch(geom, ball_geom, geom_robot, state):
    """Update the ball's last-touch ``state`` (``TOUCH_*``) from one substep's MuJoCo
    contacts ``geom`` (ncon, 2), ``geom_robot`` (ngeom,) mapping each geom to its robot's
    index (-1: not a robot's).

    A robot that comes into contact (not in contact at the substep read before) becomes
    the last toucher (the highest index of several coming at once); while the last
    toucher stays in contact with others it stays the last; when it has left and others
    remain, the lowest index of them is.
    """
    mask = 0
    for k in range(geom.shape[0]):
        a, b = geom[k, 0], geom[k, 1]
        r = -1
        if a == ball_geom:
            r = geom_robot[b]
        elif b == ball_geom:
            r = geom_robot[a]
        if r >= 0:
            mask |= 1 << r
    if mask == 0:
        state[TOUCH_MASK] = 0
        return
    new = mask & ~state[TOUCH_MASK]
    last = state[TOUCH_LAST]
    if new != 0:
        r = 0
        while (new >> (r + 1)) != 0:  # the highest bit
            r += 1
        last = r
    elif last < 0 or (mask >> last) & 1 == 0:
        r = 0
        while (mask >> r) & 1 == 0:  # the lowest bit
            r += 1
        last = r
    state[TOUCH_LAST] = last
    state[TOUCH_STEP] = last
    state[TOUCH_MASK] = mask


@jit
def substep_touch(contact_geom, ncon, ball_geom, geom_robot, state):
    """:func:`ball_touch` of one substep: the first ``ncon`` rows of ``contact_geom``, a
    view of the geom pairs of MuJoCo's whole contact array (``Physics.contact_geom_view``)."""
    ball_touch(contact_geom[:ncon], ball_geom, geom_robot, state)


@jit
def substeps_touch(mj_step, model, data, ncon, nstep, contact_geom, ball_geom, geom_robot,
                   state):
    """``nstep`` physics substeps, each followed by :func:`substep_touch` of its contacts,
    in one compiled call: ``mj_step`` is the address of MuJoCo's C function
    (:func:`call_mj_step`) called on the raw ``model`` and ``data`` addresses, ``ncon`` a
    view of ``mjData.ncon`` (1,) and ``contact_geom`` of the contact array's geom pairs
    (``Physics._native_step``, ``Physics.contact_geom_view``). The same MuJoCo calls as
    ``mujoco.mj_step(m, d, 1)`` ``nstep`` times, without a Python call per substep."""
    for _ in range(nstep):
        call_mj_step(mj_step, model, data)
        ball_touch(contact_geom[:ncon[0]], ball_geom, geom_robot, state)


@jit
def physics_step(nstep, watch, reach_m, vmax, dt, mj_step, model, data, ncon, contact_geom,
                 ball_geom, geom_robot, touch, warnings, before, new, qpos, qvel, roots,
                 vroots, ball_q, ball_v, limits, pose0, velocity0, ball0, pose1, velocity1,
                 ball1):
    """One control step of the physics in one compiled call: :func:`step_state` before
    (into ``pose0``, ``velocity0``, ``ball0``), ``nstep`` substeps of MuJoCo's C
    ``mj_step`` (with :func:`substeps_touch`'s contact reads as ``watch`` says,
    ``WATCH_*``: the gate is :func:`touch_possible` with ``reach_m``, ``vmax``, ``dt``;
    without them the touch record's contact mask cleared; ``touch[TOUCH_WATCHED]`` says
    which), and :func:`step_state` after (into ``pose1``, ``velocity1``, ``ball1``),
    whose status it returns."""
    step_state(0, warnings, before, new, qpos, qvel, roots, vroots, ball_q, ball_v, limits,
               pose0, velocity0, ball0)
    if watch == WATCH_GATED:
        watch = WATCH_ALL if touch_possible(qpos, qvel, roots, vroots, ball_q, ball_v,
                                            reach_m, vmax, dt) else WATCH_NONE
    touch[TOUCH_WATCHED] = 1 if watch == WATCH_ALL else 0
    if watch == WATCH_ALL:
        substeps_touch(mj_step, model, data, ncon, nstep, contact_geom, ball_geom,
                       geom_robot, touch)
    else:
        touch[TOUCH_MASK] = 0
        for _ in range(nstep):
            call_mj_step(mj_step, model, data)
    return step_state(1, warnings, before, new, qpos, qvel, roots, vroots, ball_q, ball_v,
                      limits, pose1, velocity1, ball1)


@jit
def touch_possible(qpos, qvel, roots, vroots, ball_q, ball_v, reach_m, vmax, dt):
    """Whether any robot can touch the ball within ``dt``: its centre within ``reach_m``
    (the farthest centre distance of a contact) plus twice the distance the two can close
    in ``dt`` (the ball at its speed, the robot at the larger of its speed and ``vmax``)."""
    bx, by = qpos[ball_q], qpos[ball_q + 1]
    ball_speed = math.hypot(qvel[ball_v], qvel[ball_v + 1])
    for i in range(roots.shape[0]):
        a, d = roots[i], vroots[i]
        speed = max(math.hypot(qvel[d], qvel[d + 1]), vmax)
        if math.hypot(qpos[a] - bx, qpos[a + 1] - by) <= reach_m + 2.0 * (
                ball_speed + speed) * dt:
            return True
    return False


@jit
def fill_observation(out, pose, velocity, ball_position, ball_velocity, goals_ally,
                     goals_opponent, time_left_s, touch):
    """An observation's numbers into ``out`` (6 n + 8): the robots' poses (n, 3) and
    velocities (n, 3), the ball's position (2) and velocity (2), the score (ally,
    opponent), the time left (s) and the step's ball contact (``touch[TOUCH_STEP]``)."""
    n = pose.shape[0]
    for i in range(n):
        for j in range(3):
            out[3 * i + j] = pose[i, j]
            out[3 * (n + i) + j] = velocity[i, j]
    k = 6 * n
    out[k], out[k + 1] = ball_position[0], ball_position[1]
    out[k + 2], out[k + 3] = ball_velocity[0], ball_velocity[1]
    out[k + 4], out[k + 5] = goals_ally, goals_opponent
    out[k + 6] = time_left_s
    out[k + 7] = touch[TOUCH_STEP]


# ---- the game's rules, once per control step ---------------------------------------------

#: A game's tally (``GameStats.tally``, one record): seconds of play with the ball in each
#: half and in each team's possession (or nobody's), passes and shots by team.
TALLY = np.dtype([("ally_half_s", np.float64), ("opponent_half_s", np.float64),
                  ("possession_ally_s", np.float64), ("possession_opponent_s", np.float64),
                  ("possession_none_s", np.float64), ("passes_ally", np.int64),
                  ("passes_opponent", np.int64), ("shots_ally", np.int64),
                  ("shots_opponent", np.int64)])
#: What the rules carry from one control step to the next (``Soccer``, one record): the
#: free-ball clock's anchor (m) and the step it started, the last robot to touch the ball
#: since the kickoff (-1: none) and whether that touch's shot has been counted.
PLAY = np.dtype([("stuck_x_m", np.float64), ("stuck_y_m", np.float64),
                 ("stuck_since", np.int64), ("last_touch", np.int64),
                 ("shot_counted", np.bool_)], align=True)
#: The rules' parameters (``Soccer``, one record): see :class:`irss_mj.tasks.soccer.Soccer`.
RULES = np.dtype([("n_ally", np.int64), ("possession_radius_m", np.float64),
                  ("stuck_distance_m", np.float64), ("free_ball_steps", np.int64),
                  ("half_length_m", np.float64), ("half_goal_width_m", np.float64),
                  ("ball_radius_m", np.float64), ("control_timestep_s", np.float64)])

#: Outcomes of :func:`play_rules`: play goes on; a goal for the ally or the opponent team
#: (nothing else counted in that step); the ball is stuck (a free ball is due).
RULE_PLAY, RULE_GOAL_ALLY, RULE_GOAL_OPPONENT, RULE_FREE_BALL = 0, 1, 2, 3

#: Slowest ball speed along the field's length (m/s) that counts as a shot.
SHOT_MIN_SPEED_M_S = 0.3


def rule_records(tally: np.ndarray, play: np.ndarray, rules: np.ndarray) -> tuple:
    """The float64 views of one record each of :data:`TALLY`, :data:`PLAY` and
    :data:`RULES` that :func:`play_rules` takes (numba dispatches a plain float array
    several times faster than a structured one; every record is a whole number of
    8-byte words, :data:`PLAY` padded by ``align=True``)."""
    return tally.view(np.float64), play.view(np.float64), rules.view(np.float64)


@jit
def play_rules(step, pose, ball, touch, tally, play, rules):
    """The rules of control step ``step`` on the state after it, in one call: the goal
    (:func:`goal_side`), the ball's half, possession, passes and shots, and
    the free-ball clock. ``pose`` (n, 3) the robots', ``ball`` (4: x, y, vx, vy), ``touch``
    the step's ball contacts (``TOUCH_*``); ``tally`` (:data:`TALLY`) and ``play``
    (:data:`PLAY`) are updated, ``rules`` (:data:`RULES`) read, each passed as its
    record's float64 view (:func:`rule_records`). Returns ``RULE_*``.

    Possession: the team of the robot whose centre is nearest the ball's (the first of
    equals), while within ``possession_radius_m``, else nobody. A pass: a touch by another
    robot of the last toucher's team. A shot: after a touch, the ball heading into the
    mouth of the goal the toucher attacks at ``SHOT_MIN_SPEED_M_S`` or more along the
    field, counted once per touch. Stuck: the ball within ``stuck_distance_m`` of the
    clock's anchor for ``free_ball_steps`` steps (moving farther restarts the clock there).
    """
    r, t, s = rules.view(RULES)[0], tally.view(TALLY)[0], play.view(PLAY)[0]
    bx, by, bvx, bvy = ball[0], ball[1], ball[2], ball[3]
    half_length, half_goal = r["half_length_m"], r["half_goal_width_m"]
    side = goal_side(bx, by, half_length, half_goal, r["ball_radius_m"])
    if side > 0:
        return RULE_GOAL_ALLY
    if side < 0:
        return RULE_GOAL_OPPONENT
    dt, n_ally = r["control_timestep_s"], r["n_ally"]
    if bx < 0:
        t["ally_half_s"] += dt
    else:
        t["opponent_half_s"] += dt
    nearest, best = 0, math.inf
    for i in range(pose.shape[0]):
        d = math.hypot(pose[i, 0] - bx, pose[i, 1] - by)
        if d < best:
            nearest, best = i, d
    if not best < r["possession_radius_m"]:
        t["possession_none_s"] += dt
    elif nearest < n_ally:
        t["possession_ally_s"] += dt
    else:
        t["possession_opponent_s"] += dt
    last = s["last_touch"]
    if touch[TOUCH_STEP] < 0:  # no touch in this step: a shot from the last one?
        if not s["shot_counted"] and last >= 0:
            ally = last < n_ally
            dx = (half_length if ally else -half_length) - bx
            if not (dx == 0 or (bvx > 0) != (dx > 0) or abs(bvx) < SHOT_MIN_SPEED_M_S):
                if abs(by + bvy * dx / bvx) < half_goal:
                    if ally:
                        t["shots_ally"] += 1
                    else:
                        t["shots_opponent"] += 1
                    s["shot_counted"] = True
    else:
        toucher = touch[TOUCH_LAST]
        if last >= 0 and last != toucher:
            if (last < n_ally) == (toucher < n_ally):
                if last < n_ally:
                    t["passes_ally"] += 1
                else:
                    t["passes_opponent"] += 1
            s["shot_counted"] = False
        elif last < 0:
            s["shot_counted"] = False
        s["last_touch"] = toucher
    if math.hypot(bx - s["stuck_x_m"], by - s["stuck_y_m"]) > r["stuck_distance_m"]:
        s["stuck_x_m"], s["stuck_y_m"], s["stuck_since"] = bx, by, step
    elif step - s["stuck_since"] >= r["free_ball_steps"]:
        return RULE_FREE_BALL
    return RULE_PLAY
