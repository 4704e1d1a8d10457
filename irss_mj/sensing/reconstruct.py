"""Coil position from one slot's wire voltages, its Cramer-Rao bound, and robot pose.

Estimator: a linear least-squares start on the wires around the
profile's zero crossing, from the infinite-wire law of a vertical coil
``V_i ((x_i - x0)^2 + h^2) = k (x_i - x0)``, rewritten linear in (x0, c2, a, c4):

    V_i x_i^2 = 2 x0 (V_i x_i) - c2 V_i + a x_i - c4,

then Gauss-Newton over (x0, y0, z0, s) against the exact loop model (finite segments,
leads and returns) on a window of wires of both families around the start.  ``z0`` (the
coil height, i.e. h) and ``s`` (a common gain: coil current, moment) are nuisances.
Noise-free signals give the true position to machine precision; with noise the estimate
reaches the Cramer-Rao bound ``Cov >= sigma^2 (G^T G)^-1``, ``G = dV/d(x0, y0, z0, s)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frontend import FrontEnd
from .wires import WireGrid

__all__ = ["LocateResult", "locate", "locate_batch", "crlb", "pose_from_coils"]


@dataclass(frozen=True)
class LocateResult:
    """Batch of coil fixes: ``xy`` (N, 2) m, ``cov`` (N, 2, 2) m^2 (local CRLB at the fix),
    ``z`` coil height (N,), ``scale`` common gain (N,), ``rms`` fit residual / sigma (N,),
    ``ok`` (N,) False where no coil was seen (dropped slot) or the fit failed."""

    xy: np.ndarray
    cov: np.ndarray
    z: np.ndarray
    scale: np.ndarray
    rms: np.ndarray
    ok: np.ndarray


def _model(p: np.ndarray, grid: WireGrid, ix: np.ndarray, iy: np.ndarray, moment: np.ndarray):
    """Unit-gain flux and its position gradient of windowed x-loops ``ix`` and y-loops ``iy``
    (N, K) for coils ``p`` (N, 3) -> flux (N, 2K), grad (N, 2K, 3)."""
    idx = np.concatenate([ix, iy + grid.nx], axis=1)
    return grid.axis_loops.flux(p, moment, idx, grad=True)


def _window(center: np.ndarray, pos: np.ndarray, k: int) -> np.ndarray:
    """Indices (N, k) of k consecutive wires around ``center``, shifted inside the grid."""
    n = len(pos)
    k = min(k, n)
    c = np.clip(np.searchsorted(pos, center), 0, n - 1)
    start = np.clip(c - k // 2, 0, n - k)
    return start[:, None] + np.arange(k)


def _ls_start(v: np.ndarray, pos: np.ndarray, mask: np.ndarray, h: float, k: int = 7):
    """Linear least-squares start for x0 of a vertical coil (N,).

    Solved in units of h and of the largest |V| for conditioning; falls back to the midpoint
    of the two extremes when the linear system is degenerate (e.g. a saturated profile).
    """
    n_slots = len(v)
    big = np.where(mask, v, -np.inf)
    small = np.where(mask, v, np.inf)
    rough = 0.5 * (pos[np.argmax(big, axis=1)] + pos[np.argmin(small, axis=1)])
    idx = _window(rough, pos, k)
    rows = np.arange(n_slots)[:, None]
    vw = v[rows, idx]
    vw = vw / np.maximum(np.abs(vw).max(axis=1, keepdims=True), 1e-300)
    xi = (pos[idx] - rough[:, None]) / h  # centred, in units of h
    w = mask[idx] / (xi**2 + 1.0) ** 2  # the equation multiplies the noise by (xi^2 + h^2)
    a = np.stack([2 * vw * xi, -vw, xi, -np.ones_like(xi)], axis=2)
    b = vw * xi**2
    ata = np.einsum("nk,nki,nkj->nij", w, a, a)
    ata += 1e-12 * np.einsum("nii->ni", ata)[:, :, None] * np.eye(4) + 1e-300 * np.eye(4)
    atb = np.einsum("nk,nki,nk->ni", w, a, b)
    with np.errstate(all="ignore"):
        try:
            u0 = np.linalg.solve(ata, atb[..., None])[:, 0, 0]
        except np.linalg.LinAlgError:
            u0 = np.full(n_slots, np.nan)
    bad = ~np.isfinite(u0) | (np.abs(u0) > 2.0)
    return np.where(bad, rough, rough + h * np.where(bad, 0.0, u0))


def locate_batch(
    sx: np.ndarray,
    sy: np.ndarray,
    grid: WireGrid | None = None,
    *,
    frontend: FrontEnd | None = None,
    mask_x: np.ndarray | None = None,
    mask_y: np.ndarray | None = None,
    window: int = 11,
    n_iter: int = 8,
    tol_m: float = 1e-6,
    min_peak_V: float | None = None,
    max_rms: float = 3.0,
    start_xy: np.ndarray | None = None,
) -> LocateResult:
    """Coil positions from many slots' calibrated signals ``sx`` (N, nx), ``sy`` (N, ny).

    ``mask_x``/``mask_y`` mark usable channels (e.g. ``Calibration.ok_x``).  ``window`` wires
    of each family around the start enter Gauss-Newton (11 wires = +-10 cm = +-3.3 h keeps
    >99 % of the Fisher information).  A slot whose largest |V| is below ``min_peak_V``
    (default 30 % of the nominal peak) saw no coil and comes back with ``ok = False``; so
    does a fit whose residual RMS exceeds ``max_rms`` sigma (a coil beyond the last wire,
    e.g. inside a goal, pulls the fit to a wrong place: RMS 4-15 there, below 1.7 for every
    good fix over 6000 noisy slots).  ``start_xy`` (N, 2), optional: where finite, the fit
    starts there (e.g. a tracker's predicted coil position) instead of at the linear start;
    a slot whose fit from there fails is fitted again from the linear start.
    """
    fe = frontend or FrontEnd()
    grid = grid or fe.grid
    sx = np.atleast_2d(np.asarray(sx, float))
    sy = np.atleast_2d(np.asarray(sy, float))
    if sx.shape[1:] != (grid.nx,) or sy.shape[1:] != (grid.ny,) or len(sx) != len(sy):
        raise ValueError(
            f"signals must have shapes (N, {grid.nx}) and (N, {grid.ny}), got {sx.shape}, "
            f"{sy.shape}"
        )
    mx = np.ones(grid.nx, bool) if mask_x is None else np.asarray(mask_x, bool)
    my = np.ones(grid.ny, bool) if mask_y is None else np.asarray(mask_y, bool)
    if mx.shape != (grid.nx,) or my.shape != (grid.ny,):
        raise ValueError("mask_x/mask_y must have shapes (nx,), (ny,)")
    n = len(sx)
    h = fe.coil_wire_height_m
    k_v = fe.gain_V_per_V * fe.omega
    moment = fe.moment_vector
    min_peak = 0.3 * fe.peak_V if min_peak_V is None else min_peak_V
    peak = np.maximum(np.abs(sx * mx).max(1), np.abs(sy * my).max(1))
    seen = peak >= min_peak

    theta = np.empty((n, 4))
    given = np.zeros(n, bool)
    if start_xy is not None:
        start_xy = np.asarray(start_xy, float).reshape(n, 2)
        given = np.all(np.isfinite(start_xy), axis=1)
        theta[given, :2] = start_xy[given]
    cold = ~given
    if cold.any():
        theta[cold, 0] = _ls_start(sx[cold], grid.x_positions, mx, h)
        theta[cold, 1] = _ls_start(sy[cold], grid.y_positions, my, h)
    theta[:, 2] = fe.coil_height_m
    theta[:, 3] = 1.0
    xlim, ylim = grid.x_extent_m, grid.y_extent_m
    rows = np.arange(n)[:, None]
    v = w = jac = None
    for it in range(n_iter + 1):
        if it <= 1:  # window around the start, re-centred once after the first step
            ix = _window(theta[:, 0], grid.x_positions, window)
            iy = _window(theta[:, 1], grid.y_positions, window)
            v = np.concatenate([sx[rows, ix], sy[rows, iy]], axis=1)
            w = np.concatenate([mx[ix], my[iy]], axis=1).astype(float)
        f, g = _model(theta[:, :3], grid, ix, iy, moment)
        s = theta[:, 3:4]
        r = v - k_v * s * f
        jac = np.concatenate([k_v * s[..., None] * g, (k_v * f)[..., None]], axis=2)
        if it == n_iter:
            break
        jtj = np.einsum("nk,nki,nkj->nij", w, jac, jac)
        jtr = np.einsum("nk,nki,nk->ni", w, jac, r)
        step = np.linalg.solve(jtj + 1e-30 * np.eye(4), jtr[..., None])[..., 0]
        step = np.where(np.isfinite(step), step, 0.0)
        # trust region on position: at most 2 cm per step, keep the coil above the wires
        big = np.linalg.norm(step[:, :2], axis=1)
        step *= np.minimum(1.0, 0.02 / np.maximum(big, 1e-300))[:, None]
        theta += step
        theta[:, 2] = np.maximum(theta[:, 2], 0.2 * fe.coil_height_m)
        if np.max(np.abs(step[seen, :2]), initial=0.0) < tol_m and it >= 1:
            f, g = _model(theta[:, :3], grid, ix, iy, moment)
            s = theta[:, 3:4]
            r = v - k_v * s * f
            jac = np.concatenate([k_v * s[..., None] * g, (k_v * f)[..., None]], axis=2)
            break
    sigma = fe.sigma_V
    jtj = np.einsum("nk,nki,nkj->nij", w, jac, jac)
    cov = sigma**2 * np.linalg.inv(jtj + 1e-30 * np.eye(4))[:, :2, :2]
    dof = np.maximum(w.sum(1) - 4, 1)
    rms = np.sqrt((w * r**2).sum(1) / dof) / sigma
    inside = (
        (theta[:, 0] > xlim[0]) & (theta[:, 0] < xlim[1])
        & (theta[:, 1] > ylim[0]) & (theta[:, 1] < ylim[1])
    )
    ok = seen & inside & np.all(np.isfinite(theta), axis=1) & (theta[:, 3] > 0.5)
    ok &= (theta[:, 3] < 2.0) & (rms < max_rms)
    retry = given & seen & ~ok
    if retry.any():  # a wrong prediction must not lock a coil out: refit from the data alone
        again = locate_batch(
            sx[retry], sy[retry], grid, frontend=fe, mask_x=mx, mask_y=my, window=window,
            n_iter=n_iter, tol_m=tol_m, min_peak_V=min_peak_V, max_rms=max_rms,
        )
        theta[retry, :4] = np.c_[again.xy, again.z, again.scale]
        cov[retry], rms[retry], ok[retry] = again.cov, again.rms, again.ok
    return LocateResult(theta[:, :2].copy(), cov, theta[:, 2].copy(), theta[:, 3].copy(), rms, ok)


def locate(
    sx: np.ndarray, sy: np.ndarray, grid: WireGrid | None = None, **kwargs
) -> tuple[float, float]:
    """Coil (x, y) in metres from one slot's calibrated signals ``sx`` (nx,), ``sy`` (ny,).

    Returns ``(nan, nan)`` when no coil was seen.  Keyword arguments as :func:`locate_batch`.
    """
    sx = np.asarray(sx, float)
    sy = np.asarray(sy, float)
    if sx.ndim != 1 or sy.ndim != 1:
        raise ValueError(f"locate takes one slot: 1-D sx, sy, got {sx.shape}, {sy.shape}")
    res = locate_batch(sx[None], sy[None], grid, **kwargs)
    if not res.ok[0]:
        return float("nan"), float("nan")
    return float(res.xy[0, 0]), float(res.xy[0, 1])


def fisher_information(coil_pos: np.ndarray, frontend: FrontEnd | None = None) -> np.ndarray:
    """Fisher information (..., 4, 4) of (x0, y0, z0, s) from every usable channel."""
    fe = frontend or FrontEnd()
    grid = fe.grid
    p = np.asarray(coil_pos, float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"coil_pos must have shape (3,) or (N, 3), got {p.shape}")
    if np.any(p[..., 2] <= 0):
        raise ValueError("coil must be above the playing surface (z > 0)")
    p2 = np.atleast_2d(p).reshape(-1, 3)
    ix = np.broadcast_to(np.arange(grid.nx), (len(p2), grid.nx))
    iy = np.broadcast_to(np.arange(grid.ny), (len(p2), grid.ny))
    f, g = _model(p2, grid, ix, iy, fe.moment_vector)
    k_v = fe.gain_V_per_V * fe.omega
    f, g = k_v * f, k_v * g  # (N, C), (N, C, 3)
    jac = np.concatenate([g, f[..., None]], axis=2)
    good = np.ones(grid.n_channels, bool)
    good[list(fe.dead_channels) + list(fe.saturated_channels)] = False
    w = good * fe.channel_gains() ** 2 / fe.sigma_V**2  # calibrated channel noise sigma / g
    info = np.einsum("c,nci,ncj->nij", w, jac, jac)
    return info.reshape(p.shape[:-1] + (4, 4))


def crlb(coil_pos: np.ndarray, frontend: FrontEnd | None = None) -> np.ndarray:
    """Cramer-Rao bound on the (x, y) covariance (m^2) of one coil fix, shape (..., 2, 2).

    ``Cov >= sigma^2 (G^T G)^-1`` with ``G = dV/d(x0, y0, z0, s)`` over every usable
    channel (exact loop model, analytic derivatives), the height and the common gain being
    nuisance parameters; sigma includes quantisation.  ``sqrt(diag)`` is the std bound.
    """
    info = fisher_information(coil_pos, frontend)
    return np.linalg.inv(info)[..., :2, :2]


def pose_from_coils(p_left: np.ndarray, p_right: np.ndarray) -> np.ndarray:
    """Robot pose (x, y, theta) from its left and right coil positions (..., 2 or 3).

    Body frame x forward, y left, left coil at +y: the left-minus-right vector is the body y
    axis ``b (-sin theta, cos theta)``, so ``theta = atan2(xR - xL, yL - yR)``; the
    position is the midpoint.
    """
    pl = np.asarray(p_left, float)
    pr = np.asarray(p_right, float)
    if pl.shape != pr.shape or pl.shape[-1] not in (2, 3):
        raise ValueError(f"p_left and p_right must share a shape (..., 2|3), got "
                         f"{pl.shape}, {pr.shape}")
    mid = 0.5 * (pl[..., :2] + pr[..., :2])
    theta = np.arctan2(pr[..., 0] - pl[..., 0], pl[..., 1] - pr[..., 1])
    return np.concatenate([mid, theta[..., None]], axis=-1)
