"""The surrogate fix model against the signal-level (ADC) pipeline it stands in for."""

from dataclasses import replace

import numpy as np
import pytest

from irss_mj.sensing import FrontEnd, MagneticPoseSensor
from irss_mj.sensing.surrogate import fix_table, window_covariance

FE = FrontEnd()
Z = FE.coil_height_m


def _fixes(fe, xy, n_draws, seed):
    """(fix_model -> (errors (n_draws, P, 2), ok (n_draws, P))) at positions ``xy``."""
    pos = np.c_[xy, np.full(len(xy), Z)]
    out = {}
    for model in ("adc", "surrogate"):
        s = MagneticPoseSensor(fe, seed=seed, fix_model=model)
        res = s.measure_fixes(np.tile(pos, (n_draws, 1)))
        out[model] = (res.xy.reshape(n_draws, len(xy), 2) - xy, res.ok.reshape(n_draws, -1))
    return out


@pytest.fixture(scope="module")
def field_fixes():
    rng = np.random.default_rng(21)
    xy = np.r_[rng.uniform([-0.74, -0.64], [0.74, 0.64], (14, 2)),
               [[0.745, 0.645], [-0.745, 0.0], [0.0, -0.645], [0.0, 0.0], [0.011, 0.007],
                [0.3, 0.3]]]
    return xy, _fixes(FE, xy, 400, seed=2)


def test_surrogate_rms_matches_adc_at_every_position(field_fixes):
    """Per position (20 places incl. walls and corners, 400 draws each), the RMS error in
    units of the windowed bound (both axes pooled; its std error is 2.5 %): the models agree
    within 12 % everywhere (6.6 % worst, measured) and within 3 % over the field, and the
    ADC pipeline sits at the bound."""
    xy, fx = field_fixes
    sd = np.sqrt(np.diagonal(window_covariance(xy, FE), axis1=1, axis2=2))[None]  # (1, P, 2)
    rms = {m: np.sqrt(np.mean((e / sd) ** 2, axis=(0, 2))) for m, (e, ok) in fx.items()}
    for m, (_e, ok) in fx.items():
        assert ok.all(), m
    ratio = rms["surrogate"] / rms["adc"]
    assert np.all(np.abs(ratio - 1) < 0.12), ratio
    assert abs(np.sqrt(np.mean(ratio**2)) - 1) < 0.03
    assert np.all(np.abs(rms["adc"] - 1) < 0.12), rms["adc"]
    assert abs(np.sqrt(np.mean(rms["adc"] ** 2)) - 1) < 0.03


def test_both_models_are_unbiased(field_fixes):
    xy, fx = field_fixes
    sd = np.sqrt(np.diagonal(window_covariance(xy, FE), axis1=1, axis2=2))
    for m, (e, _ok) in fx.items():
        z = e.mean(axis=0) / (sd / np.sqrt(e.shape[0]))  # per-position mean in its std err
        assert np.all(np.abs(z) < 4.5), (m, np.abs(z).max())
        assert np.abs(e.mean(axis=(0, 1))).max() < 2e-5, m  # pooled bias below 20 um


def test_reported_covariance_is_the_error_covariance():
    """The R handed to the EKF: fixes' squared Mahalanobis error averages 2 (2 dof)."""
    rng = np.random.default_rng(4)
    xy = rng.uniform([-0.74, -0.64], [0.74, 0.64], (3000, 2))
    s = MagneticPoseSensor(FE, seed=5)
    res = s.measure_fixes(np.c_[xy, np.full(len(xy), Z)])
    e = res.xy - xy
    d2 = np.einsum("ni,nij,nj->n", e, np.linalg.inv(res.cov), e)
    assert abs(d2.mean() - 2) < 0.1
    # and the table follows the exact bound between its nodes
    exact = window_covariance(xy, FE)
    np.testing.assert_allclose(res.cov, exact, rtol=0.02, atol=2e-9)  # diagonal ~7e-8


