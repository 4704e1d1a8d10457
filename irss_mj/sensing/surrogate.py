"""Statistically equivalent fast coil fixes: truth plus Gaussian noise of the estimator's bound.

The signal-level pipeline (front end -> calibration -> :func:`locate_batch`) reaches the
Cramer-Rao bound of its wire window and is unbiased wherever a coil can go (see
docs/sensing.md).  So a fix can be drawn instead of computed:

    fix = p_true + e,   e ~ N(0, eta^2 C(p_true)),

with ``C`` the bound of the configured front end (the same 11 + 11 wire window, nuisance
height and gain, and channel mask as ``locate_batch``; dead and saturated channels
removed) tabulated once per front end on a 5 mm grid and interpolated bilinearly, and
``eta`` the measured efficiency of the estimator (RMS error / bound).  A slot gives no fix
where the ADC pipeline gives none: a dropped radio command (``drop_prob``), or a fix outside
the region where the noise-free ADC pipeline succeeds (found once per front end by probing
its edges, e.g. inside a goal beyond the last wire).
"""

from __future__ import annotations

import hashlib
import io
import logging
import os
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from .._jit import jit
from ..io import write_atomic
from .frontend import FrontEnd
from .reconstruct import _model, _window, locate_batch

__all__ = ["EFFICIENCY", "FixTable", "cache_dir", "draw_fixes", "fix_table"]

#: RMS error of the ADC pipeline's fixes over the windowed bound (measured over 20000
#: calibrated fixes across the field: 0.999 in x, 1.003 in y; over the full-grid CRLB it is
#: 1.01, the 11-wire window's information loss).  The surrogate's noise is scaled by it.
EFFICIENCY = 1.0
#: Table spacing (m): the bound ripples by +-5 % with the 20 mm wire pitch; bilinear
#: interpolation at 5 mm follows it within 0.5 %.
TABLE_STEP_M = 0.005
_WINDOW = 11
#: Bumped whenever the table's computation changes, so an old disk cache is not reused.
TABLE_VERSION = 1

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FixTable:
    """Covariance of one coil fix tabulated over the field, and where fixes exist.

    ``x`` (nx,), ``y`` (ny,) node coordinates (m); ``cov`` (nx, ny, 3): the (xx, xy, yy)
    entries of the fix covariance (m^2, efficiency included); ``region``: (x_lo, x_hi,
    y_lo, y_hi), the open box outside which the ADC pipeline gives no fix.
    """

    x: np.ndarray
    y: np.ndarray
    cov: np.ndarray
    region: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        # flat (node, 6) table: (xx, xy, yy) and the Cholesky factor (a, b, d) of each node
        c = self.cov.reshape(-1, 3)
        a = np.sqrt(c[:, 0])
        b = c[:, 1] / a
        d = np.sqrt(np.maximum(c[:, 2] - b * b, 0.0))
        object.__setattr__(self, "_flat", np.c_[c, a, b, d])
        # the draw kernel's table arguments, converted once
        object.__setattr__(self, "kernel_args", (
            float(self.x[0]), float(self.y[0]), float(self.x[1] - self.x[0]), len(self.x),
            len(self.y), self._flat, np.asarray(self.region, float)))

    def lookup(self, xy: np.ndarray) -> np.ndarray:
        """Bilinearly interpolated (xx, xy, yy) covariance entries (N, 3) at ``xy`` (N, 2)."""
        xy = np.ascontiguousarray(xy, dtype=float)
        fix, cov = np.empty((len(xy), 2)), np.empty((len(xy), 2, 2))
        draw_fixes(xy, np.zeros((len(xy), 2)), *self.kernel_args, fix, cov,
                   np.empty(len(xy), bool))
        return np.stack([cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1]], axis=1)

    def draw(self, xy: np.ndarray, rng: np.random.Generator):
        """Fixes (N, 2), covariances (N, 2, 2) and ok (N,) for true coil centres ``xy``.

        The noise is drawn with the interpolated Cholesky factors of the nodes (exactly
        Gaussian; its covariance differs from the interpolated one by far below 0.1 %)."""
        n = rng.standard_normal((len(xy), 2))
        xy = np.ascontiguousarray(xy, dtype=float)
        fix, cov = np.empty((len(xy), 2)), np.empty((len(xy), 2, 2))
        ok = np.empty(len(xy), bool)
        draw_fixes(xy, n, *self.kernel_args, fix, cov, ok)
        return fix, cov, ok


@jit
def draw_fixes(xy, noise, x0, y0, step, nx, ny, flat, region, fix, cov, ok):
    """Fixes ``fix`` (N, 2) of true coil centres ``xy`` (N, 2): the table's six entries
    (xx, xy, yy, a, b, d) interpolated bilinearly (nodes ``x0 + step i``, ``y0 + step j``),
    the covariance ``cov`` (N, 2, 2), and the standard normals ``noise`` (N, 2) through the
    Cholesky factor [[a, 0], [b, d]]; ``ok``: the fix lies inside ``region``."""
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


def _usable(fe: FrontEnd) -> tuple[np.ndarray, np.ndarray]:
    good = np.ones(fe.grid.n_channels, bool)
    good[list(fe.dead_channels) + list(fe.saturated_channels)] = False
    return good[: fe.grid.nx], good[fe.grid.nx :]


