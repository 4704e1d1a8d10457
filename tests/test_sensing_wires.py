"""Physics of the buried wire loops: exact flux vs numerical integration and closed forms."""

import numpy as np
import pytest
from scipy.integrate import quad

from irss_mj.sensing import MU0, FrontEnd, WireGrid, wire_flux, wire_signals
from irss_mj.sensing.wires import K_DIPOLE, segment_flux

GRID = WireGrid.default()


def _quad_loop_flux(loop: np.ndarray, p: np.ndarray, m: np.ndarray) -> float:
    """Flux = loop integral of A = mu0/4pi m x r / r^3, each segment by adaptive quadrature."""
    total = 0.0
    for a, b in loop:
        ab = b - a

        def integrand(s, a=a, ab=ab):
            r = a + s * ab - p
            return K_DIPOLE * np.dot(np.cross(m, r), ab) / np.linalg.norm(r) ** 3

        total += quad(integrand, 0.0, 1.0, epsabs=0.0, epsrel=1e-12, limit=400)[0]
    return total


@pytest.mark.parametrize("method", ["axis", "segments"])
def test_flux_matches_numerical_vector_potential_integral(method):
    rng = np.random.default_rng(0)
    wires = [0, 17, 40, 41, 63, 80]
    for _ in range(4):
        p = np.r_[rng.uniform(-0.74, 0.74), rng.uniform(-0.64, 0.64), rng.uniform(0.005, 0.06)]
        m = rng.normal(size=3) * 0.005  # any axis, not only vertical
        fx, fy = wire_flux(p, m, GRID, method=method)
        for i in wires:
            ref = _quad_loop_flux(GRID.x_loops[i], p, m)
            assert abs(fx[i] - ref) <= 1e-6 * abs(ref) + 1e-22
        for j in [0, 20, 35, 36, 70]:
            ref = _quad_loop_flux(GRID.y_loops[j], p, m)
            assert abs(fy[j] - ref) <= 1e-6 * abs(ref) + 1e-22


def test_flux_matches_surface_integral_of_b():
    """Independent check: integrate B_z of the dipole over a small loop's area (Stokes)."""
    a, b = np.array([0.0, 0.0, -0.01]), np.array([0.0, 0.05, -0.01])
    c, d = np.array([0.04, 0.05, -0.01]), np.array([0.04, 0.0, -0.01])
    loop = np.array([[a, b], [b, c], [c, d], [d, a]])
    p = np.array([0.013, 0.021, 0.02])
    m = np.array([0.0, 0.0, 0.005])
    line = segment_flux(p, m, loop[:, 0], loop[:, 1]).sum()
    # loop a->b->c->d runs clockwise seen from +z: its normal is -z
    n = 400
    xs = (np.arange(n) + 0.5) / n * 0.04
    ys = (np.arange(n) + 0.5) / n * 0.05
    gx, gy = np.meshgrid(xs, ys)
    r = np.stack([gx - p[0], gy - p[1], np.full_like(gx, -0.01 - p[2])], -1)
    rn = np.linalg.norm(r, axis=-1)
    bz = K_DIPOLE * (3 * r[..., 2] * (r @ m) / rn**5 - m[2] / rn**3)
    surface = -bz.sum() * (0.04 / n) * (0.05 / n)
    assert abs(line - surface) < 1e-5 * abs(surface)


def test_centre_profile_matches_infinite_wire_within_finite_length():
    """In-field run vs Lambda = mu0 m/2pi [n_z u + n_x h]/(u^2 + h^2), u = x_i - x0.

    The run is finite (ends 0.7 m away), so each end loses at most d^2/(2 L^2) of the
    infinite-wire flux: with d <= 0.1 m that bound (1 %) is the tolerance, and the
    difference must be non-zero (the run is not infinite).
    """
    fe = FrontEnd()
    h = fe.coil_wire_height_m
    for n in ([0.0, 0.0, 1.0], [0.6, 0.0, 0.8]):
        m = fe.coil_moment_Am2 * np.array(n)
        p = np.array([0.013, 0.02, fe.coil_height_m])
        near = np.abs(GRID.x_positions - p[0]) < 0.1
        loops = GRID.x_loops[near]
        run = segment_flux(p, m, loops[:, 0, 0], loops[:, 0, 1])
        u = GRID.x_positions[near] - p[0]
        inf = MU0 * fe.coil_moment_Am2 / (2 * np.pi) * (n[2] * u + n[0] * h) / (u**2 + h**2)
        d2 = u**2 + h**2
        lmin = 0.70 - abs(p[1])
        bound = np.abs(inf) * d2 / (2 * lmin**2) + 1e-20
        assert np.all(np.abs(run - inf) <= bound)
        assert np.max(np.abs(run - inf)) > 0


