"""Statistics shared by the experiments: means with 95% bands, trends, two-arm comparisons.

The paper shows single runs; here every curve is a mean over independent seeds with a 95%
confidence band (Student t over seeds), and a trend is an ordinary least-squares slope
with its 95% interval.
"""

from __future__ import annotations

import dataclasses

import numpy as np


def _scipy_stats():
    """scipy.stats, imported when a statistic is computed (it takes about a second to
    import, which every experiment's ``--help`` and worker would otherwise pay)."""
    from scipy import stats

    return stats


def moving_average(y: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average along the last axis (the first values average what exists)."""
    y = np.asarray(y, dtype=float)
    if window <= 1:
        return y.copy()
    c = np.cumsum(y, axis=-1)
    out = np.empty_like(c)
    n = y.shape[-1]
    for i in range(n):
        lo = i - window
        out[..., i] = (c[..., i] - (c[..., lo] if lo >= 0 else 0.0)) / min(i + 1, window)
    return out


def mean_interval(values, level: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high): the mean of ``values`` and its Student t interval (the mean
    itself for one value)."""
    x = np.asarray(values, dtype=float)
    mean = float(x.mean())
    if len(x) < 2:
        return mean, mean, mean
    half = float(_scipy_stats().t.ppf(0.5 + level / 2, len(x) - 1) * x.std(ddof=1)
                 / np.sqrt(len(x)))
    return mean, mean - half, mean + half


def mean_band(runs: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over axis 0 (seeds) and the ``level`` confidence band of the mean (t over seeds).

    With one seed the band is the mean itself (nothing to estimate a spread from)."""
    runs = np.atleast_2d(np.asarray(runs, dtype=float))
    k = runs.shape[0]
    mean = runs.mean(axis=0)
    if k < 2:
        return mean, mean.copy(), mean.copy()
    half = _scipy_stats().t.ppf(0.5 + level / 2, k - 1) * runs.std(axis=0, ddof=1) / np.sqrt(k)
    return mean, mean - half, mean + half


def window_band(runs: np.ndarray, window: int, level: float = 0.95
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trailing ``window``-game mean pooled over the seeds (axis 0) and its ``level`` t band.

    At game i the sample is every seed's games i - window + 1 .. i (fewer at the start):
    games are taken as independent draws given the learning state, so with k seeds the band
    rests on k x window games, not on k means (with two seeds, t at one degree of freedom
    is 12.7 and a band over seeds alone says nothing). Game-by-game panels use it."""
    runs = np.atleast_2d(np.asarray(runs, dtype=float))
    k, n = runs.shape
    window = max(int(window), 1)
    mean, lo, hi = (np.empty(n) for _ in range(3))
    for i in range(n):
        y = runs[:, max(0, i - window + 1):i + 1].ravel()
        m = y.mean()
        half = (_scipy_stats().t.ppf(0.5 + level / 2, y.size - 1) * y.std(ddof=1) / np.sqrt(y.size)
                if y.size > 1 else 0.0)
        mean[i], lo[i], hi[i] = m, m - half, m + half
    return mean, lo, hi


@dataclasses.dataclass(frozen=True)
class Trend:
    """OLS slope of y against x with its confidence interval."""

    slope: float
    low: float
    high: float
    intercept: float
    n: int

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    @property
    def significant(self) -> bool:
        """The interval excludes zero."""
        return self.low > 0 or self.high < 0


def trend(x: np.ndarray, y: np.ndarray, level: float = 0.95) -> Trend:
    """Slope of y on x (pooled over all points given) with its ``level`` interval."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    n = len(x)
    if n < 3 or np.ptp(x) == 0:
        return Trend(float("nan"), float("nan"), float("nan"), float("nan"), n)
    r = _scipy_stats().linregress(x, y)
    half = _scipy_stats().t.ppf(0.5 + level / 2, n - 2) * r.stderr
    return Trend(float(r.slope), float(r.slope - half), float(r.slope + half),
                 float(r.intercept), n)


@dataclasses.dataclass(frozen=True)
class Difference:
    """Mean of a minus mean of b, its interval and Welch's p-value."""

    mean_a: float
    mean_b: float
    difference: float
    low: float
    high: float
    p_value: float
    n_a: int
    n_b: int

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def difference(a: np.ndarray, b: np.ndarray, level: float = 0.95) -> Difference:
    """Welch comparison of two samples (e.g. goal difference per game, learning vs baseline)."""
    a = np.asarray(a, dtype=float).ravel()
    b = np.asarray(b, dtype=float).ravel()
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    se = float(np.sqrt(va + vb))
    d = float(a.mean() - b.mean())
    if se == 0:
        return Difference(float(a.mean()), float(b.mean()), d, d, d,
                          1.0 if d == 0 else 0.0, len(a), len(b))
    dof = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
    half = float(_scipy_stats().t.ppf(0.5 + level / 2, dof)) * se
    p = float(2 * _scipy_stats().t.sf(abs(d) / se, dof))
    return Difference(float(a.mean()), float(b.mean()), d, d - half, d + half, p,
                      len(a), len(b))


@dataclasses.dataclass(frozen=True)
class Proportion:
    """A rate of successes in independent trials with its Wilson score interval."""

    rate: float
    low: float
    high: float
    successes: int
    trials: int

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def _check_counts(successes: int, trials: int) -> None:
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"a proportion needs 0 <= successes <= trials and trials >= 1, got "
                         f"{successes} of {trials}")


def wilson(successes: int, trials: int, level: float = 0.95) -> Proportion:
    """The rate ``successes / trials`` and its Wilson score interval (Wilson 1927): the
    interval of the rates p whose score test does not reject at ``level``; unlike the
    normal (Wald) interval it stays inside [0, 1] and keeps its coverage near 0 and 1,
    where the forced trials' goal rates often lie."""
    _check_counts(successes, trials)
    z = float(_scipy_stats().norm.ppf(0.5 + level / 2))
    n, p = trials, successes / trials
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return Proportion(p, max(0.0, float(centre - half)), min(1.0, float(centre + half)),
                      int(successes), int(trials))


@dataclasses.dataclass(frozen=True)
class ProportionDifference:
    """Rate a minus rate b of two independent samples and its Newcombe interval."""

    rate_a: float
    rate_b: float
    difference: float
    low: float
    high: float
    n_a: int
    n_b: int

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def newcombe_difference(successes_a: int, trials_a: int, successes_b: int, trials_b: int,
                        level: float = 0.95) -> ProportionDifference:
    """Rate a minus rate b with Newcombe's hybrid score interval (Newcombe 1998, method
    10): each rate's Wilson interval, combined as d - sqrt((p_a - l_a)^2 + (u_b - p_b)^2)
    .. d + sqrt((u_a - p_a)^2 + (p_b - l_b)^2). It keeps its coverage where a rate is 0 or
    1, where the Wald interval of a difference collapses."""
    a = wilson(successes_a, trials_a, level)
    b = wilson(successes_b, trials_b, level)
    d = a.rate - b.rate
    low = d - float(np.hypot(a.rate - a.low, b.high - b.rate))
    high = d + float(np.hypot(a.high - a.rate, b.rate - b.low))
    return ProportionDifference(a.rate, b.rate, d, max(-1.0, low), min(1.0, high),
                                a.trials, b.trials)


def detectable_effect(standard_error: float, dof: float | None = None, level: float = 0.95,
                      power: float = 0.8) -> float:
    """The smallest true effect a two-sided test at ``level`` detects with ``power``,
    given the estimate's standard error: (q(1/2 + level/2) + q(power)) x se, q the
    Student t quantile at ``dof`` degrees of freedom (the normal one without). The
    pre-registration's "smallest effect it detects", re-estimated from a run's spread."""
    dist = _scipy_stats().norm if dof is None else _scipy_stats().t(dof)
    return float((dist.ppf(0.5 + level / 2) + dist.ppf(power)) * standard_error)


def slope_standard_error(t: Trend, level: float = 0.95) -> float:
    """The standard error of a :func:`trend`'s slope, from its ``level`` interval (NaN
    without a slope)."""
    if t.n < 3 or not np.isfinite(t.low):
        return float("nan")
    return float((t.high - t.low) / (2 * _scipy_stats().t.ppf(0.5 + level / 2, t.n - 2)))
