"""Extended Kalman tracking of robot poses from single-coil fixes.

State ``[x, y, theta, v, omega]`` (field frame, body origin; m, rad, m/s, rad/s).  Process:
unicycle with the heading at the middle of the interval,
``p += v dt (cos, sin)(theta + omega dt / 2)``, ``theta += omega dt``, and white-noise
forward and angular accelerations, a cornering slip (a robot turning at speed slides
outward) and sideways diffusion for pushes (plus a small positional diffusion for knocks).
Measurement: one coil fix ``z = p + R(theta) d_coil`` at the slot's own time (the two coils
of a robot are switched on in different slots, so they are measured at different instants).

One implementation: the compiled scalar kernels :func:`predict_filter` and
:func:`update_filter` (one robot, one fix), looped over fixes by :func:`process_fixes` and
over robots by :func:`estimate_filters`; :class:`BatchTracker` holds the states of all robots
and calls them. The covariance update is ``P - K S K^T`` (the Joseph form's value for the
optimal gain), symmetrised; theta is wrapped into [-pi, pi); fixes are gated by the
chi-square test of the innovation. tests/reference_tracking.py checks the kernels against
filterpy's ``ExtendedKalmanFilter`` within 1e-9.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import jit

__all__ = [
    "TrackerConfig",
    "BatchTracker",
    "predict_filter",
    "update_filter",
    "process_fixes",
    "estimate_filters",
    "predicted_coils",
    "nees",
    "wrap_angle",
]

DIM_X, DIM_Z = 5, 2
#: :func:`update_filter`'s outcomes.
REJECTED, ACCEPTED, ACCEPTED_AS_IMPACT = 0, 1, 2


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
    ``reacquire_*``: re-initialisation from a coil pair after a detected impact. A ram can
    spin a robot up by 20-30 rad/s within one control tick (in held random driving and in
    scripted play); no white-noise or impact covariance follows that, and single-coil
    fixes cannot tell a turn from a forward shift (a rotation moves each coil along the
    heading), so the filter can turn the wrong way and was only restarted after 8 gated
    fixes (50-70 ms, errors up to 145 deg). Now a fix that fails the gate or is taken as an
    impact opens a window of ``reacquire_fixes`` fixes; as soon as the window holds coil a,
    coil b, coil a within ``reacquire_span_s`` (the first at or after the trigger) the
    pose they give at coil b's time (coil a interpolated to it) is compared with the
    filter's; if the chi-square distance of (x, y, theta) against the filter's covariance
    plus the pair's (``reacquire_pos_std_m``, ``reacquire_theta_std``) exceeds the gate, the
    filter restarts from the pair: speed from coil a's two fixes, turn rate 0 with std
    ``reacquire_omega_std`` and the speed correlated with it through coil a's lateral offset
    (a coil's forward speed is ``v - omega d_y``). A triple whose pair is not the coils'
    spacing apart within ``reacquire_spacing_tol_m`` (an outlier among them) is not used.
    ``reacquire_fixes`` = 0 turns it off.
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
    reacquire_fixes: int = 4
    reacquire_span_s: float = 0.02
    reacquire_pos_std_m: float = 1e-3
    reacquire_theta_std: float = 0.02
    reacquire_v_std: float = 0.3
    reacquire_omega_std: float = 40.0
    reacquire_spacing_tol_m: float = 3e-3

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
        if self.reacquire_fixes < 0 or min(
                self.reacquire_span_s, self.reacquire_pos_std_m, self.reacquire_theta_std,
                self.reacquire_v_std, self.reacquire_omega_std,
                self.reacquire_spacing_tol_m) <= 0:
            raise ValueError("reacquire_fixes must be >= 0 and the reacquire_* spans and "
                             "stds > 0")

    @property
    def gate_chi2(self) -> float:
        """The gate's chi-square quantile for 2 dof, in closed form: -2 ln(1 - p)."""
        return -2.0 * math.log(1.0 - self.gate_prob)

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

    def kernel_params(self) -> np.ndarray:
        """The scalars :func:`process_fixes` reads, in its order: (q_accel, q_alpha, q_pos,
        q_lateral, q_skid, gate chi^2, r_floor^2, reject inflation, impacts on,
        reacquire fixes, reacquire span, its position, heading, speed and turn-rate stds,
        the pair's spacing tolerance)."""
        return np.array([self.q_accel, self.q_alpha, self.q_pos, self.q_lateral, self.q_skid,
                         self.gate_chi2, self.r_floor_m**2, self.reject_inflation,
                         float(self.impacts_enabled), float(self.reacquire_fixes),
                         self.reacquire_span_s, self.reacquire_pos_std_m,
                         self.reacquire_theta_std, self.reacquire_v_std,
                         self.reacquire_omega_std, self.reacquire_spacing_tol_m])