def test_goal_mouths_are_fixed_and_the_no_fix_region_matches_adc():
    """Inside a goal (to |x| = 0.90 m) every slot is fixed in both models; a coil beyond the
    grid's last wire (0.96 m) gets no fix in either; up to ~1.5 cm inside it both fix
    every slot."""
    x = np.array([0.70, 0.75, 0.80, 0.85, 0.88, 0.90])
    xy = np.c_[np.r_[x, -x], np.tile([0.0, 0.15, -0.19], 4)]
    fx = _fixes(FE, xy, 60, seed=3)
    rate = {m: ok.mean(axis=0) for m, (_e, ok) in fx.items()}
    assert np.all(rate["adc"] == 1) and np.all(rate["surrogate"] == 1)
    lo, hi = fix_table(FE).region[:2]
    assert 0.90 < hi < FE.grid.x_extent_m[1] and FE.grid.x_extent_m[0] < lo < -0.90
    x = np.array([0.90, 0.93, 0.94, 0.95, 0.96, 0.98])
    xy = np.c_[np.r_[x, -x], np.tile([0.0, 0.15, -0.19], 4)]
    fx = _fixes(FE, xy, 60, seed=4)
    rate = {m: ok.mean(axis=0) for m, (_e, ok) in fx.items()}
    np.testing.assert_array_equal(rate["adc"], rate["surrogate"])
    assert np.all(rate["adc"][np.abs(xy[:, 0]) >= 0.96] == 0)
    assert np.all(rate["adc"][np.abs(xy[:, 0]) <= 0.94] == 1)


def test_drops_and_a_dead_channel_match_adc():
    """20 % radio loss and a dead x-wire under the coil: same loss rate and the same
    (larger) error there in both models."""
    fe = replace(FE, drop_prob=0.2, dead_channels=(FE.grid.x_channel(0.0),))
    xy = np.array([[0.0, 0.02], [0.003, 0.011], [0.4, -0.3]])
    fx = _fixes(fe, xy, 800, seed=6)
    rates = {m: ok.mean() for m, (_e, ok) in fx.items()}
    assert abs(rates["adc"] - 0.8) < 0.03 and abs(rates["surrogate"] - 0.8) < 0.03
    rms = {m: np.sqrt(np.mean(e[ok] ** 2, axis=0)) for m, (e, ok) in fx.items()}
    ratio = rms["surrogate"] / rms["adc"]
    assert np.all(np.abs(ratio - 1) < 0.1), ratio
    healthy = np.sqrt(np.diagonal(window_covariance(xy[:1], FE), axis1=1, axis2=2))[0]
    dead = np.sqrt(np.diagonal(window_covariance(xy[:1], fe), axis1=1, axis2=2))[0]
    assert dead[0] > 1.05 * healthy[0]  # the table knows the wire is gone


def test_surrogate_is_reproducible_and_the_default():
    pos = np.c_[np.zeros((5, 2)), np.full(5, Z)]
    a = MagneticPoseSensor(FE, seed=9).measure_fixes(pos).xy
    b = MagneticPoseSensor(FE, seed=9, fix_model="surrogate").measure_fixes(pos).xy
    np.testing.assert_array_equal(a, b)
    assert MagneticPoseSensor(FE, seed=9).fix_model == "surrogate"
    with pytest.raises(ValueError, match="fix_model"):
        MagneticPoseSensor(FE, fix_model="exact")


def test_fix_table_disk_cache_round_trip_and_corruption(tmp_path, monkeypatch):
    """The table is written to the cache on first use and read back bit for bit; a
    damaged cache file is recomputed (same table) and replaced; ``off`` writes nothing."""
    from irss_mj.sensing import WireGrid, surrogate

    small = FrontEnd(grid=WireGrid(x_extent_m=(-0.2, 0.2), y_extent_m=(-0.15, 0.15)))
    monkeypatch.setenv("IRSS_MJ_CACHE_DIR", str(tmp_path))
    fix_table.cache_clear()
    first = fix_table(small)
    files = list(tmp_path.glob("fix_table_*.npz"))
    assert len(files) == 1
    fix_table.cache_clear()
    again = fix_table(small)
    for name in ("x", "y", "cov"):
        np.testing.assert_array_equal(getattr(again, name), getattr(first, name))
    assert again.region == first.region
    size = files[0].stat().st_size
    files[0].write_bytes(files[0].read_bytes()[:1000])  # truncated by a crash elsewhere
    fix_table.cache_clear()
    rebuilt = fix_table(small)
    np.testing.assert_array_equal(rebuilt.cov, first.cov)
    assert files[0].stat().st_size == size  # replaced by a whole one
    other = FrontEnd(grid=WireGrid(x_extent_m=(-0.2, 0.2), y_extent_m=(-0.1, 0.1)))
    assert surrogate._cache_path(other) != files[0]  # another front end, another file
    monkeypatch.setenv("IRSS_MJ_CACHE_DIR", "off")
    assert surrogate.cache_dir() is None
    fix_table.cache_clear()
    fix_table(other)
    assert len(list(tmp_path.glob("fix_table_*.npz"))) == 1  # nothing written
    fix_table.cache_clear()
