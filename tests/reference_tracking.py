"""The pose filter written independently on filterpy's ``ExtendedKalmanFilter`` (one robot).

The reference the compiled kernels of :mod:`irss_mj.sensing.tracking` are checked against:
the same model (midpoint-heading unicycle, white forward and angular accelerations,
positional and sideways diffusion, single-coil fixes, chi-square gate, impact hypothesis,
fading memory on a rejection, re-initialisation from a coil pair), written here with numpy
matrices and filterpy's predict and update. It uses nothing of the code it checks but the
config's numbers.
"""

from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from irss_mj.sensing.tracking import TrackerConfig

DIM_X, DIM_Z = 5, 2


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def unicycle(x: np.ndarray, dt: float, cfg: TrackerConfig, slip_scale: float = 1.0):
    """Predicted state, Jacobian F and process noise Q of state ``x`` (5,) over ``dt``."""
    th, v, om = x[2], x[3], x[4]
    phi = th + om * dt / 2
    along = np.array([math.cos(phi), math.sin(phi)])  # unit vector of the midpoint heading
    across = np.array([-along[1], along[0]])
    xn = x.astype(float).copy()
    xn[:2] += v * dt * along
    xn[2] = wrap(th + om * dt)
    f = np.eye(DIM_X)
    f[:2, 2] = v * dt * across  # d p / d theta
    f[:2, 3] = dt * along  # d p / d v
    f[:2, 4] = v * dt * dt / 2 * across  # d p / d omega (through the midpoint heading)
    f[2, 4] = dt
    q = np.zeros((DIM_X, DIM_X))
    # white forward acceleration: (along-track position, v) as a double integrator
    block = cfg.q_accel * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    emb = np.zeros((DIM_X, 2))
    emb[:2, 0] = along
    emb[3, 1] = 1.0
    q += emb @ block @ emb.T
    # white angular acceleration on (theta, omega)
    q[np.ix_([2, 4], [2, 4])] += cfg.q_alpha * np.array([[dt**3 / 3, dt**2 / 2],
                                                         [dt**2 / 2, dt]])
    q[:2, :2] += cfg.q_pos * dt * np.eye(2)
    side = slip_scale * (cfg.q_lateral + cfg.q_skid * (v * om) ** 2) * dt
    q[:2, :2] += side * np.outer(across, across)
    return xn, f, q


def coil(x: np.ndarray, d: np.ndarray):
    """Predicted coil centre ``p + R(theta) d`` (2,) and its Jacobian H (2, 5)."""
    c, s = math.cos(x[2]), math.sin(x[2])
    rot = np.array([[c, -s], [s, c]])
    z = x[:2] + rot @ d
    h = np.zeros((DIM_Z, DIM_X))
    h[:, :2] = np.eye(2)
    h[:, 2] = np.array([[-s, -c], [c, -s]]) @ d  # d R(theta) d / d theta
    return z, h


class _UnicycleEKF(ExtendedKalmanFilter):
    """filterpy EKF whose ``predict_x`` is the nonlinear unicycle (filterpy's is linear)."""

    def __init__(self, cfg: TrackerConfig):
        super().__init__(dim_x=DIM_X, dim_z=DIM_Z)
        self.cfg = cfg
        self.dt = 0.0

    def predict_x(self, u=0):
        self.x = unicycle(self.x[:, 0], self.dt, self.cfg)[0].reshape(DIM_X, 1)


