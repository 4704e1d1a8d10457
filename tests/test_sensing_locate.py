"""Coil fixes: exactness without noise, efficiency against the Cramer-Rao bound, pose."""

from dataclasses import replace

import numpy as np
import pytest

from irss_mj.sensing import (
    FrontEnd,
    WireGrid,
    crlb,
    locate,
    locate_batch,
    pose_from_coils,
    wire_signals,
)
from irss_mj.sensing.tracking import wrap_angle

FE = FrontEnd()
Z = FE.coil_height_m


def _edge_points():
    xs, ys = 0.745, 0.645  # coil centres a robot can reach against the walls
    corners = [(sx * xs, sy * ys) for sx in (-1, 1) for sy in (-1, 1)]
    edges = [(0.0, ys), (0.0, -ys), (xs, 0.0), (-xs, 0.0), (0.3, ys), (-xs, -0.2)]
    return np.array(corners + edges + [(0.0, 0.0), (0.01, -0.01)])


@pytest.fixture(scope="module")
def calibration():
    return FE.calibrate(np.random.default_rng(11))


def test_noise_free_fix_is_exact_everywhere():
    rng = np.random.default_rng(1)
    xy = np.concatenate([rng.uniform([-0.745, -0.645], [0.745, 0.645], (300, 2)), _edge_points()])
    pos = np.c_[xy, np.full(len(xy), Z)]
    sx, sy = FE.ideal(pos)
    res = locate_batch(sx, sy, frontend=FE)
    assert res.ok.all()
    assert np.abs(res.xy - xy).max() < 1e-6
    np.testing.assert_allclose(res.z, Z, atol=1e-6)
    np.testing.assert_allclose(res.scale, 1.0, atol=1e-6)


def test_noise_free_fix_with_another_height_and_gain():
    """h and the common gain are estimated, not assumed."""
    pos = np.array([[0.2, -0.3, 0.026], [-0.7, 0.6, 0.015]])
    sx, sy = wire_signals(pos, moment=0.8 * FE.coil_moment_Am2)
    res = locate_batch(sx, sy, frontend=FE)
    assert np.abs(res.xy - pos[:, :2]).max() < 1e-6
    np.testing.assert_allclose(res.z, pos[:, 2], atol=1e-6)
    np.testing.assert_allclose(res.scale, 0.8, atol=1e-6)


def test_single_locate_matches_batch():
    sx, sy = FE.ideal([0.123, -0.456, Z])
    x, y = locate(sx, sy)
    assert abs(x - 0.123) < 1e-6 and abs(y + 0.456) < 1e-6


def test_static_fixes_reach_the_cramer_rao_bound(calibration):
    """500 random positions x 4 noise draws through the full front end (gain and offset
    errors, calibration, noise, ADC): RMS error / CRLB <= 1.2, bias < 0.1 mm."""
    rng = np.random.default_rng(2)
    xy = rng.uniform([-0.74, -0.64], [0.74, 0.64], (500, 2))
    pos = np.c_[xy, np.full(len(xy), Z)]
    cov = crlb(pos, FE)
    sd = np.sqrt(np.stack([cov[:, 0, 0], cov[:, 1, 1]], axis=1))
    errs = []
    for _ in range(4):
        cx, cy = calibration.correct(*FE.measure(pos, rng))
        res = locate_batch(cx, cy, frontend=FE, mask_x=calibration.ok_x, mask_y=calibration.ok_y)
        assert res.ok.all()
        errs.append(res.xy - xy)
    err = np.array(errs)
    ratio = np.sqrt(np.mean((err / sd) ** 2))
    assert 0.8 < ratio <= 1.2  # cannot beat the bound by much either
    assert np.all(np.abs(err.mean(axis=(0, 1))) < 1e-4)
    assert np.sqrt(np.mean(err**2)) < 0.4e-3  # sub-mm: 0.26 mm expected


def test_uncalibrated_gains_are_worse(calibration):
    """The calibration step matters: raw readings (3 % gain, 10 mV offsets) fix worse."""
    rng = np.random.default_rng(3)
    xy = rng.uniform([-0.7, -0.6], [0.7, 0.6], (300, 2))
    pos = np.c_[xy, np.full(len(xy), Z)]
    sx, sy = FE.measure(pos, rng)
    raw = locate_batch(sx, sy, frontend=FE)
    cal = locate_batch(*calibration.correct(sx, sy), frontend=FE)
    rms = [np.sqrt(np.mean((r.xy - xy) ** 2)) for r in (raw, cal)]
    assert rms[0] > 1.3 * rms[1]


def test_crlb_follows_the_dense_wire_law():
    """The dense-wire law sigma_x = (2 sigma / k) sqrt(pitch h^3 / pi) (infinite wires,
    one family, h and gain known) holds within 10 %: the nuisance h and gain cost a little,
    the exact loops (leads, y-wires that also see x through their finite length) give a
    little back."""
    fe = replace(FE, gain_error_rms=0.0)
    h = fe.coil_wire_height_m
    k = fe.gain_V_per_V * fe.omega * 4e-7 * np.pi * fe.coil_moment_Am2 / (2 * np.pi)
    law = 2 * fe.sigma_V / k * np.sqrt(fe.grid.pitch_m * h**3 / np.pi)
    sd = np.sqrt(crlb(np.array([0.301, -0.2, Z]), fe)[0, 0])
    assert abs(sd / law - 1) < 0.1
    # and the bound grows like sqrt(pitch)
    coarse = replace(fe, grid=WireGrid(pitch_m=0.01))
    sd_fine = np.sqrt(crlb(np.array([0.301, -0.2, Z]), coarse)[0, 0])
    assert abs(sd / sd_fine - np.sqrt(2)) < 0.1