def window_covariance(xy: np.ndarray, fe: FrontEnd) -> np.ndarray:
    """Bound (N, 2, 2) on a fix from the 11 + 11 wires ``locate_batch`` fits around ``xy``
    (nuisance height and common gain, usable channels only, true channel gains)."""
    grid = fe.grid
    p = np.c_[xy, np.full(len(xy), fe.coil_height_m)]
    ix = _window(p[:, 0], grid.x_positions, _WINDOW)
    iy = _window(p[:, 1], grid.y_positions, _WINDOW)
    f, g = _model(p, grid, ix, iy, fe.moment_vector)
    k_v = fe.gain_V_per_V * fe.omega
    jac = np.concatenate([k_v * g, (k_v * f)[..., None]], axis=2)
    mx, my = _usable(fe)
    gains = fe.channel_gains()
    w = np.concatenate([mx[ix] * gains[ix] ** 2, my[iy] * gains[grid.nx + iy] ** 2], axis=1)
    info = np.einsum("nk,nki,nkj->nij", w, jac, jac) / fe.sigma_V**2
    return np.linalg.inv(info)[:, :2, :2]


def _edge(fe: FrontEnd, axis: int, sign: int) -> float:
    """Outermost coordinate along ``axis`` (0: x, 1: y) towards ``sign`` up to which the
    noise-free ADC pipeline still fixes a coil on the field's centre line (1 mm steps)."""
    grid = fe.grid
    lim = (grid.x_extent_m, grid.y_extent_m)[axis]
    end = lim[1] if sign > 0 else lim[0]
    s = end - sign * np.arange(0.0, 0.05, 0.001)  # from the grid's end inwards
    pos = np.zeros((len(s), 3))
    pos[:, axis] = s
    pos[:, 2] = fe.coil_height_m
    ideal = replace(fe, gain_error_rms=0.0, offset_rms_V=0.0, drop_prob=0.0)
    sx, sy = ideal.ideal(pos)
    mx, my = _usable(fe)
    sx = np.where(mx, sx, 0.0)
    sy = np.where(my, sy, 0.0)
    res = locate_batch(sx, sy, frontend=fe, mask_x=mx, mask_y=my)
    good = res.ok & (np.abs(res.xy[:, axis] - s) < 1e-4)
    first = int(np.argmax(good)) if good.any() else len(s) - 1
    return float(s[first] + sign * 0.0005)  # halfway to the first failing probe


def cache_dir() -> Path | None:
    """Where fix tables are kept between runs: ``$IRSS_MJ_CACHE_DIR`` (``off`` disables the
    disk cache), else ``$XDG_CACHE_HOME/irss-mj``, else ``~/.cache/irss-mj``."""
    env = os.environ.get("IRSS_MJ_CACHE_DIR")
    if env is not None:
        return None if env.strip().lower() in ("", "off", "0", "none") else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "irss-mj"


def _fingerprint(fe: FrontEnd) -> str:
    """Everything the table depends on (stored in the file and hashed into its name)."""
    return repr((TABLE_VERSION, TABLE_STEP_M, EFFICIENCY, _WINDOW, fe))


def _cache_path(fe: FrontEnd) -> Path | None:
    root = cache_dir()
    if root is None:
        return None
    digest = hashlib.sha256(_fingerprint(fe).encode()).hexdigest()[:20]
    return root / f"fix_table_{digest}.npz"


def _load(path: Path, key: str) -> FixTable | None:
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["key"]) != key:
                return None
            x, y, cov, region = z["x"], z["y"], z["cov"], z["region"]
        if cov.shape != (len(x), len(y), 3) or region.shape != (4,) or not np.isfinite(
                cov).all():
            return None
        return FixTable(x, y, cov, tuple(float(r) for r in region))
    except Exception:  # a corrupt, truncated or foreign file: recompute
        return None


@lru_cache(maxsize=16)
def fix_table(fe: FrontEnd) -> FixTable:
    """The fix table of front end ``fe`` (computed once per configuration and cached, in
    memory and on disk under :func:`cache_dir`; a damaged cache file is recomputed)."""
    key = replace(fe, drop_prob=0.0)  # radio loss does not change the table
    if key != fe:
        return fix_table(key)
    path = _cache_path(fe)
    fingerprint = _fingerprint(fe)
    if path is not None and path.exists():
        table = _load(path, fingerprint)
        if table is not None:
            return table
        log.info("fix table cache %s is unusable; recomputing it", path)
    table = _compute(fe)
    if path is not None:
        buf = io.BytesIO()
        np.savez(buf, key=np.array(fingerprint), x=table.x, y=table.y, cov=table.cov,
                 region=np.array(table.region))
        try:
            write_atomic(path, buf.getvalue())
        except OSError as e:  # a read-only home: the table still works, only uncached
            log.info("cannot cache the fix table in %s: %s", path, e)
    return table


def _compute(fe: FrontEnd) -> FixTable:
    grid = fe.grid
    (xl, xh), (yl, yh) = grid.x_extent_m, grid.y_extent_m
    x = np.arange(xl, xh + 0.5 * TABLE_STEP_M, TABLE_STEP_M)
    y = np.arange(yl, yh + 0.5 * TABLE_STEP_M, TABLE_STEP_M)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    xy = np.c_[gx.ravel(), gy.ravel()]
    cov = np.concatenate([window_covariance(xy[k : k + 8192], fe)
                          for k in range(0, len(xy), 8192)])
    cov *= EFFICIENCY**2
    ent = np.stack([cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1]], axis=1).reshape(len(x), len(y), 3)
    region = (_edge(fe, 0, -1), _edge(fe, 0, 1), _edge(fe, 1, -1), _edge(fe, 1, 1))
    return FixTable(x, y, ent, region)