# ---- the filter's laws (compiled kernels; one robot, one interval or fix) --------------

@jit(inline=True)
def predict_filter(xi, Pi, dt, q_accel, q_alpha, q_pos, q_lat, q_skid, xo, Po, F, FP):
    """One robot's unicycle predict over ``dt``: state ``xi`` (5,) and covariance ``Pi``
    (5, 5) into ``xo`` and ``Po`` (either may be its input); ``F``, ``FP`` are scratch
    (5, 5).

    ``F`` is the Jacobian of the midpoint-heading unicycle; ``Q``: white forward
    acceleration along the midpoint heading (``q_accel [[dt^3/3, dt^2/2], [dt^2/2, dt]]``
    on (along-track position, v)), white angular acceleration on (theta, omega) the same
    way, ``q_pos dt`` on x and y, and the sideways diffusion ``(q_lat + q_skid (v omega)^2)
    dt`` across the midpoint heading (``q_lat``, ``q_skid`` already scaled per robot)."""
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
    for a in range(5):  # Pi is no longer read: Po may be Pi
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


@jit(inline=True)
def update_filter(xi, Pi, dx, dy, z0, z1, r, gate, r_floor2, inflation, impacts, imp, pht, Pt):
    """Fuse one coil fix ``(z0, z1)`` with covariance ``r`` (2, 2) of the coil at body
    offset ``(dx, dy)`` into state ``xi`` (5,) and covariance ``Pi`` (5, 5) in place.

    Measurement ``h = p + R(theta) d``, ``H = [I2 | dh/dtheta | 0 0]``; ``r_floor2`` is
    added to R's diagonal. A fix whose innovation fails the chi-square ``gate`` is tried
    again against ``P + diag(imp)`` (the impact hypothesis, when ``impacts``); a fix that
    fails both leaves the state and multiplies P by ``inflation``. ``pht`` (5, 2), ``Pt``
    (5, 5) are scratch. Returns REJECTED, ACCEPTED or ACCEPTED_AS_IMPACT."""
    th = xi[2]
    c, s = math.cos(th), math.sin(th)
    rx, ry = c * dx - s * dy, s * dx + c * dy
    h0, h1 = -ry, rx
    y0 = z0 - xi[0] - rx
    y1 = z1 - xi[1] - ry
    good = False
    hit = False
    i00 = i01 = i10 = i11 = sy0 = sy1 = 0.0
    for attempt in range(2):
        if attempt == 1:
            if not impacts:
                break
            for a in range(5):
                Pi[a, a] += imp[a]
        for a in range(5):
            pht[a, 0] = Pi[a, 0] + Pi[a, 2] * h0
            pht[a, 1] = Pi[a, 1] + Pi[a, 2] * h1
        s00 = pht[0, 0] + h0 * pht[2, 0] + r[0, 0] + r_floor2
        s01 = pht[0, 1] + h0 * pht[2, 1] + r[0, 1]
        s10 = pht[1, 0] + h1 * pht[2, 0] + r[1, 0]
        s11 = pht[1, 1] + h1 * pht[2, 1] + r[1, 1] + r_floor2
        det = s00 * s11 - s01 * s10
        i00, i01, i10, i11 = s11 / det, -s01 / det, -s10 / det, s00 / det
        sy0 = i00 * y0 + i01 * y1
        sy1 = i10 * y0 + i11 * y1
        d2 = y0 * sy0 + y1 * sy1
        if d2 <= gate:
            good = True
            hit = attempt == 1
            break
        if attempt == 0:  # keep the predicted P for a rejection
            for a in range(5):
                for b in range(5):
                    Pt[a, b] = Pi[a, b]
    if not good:
        for a in range(5):
            for b in range(5):
                Pi[a, b] = 0.5 * (Pt[a, b] + Pt[b, a]) * inflation
        return REJECTED
    for a in range(5):
        xi[a] += pht[a, 0] * sy0 + pht[a, 1] * sy1
    xi[2] = (xi[2] + math.pi) % (2 * math.pi) - math.pi
    for a in range(5):
        k0 = pht[a, 0] * i00 + pht[a, 1] * i10
        k1 = pht[a, 0] * i01 + pht[a, 1] * i11
        for b in range(5):
            Pt[a, b] = Pi[a, b] - (k0 * pht[b, 0] + k1 * pht[b, 1])
    for a in range(5):
        for b in range(5):
            Pi[a, b] = 0.5 * (Pt[a, b] + Pt[b, a])
    return ACCEPTED_AS_IMPACT if hit else ACCEPTED


