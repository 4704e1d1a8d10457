"""Extended Kalman tracking of robot poses from single-coil fixes.

State ``[x, y, theta, v, omega]`` (field frame, body origin; m, rad, m/s, rad/s).  Process:
unicycle with the heading at the middle of the interval,
``p += v dt (cos, sin)(theta + omega dt / 2)``, ``theta += omega dt``, and white-noise
forward and angular accelerations, a cornering slip (a robot turning at speed slides
outward) and sideways diffusion for pushes (plus a small positional diffusion for knocks).
Measurement: one coil fix ``z = p + R(theta) d_coil`` at the slot's own time
(DESIGN.md section 4: the two coils of a robot are measured at different instants).

Two implementations of the same equations: :class:`RobotTracker` wraps filterpy's
``ExtendedKalmanFilter`` for one robot (the reference), :class:`BatchTracker` is pure numpy
over all robots (what the tasks use).  Both use the Joseph-form covariance update, keep P
symmetric, wrap theta into (-pi, pi] and gate fixes by the chi-square test of the innovation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.stats import chi2

from ._kernel import estimate_kernel, process_kernel

__all__ = [
    "TrackerConfig",
    "RobotTracker",
    "BatchTracker",
    "unicycle_predict",
    "coil_measurement",
    "nees",
    "wrap_angle",
]

DIM_X, DIM_Z = 5, 2


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class TrackerConfig:
    """Tuning of the pose filters (one place for the defaults).

    ``q_accel``: PSD of the forward acceleration (m^2/s^3); ``q_alpha``: PSD of the angular
    acceleration (rad^2/s^3); ``q_pos``: positional diffusion (m^2/s) for wheel slip and
    knocks; ``q_lateral`` (m^2/s) and ``q_skid`` (s^3): sideways slip, a diffusion
    ``(q_lateral + q_skid (v omega)^2) dt`` across the midpoint heading. The unicycle cannot
    move sideways but the simulated robots do: in 30 s of learning-team 3 vs 3 play the true
    sideways speed has a 95th percentile of 0.15-0.23 m/s. Robots clear of others skid
    outward in fast turns, with a sideways speed RMS of about 0.025-0.03 s x |v omega|
    (correlation -0.82 to -0.87 with v omega, lagging it by ~33 ms); a diffusion with that
    RMS and correlation time is 2 (0.025)^2 0.03 ~ 4e-5 s^3 x (v omega)^2, the ``q_skid``
    default. ``q_lateral`` covers pushes by other robots (~0.05 m/s RMS). A deterministic
    skid in the motion model (-0.023 s x v omega, the least-squares fit) did worse: the skid
    lags the turn. Without either term the filter explained a slide as a turn: 5 % radio
    drops cost 12.9 mm RMSE and 28 restarts in a 30 s learning-team game (now 0.6 mm, none).
    ``BatchTracker.slip_scale`` switches the slip noise off per robot (one working coil).
    ``q_alpha`` = 300: the robots turn in at up to 2 a / track = 220 rad/s^2; in
    scripted 3 vs 3 play (20 s games, six seeds) 60 gave heading RMSE up to 2.5 degrees
    with filter restarts, 300 gives 0.66-1.43 degrees and position RMSE 0.47-0.85 mm. On
    the synthetic test drive it leaves the filter conservative (pose NEES below 3).
    ``gate_prob``: chi-square gate on the 2-dof innovation (reject beyond this quantile).
    ``r_floor_m``: lower bound on a fix's std so R is never 0.
    ``max_coast_s``: an estimate asked for more than this long after the filter's last fix
    is predicted only this far and reported at rest (a robot whose fixes stopped, e.g. all
    slots lost over the radio, stays where its coast ended instead of running off at its
    last speed).
    ``reject_inflation``: a gated fix multiplies P by this factor (fading memory), so a real
    manoeuvre the model did not expect is caught by the next fix while a lone outlier costs
    little; without it a sharp turn-in during a radio gap can lock the filter out.
    ``impact_speed_std`` (m/s), ``impact_turn_std`` (rad/s), ``impact_window_s`` (s): the
    impact hypothesis. Soccer robots collide: a robot ramming another through the ball
    goes from +1.2 to -0.6 m/s and spins up to 8 rad/s within 5 ms (measured in the
    simulator), far outside any white-noise acceleration model. A fix that fails the gate
    is tested again against ``P + Q_impact`` (a velocity and turn-rate jump of these stds
    at an unknown instant of the last ``impact_window_s``, so position and heading spread by
    std x window); if it passes, it is fused with that covariance (counted in
    ``n_impacts``) instead of being rejected. A true outlier fails both gates. Set the stds
    to 0 to turn the hypothesis off. Defaults tuned on scripted 3 vs 3 play in the
    simulator (tests/test_observers.py): wider jumps (3 m/s, 60 rad/s) let single-coil
    fixes pull the heading away; without the hypothesis the filters restarted about once
    per robot every 1.5 s of play.
    """

    q_accel: float = 1.0
    q_alpha: float = 300.0
    q_pos: float = 3e-7
    q_lateral: float = 3e-5
    q_skid: float = 4e-5
    gate_prob: float = 0.9999
    r_floor_m: float = 2e-5
    reject_inflation: float = 2.0
    impact_speed_std: float = 0.7
    impact_turn_std: float = 7.0
    impact_window_s: float = 0.003
    init_pos_std_m: float = 0.01
    init_theta_std: float = 0.3
    init_v_std: float = 2.0
    init_omega_std: float = 10.0
    max_coast_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ("q_accel", "q_alpha", "r_floor_m", "max_coast_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0")
        if self.q_pos < 0 or self.q_lateral < 0 or self.q_skid < 0:
            raise ValueError("q_pos, q_lateral and q_skid must be >= 0")
        if self.reject_inflation < 1:
            raise ValueError("reject_inflation must be >= 1")
        if min(self.impact_speed_std, self.impact_turn_std, self.impact_window_s) < 0:
            raise ValueError("impact_speed_std, impact_turn_std and impact_window_s must be >= 0")
        if not 0 < self.gate_prob < 1:
            raise ValueError("gate_prob must be in (0, 1)")

    @property
    def gate_chi2(self) -> float:
        return float(chi2.ppf(self.gate_prob, DIM_Z))

    def impact_covariance(self) -> np.ndarray:
        """Q_impact (5, 5): the spread a collision adds (see the class docstring)."""
        sv, sw, w = self.impact_speed_std, self.impact_turn_std, self.impact_window_s
        return np.diag([(sv * w) ** 2, (sv * w) ** 2, (sw * w) ** 2, sv**2, sw**2])

    @property
    def impacts_enabled(self) -> bool:
        return self.impact_speed_std > 0 or self.impact_turn_std > 0

    def initial_covariance(self) -> np.ndarray:
        return np.diag(
            [self.init_pos_std_m**2, self.init_pos_std_m**2, self.init_theta_std**2,
             self.init_v_std**2, self.init_omega_std**2]
        )


def unicycle_predict(x: np.ndarray, dt: np.ndarray, cfg: TrackerConfig, slip_scale=1.0):
    """Predicted states, Jacobians F and process noise Q for states ``x`` (n, 5) over ``dt`` (n,).

    Midpoint-heading unicycle; Q from white forward acceleration along the midpoint heading
    (``q_accel [[dt^3/3, dt^2/2], [dt^2/2, dt]]`` on (along-track position, v)), white angular
    acceleration on (theta, omega) the same way, ``q_pos dt`` on x and y, and sideways
    diffusion ``slip_scale (q_lateral + q_skid (v omega)^2) dt`` across the midpoint heading
    (``slip_scale``: scalar or (n,); 0 for a robot held to the plain unicycle).
    """
    x = np.asarray(x, float)
    dt = np.asarray(dt, float)
    th, v, om = x[:, 2], x[:, 3], x[:, 4]
    phi = th + 0.5 * om * dt
    c, s = np.cos(phi), np.sin(phi)
    xn = x.copy()
    xn[:, 0] += v * c * dt
    xn[:, 1] += v * s * dt
    xn[:, 2] = wrap_angle(th + om * dt)
    n = len(x)
    f = np.broadcast_to(np.eye(DIM_X), (n, DIM_X, DIM_X)).copy()
    f[:, 0, 2] = -v * s * dt
    f[:, 0, 3] = c * dt
    f[:, 0, 4] = -0.5 * v * s * dt * dt
    f[:, 1, 2] = v * c * dt
    f[:, 1, 3] = s * dt
    f[:, 1, 4] = 0.5 * v * c * dt * dt
    f[:, 2, 4] = dt
    dt2, dt3 = dt * dt, dt * dt * dt
    qa, qw = cfg.q_accel, cfg.q_alpha
    q = np.zeros((n, DIM_X, DIM_X))
    u = np.stack([c, s], axis=1)
    q[:, :2, :2] = (qa * dt3 / 3)[:, None, None] * u[:, :, None] * u[:, None, :]
    q[:, 0, 0] += cfg.q_pos * dt
    q[:, 1, 1] += cfg.q_pos * dt
    nrm = np.stack([-s, c], axis=1)  # sideways slip: diffusion across the midpoint heading
    q_side = slip_scale * (cfg.q_lateral + cfg.q_skid * (v * om) ** 2) * dt
    q[:, :2, :2] += q_side[:, None, None] * nrm[:, :, None] * nrm[:, None, :]
    q[:, :2, 3] = (qa * dt2 / 2)[:, None] * u
    q[:, 3, :2] = q[:, :2, 3]
    q[:, 3, 3] = qa * dt
    q[:, 2, 2] = qw * dt3 / 3
    q[:, 2, 4] = q[:, 4, 2] = qw * dt2 / 2
    q[:, 4, 4] = qw * dt
    return xn, f, q


def coil_measurement(x: np.ndarray, d: np.ndarray):
    """Predicted coil position ``p + R(theta) d`` (n, 2) and its Jacobian H (n, 2, 5).

    ``d`` (n, 2) is the coil's body-frame (x forward, y left) offset from the body origin.
    """
    th = x[:, 2]
    c, s = np.cos(th), np.sin(th)
    dx, dy = d[:, 0], d[:, 1]
    z = np.stack([x[:, 0] + c * dx - s * dy, x[:, 1] + s * dx + c * dy], axis=1)
    h = np.zeros((len(x), DIM_Z, DIM_X))
    h[:, 0, 0] = h[:, 1, 1] = 1.0
    h[:, 0, 2] = -s * dx - c * dy
    h[:, 1, 2] = c * dx - s * dy
    return z, h


def nees(x_est: np.ndarray, p: np.ndarray, x_true: np.ndarray, idx=(0, 1, 2)) -> np.ndarray:
    """Normalised estimation error squared over state components ``idx`` (theta wrapped).

    ``x_est``, ``x_true`` (..., 5), ``p`` (..., 5, 5) -> (...).  For a consistent filter its
    mean is ``len(idx)``.
    """
    idx = list(idx)
    e = np.asarray(x_est, float)[..., idx] - np.asarray(x_true, float)[..., idx]
    if 2 in idx:
        k = idx.index(2)
        e[..., k] = wrap_angle(e[..., k])
    pp = np.asarray(p, float)[..., idx, :][..., :, idx]
    return np.einsum("...i,...i->...", e, np.linalg.solve(pp, e[..., None])[..., 0])


def _symmetrise(p: np.ndarray) -> np.ndarray:
    return 0.5 * (p + np.swapaxes(p, -1, -2))


class _UnicycleEKF(ExtendedKalmanFilter):
    """filterpy EKF whose ``predict_x`` is the nonlinear unicycle (filterpy's is linear)."""

    def __init__(self, cfg: TrackerConfig):
        super().__init__(dim_x=DIM_X, dim_z=DIM_Z)
        self.cfg = cfg
        self.dt = 0.0

    def predict_x(self, u=0):
        xn, _, _ = unicycle_predict(self.x.reshape(1, DIM_X), np.array([self.dt]), self.cfg)
        self.x = xn.reshape(DIM_X, 1)


class RobotTracker:
    """EKF of one robot on filterpy (reference implementation; see :class:`BatchTracker`).

    ``coil_offsets`` (n_coils, 2 or 3): body-frame coil offsets (x forward, y left).
    """

    def __init__(
        self,
        x0: np.ndarray,
        t0: float,
        coil_offsets: np.ndarray,
        config: TrackerConfig | None = None,
        p0: np.ndarray | None = None,
    ):
        self.cfg = config or TrackerConfig()
        self.coil_offsets = np.asarray(coil_offsets, float)[:, :2]
        self.ekf = _UnicycleEKF(self.cfg)
        x0 = np.asarray(x0, float)
        if x0.shape != (DIM_X,):
            raise ValueError(f"x0 must have shape (5,), got {x0.shape}")
        self.ekf.x = x0.reshape(DIM_X, 1).copy()
        self.ekf.P = (self.cfg.initial_covariance() if p0 is None else np.array(p0, float))
        self.t = float(t0)
        self.n_rejected = 0
        self.n_accepted = 0
        self.n_impacts = 0
        self.slip_scale = 1.0  # factor on the sideways-slip noise (see BatchTracker)

    @property
    def x(self) -> np.ndarray:
        return self.ekf.x[:, 0].copy()

    @property
    def P(self) -> np.ndarray:  # noqa: N802 (Kalman notation)
        return self.ekf.P.copy()

    def predict(self, t: float) -> None:
        """Propagate the state to time ``t`` (s); ``t`` must not lie in the past."""
        dt = float(t) - self.t
        if dt < -1e-12:
            raise ValueError(f"cannot predict backwards ({dt:.3g} s)")
        if dt > 0:
            _, f, q = unicycle_predict(self.ekf.x.reshape(1, DIM_X), np.array([dt]), self.cfg,
                                       self.slip_scale)
            self.ekf.F, self.ekf.Q, self.ekf.dt = f[0], q[0], dt
            self.ekf.predict()
            self.ekf.P = _symmetrise(self.ekf.P)
        self.t = max(self.t, float(t))

    def update(self, t: float, coil: int, z: np.ndarray, r: np.ndarray) -> bool:
        """Fuse one coil fix ``z`` (2,) with covariance ``r`` (2, 2) taken at time ``t``.

        Returns False (and counts it) when the innovation fails the chi-square gate.
        """
        self.predict(t)
        d = self.coil_offsets[coil][None]
        r = _floor_r(np.asarray(r, float)[None], self.cfg.r_floor_m)[0]
        zp, h = coil_measurement(self.ekf.x.reshape(1, DIM_X), d)
        hmat = h[0]
        y = np.asarray(z, float) - zp[0]
        s = hmat @ self.ekf.P @ hmat.T + r
        if y @ np.linalg.solve(s, y) > self.cfg.gate_chi2:
            impact = self.ekf.P + self.cfg.impact_covariance()
            s = hmat @ impact @ hmat.T + r
            if not self.cfg.impacts_enabled or y @ np.linalg.solve(s, y) > self.cfg.gate_chi2:
                self.n_rejected += 1
                self.ekf.P = self.ekf.P * self.cfg.reject_inflation
                return False
            self.ekf.P = impact  # the impact hypothesis explains the fix: fuse it with it
            self.n_impacts += 1

        def hx(x):
            return coil_measurement(x.reshape(1, DIM_X), d)[0].reshape(DIM_Z, 1)

        # filterpy's update skips reshape_z: pass z as a (dim_z, 1) column
        self.ekf.update(np.asarray(z, float).reshape(DIM_Z, 1), lambda x: hmat, hx, R=r)
        self.ekf.x[2, 0] = wrap_angle(self.ekf.x[2, 0])
        self.ekf.P = _symmetrise(self.ekf.P)
        self.n_accepted += 1
        return True


def _floor_r(r: np.ndarray, floor: float) -> np.ndarray:
    """Add ``floor^2`` to R's diagonal so it is never singular or zero."""
    return r + floor**2 * np.eye(DIM_Z)


_EYE_FLAT = np.eye(DIM_X).ravel()
_HALF_PI = np.array([0.0, 0.5 * np.pi])
_POWERS = np.array([1.0, 2.0, 3.0])
_SIGN = np.array([-1.0, 1.0])
_ADJ = np.array([[1.0, -1.0], [-1.0, 1.0]])


def _predict_basis(cfg: TrackerConfig) -> np.ndarray:
    """(15, 50) map from the predict features to (F - I, Q) flattened (see ``_round``).

    Features (``_predict_all``): [v dt c, v dt s, dt c, dt s, v dt^2 c, v dt^2 s, dt, dt^2,
    dt^3, dt^3 cc, dt^3 cs, dt^3 sc, dt^3 ss, dt^2 c, dt^2 s] with (c, s) of the midpoint
    heading; the entries are those of :func:`unicycle_predict` without the sideways term,
    which ``_predict_all`` adds per robot.
    """
    b = np.zeros((15, 2, DIM_X, DIM_X))
    fm, qm = b[:, 0], b[:, 1]
    fm[1, 0, 2] = -1.0  # -v dt s
    fm[2, 0, 3] = 1.0  # c dt
    fm[5, 0, 4] = -0.5  # -v dt^2 s / 2
    fm[0, 1, 2] = 1.0  # v dt c
    fm[3, 1, 3] = 1.0  # s dt
    fm[4, 1, 4] = 0.5  # v dt^2 c / 2
    fm[6, 2, 4] = 1.0  # dt
    qa, qw = cfg.q_accel, cfg.q_alpha
    qm[6, 0, 0] = qm[6, 1, 1] = cfg.q_pos
    qm[6, 3, 3] = qa
    qm[6, 4, 4] = qw
    qm[7, 2, 4] = qm[7, 4, 2] = qw / 2
    qm[8, 2, 2] = qw / 3
    qm[9, 0, 0] = qa / 3
    qm[10, 0, 1] = qa / 3
    qm[11, 1, 0] = qa / 3
    qm[12, 1, 1] = qa / 3
    qm[13, 0, 3] = qm[13, 3, 0] = qa / 2
    qm[14, 1, 3] = qm[14, 3, 1] = qa / 2
    return b.reshape(15, 50)


class BatchTracker:
    """The same EKF for ``n`` robots at once, pure numpy (the tasks' tracker).

    Fixes of different robots are independent, so a batch of fixes is applied in rounds:
    round k holds the k-th fix (in time order) of every robot that has one, and each round is
    one vectorised predict + update.
    """

    def __init__(
        self, n: int, coil_offsets: np.ndarray, config: TrackerConfig | None = None
    ):
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.n = n
        self.cfg = config or TrackerConfig()
        self.coil_offsets = np.asarray(coil_offsets, float)[:, :2]
        self.x = np.zeros((n, DIM_X))
        self.P = np.broadcast_to(self.cfg.initial_covariance(), (n, DIM_X, DIM_X)).copy()
        self.t = np.zeros(n)
        self.initialized = np.zeros(n, bool)
        self.n_rejected = np.zeros(n, int)
        self.n_accepted = np.zeros(n, int)
        #: Use the compiled kernel (same equations) when numba is installed.
        self.compiled = True
        self.n_impacts = np.zeros(n, int)
        #: Per-robot factor on the sideways-slip noise (q_lateral, q_skid); the sensor sets 0
        #: for a robot with one working coil, whose heading is then seen only through the
        #: unicycle's no-sideways-motion constraint.
        self.slip_scale = np.ones(n)
        self.consecutive_rejects = np.zeros(n, int)
        self.reject_rate = np.zeros(n)  # exponential average over the last ~10 fixes
        self._gate = self.cfg.gate_chi2
        self._impact_diag = np.diag(self.cfg.impact_covariance()).copy()
        self._orders: dict[int, tuple] = {}  # (arange(n), accept flags) by n: order_buffers
        c = self.cfg  # the process kernel's scalars, in its order
        self._kernel_cfg = np.array([c.q_accel, c.q_alpha, c.q_pos, c.q_lateral, c.q_skid,
                                     self._gate, c.r_floor_m**2, c.reject_inflation,
                                     float(c.impacts_enabled)])
        self._basis = _predict_basis(self.cfg)
        self.version = 0  # bumped by every change of the filters (for callers' caches)

    def init_robot(self, i, x0: np.ndarray, t0, p0: np.ndarray | None = None) -> None:
        """(Re)start robots ``i`` at states ``x0`` (k, 5) and times ``t0``."""
        i = np.atleast_1d(i)
        self.version += 1
        self.x[i] = x0
        self.P[i] = self.cfg.initial_covariance() if p0 is None else p0
        self.t[i] = t0
        self.initialized[i] = True
        self.consecutive_rejects[i] = 0
        self.reject_rate[i] = 0.0

    def predict(self, i: np.ndarray, t: np.ndarray) -> None:
        """Propagate robots ``i`` (distinct) to times ``t``."""
        self.version += 1
        dt = np.asarray(t, float) - self.t[i]
        if np.any(dt < -1e-12):
            raise ValueError("cannot predict backwards")
        dt = np.maximum(dt, 0.0)
        xn, f, q = unicycle_predict(self.x[i], dt, self.cfg, self.slip_scale[i])
        p = f @ self.P[i] @ np.swapaxes(f, 1, 2) + q
        self.x[i] = xn
        self.P[i] = _symmetrise(p)
        self.t[i] = np.maximum(self.t[i], t)

    def update(self, i: np.ndarray, coil: np.ndarray, z: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Fuse fixes ``z`` (k, 2), covariances ``r`` (k, 2, 2) of coils ``coil`` of robots ``i``
        (distinct, already predicted to the fix times).  Returns the accepted mask (k,)."""
        self.version += 1
        x, p = self.x[i], self.P[i]
        r = _floor_r(np.asarray(r, float), self.cfg.r_floor_m)
        zp, h = coil_measurement(x, self.coil_offsets[coil])
        y = np.asarray(z, float) - zp
        ht = np.swapaxes(h, 1, 2)
        pht = p @ ht
        s = h @ pht + r
        si = np.linalg.inv(s)
        d2 = np.einsum("ki,kij,kj->k", y, si, y)
        acc = d2 <= self._gate
        if self.cfg.impacts_enabled and not acc.all():  # the impact hypothesis
            p_imp = p + self.cfg.impact_covariance()
            pht_i = p_imp @ ht
            si_i = np.linalg.inv(h @ pht_i + r)
            hit = ~acc & (np.einsum("ki,kij,kj->k", y, si_i, y) <= self._gate)
            p = np.where(hit[:, None, None], p_imp, p)
            pht = np.where(hit[:, None, None], pht_i, pht)
            si = np.where(hit[:, None, None], si_i, si)
            self.n_impacts[i[hit]] += 1
            acc = acc | hit
        k = pht @ si
        i_kh = np.eye(DIM_X) - k @ h
        xn = x + np.einsum("kij,kj->ki", k, y)
        xn[:, 2] = wrap_angle(xn[:, 2])
        pn = _symmetrise(i_kh @ p @ np.swapaxes(i_kh, 1, 2) + k @ r @ np.swapaxes(k, 1, 2))
        self.reject_rate[i] = 0.9 * self.reject_rate[i] + 0.1 * ~acc
        ia = i[acc]
        self.x[ia] = xn[acc]
        self.P[ia] = pn[acc]
        self.n_accepted[ia] += 1
        self.consecutive_rejects[ia] = 0
        ir = i[~acc]
        self.P[ir] = p[~acc] * self.cfg.reject_inflation
        self.n_rejected[ir] += 1
        self.consecutive_rejects[ir] += 1
        return acc

    def process(
        self, t: np.ndarray, i: np.ndarray, coil: np.ndarray, z: np.ndarray, r: np.ndarray
    ) -> np.ndarray:
        """Apply a batch of fixes (any order) at their own times; returns accepted mask.

        Round-parallel: round k holds the k-th fix (in time order) of every robot that has
        one; each round is one predict + update of all ``n`` robots at once on (n, 5, 5)
        arrays (robots without a fix in the round predict over dt = 0, which leaves them
        unchanged, and are masked out of the update), with the 2 x 2 innovation inverted in
        closed form.  The same equations as :meth:`predict` + :meth:`update` and filterpy's
        sequential EKF (tested within 1e-9); the covariance update is ``P - K S K^T`` (equal
        to the Joseph form for the optimal gain), symmetrised.
        """
        t = np.asarray(t, float)
        i = np.asarray(i, int)
        coil = np.asarray(coil, int)
        nf = len(t)
        acc = np.zeros(nf, bool)
        if nf == 0:
            return acc
        if np.min(t - self.t[i]) < -1e-12:
            raise ValueError("cannot predict backwards")
        self.version += 1
        z = np.asarray(z, float)
        r = np.asarray(r, float)
        order = np.lexsort((t, i))  # grouped by robot, in time order
        if self.compiled and process_kernel is not None:
            return self._process_compiled(t, i, coil, z, r, order, acc)
        i_sorted = i[order]
        counts = np.bincount(i, minlength=self.n)
        rank = np.arange(nf) - (np.cumsum(counts) - counts)[i_sorted]
        n_rounds = int(counts.max())
        # scatter the fixes into (round, robot) tables; absent entries are inactive
        slot = np.full((n_rounds, self.n), -1)
        slot[rank, i_sorted] = order
        active = slot >= 0
        safe = np.where(active, slot, 0)
        tt = np.where(active, t[safe], self.t)  # inactive robots: dt = 0 in their round
        z_all = z[safe]
        r_all = r[safe] + self.cfg.r_floor_m**2 * np.eye(DIM_Z)
        d_all = self.coil_offsets[coil[safe]]
        good = np.empty((n_rounds, self.n), bool)
        for k in range(n_rounds):
            tk = np.maximum(tt[k], self.t)
            good[k] = self._round(tk - self.t, active[k], d_all[k], z_all[k], r_all[k])
            self.t = tk
        acc[slot[active]] = good[active]
        return acc

    def process_in_order(self, t: np.ndarray, i: np.ndarray, coil: np.ndarray, z: np.ndarray,
                         r: np.ndarray) -> int:
        """:meth:`process` for fixes the caller guarantees are in time order and no earlier
        than their filters' times (a sensor's slots), with the arrays already of the right
        types: the same updates without the sorting and checks. Returns how many fixes the
        gate rejected."""
        nf = len(t)
        if not (self.compiled and process_kernel is not None):
            return nf - int(self.process(t, i, coil, z, r).sum())
        self.version += 1
        order, acc = self.order_buffers(nf)
        return process_kernel(
            self.x, self.P, self.t, t, i, coil, self.coil_offsets, z, r, order,
            self._kernel_cfg, self.slip_scale, self._impact_diag, acc,
            self.n_accepted, self.n_rejected, self.n_impacts, self.consecutive_rejects,
            self.reject_rate)

    def order_buffers(self, nf: int) -> tuple[np.ndarray, np.ndarray]:
        """The process kernel's in-order index ``arange(nf)`` and a scratch array of ``nf``
        accept flags, kept per ``nf`` (the kernel writes the flags; nobody reads them
        after the call)."""
        b = self._orders.get(nf)
        if b is None:
            b = self._orders[nf] = (np.arange(nf), np.empty(nf, bool))
        return b

    def _predict_all(self, dt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States and covariances of all n robots predicted over ``dt`` (n,) (no commit).

        :func:`unicycle_predict`'s equations with F = I + G @ B_F and Q = G @ B_Q from one
        feature matrix G (few array operations: this runs several times per control tick).
        """
        x = self.x
        th, v, om = x[:, 2], x[:, 3], x[:, 4]
        omdt = om * dt
        phi = th + 0.5 * omdt
        u = np.cos(phi[:, None] - _HALF_PI)  # (cos, sin) of the midpoint heading
        dtp = dt[:, None] ** _POWERS  # dt, dt^2, dt^3
        vdt = (v * dt)[:, None]
        vu = vdt * u
        uu = (u[:, :, None] * u[:, None, :]).reshape(-1, 4) * dtp[:, 2:3]
        feat = np.concatenate(
            [vu, dtp[:, :1] * u, vu * dtp[:, :1], dtp, uu, dtp[:, 1:2] * u], axis=1
        )
        fq = feat @ self._basis
        f = (fq[:, :25] + _EYE_FLAT).reshape(-1, DIM_X, DIM_X)
        xp = x.copy()
        xp[:, :2] += vu
        xp[:, 2] = (th + omdt + np.pi) % (2 * np.pi) - np.pi
        pp = f @ self.P @ f.transpose(0, 2, 1) + fq[:, 25:].reshape(-1, DIM_X, DIM_X)
        cfg = self.cfg
        q_side = self.slip_scale * (cfg.q_lateral + cfg.q_skid * (v * om) ** 2) * dt
        nrm = u[:, ::-1] * _SIGN  # (-s, c): across the midpoint heading
        pp[:, :2, :2] += q_side[:, None, None] * nrm[:, :, None] * nrm[:, None, :]
        return xp, pp

    def _round(self, dt, active, d, z, r) -> np.ndarray:
        """One predict (over ``dt`` (n,)) + gated update of all n robots; ``active`` (n,)
        marks robots that have a fix ``z`` (n, 2) of the coil at body offset ``d`` (n, 2)
        with floored covariance ``r`` (n, 2, 2).  Returns the gate's accept mask (n,)."""
        cfg = self.cfg
        xp, pp = self._predict_all(dt)
        # ---- update: h(x) = p + R(theta) d, H = [I2 | dh/dtheta | 0 0]
        u = np.cos(xp[:, 2:3] - _HALF_PI)  # (cos, sin) theta
        rot = u * d[:, :1] + u[:, ::-1] * _SIGN * d[:, 1:]  # R(theta) d = (rx, ry)
        hcol = rot[:, ::-1] * _SIGN  # dh/dtheta = (-ry, rx)
        y = z - xp[:, :2] - rot
        xn, pn, d2 = self._fuse(xp, pp, hcol, y, r)
        # ---- gate (then the impact hypothesis for what failed it), commit
        good = d2 <= self._gate
        if cfg.impacts_enabled and (active & ~good).any():
            pi = pp + cfg.impact_covariance()
            xi, pni, d2i = self._fuse(xp, pi, hcol, y, r)
            hit = active & ~good & (d2i <= self._gate)
            if hit.any():
                xn = np.where(hit[:, None], xi, xn)
                pn = np.where(hit[:, None, None], pni, pn)
                self.n_impacts += hit
                good = good | hit
        apply = active & good
        rej = active > good
        self.x = np.where(apply[:, None], xn, xp)
        if rej.any():
            pp = 0.5 * (pp + pp.transpose(0, 2, 1))
            pp = np.where(rej[:, None, None], pp * cfg.reject_inflation, pp)
            self.n_rejected += rej
        self.P = np.where(apply[:, None, None], pn, pp)
        self.reject_rate -= active * 0.1 * (self.reject_rate - rej)
        self.n_accepted += apply
        self.consecutive_rejects = (self.consecutive_rejects + rej) * ~apply
        return good

    def _process_compiled(self, t, i, coil, z, r, order, acc) -> np.ndarray:
        """The same sequence of predicts and gated updates as the rounds, compiled."""
        imp = self._impact_diag
        process_kernel(self.x, self.P, self.t, t, i, coil, self.coil_offsets, z,
                       np.ascontiguousarray(r), order, self._kernel_cfg, self.slip_scale, imp,
                       acc, self.n_accepted, self.n_rejected, self.n_impacts,
                       self.consecutive_rejects, self.reject_rate)
        return acc

    @staticmethod
    def _fuse(xp, pp, hcol, y, r):
        """EKF update of all robots with innovation ``y``: (state, covariance, NIS)."""
        pht = pp[:, :, :2] + pp[:, :, 2:3] * hcol[:, None, :]  # P H^T (n, 5, 2)
        sm = pht[:, :2, :] + hcol[:, :, None] * pht[:, 2:3, :] + r
        det = sm[:, 0, 0] * sm[:, 1, 1] - sm[:, 0, 1] * sm[:, 1, 0]
        si = sm[:, ::-1, ::-1] * (_ADJ / det[:, None, None])  # closed-form 2 x 2 inverse
        siy = (si @ y[:, :, None])[:, :, 0]
        d2 = (y * siy).sum(axis=1)
        xn = xp + (pht @ siy[:, :, None])[:, :, 0]
        xn[:, 2] = (xn[:, 2] + np.pi) % (2 * np.pi) - np.pi
        pn = pp - (pht @ si) @ pht.transpose(0, 2, 1)  # P - K S K^T, K = P H^T S^-1
        return xn, 0.5 * (pn + pn.transpose(0, 2, 1)), d2

    def estimate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """States (n, 5) and covariances predicted to time ``t`` without changing the filter.

        A robot last fixed more than ``max_coast_s`` before ``t`` is predicted that far and
        reported at rest (v = omega = 0).
        """
        cfg = self.cfg
        if self.compiled and estimate_kernel is not None:
            x, p = np.empty_like(self.x), np.empty_like(self.P)
            estimate_kernel(self.x, self.P, self.t, float(t), cfg.max_coast_s, cfg.q_accel,
                            cfg.q_alpha, cfg.q_pos, self.slip_scale, cfg.q_lateral, cfg.q_skid,
                            x, p)
            return x, p
        dt = np.clip(float(t) - self.t, 0.0, cfg.max_coast_s)
        x, p = self._predict_all(dt)
        stale = float(t) - self.t > cfg.max_coast_s
        if stale.any():
            x[stale, 3:] = 0.0
        return x, p
