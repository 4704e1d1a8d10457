"""Synthetic robot kinematics for testing and benchmarking the sensing pipeline.

Not a physics model: a unicycle that drives through random waypoints with a speed profile
between ``v_min`` and ``v_max`` and a first-order lag on the turn rate, integrated finely, so
that the true pose can be read at any slot's exact time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .._jit import jit
from .tracking import wrap_angle

__all__ = ["DriveLog", "Trajectory", "coil_positions", "drive", "random_trajectory"]


@dataclass(frozen=True)
class Trajectory:
    """Truth sampled every ``dt`` seconds: ``t`` (T,), ``state`` (T, 5) [x, y, theta, v, omega]."""

    t: np.ndarray
    state: np.ndarray

    @cached_property
    def _columns(self) -> np.ndarray:
        """The state's columns, contiguous, theta unwrapped (5, T): computed once, since
        :meth:`at` is called at every slot of a drive (unwrapping per call made a 4 s
        drive cost 14 s)."""
        cols = np.ascontiguousarray(self.state.T)
        cols[2] = np.unwrap(cols[2])
        return cols

    def at(self, t: np.ndarray) -> np.ndarray:
        """States (N, 5) at times ``t`` by linear interpolation (theta unwrapped first)."""
        t = np.asarray(t, float)
        cols = [np.interp(t, self.t, c) for c in self._columns]
        cols[2] = wrap_angle(cols[2])
        return np.stack(cols, axis=-1)


def random_trajectory(
    duration_s: float,
    rng: np.random.Generator,
    dt: float = 1e-4,
    v_min: float = 0.5,
    v_max: float = 2.5,
    omega_max: float = 10.0,
    tau_omega: float = 0.05,
    period_v: float = 2.0,
    box: tuple[float, float] = (0.45, 0.35),
    skid_s: float = 0.0,
) -> Trajectory:
    """Curves and turns at up to ``v_max`` m/s, staying well inside the playing area.

    Speed follows ``v_min + (v_max - v_min) (1 - cos(2 pi t / period_v)) / 2``, slowed near the
    walls; the heading is steered towards random waypoints inside ``box`` (half-extents)
    with a proportional law limited to ``omega_max`` and a lag ``tau_omega`` (finite angular
    acceleration).  Integrated with the midpoint-heading unicycle at ``dt``; ``skid_s`` > 0
    adds a cornering slip, sideways velocity ``-skid_s v omega`` (0.023 s fits the
    simulated robots; see :class:`~irss_mj.sensing.TrackerConfig`).
    """
    n = int(round(duration_s / dt)) + 1
    t = np.arange(n) * dt
    st = np.zeros((n, 5))
    bx, by = box
    px, py, th = rng.uniform(-bx, bx), rng.uniform(-by, by), rng.uniform(-np.pi, np.pi)
    tx, ty = rng.uniform(-bx, bx), rng.uniform(-by, by)
    phase = rng.uniform(0, 2 * np.pi)
    pose = np.array([px, py, th, 0.0])  # x, y, theta, omega
    params = np.array([dt, v_min, v_max, omega_max, tau_omega, period_v, skid_s, phase])
    k, fresh = 0, False
    while k < n:  # compiled between waypoints; the generator draws each new one in order
        k = _integrate(st, pose, k, fresh, tx, ty, params)
        if k < n:
            tx, ty = rng.uniform(-bx, bx), rng.uniform(-by, by)
            fresh = True
    return Trajectory(t, st)


@jit
def _integrate(st: np.ndarray, pose: np.ndarray, k: int, fresh: bool, tx: float, ty: float,
               params: np.ndarray) -> int:
    """Rows ``k`` on of ``st`` from ``pose`` (updated in place) toward the waypoint
    (``tx``, ``ty``); returns the step at which it comes within 12 cm (that row not yet
    written: the caller draws the next waypoint) or ``len(st)``.  A ``fresh`` waypoint,
    drawn at step ``k``, is not tested at that step (one test per step: a waypoint drawn
    within 12 cm is steered to for one step, then replaced)."""
    dt, v_min, v_max, omega_max, tau_omega, period_v, skid_s, phase = params
    px, py, th, om = pose[0], pose[1], pose[2], pose[3]
    n = st.shape[0]
    while k < n:
        wall = min(0.70 - abs(px), 0.60 - abs(py))
        v = v_min + (v_max - v_min) * 0.5 * (1 - math.cos(2 * math.pi * (k * dt) / period_v
                                                           + phase))
        v *= min(max(wall / 0.25, 0.3), 1.0)
        if math.hypot(tx - px, ty - py) < 0.12 and not fresh:
            break
        fresh = False
        err = (math.atan2(ty - py, tx - px) - th + math.pi) % (2 * math.pi) - math.pi
        om_cmd = min(max(8.0 * err, -omega_max), omega_max)
        om += (om_cmd - om) * dt / tau_omega
        st[k, 0], st[k, 1], st[k, 2], st[k, 3], st[k, 4] = px, py, th, v, om
        phi = th + 0.5 * om * dt
        slide = skid_s * v * om * dt
        px += v * math.cos(phi) * dt + slide * math.sin(phi)
        py += v * math.sin(phi) * dt - slide * math.cos(phi)
        th = (th + om * dt + math.pi) % (2 * math.pi) - math.pi
        k += 1
    pose[0], pose[1], pose[2], pose[3] = px, py, th, om
    return k


def coil_positions(state: np.ndarray, coil_offsets: np.ndarray, coil: np.ndarray) -> np.ndarray:
    """Field-frame coil centres (N, 3) for robot states (N, >=3) and coil indices (N,)."""
    d = np.asarray(coil_offsets, float)[np.asarray(coil, int)]
    th = state[:, 2]
    c, s = np.cos(th), np.sin(th)
    return np.stack(
        [state[:, 0] + c * d[:, 0] - s * d[:, 1], state[:, 1] + s * d[:, 0] + c * d[:, 1], d[:, 2]],
        axis=1,
    )


@dataclass(frozen=True)
class DriveLog:
    """Per control tick: ``t`` (T,), truth (T, R, 5), estimate (T, R, 5), covariance
    (T, R, 5, 5) and wall seconds spent in the sensor (float)."""

    t: np.ndarray
    truth: np.ndarray
    estimate: np.ndarray
    cov: np.ndarray
    wall_s: float


def drive(sensor, trajectories: list[Trajectory], duration_s: float, tick_s: float = 1 / 60):
    """Run ``sensor`` (a :class:`~irss_mj.sensing.MagneticPoseSensor`) along one trajectory per
    robot, the way a task does: per control tick, ask the slot schedule, evaluate the true
    coil centres at each slot's time, call ``step``, read the estimates at the tick's end."""
    import time

    fe = sensor.frontend
    n_ticks = int(round(duration_s / tick_s))
    rows = []
    wall = 0.0
    for k in range(n_ticks):
        t0, t1 = k * tick_s, (k + 1) * tick_s
        ts, ri, ci = sensor.slot_schedule(t0, t1)
        st = np.empty((len(ts), 5))
        for r, tr in enumerate(trajectories):
            sel = ri == r
            st[sel] = tr.at(ts[sel])
        xyz = coil_positions(st, fe.coil_offsets, ci)
        a = time.perf_counter()
        sensor.step(ts, ri, ci, xyz, t_now=t1)
        x, p = sensor.states(t1)
        wall += time.perf_counter() - a
        x = x.copy()
        x[~sensor.tracker.initialized] = np.nan
        truth = np.stack([tr.at(np.array([t1]))[0] for tr in trajectories])
        rows.append((t1, truth, x, p))
    t, truth, est, cov = (np.array(v) for v in zip(*rows, strict=True))
    return DriveLog(t, truth, est, cov, wall)