@jit(inline=True)
def _count(i, outcome, n_acc, n_rej, n_imp, consec, rate):
    """The per-robot counters after one fix's ``outcome``."""
    if outcome == REJECTED:
        n_rej[i] += 1
        consec[i] += 1
        rate[i] -= 0.1 * (rate[i] - 1.0)
    else:
        n_acc[i] += 1
        consec[i] = 0
        if outcome == ACCEPTED_AS_IMPACT:
            n_imp[i] += 1
        rate[i] -= 0.1 * rate[i]


@jit(inline=True)
def reacquire(xi, Pi, ti, hist, offsets, cfg, span, start):
    """Re-initialise one robot's filter from the coil pair in ``hist`` (rows 0-2: the
    robot's last three fixes (t, coil, x, y), oldest first) if they are coil a, b, a within
    ``span``, the first at or after ``start``, taken up to the filter's time ``ti``, and
    the pose they give at coil b's time disagrees with the filter's (see
    :class:`TrackerConfig`, ``reacquire_*``). Returns -1: no such pair (yet), 0: the pair
    agrees (or is not the coils' spacing apart), 1: the filter restarted from it."""
    t0, c0, t1, c1, t2, c2 = hist[0, 0], hist[0, 1], hist[1, 0], hist[1, 1], hist[2, 0], \
        hist[2, 1]
    if not (t0 >= start and c0 == c2 and c0 != c1 and t0 < t1 < t2 and t2 - t0 <= span):
        return -1
    if abs(ti - t1) > 1e-9:
        return -1
    a = (t1 - t0) / (t2 - t0)
    ax = (1.0 - a) * hist[0, 2] + a * hist[2, 2]  # coil a at coil b's time
    ay = (1.0 - a) * hist[0, 3] + a * hist[2, 3]
    ca, cb = int(c0), int(c1)
    ex = ax - hist[1, 2]  # coil a minus coil b, measured and in the body frame
    ey = ay - hist[1, 3]
    bx = offsets[ca, 0] - offsets[cb, 0]
    by = offsets[ca, 1] - offsets[cb, 1]
    if abs(math.sqrt(ex * ex + ey * ey) - math.sqrt(bx * bx + by * by)) > cfg[15]:
        return 0  # not the coils' spacing apart: an outlier among the three
    th = math.atan2(ey, ex) - math.atan2(by, bx)
    th = (th + math.pi) % (2 * math.pi) - math.pi
    c, s = math.cos(th), math.sin(th)
    mx = 0.5 * (offsets[ca, 0] + offsets[cb, 0])
    my = 0.5 * (offsets[ca, 1] + offsets[cb, 1])
    px = 0.5 * (ax + hist[1, 2]) - (c * mx - s * my)
    py = 0.5 * (ay + hist[1, 3]) - (s * mx + c * my)
    sp, sth, sv, sw = cfg[11], cfg[12], cfg[13], cfg[14]
    # chi-square distance of the pair's pose from the filter's (x, y, theta)
    d0, d1 = px - xi[0], py - xi[1]
    d2 = (th - xi[2] + math.pi) % (2 * math.pi) - math.pi
    m00, m01, m02 = Pi[0, 0] + sp * sp, Pi[0, 1], Pi[0, 2]
    m11, m12, m22 = Pi[1, 1] + sp * sp, Pi[1, 2], Pi[2, 2] + sth * sth
    # 3 x 3 inverse by cofactors (symmetric)
    c00 = m11 * m22 - m12 * m12
    c01 = m02 * m12 - m01 * m22
    c02 = m01 * m12 - m02 * m11
    c11 = m00 * m22 - m02 * m02
    c12 = m01 * m02 - m00 * m12
    c22 = m00 * m11 - m01 * m01
    det = m00 * c00 + m01 * c01 + m02 * c02
    q = (d0 * (c00 * d0 + c01 * d1 + c02 * d2) + d1 * (c01 * d0 + c11 * d1 + c12 * d2)
         + d2 * (c02 * d0 + c12 * d1 + c22 * d2)) / det
    if q <= cfg[5]:
        return 0
    va = ((hist[2, 2] - hist[0, 2]) * c + (hist[2, 3] - hist[0, 3]) * s) / (t2 - t0)
    ry = offsets[ca, 1]  # coil a's forward speed is v - omega ry (ry: its lateral offset)
    xi[0], xi[1], xi[2], xi[3], xi[4] = px, py, th, va, 0.0
    for i in range(5):
        for j in range(5):
            Pi[i, j] = 0.0
    Pi[0, 0] = Pi[1, 1] = sp * sp
    Pi[2, 2] = sth * sth
    Pi[3, 3] = sv * sv + ry * ry * sw * sw
    Pi[3, 4] = Pi[4, 3] = ry * sw * sw
    Pi[4, 4] = sw * sw
    return 1