def test_dropped_slot_is_flagged():
    fe = replace(FE, drop_prob=0.5)
    pos = np.c_[np.zeros((200, 2)), np.full(200, Z)]
    sx, sy = fe.measure(pos, np.random.default_rng(4))
    res = locate_batch(sx, sy, frontend=fe)
    assert 0.4 < (~res.ok).mean() < 0.6
    assert np.abs(res.xy[res.ok]).max() < 5e-3


def test_dead_and_saturated_channels_are_found_and_masked():
    g = FE.grid
    dead, sat = g.x_channel(0.0), g.y_channel(0.02)  # the wires under the test points
    np.testing.assert_allclose([g.x_positions[dead], g.y_positions[sat - g.nx]], [0, 0.02],
                               atol=1e-12)
    fe = replace(FE, dead_channels=(dead,), saturated_channels=(sat,))
    cal = fe.calibrate(np.random.default_rng(5))
    assert not cal.ok_x[dead] and not cal.ok_y[sat - g.nx]
    assert cal.ok_x.sum() == g.nx - 1 and cal.ok_y.sum() == g.ny - 1
    xy = np.array([[0.0, 0.02], [0.003, 0.011], [0.4, -0.3]])
    pos = np.c_[xy, np.full(len(xy), Z)]
    rng = np.random.default_rng(6)
    errs = []
    for _ in range(50):
        cx, cy = cal.correct(*fe.measure(pos, rng))
        res = locate_batch(cx, cy, frontend=fe, mask_x=cal.ok_x, mask_y=cal.ok_y)
        errs.append(res.xy - xy)
    assert np.sqrt(np.mean(np.square(errs))) < 0.6e-3


def test_pose_from_coils_convention():
    """Left coil at body +y: heading 0 puts the left coil at larger y."""
    pose = pose_from_coils([0.0, 0.0325], [0.0, -0.0325])
    np.testing.assert_allclose(pose, [0, 0, 0], atol=1e-15)
    for th in np.linspace(-3, 3, 7):
        left = np.array([-np.sin(th), np.cos(th)]) * 0.0325 + [0.1, 0.2]
        right = -np.array([-np.sin(th), np.cos(th)]) * 0.0325 + [0.1, 0.2]
        np.testing.assert_allclose(pose_from_coils(left, right), [0.1, 0.2, th], atol=1e-12)
    with pytest.raises(ValueError):
        pose_from_coils([0, 0], [0, 0, 0])


def test_static_robot_pose_accuracy(calibration):
    """Robot at rest, both coils measured: position RMSE <= 1 mm, heading RMSE <= 1 deg."""
    rng = np.random.default_rng(7)
    n = 200
    poses = np.c_[
        rng.uniform(-0.7, 0.7, n), rng.uniform(-0.6, 0.6, n), rng.uniform(-np.pi, np.pi, n)
    ]
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    off = FE.coil_offsets
    coils = [np.c_[poses[:, 0] - s * d[1], poses[:, 1] + c * d[1], np.full(n, d[2])] for d in off]
    est = []
    for _ in range(3):
        fixes = []
        for p in coils:
            cx, cy = calibration.correct(*FE.measure(p, rng))
            fixes.append(locate_batch(cx, cy, frontend=FE).xy)
        est.append(pose_from_coils(fixes[0], fixes[1]))
    est = np.array(est)
    pos_rmse = np.sqrt(np.mean(np.sum((est[..., :2] - poses[:, :2]) ** 2, axis=-1)))
    head_rmse = np.sqrt(np.mean(wrap_angle(est[..., 2] - poses[:, 2]) ** 2))
    assert pos_rmse <= 1.0e-3
    assert np.degrees(head_rmse) <= 1.0
    # sigma_theta ~ sqrt(2) sigma_p / b: about 0.33 deg here
    assert 0.15 < np.degrees(head_rmse) < 0.6


def test_bad_locate_inputs_raise():
    with pytest.raises(ValueError, match="shape"):
        locate_batch(np.zeros((2, 10)), np.zeros((2, 71)))
    with pytest.raises(ValueError):
        locate(np.zeros((1, FE.grid.nx)), np.zeros((1, 71)))
    with pytest.raises(ValueError, match="mask"):
        locate_batch(np.zeros((1, FE.grid.nx)), np.zeros((1, 71)), mask_x=np.ones(3, bool))
    with pytest.raises(ValueError, match="above"):
        crlb(np.array([0.0, 0.0, -0.01]))


def test_no_signal_gives_nan():
    x, y = locate(np.zeros(FE.grid.nx), np.zeros(71))
    assert np.isnan(x) and np.isnan(y)
