"""Buried wire grid and the exact flux a magnetic dipole links with each wire loop.

Physics (DESIGN.md section 4): a coil of moment ``m`` (A m^2, vector) at ``p`` has the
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

__all__ = ["MU0", "WireGrid", "segment_flux", "segment_flux_grad", "wire_flux"]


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
    ``sigma ~ sqrt(pitch h^3)`` holds; 81 + 71 = 152 channels cover the field), depth
    10 mm (wire under the floor board), extent = playing area 1.50 x 1.30 m plus 5 cm margin
    on every side (coils of a robot pressed to a wall are still 5 cm inside the grid's
    outer wire), return 15 cm outside the grid.
    """

    pitch_m: float = 0.02
    depth_m: float = 0.010
    x_extent_m: tuple[float, float] = (-0.80, 0.80)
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

    Exact line integral of the dipole's vector potential along the segment (DESIGN eq. for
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
    coil_pos: np.ndarray, moment: np.ndarray, grid: WireGrid | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Flux (Wb) linked by every x-loop and y-loop for a dipole ``moment`` (A m^2, 3-vector).

    ``coil_pos`` (3,) or (N, 3) -> ``(flux_x, flux_y)`` of shapes (nx,), (ny,) or (N, nx),
    (N, ny).  Sum of the exact segment formula over each loop's four segments.
    """
    grid = grid or WireGrid.default()
    p = _as_points(coil_pos)
    if np.any(p[..., 2] <= -grid.depth_m):
        raise ValueError("coil must be above the wires (z > -depth_m)")
    m = np.asarray(moment, dtype=float)
    pe = p[..., None, None, :]
    me = m[..., None, None, :] if m.ndim > 1 else m
    out = []
    for loops in (grid.x_loops, grid.y_loops):
        f = segment_flux(pe, me, loops[:, :, 0], loops[:, :, 1])
        out.append(f.sum(axis=-1))
    return out[0], out[1]