@jit
def process_fixes(x, P, t_robot, times, robots, coils, offsets, z, r, order, cfg, slip, imp,
                  acc, n_acc, n_rej, n_imp, consec, rate, reacq):
    """The fixes ``z`` (of coil ``coils[k]`` at body ``offsets``, covariance ``r``) in the
    given ``order``, each predicted to (at least) its robot's time and fused;
    ``cfg``: :meth:`TrackerConfig.kernel_params`, ``slip`` (n,) scales the slip noise per
    robot. ``reacq`` (n, 4, 4): per robot its last three fixes (t, coil, x, y) and (fixes
    left in its re-acquisition window, the trigger's time, restarts from a pair, 0) (see
    :func:`reacquire`). Updates the filters and counters in place; returns how many fixes
    were gated."""
    q_accel, q_alpha, q_pos, q_lateral, q_skid = cfg[0], cfg[1], cfg[2], cfg[3], cfg[4]
    gate, r_floor2, inflation, impacts = cfg[5], cfg[6], cfg[7], cfg[8] > 0
    n_window, span = int(cfg[9]), cfg[10]
    F = np.empty((5, 5))
    FP = np.empty((5, 5))
    Pt = np.empty((5, 5))
    pht = np.empty((5, 2))
    gated = 0
    for o in range(order.shape[0]):
        k = order[o]
        i = robots[k]
        tk = max(times[k], t_robot[i])
        if n_window > 0:
            for m in range(2):
                for c in range(4):
                    reacq[i, m, c] = reacq[i, m + 1, c]
            reacq[i, 2, 0], reacq[i, 2, 1] = times[k], coils[k]
            reacq[i, 2, 2], reacq[i, 2, 3] = z[k, 0], z[k, 1]
            if reacq[i, 3, 0] > 0:
                reacq[i, 3, 0] -= 1.0
                done = reacquire(x[i], P[i], t_robot[i], reacq[i], offsets, cfg, span,
                                 reacq[i, 3, 1])
                if done >= 0:
                    reacq[i, 3, 0] = 0.0
                if done == 1:
                    reacq[i, 3, 2] += 1.0
                    consec[i] = 0
                    rate[i] = 0.0
        dt = tk - t_robot[i]
        t_robot[i] = tk
        predict_filter(x[i], P[i], dt, q_accel, q_alpha, q_pos, slip[i] * q_lateral,
                       slip[i] * q_skid, x[i], P[i], F, FP)
        outcome = update_filter(x[i], P[i], offsets[coils[k], 0], offsets[coils[k], 1],
                                z[k, 0], z[k, 1], r[k], gate, r_floor2, inflation, impacts,
                                imp, pht, Pt)
        _count(i, outcome, n_acc, n_rej, n_imp, consec, rate)
        acc[k] = outcome != REJECTED
        if outcome == REJECTED:
            gated += 1
        if outcome != ACCEPTED and n_window > 0 and reacq[i, 3, 0] == 0:
            reacq[i, 3, 0] = n_window
            reacq[i, 3, 1] = times[k]
    return gated


