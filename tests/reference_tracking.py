"""The pose filter written independently on filterpy's ``ExtendedKalmanFilter`` (one robot).

The reference the compiled kernels of :mod:`irss_mj.sensing.tracking` are checked against:
the same model (midpoint-heading unicycle, white forward and angular accelerations,
positional and sideways diffusion, single-coil fixes, chi-square gate, impact hypothesis,
fading memory on a rejection), written here with numpy matrices and filterpy's predict and
update. It uses nothing of the code it checks but the config's numbers.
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

    def update(self, t: float, coil_index: int, z, r) -> bool:
        """Fuse one fix ``z`` (2,) of covariance ``r`` (2, 2) taken at ``t``; False when gated."""
        self.predict(t)
        d = self.coil_offsets[coil_index]
        r = np.asarray(r, float) + self.cfg.r_floor_m**2 * np.eye(DIM_Z)
        zp, h = coil(self.ekf.x[:, 0], d)
        y = np.asarray(z, float) - zp
        if y @ np.linalg.solve(h @ self.ekf.P @ h.T + r, y) > self.gate:
            impact = self.ekf.P + self.q_impact
            enabled = self.cfg.impact_speed_std > 0 or self.cfg.impact_turn_std > 0
            if not enabled or y @ np.linalg.solve(h @ impact @ h.T + r, y) > self.gate:
                self.n_rejected += 1
                self.ekf.P = self.ekf.P * self.cfg.reject_inflation
                return False
            self.ekf.P = impact
            self.n_impacts += 1
        self.ekf.update(np.asarray(z, float).reshape(DIM_Z, 1), lambda x: h,
                        lambda x: coil(x[:, 0], d)[0].reshape(DIM_Z, 1), R=r)
        self.ekf.x[2, 0] = wrap(self.ekf.x[2, 0])
        self.ekf.P = 0.5 * (self.ekf.P + self.ekf.P.T)
        self.n_accepted += 1
        return True
