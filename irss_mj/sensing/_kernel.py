"""Compiled (numba) form of :meth:`BatchTracker.process`: the same EKF equations, fix by fix.

The numpy round-parallel path spends nearly all its time in call overhead on (n, 5, 5)
arrays (about 45 numpy calls per round, 3 rounds per 60 Hz tick); this kernel runs the
identical predict / gate / impact / update sequence in scalar loops. Tests check it against
the numpy path and the filterpy reference within 1e-9.
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a dependency; this keeps imports working
    njit = None

DIM_X = 5


def _predict_row(xi, Pi, dt, q_accel, q_alpha, q_pos, q_lat, q_skid, xo, Po, F, FP):
    """One robot's unicycle predict with sideways slip noise (``unicycle_predict``): state
    ``xi`` (5,) and covariance ``Pi`` (5, 5) over ``dt`` into ``xo`` and ``Po`` (``xo`` may
    be ``xi``); ``F``, ``FP`` are scratch (5, 5)."""
    th, v, om = xi[2], xi[3], xi[4]
    phi = th + 0.5 * om * dt
    c, s = math.cos(phi), math.sin(phi)
    for a in range(5):
        for b in range(5):
            F[a, b] = 1.0 if a == b else 0.0
    F[0, 2] = -v * s * dt
    F[0, 3] = c * dt
    F[0, 4] = -0.5 * v * s * dt * dt
    F[1, 2] = v * c * dt
    F[1, 3] = s * dt
    F[1, 4] = 0.5 * v * c * dt * dt
    F[2, 4] = dt
    q_side = (q_lat + q_skid * (v * om) ** 2) * dt  # sideways slip (pushes, skids)
    x0, x1 = xi[0], xi[1]
    xo[0] = x0 + v * c * dt
    xo[1] = x1 + v * s * dt
    xo[2] = (th + om * dt + math.pi) % (2 * math.pi) - math.pi
    xo[3] = v
    xo[4] = om
    for a in range(5):
        for b in range(5):
            acc_ab = 0.0
            for m in range(5):
                acc_ab += F[a, m] * Pi[m, b]
            FP[a, b] = acc_ab
    for a in range(5):
        for b in range(5):
            acc_ab = 0.0
            for m in range(5):
                acc_ab += FP[a, m] * F[b, m]
            Po[a, b] = acc_ab
    d2, d3 = dt * dt, dt * dt * dt
    Po[0, 0] += q_accel * d3 / 3 * c * c + q_pos * dt + q_side * s * s
    Po[0, 1] += q_accel * d3 / 3 * c * s - q_side * c * s
    Po[1, 0] += q_accel * d3 / 3 * s * c - q_side * c * s
    Po[1, 1] += q_accel * d3 / 3 * s * s + q_pos * dt + q_side * c * c
    Po[0, 3] += q_accel * d2 / 2 * c
    Po[1, 3] += q_accel * d2 / 2 * s
    Po[3, 0] += q_accel * d2 / 2 * c
    Po[3, 1] += q_accel * d2 / 2 * s
    Po[3, 3] += q_accel * dt
    Po[2, 2] += q_alpha * d3 / 3
    Po[2, 4] += q_alpha * d2 / 2
    Po[4, 2] += q_alpha * d2 / 2
    Po[4, 4] += q_alpha * dt


if njit is not None:
    _predict_row = njit(cache=True, nogil=True)(_predict_row)


def _process(x, P, t_robot, times, robots, coils, offsets, z, r, order, cfg, slip, imp, acc,
             n_acc, n_rej, n_imp, consec, rate):
    """The fixes ``z`` (of coil ``coils[k]`` at body ``offsets``, covariance ``r``) in the
    given ``order``; ``cfg``: (q_accel, q_alpha, q_pos, q_lateral, q_skid, gate chi^2,
    r_floor^2, reject inflation, impacts on), ``slip`` (n,) scales the slip noise per
    robot. Updates the filters and counters in place; returns how many fixes were gated."""
    q_accel, q_alpha, q_pos, q_lateral, q_skid = cfg[0], cfg[1], cfg[2], cfg[3], cfg[4]
    gate, r_floor2, inflation, impacts = cfg[5], cfg[6], cfg[7], cfg[8] > 0
    F = np.empty((5, 5))
    FP = np.empty((5, 5))
    Pn = np.empty((5, 5))
    Pt = np.empty((5, 5))
    pht = np.empty((5, 2))
    gated = 0  # fixes that failed the gate (returned)
    for o in range(order.shape[0]):
        k = order[o]
        i = robots[k]
        tk = max(times[k], t_robot[i])
        dt = tk - t_robot[i]
        t_robot[i] = tk
        # ---- predict (unicycle_predict)
        _predict_row(x[i], P[i], dt, q_accel, q_alpha, q_pos, slip[i] * q_lateral,
                     slip[i] * q_skid, x[i], Pn, F, FP)
        # ---- update: h = p + R(theta) d, H = [I2 | dh/dtheta | 0 0]
        th = x[i, 2]
        c, s = math.cos(th), math.sin(th)
        dx, dy = offsets[coils[k], 0], offsets[coils[k], 1]
        rx, ry = c * dx - s * dy, s * dx + c * dy
        h0, h1 = -ry, rx
        y0 = z[k, 0] - x[i, 0] - rx
        y1 = z[k, 1] - x[i, 1] - ry
        good = False
        hit = False
        for attempt in range(2):
            if attempt == 1:
                if not impacts:
                    break
                for a in range(5):
                    Pn[a, a] += imp[a]
            for a in range(5):
                pht[a, 0] = Pn[a, 0] + Pn[a, 2] * h0
                pht[a, 1] = Pn[a, 1] + Pn[a, 2] * h1
            s00 = pht[0, 0] + h0 * pht[2, 0] + r[k, 0, 0] + r_floor2
            s01 = pht[0, 1] + h0 * pht[2, 1] + r[k, 0, 1]
            s10 = pht[1, 0] + h1 * pht[2, 0] + r[k, 1, 0]
            s11 = pht[1, 1] + h1 * pht[2, 1] + r[k, 1, 1] + r_floor2
            det = s00 * s11 - s01 * s10
            i00, i01, i10, i11 = s11 / det, -s01 / det, -s10 / det, s00 / det
            sy0 = i00 * y0 + i01 * y1
            sy1 = i10 * y0 + i11 * y1
            d2 = y0 * sy0 + y1 * sy1
            if d2 <= gate:
                good = True
                hit = attempt == 1
                break
            if attempt == 0:
                for a in range(5):
                    for b in range(5):
                        Pt[a, b] = Pn[a, b]
        if good:
            for a in range(5):
                x[i, a] += pht[a, 0] * sy0 + pht[a, 1] * sy1
            x[i, 2] = (x[i, 2] + math.pi) % (2 * math.pi) - math.pi
            for a in range(5):
                k0 = pht[a, 0] * i00 + pht[a, 1] * i10
                k1 = pht[a, 0] * i01 + pht[a, 1] * i11
                for b in range(5):
                    Pt[a, b] = Pn[a, b] - (k0 * pht[b, 0] + k1 * pht[b, 1])
            for a in range(5):
                for b in range(5):
                    P[i, a, b] = 0.5 * (Pt[a, b] + Pt[b, a])
            n_acc[i] += 1
            consec[i] = 0
            if hit:
                n_imp[i] += 1
            rate[i] -= 0.1 * rate[i]
        else:
            for a in range(5):
                for b in range(5):
                    P[i, a, b] = 0.5 * (Pt[a, b] + Pt[b, a]) * inflation
            n_rej[i] += 1
            consec[i] += 1
            rate[i] -= 0.1 * (rate[i] - 1.0)
            gated += 1
        acc[k] = good
    return gated


def _hermite_coils(times, robot, coil, t0, t1, p0, v0, p1, v1, offsets, out):
    """True coil centres at slot ``times``: cubic Hermite robot poses inside [t0, t1]."""
    h = t1 - t0
    for k in range(times.shape[0]):
        i, c = robot[k], coil[k]
        s = (times[k] - t0) / h
        s2, s3 = s * s, s * s * s
        a0, a1 = 2 * s3 - 3 * s2 + 1, -2 * s3 + 3 * s2
        b0, b1 = s3 - 2 * s2 + s, s3 - s2
        dth = (p1[i, 2] - p0[i, 2] + math.pi) % (2 * math.pi) - math.pi
        x = a0 * p0[i, 0] + a1 * p1[i, 0] + h * (b0 * v0[i, 0] + b1 * v1[i, 0])
        y = a0 * p0[i, 1] + a1 * p1[i, 1] + h * (b0 * v0[i, 1] + b1 * v1[i, 1])
        th = (a0 * p0[i, 2] + a1 * (p0[i, 2] + dth) + h * (b0 * v0[i, 2] + b1 * v1[i, 2]))
        cs, sn = math.cos(th), math.sin(th)
        dx, dy = offsets[c, 0], offsets[c, 1]
        out[k, 0] = x + cs * dx - sn * dy
        out[k, 1] = y + sn * dx + cs * dy
        out[k, 2] = offsets[c, 2]


def _surrogate_draw(xy, noise, x0, y0, step, nx, ny, flat, region, fix, cov, ok):
    """:meth:`FixTable.draw` fix by fix: bilinear (xx, xy, yy, a, b, d), then the draw."""
    row = np.empty(6)
    for n in range(xy.shape[0]):
        fx = min(max((xy[n, 0] - x0) / step, 0.0), nx - 1.000001)
        fy = min(max((xy[n, 1] - y0) / step, 0.0), ny - 1.000001)
        ix, iy = int(fx), int(fy)
        wx, wy = fx - ix, fy - iy
        k = ix * ny + iy
        for m in range(6):
            lo = flat[k, m] + wy * (flat[k + 1, m] - flat[k, m])
            hi = flat[k + ny, m] + wy * (flat[k + ny + 1, m] - flat[k + ny, m])
            row[m] = lo + wx * (hi - lo)
        fix[n, 0] = xy[n, 0] + row[3] * noise[n, 0]
        fix[n, 1] = xy[n, 1] + row[4] * noise[n, 0] + row[5] * noise[n, 1]
        cov[n, 0, 0] = row[0]
        cov[n, 0, 1] = row[1]
        cov[n, 1, 0] = row[1]
        cov[n, 1, 1] = row[2]
        ok[n] = (region[0] < fix[n, 0] < region[1]) and (region[2] < fix[n, 1] < region[3])


def _estimate(x, P, t_robot, t, max_coast, q_accel, q_alpha, q_pos, slip, q_lateral, q_skid,
              xo, Po):
    """:meth:`BatchTracker.estimate`: every robot predicted to ``t`` (at most ``max_coast``
    past its last fix; a robot coasting longer is reported at rest); ``slip`` (n,) scales
    the sideways-slip noise ``q_lateral``, ``q_skid`` per robot."""
    F = np.empty((5, 5))
    FP = np.empty((5, 5))
    for i in range(x.shape[0]):
        gap = t - t_robot[i]
        dt = min(max(gap, 0.0), max_coast)
        _predict_row(x[i], P[i], dt, q_accel, q_alpha, q_pos, slip[i] * q_lateral,
                     slip[i] * q_skid, xo[i], Po[i], F, FP)
        if gap > max_coast:
            xo[i, 3] = 0.0
            xo[i, 4] = 0.0


def _interval_fixes(k0, slot_s, n_robots, t0, t1, p0, v0, p1, v1, offsets, noise, drop,
                    drop_prob, stuck, tracked, x0, y0, step, nx, ny, flat, region, times,
                    robot, coil, fix, cov, ok):
    """The slots k0, k0+1, ... of one physics interval [t0, t1] in one pass: each slot's
    time, robot and coil (:meth:`FrontEnd.slot_schedule`), the true coil centre
    (:func:`_hermite_coils`), the surrogate fix (:func:`_surrogate_draw` with the standard
    normals ``noise``), the radio drop (``drop`` uniforms against ``drop_prob``) and the
    coils that never switch on (``stuck`` (n_robots, 2)). Returns how many slots give no
    fix for a ``tracked`` robot (0: every fix goes straight to a running filter).
    Compiled only (it calls the other compiled kernels)."""
    n_coils = 2 * n_robots
    for m in range(times.shape[0]):
        k = k0 + m
        times[m] = (k + 0.5) * slot_s
        j = k % n_coils
        robot[m] = j % n_robots
        coil[m] = j // n_robots
    xyz = np.empty((times.shape[0], 3))
    hermite_coils_kernel(times, robot, coil, t0, t1, p0, v0, p1, v1, offsets, xyz)
    surrogate_draw_kernel(xyz, noise, x0, y0, step, nx, ny, flat, region, fix, cov, ok)
    unusable = 0
    for m in range(times.shape[0]):
        if drop_prob > 0 and drop[m] < drop_prob:
            ok[m] = False
        if stuck[robot[m], coil[m]]:
            ok[m] = False
        if not (ok[m] and tracked[robot[m]]):
            unusable += 1
    return unusable


def _interval_track(k0, slot_s, n_robots, t0, t1, p0, v0, p1, v1, offsets, noise, drop,
                    drop_prob, stuck, tracked, x0, y0, step, nx, ny, flat, region, times,
                    robot, coil, fix, cov, ok, x, P, t_robot, trk_offsets, order, cfg, slip,
                    imp, acc, n_acc, n_rej, n_imp, consec, rate, max_coast, xo, Po):
    """One physics interval of a sensor in one call: :func:`_interval_fixes`, then, when
    every fix goes to a running filter, :func:`_process` of them in time order and, when
    none was gated, :func:`_estimate` of every filter at ``t1`` into ``xo``, ``Po``.

    Returns -1 when some slot gave no usable fix (nothing processed: the caller takes the
    general path with the fixes made), the number of gated fixes when any was (processed,
    not estimated: a filter may have become lost), 0 when all is done. The same
    operations in the same order as the three calls. Compiled only."""
    unusable = interval_fixes_kernel(
        k0, slot_s, n_robots, t0, t1, p0, v0, p1, v1, offsets, noise, drop, drop_prob,
        stuck, tracked, x0, y0, step, nx, ny, flat, region, times, robot, coil, fix, cov, ok)
    if unusable:
        return -1
    gated = process_kernel(x, P, t_robot, times, robot, coil, trk_offsets, fix, cov, order,
                           cfg, slip, imp, acc, n_acc, n_rej, n_imp, consec, rate)
    if gated:
        return gated
    estimate_kernel(x, P, t_robot, t1, max_coast, cfg[0], cfg[1], cfg[2], slip, cfg[3],
                    cfg[4], xo, Po)
    return 0


def _observed_motion(x, tracked, pose, velocity, pose_out, velocity_out):
    """Poses (n, 3) and field-frame velocities (vx, vy, turn rate) from filter states
    ``x`` (n, 5); a robot not ``tracked`` (or with a non-finite state) keeps ``pose``,
    ``velocity``."""
    for i in range(x.shape[0]):
        if tracked[i] and math.isfinite(x[i, 0]):
            th, v = x[i, 2], x[i, 3]
            pose_out[i, 0], pose_out[i, 1], pose_out[i, 2] = x[i, 0], x[i, 1], th
            velocity_out[i, 0] = v * math.cos(th)
            velocity_out[i, 1] = v * math.sin(th)
            velocity_out[i, 2] = x[i, 4]
        else:
            for a in range(3):
                pose_out[i, a] = pose[i, a]
                velocity_out[i, a] = velocity[i, a]


process_kernel = njit(cache=True, nogil=True)(_process) if njit is not None else None
hermite_coils_kernel = njit(cache=True, nogil=True)(_hermite_coils) if njit is not None else None
_observed_motion_kernel = (njit(cache=True, nogil=True)(_observed_motion) if njit is not None
                           else _observed_motion)


def observed_motion(x, tracked, pose, velocity):
    """:func:`_observed_motion` into new arrays: ``(pose, velocity)``, each (n, 3)."""
    pose_out, velocity_out = np.empty((x.shape[0], 3)), np.empty((x.shape[0], 3))
    _observed_motion_kernel(x, tracked, pose, velocity, pose_out, velocity_out)
    return pose_out, velocity_out


#: :func:`_hermite_coils`, compiled where numba is installed.
hermite_coils = hermite_coils_kernel if njit is not None else _hermite_coils
surrogate_draw_kernel = (njit(cache=True, nogil=True)(_surrogate_draw) if njit is not None
                         else None)
estimate_kernel = njit(cache=True, nogil=True)(_estimate) if njit is not None else None
interval_fixes_kernel = (njit(cache=True, nogil=True)(_interval_fixes) if njit is not None
                         else None)
interval_track_kernel = (njit(cache=True, nogil=True)(_interval_track) if njit is not None
                         else None)