@jit
def predict_filters(x, P, t_robot, robots, times, cfg, slip):
    """Robots ``robots`` predicted to ``times`` in place (each no earlier than its time)."""
    F = np.empty((5, 5))
    FP = np.empty((5, 5))
    for k in range(robots.shape[0]):
        i = robots[k]
        dt = max(times[k] - t_robot[i], 0.0)
        predict_filter(x[i], P[i], dt, cfg[0], cfg[1], cfg[2], slip[i] * cfg[3],
                       slip[i] * cfg[4], x[i], P[i], F, FP)
        t_robot[i] = max(t_robot[i], times[k])


@jit
def update_filters(x, P, robots, coils, offsets, z, r, cfg, imp, acc, n_acc, n_rej, n_imp,
                   consec, rate):
    """Fixes ``z`` of robots ``robots`` (distinct, already predicted to the fix times)."""
    Pt = np.empty((5, 5))
    pht = np.empty((5, 2))
    for k in range(robots.shape[0]):
        i = robots[k]
        outcome = update_filter(x[i], P[i], offsets[coils[k], 0], offsets[coils[k], 1],
                                z[k, 0], z[k, 1], r[k], cfg[5], cfg[6], cfg[7], cfg[8] > 0,
                                imp, pht, Pt)
        _count(i, outcome, n_acc, n_rej, n_imp, consec, rate)
        acc[k] = outcome != REJECTED


@jit
def estimate_filters(x, P, t_robot, t, max_coast, q_accel, q_alpha, q_pos, slip, q_lateral,
                     q_skid, xo, Po):
    """Every robot predicted to ``t`` into ``xo``, ``Po`` (at most ``max_coast`` past its
    last fix; a robot coasting longer is reported at rest); ``slip`` (n,) scales the
    sideways-slip noise ``q_lateral``, ``q_skid`` per robot."""
    F = np.empty((5, 5))
    FP = np.empty((5, 5))
    for i in range(x.shape[0]):
        gap = t - t_robot[i]
        dt = min(max(gap, 0.0), max_coast)
        predict_filter(x[i], P[i], dt, q_accel, q_alpha, q_pos, slip[i] * q_lateral,
                       slip[i] * q_skid, xo[i], Po[i], F, FP)
        if gap > max_coast:
            xo[i, 3] = 0.0
            xo[i, 4] = 0.0