class RobotTracker:
    """One robot's filter on filterpy. ``coil_offsets`` (n_coils, 2 or 3): body frame."""

    def __init__(self, x0, t0: float, coil_offsets, config: TrackerConfig | None = None,
                 p0=None):
        self.cfg = config or TrackerConfig()
        self.coil_offsets = np.asarray(coil_offsets, float)[:, :2]
        x0 = np.asarray(x0, float)
        if x0.shape != (DIM_X,):
            raise ValueError(f"x0 must have shape (5,), got {x0.shape}")
        self.ekf = _UnicycleEKF(self.cfg)
        self.ekf.x = x0.reshape(DIM_X, 1).copy()
        c = self.cfg
        self.ekf.P = (np.diag([c.init_pos_std_m**2, c.init_pos_std_m**2, c.init_theta_std**2,
                               c.init_v_std**2, c.init_omega_std**2])
                      if p0 is None else np.array(p0, float))
        self.t = float(t0)
        self.n_rejected = self.n_accepted = self.n_impacts = 0
        self.slip_scale = 1.0
        w = c.impact_window_s
        self.q_impact = np.diag([(c.impact_speed_std * w) ** 2] * 2
                                + [(c.impact_turn_std * w) ** 2, c.impact_speed_std**2,
                                   c.impact_turn_std**2])
        self.gate = -2.0 * math.log(1.0 - c.gate_prob)  # chi-square quantile, 2 dof
        self.history: list[tuple] = []  # the last three fixes (t, coil, z)
        self.window, self.window_start, self.n_reinitialised = 0, -math.inf, 0

    @property
    def x(self) -> np.ndarray:
        return self.ekf.x[:, 0].copy()

    @property
    def P(self) -> np.ndarray:  # noqa: N802 (Kalman notation)
        return self.ekf.P.copy()

    def predict(self, t: float) -> None:
        dt = float(t) - self.t
        if dt < -1e-12:
            raise ValueError(f"cannot predict backwards ({dt:.3g} s)")
        if dt > 0:
            _, f, q = unicycle(self.ekf.x[:, 0], dt, self.cfg, self.slip_scale)
            self.ekf.F, self.ekf.Q, self.ekf.dt = f, q, dt
            self.ekf.predict()
            self.ekf.P = 0.5 * (self.ekf.P + self.ekf.P.T)
        self.t = max(self.t, float(t))

    def _pair_restart(self) -> bool | None:
        """Coil a, b, a in the history, all in the window: restart from the pair when its
        pose at coil b's time disagrees with the filter's. None: no such pair."""
        c = self.cfg
        if len(self.history) < 3:
            return None
        (t0, c0, a0), (t1, c1, b1), (t2, c2, a2) = self.history
        if not (t0 >= self.window_start and c0 == c2 != c1 and t0 < t1 < t2
                and t2 - t0 <= c.reacquire_span_s and abs(self.t - t1) <= 1e-9):
            return None
        a1 = a0 + (a2 - a0) * (t1 - t0) / (t2 - t0)  # coil a at coil b's time
        da, db = self.coil_offsets[c0], self.coil_offsets[c1]
        if abs(np.linalg.norm(a1 - b1) - np.linalg.norm(da - db)) > c.reacquire_spacing_tol_m:
            return False  # an outlier among the three
        turn = complex(*(a1 - b1)) / complex(*(da - db))
        theta = math.atan2(turn.imag, turn.real)
        mid = np.exp(1j * theta) * complex(*(da + db)) / 2
        p = (a1 + b1) / 2 - np.array([mid.real, mid.imag])
        x = self.ekf.x[:, 0]
        d = np.r_[p - x[:2], wrap(theta - x[2])]
        m = self.ekf.P[:3, :3] + np.diag([c.reacquire_pos_std_m**2] * 2
                                         + [c.reacquire_theta_std**2])
        if d @ np.linalg.solve(m, d) <= self.gate:
            return False
        heading = np.array([math.cos(theta), math.sin(theta)])
        v_coil = (a2 - a0) @ heading / (t2 - t0)
        # the coil's forward speed is v - omega * (its lateral offset)
        lat, sw = da[1], c.reacquire_omega_std
        self.ekf.x = np.array([p[0], p[1], theta, v_coil, 0.0]).reshape(DIM_X, 1)
        pv = np.zeros((DIM_X, DIM_X))
        pv[:2, :2] = c.reacquire_pos_std_m**2 * np.eye(2)
        pv[2, 2] = c.reacquire_theta_std**2
        pv[np.ix_([3, 4], [3, 4])] = np.array([[c.reacquire_v_std**2 + lat**2 * sw**2,
                                                lat * sw**2], [lat * sw**2, sw**2]])
        self.ekf.P = pv
        self.n_reinitialised += 1
        return True

    def update(self, t: float, coil_index: int, z, r) -> bool:
        """Fuse one fix ``z`` (2,) of covariance ``r`` (2, 2) taken at ``t``; False when gated."""
        if self.cfg.reacquire_fixes > 0:
            self.history = (self.history + [(float(t), int(coil_index),
                                             np.asarray(z, float))])[-3:]
            if self.window > 0:
                self.window -= 1
                if self._pair_restart() is not None:
                    self.window = 0
        accepted, impact = self._fuse(t, coil_index, z, r)
        if (not accepted or impact) and self.cfg.reacquire_fixes > 0 and self.window == 0:
            self.window, self.window_start = self.cfg.reacquire_fixes, float(t)
        return accepted

    def _fuse(self, t: float, coil_index: int, z, r) -> tuple[bool, bool]:
        """Predict to ``t`` and fuse the fix: (accepted, as an impact)."""
        self.predict(t)
        impact = False
        d = self.coil_offsets[coil_index]
        r = np.asarray(r, float) + self.cfg.r_floor_m**2 * np.eye(DIM_Z)
        zp, h = coil(self.ekf.x[:, 0], d)
        y = np.asarray(z, float) - zp
        if y @ np.linalg.solve(h @ self.ekf.P @ h.T + r, y) > self.gate:
            impact_p = self.ekf.P + self.q_impact
            enabled = self.cfg.impact_speed_std > 0 or self.cfg.impact_turn_std > 0
            if not enabled or y @ np.linalg.solve(h @ impact_p @ h.T + r, y) > self.gate:
                self.n_rejected += 1
                self.ekf.P = self.ekf.P * self.cfg.reject_inflation
                return False, False
            self.ekf.P = impact_p
            self.n_impacts += 1
            impact = True
        self.ekf.update(np.asarray(z, float).reshape(DIM_Z, 1), lambda x: h,
                        lambda x: coil(x[:, 0], d)[0].reshape(DIM_Z, 1), R=r)
        self.ekf.x[2, 0] = wrap(self.ekf.x[2, 0])
        self.ekf.P = 0.5 * (self.ekf.P + self.ekf.P.T)
        self.n_accepted += 1
        return True, impact
