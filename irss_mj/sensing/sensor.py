"""The whole magnetic pose pipeline for a team of robots: slots -> fixes -> poses.

The caller (a task) asks :meth:`MagneticPoseSensor.slot_schedule` which coil is on at which
time inside the coming physics interval, evaluates the true coil centres at those instants
(interpolating the pose inside the physics step) and hands them to :meth:`step`, which
makes every slot's coil fix in one vectorised call and runs the batched EKF at each fix's
own time.  Two fix models: ``"surrogate"`` (the default) draws each fix from the
estimator's tabulated error covariance (:mod:`irss_mj.sensing.surrogate`);
``"adc"`` simulates the front end and runs :func:`locate_batch` on the wire voltages.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import jit
from .frontend import Calibration, FrontEnd
from .reconstruct import LocateResult, locate_batch, pose_from_coils
from .surrogate import draw_fixes, fix_table
from .tracking import BatchTracker, TrackerConfig, estimate_filters, process_fixes

__all__ = ["FIX_MODELS", "MagneticPoseSensor", "hermite_coils"]

FIX_MODELS = ("surrogate", "adc")


class MagneticPoseSensor:
    """Simulated MFG coil / buried-wire pose sensor with per-robot EKF tracking.

    ``frontend`` sets the hardware (and ``n_robots``); ``seed`` makes every noise draw
    reproducible.  ``fix_model="surrogate"`` (default) draws each coil fix as the true
    centre plus Gaussian noise with the ADC estimator's covariance at that place, tabulated
    once per front end (dead and saturated channels masked, radio drops and the no-fix
    region beyond the last wires reproduced); ``fix_model="adc"`` runs the signal-level
    pipeline (front end, calibration, Gauss-Newton fit), about 20x slower.  ``calibrate``
    runs the front end's calibration at construction (as the real system would at power-up;
    the ADC model uses it, the surrogate models a calibrated board and calibrates only if
    :attr:`calibration` is read).  A robot's filter starts from its first left/right pair
    of fixes (see ``_try_start``), or from :meth:`reset`; after ``max_consecutive_rejects``
    gated fixes in a row, or when over 30 % of its recent fixes were gated, it restarts.
    """

    def __init__(
        self,
        frontend: FrontEnd | None = None,
        tracker: TrackerConfig | None = None,
        seed: int = 0,
        calibrate: bool = True,
        max_consecutive_rejects: int = 8,
        fix_model: str = "surrogate",
    ):
        if fix_model not in FIX_MODELS:
            raise ValueError(f"fix_model must be one of {FIX_MODELS}, got {fix_model!r}")
        self.frontend = fe = frontend or FrontEnd()
        self.fix_model = fix_model
        self.rng = np.random.default_rng(seed)
        self._calibrate = calibrate
        self._calibration: Calibration | None = None
        if fix_model == "adc":
            self._calibration = self._make_calibration(self.rng)
            self.table = None
        else:
            self._cal_seed = seed
            self.table = fix_table(fe)
        self.tracker = BatchTracker(fe.n_robots, fe.coil_offsets, tracker)
        self._stuck = np.zeros((fe.n_robots, 2), bool)  # coils that never switch on
        for r, c in fe.stuck_coils:
            self._stuck[r, c] = True
            self.tracker.slip_scale[r] = 0.0  # one coil left: the plain unicycle
        self.max_consecutive_rejects = max_consecutive_rejects
        self._buffers: dict[int, tuple] = {}  # track_interval's arrays by slot count
        self._interval_tails: dict[int, tuple] = {}  # its kernel's arguments by slot count
        self._normals, self._normal_next = np.empty((0, 2)), 0  # drawn ahead (_draws)
        self._recent = np.full((fe.n_robots, 3, 4), np.nan)  # last fixes (t, coil, x, y)
        self.n_slots = 0
        self.n_lost = 0  # slots with no usable fix (radio loss, fit failure, off the grid)
        self.n_restarts = 0
        self._cache: tuple | None = None  # ((t, tracker version), x, P) of the last estimate
        #: the estimate track_interval's kernel writes, (x, P), reused every interval
        self._interval_estimate = (np.empty_like(self.tracker.x), np.empty_like(self.tracker.P))

    def _make_calibration(self, rng: np.random.Generator) -> Calibration:
        fe = self.frontend
        return fe.calibrate(rng) if self._calibrate else Calibration.identity(fe.grid)

    @property
    def calibration(self) -> Calibration:
        """The board's channel calibration (the surrogate computes it on first use, from its
        own random stream, so reading it does not change the fixes)."""
        if self._calibration is None:
            self._calibration = self._make_calibration(np.random.default_rng([self._cal_seed, 7]))
        return self._calibration

    @property
    def n_robots(self) -> int:
        return self.frontend.n_robots

    def slot_schedule(self, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(slot_times, robot_index, coil_index)`` of the slots measured in [t0, t1)."""
        return self.frontend.slot_schedule(t0, t1)

    def reset(self, poses: np.ndarray, t: float, velocities: np.ndarray | None = None) -> None:
        """Start every filter at known poses (n_robots, 3) at time ``t`` (e.g. a kickoff)."""
        poses = np.asarray(poses, float)
        if poses.shape != (self.n_robots, 3):
            raise ValueError(f"poses must have shape ({self.n_robots}, 3), got {poses.shape}")
        x0 = np.zeros((self.n_robots, 5))
        x0[:, :3] = poses
        if velocities is not None:
            x0[:, 3:] = velocities
        cfg = self.tracker.cfg
        p0 = np.diag([1e-6, 1e-6, 1e-4, cfg.init_v_std**2 * 0.01, cfg.init_omega_std**2 * 0.01])
        self.tracker.init_robot(np.arange(self.n_robots), x0, t, p0)
        self._recent[:] = np.nan
        self._cache = None

    def measure_fixes(self, coil_xyz: np.ndarray, start_xy: np.ndarray | None = None):
        """Coil fixes (a :class:`LocateResult`) for a batch of slots' true centres (N, 3).

        Surrogate: truth + tabulated noise.  ADC: front end + calibration + vectorised
        locate, starting Gauss-Newton from ``start_xy`` (N, 2) where it is finite (the
        tracker's predicted coil position) instead of the linear start.
        """
        fe = self.frontend
        xyz = np.asarray(coil_xyz, float).reshape(-1, 3)
        n = len(xyz)
        if self.fix_model == "surrogate":
            xy, cov, ok = self.table.draw(xyz[:, :2], self.rng)
            if fe.drop_prob > 0:
                ok &= self.rng.random(n) >= fe.drop_prob
            one = np.ones(n)
            return LocateResult(xy, cov, xyz[:, 2], one, one, ok)
        sx, sy = fe.measure(xyz, self.rng)
        cal = self.calibration
        cx, cy = cal.correct(sx, sy)
        return locate_batch(
            cx, cy, fe.grid, frontend=fe, mask_x=cal.ok_x, mask_y=cal.ok_y,
            start_xy=start_xy,
        )

    def step(
        self,
        slot_times: np.ndarray,
        robot_index: np.ndarray,
        coil_index: np.ndarray,
        coil_xyz: np.ndarray,
        t_now: float | None = None,
    ) -> np.ndarray:
        """Measure the given slots (true coil centres ``coil_xyz`` (N, 3) at ``slot_times``),
        update the filters, and return pose estimates (n_robots, 3) at ``t_now`` (default: the
        last slot time).  Robots without a started filter read NaN."""
        t = np.asarray(slot_times, float).reshape(-1)
        ri = np.asarray(robot_index, int).reshape(-1)
        ci = np.asarray(coil_index, int).reshape(-1)
        xyz = np.asarray(coil_xyz, float).reshape(-1, 3) if len(t) else np.zeros((0, 3))
        if not (len(t) == len(ri) == len(ci) == len(xyz)):
            raise ValueError("slot_times, robot_index, coil_index, coil_xyz must have equal length")
        if len(t) and (ri.min() < 0 or ri.max() >= self.n_robots or ci.min() < 0 or ci.max() > 1):
            raise ValueError("robot_index or coil_index out of range")
        if t_now is None:
            t_now = float(t.max()) if len(t) else float(self.tracker.t.max())
        if len(t):
            self._cache = None
            self._fuse(t, ri, ci, xyz)
        return self.poses(t_now)

    def _predicted_coils(self, t, ri, ci) -> np.ndarray | None:
        """Tracker's predicted coil (x, y) (N, 2) at the slots (NaN for robots not tracked)."""
        trk = self.tracker
        if not trk.initialized[ri].any():
            return None
        zp = trk.predicted_coils(t, ri, ci)
        zp[~trk.initialized[ri]] = np.nan
        return zp

    def track_interval(self, t0: float, t1: float, p0: np.ndarray, v0: np.ndarray,
                       p1: np.ndarray, v1: np.ndarray, coil_offsets: np.ndarray) -> np.ndarray:
        """Measure every slot of the physics interval [t0, t1) and return the filter states
        (n_robots, 5) at ``t1`` (read-only, and valid until the next call: the next interval
        writes into the same array; NaN-free but stale for robots not tracked).

        The robots' true poses ``p`` (n, 3) and velocities ``v`` (n, 3: vx, vy, turn rate)
        at both ends give the coil centres at the slot times (cubic Hermite, see
        :mod:`irss_mj.tasks.observers`; ``coil_offsets`` (2, 3) in the body frame). The
        same fixes, random draws and filter updates as :meth:`slot_schedule`, coil
        interpolation and :meth:`step`; with the surrogate fix model in one compiled pass
        (:func:`interval_track`).
        """
        fe = self.frontend
        k0 = max(math.ceil(t0 / fe.slot_s - 0.5 - 1e-9), 0)
        n = max(math.ceil(t1 / fe.slot_s - 0.5 - 1e-9), 0) - k0
        if n <= 0:
            return self._estimate(t1)[0]
        if self.fix_model != "surrogate":
            times, ri, ci = self.slot_schedule(t0, t1)
            xyz = np.empty((n, 3))
            hermite_coils(times, ri, ci, t0, t1, p0, v0, p1, v1, coil_offsets, xyz)
            self.step(times, ri, ci, xyz, t_now=t1)
            return self._estimate(t1)[0]
        tail = self._interval_tails.get(n)
        if tail is None:
            tail = self._interval_tails[n] = self._interval_tail(n, self._buffers_for(n))
        noise = self._noise(n)
        trk = self.tracker
        self._cache = None
        status = interval_track(k0, fe.slot_s, fe.n_robots, t0, t1, p0, v0, p1, v1,
                                coil_offsets, noise, *tail)
        if status < 0:  # lost slots, or a filter (re)starting: the general path
            _, _, times, xy, cov, ri, ci, ok = self._buffers[n]
            self._apply(times, ri, ci, xy, cov, ok, in_order=True)
            return self._estimate(t1)[0]
        xo = self._interval_estimate[0]
        trk.version += 1
        self.n_slots += n
        if status > 0:  # some fixes were gated: a filter may have become lost
            self._drop_lost_tracks()
            return self._estimate(t1)[0]
        self._cache = ((float(t1), trk.version), *self._interval_estimate)
        return xo

    def _interval_tail(self, n: int, buffers: tuple) -> tuple:
        """:func:`interval_track`'s arguments after the interval's normals for ``n``
        slots: every one an array that stays the same object from interval to interval
        (the slot buffers of ``n``, the fix table, the filters' states and counters) or
        a constant, so :meth:`track_interval` looks them up once per slot count."""
        fe, trk = self.frontend, self.tracker
        _, drop, times, xy, cov, ri, ci, ok = buffers
        order, acc = trk.order_buffers(n)
        xo, po = self._interval_estimate
        return (drop, fe.drop_prob, self._stuck, trk.initialized, *self.table.kernel_args,
                times, ri, ci, xy, cov, ok, trk.x, trk.P, trk.t, trk.coil_offsets, order,
                trk._kernel_cfg, trk.slip_scale, trk._impact_diag, acc, trk.n_accepted,
                trk.n_rejected, trk.n_impacts, trk.consecutive_rejects, trk.reject_rate,
                trk.reacquisition, trk.cfg.max_coast_s, xo, po)

    #: Slots (rows of two standard normals) :meth:`_draws` takes at a time from the
    #: sensor's generator when no radio-drop draw interleaves with them (``drop_prob`` 0).
    NORMAL_BLOCK = 4096

    def _draws(self, n: int) -> tuple:
        """The interval buffers for ``n`` slots (reused: nothing keeps a reference past the
        call), with the interval's standard normals (n, 2) and radio-drop uniforms drawn
        (the draws of :meth:`measure_fixes`, in its order).

        Without radio drops the normals are the interval's rows of a block of
        :attr:`NORMAL_BLOCK` rows drawn ahead: numpy's normal stream does not depend on
        how it is cut, so these are the numbers of one draw per interval, without a call
        into the generator (cold after each physics step) every control step. (A sensor
        driven by :meth:`step` between intervals then draws after the block.)"""
        return (self._noise(n), *self._buffers_for(n)[1:])

    def _buffers_for(self, n: int) -> tuple:
        """:meth:`_draws`'s buffers for ``n`` slots (made on first use)."""
        buffers = self._buffers.get(n)
        if buffers is None:
            buffers = self._buffers[n] = (
                np.empty((n, 2)), np.empty(n), np.empty(n), np.empty((n, 2)),
                np.empty((n, 2, 2)), np.empty(n, np.intp), np.empty(n, np.intp),
                np.empty(n, bool))
        return buffers

    def _noise(self, n: int) -> np.ndarray:
        """The interval's standard normals (n, 2), with its radio-drop uniforms drawn
        into the ``n`` slots' buffer where there are radio drops (see :meth:`_draws`)."""
        if self.frontend.drop_prob > 0:
            buffers = self._buffers_for(n)
            self.rng.standard_normal(out=buffers[0])
            self.rng.random(out=buffers[1])
            return buffers[0]
        pool, i = self._normals, self._normal_next
        if i + n > len(pool):
            pool = self._normals = np.concatenate(
                (pool[i:], self.rng.standard_normal((max(self.NORMAL_BLOCK, n), 2))))
            i = 0
        self._normal_next = i + n
        return pool[i:i + n]  # the interval's rows of the block

    def interval_fixes(self, t0: float, t1: float, p0: np.ndarray, v0: np.ndarray,
                       p1: np.ndarray, v1: np.ndarray, coil_offsets: np.ndarray) -> tuple:
        """The surrogate fixes of the slots of [t0, t1) as :meth:`track_interval` makes them
        (the same random draws), without updating the filters: ``(times, robot, coil, xy,
        cov, ok)`` (views of reused buffers). For timing the fixes apart from the filters
        (``irss_mj.bench.tracking_share``)."""
        fe = self.frontend
        if self.fix_model != "surrogate":
            raise ValueError("interval_fixes needs the surrogate fix model")
        k0 = max(math.ceil(t0 / fe.slot_s - 0.5 - 1e-9), 0)
        n = max(math.ceil(t1 / fe.slot_s - 0.5 - 1e-9), 0) - k0
        if n <= 0:
            e = np.empty(0)
            return e, e.astype(np.intp), e.astype(np.intp), np.empty((0, 2)), \
                np.empty((0, 2, 2)), e.astype(bool)
        noise, drop, times, xy, cov, ri, ci, ok = self._draws(n)
        interval_fixes(k0, fe.slot_s, fe.n_robots, t0, t1, p0, v0, p1, v1, coil_offsets,
                       noise, drop, fe.drop_prob, self._stuck, self.tracker.initialized,
                       *self.table.kernel_args, times, ri, ci, xy, cov, ok)
        return times, ri, ci, xy, cov, ok

    def _fuse(self, t, ri, ci, xyz) -> None:
        start = self._predicted_coils(t, ri, ci) if self.fix_model == "adc" else None
        fix = self.measure_fixes(xyz, start)
        self._apply(t, ri, ci, fix.xy, fix.cov, fix.ok)

    def _apply(self, t, ri, ci, xy, cov, ok, in_order: bool = False) -> None:
        """Feed the fixes ``xy`` (N, 2) with covariances ``cov`` where ``ok`` to the filters
        (``in_order``: the fixes are in time order, none before its filter's time)."""
        self.n_slots += len(t)
        if self.frontend.stuck_coils:  # a coil that never switches on gives no fix
            ok = ok & ~self._stuck[ri, ci]
        trk = self.tracker
        tracked = trk.initialized[ri]
        use = ok & tracked
        if not use.all():
            self.n_lost += len(t) - int(ok.sum())
            cold = np.flatnonzero(ok & ~tracked)
            if len(cold):  # rare path (start-up, restart): start filters from fix triples
                for k in cold[np.argsort(t[cold], kind="stable")]:
                    if trk.initialized[ri[k]]:
                        use[k] = True
                    else:
                        self._try_start(ri[k], ci[k], t[k], xy[k])
            if not use.any():
                return
            if in_order and not len(cold):  # lost slots only: the rest keep their order
                if trk.process_in_order(t[use], ri[use], ci[use], xy[use], cov[use]):
                    self._drop_lost_tracks()
                return
            acc = trk.process(t[use], ri[use], ci[use], xy[use], cov[use])
        else:
            acc = trk.process(t, ri, ci, xy, cov)
        if not acc.all():  # a gated fix: a filter may have become lost
            self._drop_lost_tracks()

    def _drop_lost_tracks(self) -> None:
        """Stop the filters that have lost their robot (see the class docstring)."""
        trk = self.tracker
        lost = trk.initialized & (
            (trk.consecutive_rejects >= self.max_consecutive_rejects) | (trk.reject_rate > 0.3)
        )
        if lost.any():
            trk.initialized[lost] = False
            self._recent[lost] = np.nan

    def _try_start(self, r: int, c: int, t: float, xy: np.ndarray) -> None:
        """Start robot r's filter from its last three fixes (coil a, b, a) if they are recent:
        coil a is interpolated to coil b's time, so the pair is simultaneous; the velocity
        comes from the two fixes of coil a."""
        hist = self._recent[r]
        hist[:-1] = hist[1:]
        hist[-1] = (t, c, *xy)
        (t0, c0, *p0), (t1, c1, *p1), (t2, c2, *p2) = hist
        span = self.frontend.cycle_s * 1.5
        if not (np.isfinite(t0) and c0 == c2 != c1 and t2 - t0 <= span and t0 < t1 < t2):
            return
        p0, p1, p2 = np.array(p0), np.array(p1), np.array(p2)
        a = (t1 - t0) / (t2 - t0)
        pa = (1 - a) * p0 + a * p2  # coil a at time t1
        left, right = (pa, p1) if c0 == 0 else (p1, pa)
        x0 = np.zeros(5)
        x0[:3] = pose_from_coils(left, right)
        vel = (p2 - p0) / (t2 - t0)
        x0[3] = vel @ [np.cos(x0[2]), np.sin(x0[2])]
        cfg = self.tracker.cfg
        p_init = np.diag([3e-3**2, 3e-3**2, 0.1**2, 0.3**2, cfg.init_omega_std**2])
        self.tracker.init_robot(r, x0, t1, p_init)
        self.n_restarts += 1
        hist[:] = np.nan

    def _estimate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        key = (float(t), self.tracker.version)
        c = self._cache
        if c is None or c[0] != key:
            x, p = self.tracker.estimate(key[0])
            self._cache = c = (key, x, p)
        return c[1], c[2]

    def poses(self, t: float) -> np.ndarray:
        """Current pose estimates (n_robots, 3) predicted to time ``t``."""
        x, _ = self._estimate(t)
        out = x[:, :3].copy()
        out[~self.tracker.initialized] = np.nan
        return out

    def states(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Full filter states (n_robots, 5) and covariances predicted to time ``t``."""
        x, p = self._estimate(t)
        return x.copy(), p.copy()


# ---- one physics interval's slots (compiled kernels) -----------------------------------

@jit
def hermite_coils(times, robot, coil, t0, t1, p0, v0, p1, v1, offsets, out):
    """True coil centres ``out`` (N, 3) at slot ``times``: the robot poses inside [t0, t1]
    interpolated by cubic Hermite from the poses ``p`` (n, 3) and velocities ``v`` (n, 3)
    at both ends (the heading unwrapped across the step), plus the coil's body offset."""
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


@jit
def interval_fixes(k0, slot_s, n_robots, t0, t1, p0, v0, p1, v1, offsets, noise, drop,
                   drop_prob, stuck, tracked, x0, y0, step, nx, ny, flat, region, times,
                   robot, coil, fix, cov, ok):
    """The slots k0, k0+1, ... of one physics interval [t0, t1] in one pass: each slot's
    time, robot and coil (:meth:`FrontEnd.slot_schedule`), the true coil centre
    (:func:`hermite_coils`), the surrogate fix (:func:`draw_fixes` with the standard
    normals ``noise``), the radio drop (``drop`` uniforms against ``drop_prob``) and the
    coils that never switch on (``stuck`` (n_robots, 2)). Returns how many slots give no
    fix for a ``tracked`` robot (0: every fix goes straight to a running filter)."""
    n_coils = 2 * n_robots
    for m in range(times.shape[0]):
        k = k0 + m
        times[m] = (k + 0.5) * slot_s
        j = k % n_coils
        robot[m] = j % n_robots
        coil[m] = j // n_robots
    xyz = np.empty((times.shape[0], 3))
    hermite_coils(times, robot, coil, t0, t1, p0, v0, p1, v1, offsets, xyz)
    draw_fixes(xyz, noise, x0, y0, step, nx, ny, flat, region, fix, cov, ok)
    unusable = 0
    for m in range(times.shape[0]):
        if drop_prob > 0 and drop[m] < drop_prob:
            ok[m] = False
        if stuck[robot[m], coil[m]]:
            ok[m] = False
        if not (ok[m] and tracked[robot[m]]):
            unusable += 1
    return unusable


@jit
def interval_track(k0, slot_s, n_robots, t0, t1, p0, v0, p1, v1, offsets, noise, drop,
                   drop_prob, stuck, tracked, x0, y0, step, nx, ny, flat, region, times,
                   robot, coil, fix, cov, ok, x, P, t_robot, trk_offsets, order, cfg, slip,
                   imp, acc, n_acc, n_rej, n_imp, consec, rate, reacq, max_coast, xo, Po):
    """One physics interval of a sensor in one call: :func:`interval_fixes`, then, when
    every fix goes to a running filter, :func:`process_fixes` of them in time order and,
    when none was gated, :func:`estimate_filters` of every filter at ``t1`` into ``xo``,
    ``Po``.

    Returns -1 when some slot gave no usable fix (nothing processed: the caller takes the
    general path with the fixes made), the number of gated fixes when any was (processed,
    not estimated: a filter may have become lost), 0 when all is done."""
    unusable = interval_fixes(
        k0, slot_s, n_robots, t0, t1, p0, v0, p1, v1, offsets, noise, drop, drop_prob,
        stuck, tracked, x0, y0, step, nx, ny, flat, region, times, robot, coil, fix, cov, ok)
    if unusable:
        return -1
    gated = process_fixes(x, P, t_robot, times, robot, coil, trk_offsets, fix, cov, order,
                          cfg, slip, imp, acc, n_acc, n_rej, n_imp, consec, rate, reacq)
    if gated:
        return gated
    estimate_filters(x, P, t_robot, t1, max_coast, cfg[0], cfg[1], cfg[2], slip, cfg[3],
                     cfg[4], xo, Po)
    return 0