@jit
def predicted_coils(x, t_robot, times, robots, coils, offsets, cfg, out):
    """The filters' predicted coil centres ``p + R(theta) d`` (N, 2) at slot ``times``
    (the ADC fit's start)."""
    xi = np.empty(5)
    Pi = np.zeros((5, 5))
    F = np.empty((5, 5))
    FP = np.empty((5, 5))
    for k in range(times.shape[0]):
        i = robots[k]
        predict_filter(x[i], Pi, max(times[k] - t_robot[i], 0.0), cfg[0], cfg[1], cfg[2],
                       0.0, 0.0, xi, Pi, F, FP)
        c, s = math.cos(xi[2]), math.sin(xi[2])
        dx, dy = offsets[coils[k], 0], offsets[coils[k], 1]
        out[k, 0] = xi[0] + c * dx - s * dy
        out[k, 1] = xi[1] + s * dx + c * dy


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


class BatchTracker:
    """The pose filters of ``n`` robots: their states, covariances, times and counters,
    advanced by the compiled kernels (a robot's fixes in time order; robots independent).
    """

    def __init__(
        self, n: int, coil_offsets: np.ndarray, config: TrackerConfig | None = None
    ):
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.n = n
        self.cfg = config or TrackerConfig()
        self.coil_offsets = np.ascontiguousarray(np.asarray(coil_offsets, float)[:, :2])
        self.x = np.zeros((n, DIM_X))
        self.P = np.broadcast_to(self.cfg.initial_covariance(), (n, DIM_X, DIM_X)).copy()
        self.t = np.zeros(n)
        self.initialized = np.zeros(n, bool)
        self.n_rejected = np.zeros(n, int)
        self.n_accepted = np.zeros(n, int)
        self.n_impacts = np.zeros(n, int)
        #: Per-robot factor on the sideways-slip noise (q_lateral, q_skid); the sensor sets 0
        #: for a robot with one working coil, whose heading is then seen only through the
        #: unicycle's no-sideways-motion constraint.
        self.slip_scale = np.ones(n)
        self.consecutive_rejects = np.zeros(n, int)
        self.reject_rate = np.zeros(n)  # exponential average over the last ~10 fixes
        #: Per robot its last three fixes (t, coil, x, y) and (fixes left in its
        #: re-acquisition window, the window's start, restarts from a coil pair, 0): one
        #: array, so the compiled calls take one argument for it (see ``reacquire_*``).
        self.reacquisition = np.zeros((n, 4, 4))
        self.reacquisition[:, :3] = np.nan
        self._orders: dict[int, tuple] = {}  # (arange(n), accept flags) by n: order_buffers
        self._kernel_cfg = self.cfg.kernel_params()
        self._impact_diag = np.diag(self.cfg.impact_covariance()).copy()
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
        self.reacquisition[i, :3] = np.nan
        self.reacquisition[i, 3, :2] = 0.0

    @property
    def n_reinitialised(self) -> np.ndarray:
        """(n,) restarts from a coil pair per robot."""
        return self.reacquisition[:, 3, 2].astype(int)

    def _counters(self) -> tuple:
        return (self.n_accepted, self.n_rejected, self.n_impacts, self.consecutive_rejects,
                self.reject_rate)

    def predict(self, i: np.ndarray, t: np.ndarray) -> None:
        """Propagate robots ``i`` (distinct) to times ``t``."""
        i = np.atleast_1d(np.asarray(i, np.intp))
        t = np.broadcast_to(np.asarray(t, float), i.shape).copy()
        if np.any(t - self.t[i] < -1e-12):
            raise ValueError("cannot predict backwards")
        self.version += 1
        predict_filters(self.x, self.P, self.t, i, t, self._kernel_cfg, self.slip_scale)

    def update(self, i: np.ndarray, coil: np.ndarray, z: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Fuse fixes ``z`` (k, 2), covariances ``r`` (k, 2, 2) of coils ``coil`` of robots ``i``
        (distinct, already predicted to the fix times).  Returns the accepted mask (k,)."""
        i = np.atleast_1d(np.asarray(i, np.intp))
        self.version += 1
        acc = np.empty(len(i), bool)
        update_filters(self.x, self.P, i, np.asarray(coil, np.intp), self.coil_offsets,
                       np.ascontiguousarray(z, float), np.ascontiguousarray(r, float),
                       self._kernel_cfg, self._impact_diag, acc, *self._counters())
        return acc

    def process(
        self, t: np.ndarray, i: np.ndarray, coil: np.ndarray, z: np.ndarray, r: np.ndarray
    ) -> np.ndarray:
        """Apply a batch of fixes (any order) at their own times; returns accepted mask.

        Each robot's fixes are applied in time order (robots are independent), each one a
        predict to its time and a gated update."""
        t = np.asarray(t, float)
        i = np.asarray(i, np.intp)
        coil = np.asarray(coil, np.intp)
        nf = len(t)
        acc = np.zeros(nf, bool)
        if nf == 0:
            return acc
        if np.min(t - self.t[i]) < -1e-12:
            raise ValueError("cannot predict backwards")
        self.version += 1
        order = np.lexsort((t, i))  # grouped by robot, in time order
        process_fixes(self.x, self.P, self.t, t, i, coil, self.coil_offsets,
                      np.ascontiguousarray(z, float), np.ascontiguousarray(r, float), order,
                      self._kernel_cfg, self.slip_scale, self._impact_diag, acc,
                      *self._counters(), self.reacquisition)
        return acc

    def process_in_order(self, t: np.ndarray, i: np.ndarray, coil: np.ndarray, z: np.ndarray,
                         r: np.ndarray) -> int:
        """:meth:`process` for fixes the caller guarantees are in time order and no earlier
        than their filters' times (a sensor's slots), with the arrays already of the right
        types: the same updates without the sorting and checks. Returns how many fixes the
        gate rejected."""
        self.version += 1
        order, acc = self.order_buffers(len(t))
        return process_fixes(self.x, self.P, self.t, t, i, coil, self.coil_offsets, z, r,
                             order, self._kernel_cfg, self.slip_scale, self._impact_diag, acc,
                             *self._counters(), self.reacquisition)

    def order_buffers(self, nf: int) -> tuple[np.ndarray, np.ndarray]:
        """The process kernel's in-order index ``arange(nf)`` and a scratch array of ``nf``
        accept flags, kept per ``nf`` (the kernel writes the flags; nobody reads them
        after the call)."""
        b = self._orders.get(nf)
        if b is None:
            b = self._orders[nf] = (np.arange(nf), np.empty(nf, bool))
        return b

    def estimate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """States (n, 5) and covariances predicted to time ``t`` without changing the filter.

        A robot last fixed more than ``max_coast_s`` before ``t`` is predicted that far and
        reported at rest (v = omega = 0).
        """
        cfg = self.cfg
        x, p = np.empty_like(self.x), np.empty_like(self.P)
        estimate_filters(self.x, self.P, self.t, float(t), cfg.max_coast_s, cfg.q_accel,
                         cfg.q_alpha, cfg.q_pos, self.slip_scale, cfg.q_lateral, cfg.q_skid,
                         x, p)
        return x, p

    def predicted_coils(self, t: np.ndarray, i: np.ndarray, coil: np.ndarray) -> np.ndarray:
        """The filters' predicted coil centres (N, 2) at times ``t`` (state only)."""
        out = np.empty((len(t), 2))
        predicted_coils(self.x, self.t, np.asarray(t, float), np.asarray(i, np.intp),
                        np.asarray(coil, np.intp), self.coil_offsets, self._kernel_cfg, out)
        return out
