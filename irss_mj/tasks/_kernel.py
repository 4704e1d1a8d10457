"""Compiled (numba) per-control-step reads of the soccer state: the robots' poses and
velocities, the ball, and the one cheap test of the whole state that
:meth:`Soccer.check_faults` runs every step. Each is one call instead of a dozen numpy
operations on arrays of six robots (numpy's per-call cost dominated them). Compiled by
:func:`irss_mj._jit.jit`; tests check them against numpy forms written in the tests.
"""

from __future__ import annotations

import math

from irss_mj._jit import jit

#: Codes returned by :func:`snapshot`.
#: STATE_BAD: a qpos or qvel entry non-finite or beyond ``limits[7]`` (MuJoCo's mjMAXVAL,
#: the bound of its own position and velocity checks).
STATE_OK, STATE_BAD, STATE_SUSPECT = 0, 1, 2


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
#: read (a bit mask), the last robot in contact during the current control step (-1: none).
TOUCH_LAST, TOUCH_MASK, TOUCH_STEP = 0, 1, 2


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
