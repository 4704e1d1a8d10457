"""Buried wire grid and the exact flux a magnetic dipole links with each wire loop.

Physics: a coil of moment ``m`` (A m^2, vector) at ``p`` has the
vector potential ``A(r) = mu0/(4 pi) m x (r - p) / |r - p|^3``.  The flux linked by a closed
loop is ``Lambda = loop-integral A . dl``; for one straight segment this integral is exact:

    Lambda_seg = mu0/(4 pi) [(m x r_perp) . t / d^2] [s2/sqrt(d^2+s2^2) - s1/sqrt(d^2+s1^2)]

with ``r_perp`` from the dipole to the foot of its perpendicular on the segment's line,
``d = |r_perp|``, ``t`` the unit direction and ``s1, s2`` the ends measured from the foot.
A loop's flux is the sum over its segments; the sign follows the loop's circulation.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

MU0 = 4e-7 * np.pi  # vacuum permeability, T m / A (the classical value; 1e-10 off CODATA 2018)
K_DIPOLE = MU0 / (4.0 * np.pi)  # mu0 / (4 pi), T m / A

__all__ = ["MU0", "AxisLoops", "WireGrid", "segment_flux", "segment_flux_grad", "wire_flux"]


@dataclass(frozen=True)
class WireGrid:
    """Two families of buried wire loops under the field (field frame, metres).

    * x-wires run along y at ``x = x_i`` and measure a coil's x; y-wires run along x at
      ``y = y_j`` and measure y.
    * Every wire is one closed rectangular loop in the plane ``z = -depth_m``.  An x-wire's
      in-field run goes in +y at ``x_i`` from ``y_extent_m[0]`` to ``y_extent_m[1]``; at the
      far end it turns along x, under the border, to a return conductor that runs back in
      -y at ``x_r = x_extent_m[1] + return_offset_m`` (wires with ``x_i >= 0``) or
      ``x_extent_m[0] - return_offset_m`` (``x_i < 0``), and closes along x at the near end.
      So every loop lies on the side of its wire nearer the border, the leads stay under the
      border strip, and the return lies ``return_offset_m`` outside the grid.
    * y-wires are the same with x and y exchanged; their in-field run goes in -x so that a
      vertical coil gives the same profile shape in both families:
      ``V_j ~ (y_j - y0) / ((y_j - y0)^2 + h^2)``.

    Defaults: pitch 20 mm (below the 30 mm coil-wire height, so at least three wires sit
    inside the +-h peak of the profile and the dense-wire CRLB law
    ``sigma ~ sqrt(pitch h^3)`` holds; 97 + 71 = 168 channels cover the field), depth
    10 mm (wire under the floor board), extent: along x the playing area and both goals
    (15 cm deep, to |x| = 0.90 m) plus 6 cm, so a robot inside a goal mouth is still fixed
    (with the grid ending at the field's 0.80 m its filter coasted there without fixes and
    ran off by half a metre in learning-team play); along y the playing area 1.30 m plus
    5 cm on each side (coils of a robot pressed to a wall are still 5 cm inside the grid's
    outer wire); return 15 cm outside the grid.
    """

    pitch_m: float = 0.02
    depth_m: float = 0.010
    x_extent_m: tuple[float, float] = (-0.96, 0.96)
    y_extent_m: tuple[float, float] = (-0.70, 0.70)
    return_offset_m: float = 0.15

    def __post_init__(self) -> None:
        if not np.isfinite(self.pitch_m) or self.pitch_m <= 0:
            raise ValueError(f"pitch_m must be > 0, got {self.pitch_m}")
        if not np.isfinite(self.depth_m) or self.depth_m < 0:
            raise ValueError(f"depth_m must be >= 0 (wires below the surface), got {self.depth_m}")
        if not self.return_offset_m > 0:
            raise ValueError(f"return_offset_m must be > 0, got {self.return_offset_m}")
        for name in ("x_extent_m", "y_extent_m"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"{name} must be (low, high) with low < high, got {(lo, hi)}")
            if (hi - lo) < 3 * self.pitch_m:
                raise ValueError(f"{name} spans fewer than 4 wires at pitch {self.pitch_m}")

    @classmethod
    def default(cls) -> WireGrid:
        """The project's default grid (20 mm pitch, 10 mm deep, field + 5 cm margin)."""
        return cls()

    @staticmethod
    def _positions(lo: float, hi: float, pitch: float) -> np.ndarray:
        n = int(np.floor((hi - lo) / pitch + 1e-9)) + 1
        start = lo + 0.5 * ((hi - lo) - (n - 1) * pitch)  # centre the comb in the extent
        return start + pitch * np.arange(n)

    @cached_property
    def x_positions(self) -> np.ndarray:
        """Sorted x of the x-wires (m), shape (nx,)."""
        return self._positions(*self.x_extent_m, self.pitch_m)

    @cached_property
    def y_positions(self) -> np.ndarray:
        """Sorted y of the y-wires (m), shape (ny,)."""
        return self._positions(*self.y_extent_m, self.pitch_m)

    @property
    def nx(self) -> int:
        return len(self.x_positions)

    def x_channel(self, x: float) -> int:
        """Front-end channel index of the x-wire nearest to ``x`` (m)."""
        return int(np.argmin(np.abs(self.x_positions - x)))

    def y_channel(self, y: float) -> int:
        """Front-end channel index of the y-wire nearest to ``y`` (m) (after the x-wires)."""
        return self.nx + int(np.argmin(np.abs(self.y_positions - y)))

    @property
    def ny(self) -> int:
        return len(self.y_positions)

    @property
    def n_channels(self) -> int:
        """Total ADC channels: x-wires first, then y-wires."""
        return self.nx + self.ny

    def _loops(self, family: str) -> np.ndarray:
        z = -self.depth_m
        if family == "x":
            (a_lo, a_hi), (b_lo, b_hi), pos = self.x_extent_m, self.y_extent_m, self.x_positions
        elif family == "y":
            (a_lo, a_hi), (b_lo, b_hi), pos = self.y_extent_m, self.x_extent_m, self.y_positions
        else:
            raise ValueError(f"family must be 'x' or 'y', got {family!r}")
        ret = np.where(pos >= 0, a_hi + self.return_offset_m, a_lo - self.return_offset_m)
        n = len(pos)
        # corners in (across, along) coordinates: run from along=lo to along=hi at `pos`
        start, end = (b_lo, b_hi) if family == "x" else (b_hi, b_lo)
        corners = np.empty((n, 4, 2))
        corners[:, 0] = np.stack([pos, np.full(n, start)], axis=1)
        corners[:, 1] = np.stack([pos, np.full(n, end)], axis=1)
        corners[:, 2] = np.stack([ret, np.full(n, end)], axis=1)
        corners[:, 3] = np.stack([ret, np.full(n, start)], axis=1)
        if family == "y":
            corners = corners[..., ::-1]  # (y, x) -> (x, y)
        pts = np.concatenate([corners, np.full((n, 4, 1), z)], axis=2)
        return np.stack([pts, np.roll(pts, -1, axis=1)], axis=2)  # (n, 4, 2, 3)

    @cached_property
    def x_loops(self) -> np.ndarray:
        """Segments of every x-wire loop, shape (nx, 4, 2, 3): [wire, segment, start/end, xyz].

        Segment 0 is the in-field run (+y), 1 the far lead, 2 the return (-y), 3 the near lead.
        """
        return self._loops("x")

    @cached_property
    def y_loops(self) -> np.ndarray:
        """Segments of every y-wire loop, shape (ny, 4, 2, 3); segment 0 is the run (-x)."""
        return self._loops("y")

    @cached_property
    def axis_loops(self) -> AxisLoops:
        """Fast closed-form evaluator of every loop, channels x-wires first then y-wires."""
        return AxisLoops(np.concatenate([self.x_loops, self.y_loops]))

    def loop_segments(self, family: str) -> np.ndarray:
        """Segments (start, end, 3-D points) of each loop of ``family`` ('x' or 'y')."""
        if family not in ("x", "y"):
            raise ValueError(f"family must be 'x' or 'y', got {family!r}")
        return self.x_loops if family == "x" else self.y_loops