def test_loop_return_and_leads_explain_the_rest():
    """Whole loop vs infinite wire: the difference is the return (an infinite wire 0.95 m off,
    in the opposite direction) plus the leads 0.7 m off, each bounded by 2 K m / distance."""
    fe = FrontEnd()
    m = fe.moment_vector
    p = np.array([0.013, 0.0, fe.coil_height_m])
    h = fe.coil_wire_height_m
    fx, _ = wire_flux(p, m, GRID)
    near = np.abs(GRID.x_positions - p[0]) < 0.1
    u = GRID.x_positions[near] - p[0]
    k = MU0 * fe.coil_moment_Am2 / (2 * np.pi)
    inf = k * u / (u**2 + h**2)
    x_r = np.where(GRID.x_positions[near] >= 0, 0.95, -0.95)
    ret = -k * (x_r - p[0]) / ((x_r - p[0]) ** 2 + h**2)
    leads_bound = 2 * (2 * K_DIPOLE * fe.coil_moment_Am2 / 0.70)
    rest = fx[near] - inf - ret
    assert np.all(np.abs(rest) < leads_bound)
    # without the return the bound fails: the return path matters at the 5 % level
    assert np.any(np.abs(fx[near] - inf) > 0.5 * leads_bound)


def test_vertical_coil_profile_shape():
    """Odd profile with extremes +-G omega mu0 m / (4 pi h) at u = +-h."""
    fe = FrontEnd()
    fine = WireGrid(pitch_m=0.001)
    x0 = 0.3
    sx, _ = wire_signals([x0, 0.0, fe.coil_height_m], grid=fine)
    xi = fine.x_positions
    assert abs(xi[np.argmax(sx)] - x0 - fe.coil_wire_height_m) <= 0.002
    assert abs(xi[np.argmin(sx)] - x0 + fe.coil_wire_height_m) <= 0.002
    # the return path and leads add a nearly uniform offset (~ -12 % of the peak) that cancels
    # in the peak-to-peak swing
    assert abs(0.5 * (sx.max() - sx.min()) / fe.peak_V - 1) < 0.01
    assert abs(sx.max() / fe.peak_V - 1) > 0.05
    # at the centre, wires on either side return on opposite sides of the field: the swing
    # shrinks by ~10 % (the exact model knows it; the infinite-wire law does not)
    sx0, _ = wire_signals([0.0, 0.0, fe.coil_height_m], grid=fine)
    assert 0.85 < 0.5 * (sx0.max() - sx0.min()) / fe.peak_V < 0.95


def test_default_grid_is_sorted_and_covers_the_field():
    g = WireGrid.default()
    # along x the goals too: a robot inside a goal mouth reaches |x| = 0.90 - 0.0375 m
    for pos, lim in ((g.x_positions, 0.90), (g.y_positions, 0.65)):
        assert np.all(np.diff(pos) > 0)
        np.testing.assert_allclose(np.diff(pos), g.pitch_m)
        assert pos[0] < -lim and pos[-1] > lim
    assert (g.nx, g.ny) == (97, 71)


def test_loops_are_closed_rectangles():
    for loops in (GRID.x_loops, GRID.y_loops):
        np.testing.assert_allclose(loops[:, :, 1], np.roll(loops[:, :, 0], -1, axis=1))
        assert np.all(loops[..., 2] == -GRID.depth_m)
    # x-wire runs go +y, y-wire runs go -x
    assert np.all(GRID.x_loops[:, 0, 1, 1] > GRID.x_loops[:, 0, 0, 1])
    assert np.all(GRID.y_loops[:, 0, 1, 0] < GRID.y_loops[:, 0, 0, 0])


def test_batch_equals_single():
    pts = np.array([[0.1, 0.2, 0.02], [-0.5, 0.6, 0.03]])
    bx, by = wire_signals(pts)
    for k, p in enumerate(pts):
        sx, sy = wire_signals(p)
        np.testing.assert_array_equal(bx[k], sx)
        np.testing.assert_array_equal(by[k], sy)


@pytest.mark.parametrize(
    "kwargs", [dict(pitch_m=-0.01), dict(pitch_m=0.0), dict(depth_m=-0.001),
               dict(x_extent_m=(0.5, -0.5)), dict(return_offset_m=0.0)]
)
def test_bad_grid_raises(kwargs):
    with pytest.raises(ValueError):
        WireGrid(**kwargs)


def test_bad_coil_inputs_raise():
    with pytest.raises(ValueError, match="above the playing surface"):
        wire_signals([0.0, 0.0, -0.005])
    with pytest.raises(ValueError, match="above the playing surface"):
        wire_signals([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="shape"):
        wire_signals([0.0, 0.0])
    with pytest.raises(ValueError, match="coil_axis"):
        wire_signals([0.0, 0.0, 0.02], coil_axis=(0, 0, 0))
    with pytest.raises(ValueError):
        FrontEnd(slot_s=-1e-3)
    with pytest.raises(ValueError):
        FrontEnd(dead_channels=(500,))