def _as_points(coil_pos: np.ndarray) -> np.ndarray:
    p = np.asarray(coil_pos, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"coil position must have shape (3,) or (N, 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("coil position must be finite")
    return p


def _segment_terms(p: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Shared geometry of the segment formula; p broadcasts against a and b (..., 3)."""
    ab = b - a
    length = np.linalg.norm(ab, axis=-1)
    t = ab / length[..., None]
    u = a - p  # dipole -> segment start
    s1 = np.einsum("...k,...k->...", u, t)
    s2 = s1 + length
    r_perp = u - s1[..., None] * t  # dipole -> foot of the perpendicular
    d2 = np.einsum("...k,...k->...", r_perp, r_perp)
    ru = np.sqrt(d2 + s1 * s1)
    rv = np.sqrt(d2 + s2 * s2)
    q = s2 / rv - s1 / ru
    return t, u, s1, s2, r_perp, d2, ru, rv, q


def segment_flux(p: np.ndarray, m: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Flux (Wb) that a dipole of moment ``m`` at ``p`` links through segment a->b.

    Exact line integral of the dipole's vector potential along the segment (the closed form
    ``Lambda_seg``).  All arguments broadcast over leading axes; the last axis is xyz.
    """
    t, u, _, _, r_perp, d2, _, _, q = _segment_terms(p, a, b)
    c = np.einsum("...k,...k->...", np.cross(m, r_perp), t)  # (m x r_perp) . t
    return K_DIPOLE * c * q / d2


def segment_flux_grad(p: np.ndarray, m: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Flux through segment a->b and its gradient with respect to the dipole position p.

    Returns ``(flux, dflux_dp)`` with shapes ``(...)`` and ``(..., 3)``.  Derivation:
    ``c = (m x r_perp).t`` has ``dc/dp = m x t``; ``d(d^2)/dp = -2 r_perp``;
    ``d(s/|r|)/dp = -t/|r| + s r/|r|^3`` at each end.
    """
    t, u, s1, s2, r_perp, d2, ru, rv, q = _segment_terms(p, a, b)
    m = np.broadcast_to(m, np.broadcast_shapes(np.shape(m), u.shape))
    c = np.einsum("...k,...k->...", np.cross(m, r_perp), t)
    v = u + (s2 - s1)[..., None] * t  # dipole -> segment end
    dq = (
        t * (1.0 / ru - 1.0 / rv)[..., None]
        + v * (s2 / rv**3)[..., None]
        - u * (s1 / ru**3)[..., None]
    )
    dc = np.cross(m, t)
    inv_d2 = 1.0 / d2
    flux = K_DIPOLE * c * q * inv_d2
    grad = K_DIPOLE * (
        dc * (q * inv_d2)[..., None]
        + dq * (c * inv_d2)[..., None]
        + r_perp * (2.0 * c * q * inv_d2 * inv_d2)[..., None]
    )
    return flux, grad


def wire_flux(
    coil_pos: np.ndarray,
    moment: np.ndarray,
    grid: WireGrid | None = None,
    method: str = "axis",
) -> tuple[np.ndarray, np.ndarray]:
    """Flux (Wb) linked by every x-loop and y-loop for a dipole ``moment`` (A m^2, 3-vector).

    ``coil_pos`` (3,) or (N, 3) -> ``(flux_x, flux_y)`` of shapes (nx,), (ny,) or (N, nx),
    (N, ny).  Sum of the exact segment formula over each loop's four segments;
    ``method="axis"`` uses its closed form for axis-aligned segments (:class:`AxisLoops`,
    ~5x faster), ``"segments"`` the general vector form (:func:`segment_flux`).
    """
    grid = grid or WireGrid.default()
    p = _as_points(coil_pos)
    if np.any(p[..., 2] <= -grid.depth_m):
        raise ValueError("coil must be above the wires (z > -depth_m)")
    m = np.asarray(moment, dtype=float)
    if method == "axis":
        if m.shape != (3,):
            raise ValueError("method='axis' takes one moment vector (3,)")
        f = grid.axis_loops.flux(np.atleast_2d(p), m)[0]
        fx, fy = f[:, : grid.nx], f[:, grid.nx :]
        return (fx[0], fy[0]) if p.ndim == 1 else (fx, fy)
    if method != "segments":
        raise ValueError(f"method must be 'axis' or 'segments', got {method!r}")
    pe = p[..., None, None, :]
    me = m[..., None, None, :] if m.ndim > 1 else m
    out = []
    for loops in (grid.x_loops, grid.y_loops):
        f = segment_flux(pe, me, loops[:, :, 0], loops[:, :, 1])
        out.append(f.sum(axis=-1))
    return out[0], out[1]


class AxisLoops:
    """Fast evaluator of the loop flux for loops made of axis-aligned horizontal segments.

    For a segment along y at x = X (depth Z) from y = A to y = B, the exact formula reduces to
    ``K (m_z a - m_x b) / d^2 [g(B) - g(A)]`` with ``a = X - x0``, ``b = Z - z0``,
    ``d^2 = a^2 + b^2`` and ``g(Y) = (Y - y0) / sqrt(d^2 + (Y - y0)^2)`` (the direction sign
    cancels); segments along x are the same with x and y exchanged and ``(m_y b - m_z a)``.
    All segments of all loops are evaluated in one array expression.
    """

    def __init__(self, loops: np.ndarray):
        loops = np.asarray(loops, float)  # (n, S, 2, 3)
        d = loops[:, :, 1] - loops[:, :, 0]
        along_y = np.abs(d[..., 0]) < 1e-15
        along_x = np.abs(d[..., 1]) < 1e-15
        flat = np.abs(d[..., 2]) < 1e-15
        if not (np.all(along_x ^ along_y) and np.all(flat)):
            raise ValueError("AxisLoops needs loops of flat x- or y-directed segments")
        self.z = loops[..., 2]  # (n, S, 2)
        if np.ptp(self.z) > 1e-15:
            raise ValueError("AxisLoops needs all segments at one depth")
        self.z = float(loops[0, 0, 0, 2])
        self.xdir = along_x  # (n, S): segment runs along x, so its perpendicular axis is y
        start, end = loops[:, :, 0], loops[:, :, 1]
        self.perp = np.where(along_x, start[..., 1], start[..., 0])
        self.e0 = np.where(along_x, start[..., 0], start[..., 1])
        self.e1 = np.where(along_x, end[..., 0], end[..., 1])

    def flux(self, p: np.ndarray, m: np.ndarray, idx: np.ndarray | None = None, grad=False):
        """Flux (Wb) of loops ``idx`` (N, K) (all loops if None) for coils ``p`` (N, 3) and one
        moment ``m`` (3,).  With ``grad`` also its gradient (N, K, 3) w.r.t. the coil position.
        """
        if idx is None:
            xd, perp, e0, e1 = (a[None] for a in (self.xdir, self.perp, self.e0, self.e1))
        else:
            xd, perp, e0, e1 = self.xdir[idx], self.perp[idx], self.e0[idx], self.e1[idx]
        x0 = p[:, 0, None, None]
        y0 = p[:, 1, None, None]
        b = self.z - p[:, 2, None, None]
        mx, my, mz = m
        # y-directed: c = m_z a - m_x b;  x-directed: c = m_y b - m_z a
        alpha = np.where(xd, -mz, mz)
        beta = np.where(xd, -my, mx)
        p_perp = np.where(xd, y0, x0)
        p_along = np.where(xd, x0, y0)
        a = perp - p_perp
        d2 = a * a + b * b
        u0 = e0 - p_along
        u1 = e1 - p_along
        r0 = np.sqrt(d2 + u0 * u0)
        r1 = np.sqrt(d2 + u1 * u1)
        dg = u1 / r1 - u0 / r0
        c = alpha * a - beta * b
        inv = 1.0 / d2
        cq = c * inv
        f = K_DIPOLE * (cq * dg).sum(-1)
        if not grad:
            return f, None
        r03, r13 = r0 * r0 * r0, r1 * r1 * r1
        dg_de = d2 * (1.0 / r13 - 1.0 / r03)  # d(dg)/d(shift of both ends)
        dg_dd2 = -0.5 * (u1 / r13 - u0 / r03)
        common = -2.0 * (cq * dg_dd2 - cq * dg * inv)  # d f / d(d2) times -2
        df_dperp = -alpha * dg * inv + common * a
        df_dalong = -cq * dg_de
        df_dz = beta * dg * inv + common * b
        gx = np.where(xd, df_dalong, df_dperp).sum(-1)
        gy = np.where(xd, df_dperp, df_dalong).sum(-1)
        return f, K_DIPOLE * np.stack([gx, gy, df_dz.sum(-1)], axis=-1)
