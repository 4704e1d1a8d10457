"""The pre-registered verdicts: each paper experiment's rule, written once, and the keys
every summary.json carries (docs/experiments.md, "Pre-registration of the full study").

Every experiment's summary.json has ``expected`` (the paper's outcome; ``null`` beyond the
paper), ``measured`` (the quantity the criterion reads, with its interval), ``criterion``
(the rule as text), ``verdict``, ``sizes`` (as run), ``declared_sizes`` and
``size_as_declared``. A verdict is computed at any size, but ``size_as_declared`` is true
only for a run at the declared size (and never for ``--quick``): a smoke run's verdict is
not the study's result, and ``verdict_note`` says so.

The rules read intervals; where one cannot be formed (one seed: no spread over seeds) its
ends are NaN, and a comparison with NaN is false, so such a run is ``inconclusive``; in
summary.json those ends are ``null``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from irss_mj import stats

REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE = "reproduced", "not reproduced", "inconclusive"
HOLDS, DOES_NOT_HOLD = "holds", "does not hold"
#: The studies beyond the paper: estimates and intervals, no verdict.
BEYOND_PAPER = "no claim (beyond the paper)"
#: A run that lacks what its criterion measures (sim-human without the learning or the
#: baseline arm, or with fewer than two second-half games of each: no Welch interval).
NOT_MEASURED = "not measured"

#: Sections 4.2 and 4.3: an effect below this many goals (per game; over the 60 games) is
#: of no interest; an interval whose upper end is below it is "not reproduced".
MARGIN_GOALS = 0.3
#: Section 4.3: the games over which the slope's rise is read (rise = slope x 60).
TREND_GAMES = 60
#: Case 1's premise: the operator scores alone in at most this share of the trials.
OPERATOR_ALONE_MAX = 0.25

CASE1_EXPECTED = "wait_for_pass"
CASE2_EXPECTED = {"before_switch": "wait_for_pass", "at_end": "blocking"}

EXPECTED = {
    "case1": CASE1_EXPECTED,
    "case2": CASE2_EXPECTED,
    "sim-human": "the ally team's score increases and the opponent's decreases slightly: "
                 "the learning team's goal difference above the uniform baseline's",
    "two-operators": "the learning team's goals increase slightly over the 60 games and "
                     "the pre-programmed team's decrease slightly: a rising goal difference",
    "premise": {"case1": HOLDS, "case2": HOLDS},
}

#: The clauses of a rule are read in order, the first that applies decides: an interval
#: above 0 whose upper end is below the margin (a small effect, surely positive) is
#: "reproduced".
IN_ORDER = " (the first clause that applies decides)"

CRITERIA = {
    "case1": "reproduced: final_preferred_action is wait_for_pass and the t interval over "
             "seeds of Q(wait_for_pass) - max Q(other) lies above 0; not reproduced: another "
             "action is preferred and the t interval over seeds of Q(it) - Q(wait_for_pass) "
             "lies above 0; inconclusive otherwise" + IN_ORDER,
    "case2": "reproduced: preferred_before_switch is wait_for_pass and preferred_at_end is "
             "blocking; not reproduced: either is another action whose t interval over "
             "seeds of Q(it) - Q(the paper's action) lies above 0; inconclusive "
             "otherwise" + IN_ORDER,
    "sim-human": "goal difference per game over the second half of the games, learning "
                 "minus baseline (Welch, games pooled over seeds): reproduced if its 95 % "
                 f"interval lies above 0; not reproduced if its upper end is below "
                 f"{MARGIN_GOALS} goals per game; inconclusive otherwise" + IN_ORDER,
    "two-operators": "OLS slope of the learning team's goal difference per game over the "
                     "games, pooled over seeds, read as a rise over 60 games (60 x slope): "
                     "reproduced if its 95 % interval lies above 0; not reproduced if its "
                     f"upper end is below {MARGIN_GOALS} goals over the 60 games; "
                     "inconclusive otherwise" + IN_ORDER,
    "premise": {
        "case1": "holds if the ally-goal rate with wait_for_pass forced exceeds that with "
                 "blocking and that with intercept forced (the Newcombe 95 % interval of "
                 "each difference above 0) and the operator scores alone (an ally goal "
                 "whose last touch is the operator) in at most 25 % of the forced trials "
                 "(pooled over the three actions); does not hold otherwise",
        "case2": "holds if before the switch (the operator passing) the rate with "
                 "wait_for_pass forced minus that with blocking forced has its Newcombe "
                 "95 % interval above 0, and after it (the operator shooting) blocking "
                 "minus wait_for_pass has its interval not below 0 (upper end >= 0); does "
                 "not hold otherwise",
    },
}

#: The sizes a verdict rests on, as pre-registered: (">=", n) at least, ("==", v) exactly.
DECLARED = {
    "case1": {"seeds": (">=", 5), "trials_per_seed": ("==", 60)},
    "case2": {"seeds": (">=", 5), "trials_per_seed": ("==", 45),
              "switch_after_trials": ("==", 15)},
    "sim-human": {"seeds": (">=", 3), "learning_games_per_run": ("==", 200),
                  "game_seconds": ("==", 120.0), "has_learning_and_baseline": ("==", True)},
    "two-operators": {"seeds": (">=", 3), "games_per_seed": ("==", 60),
                      "game_seconds": ("==", 120.0), "swap_every_games": ("==", 10)},
    "premise": {"trials_per_action_and_phase": (">=", 40)},
}


# ---- intervals -------------------------------------------------------------------------
def seed_interval(values: Sequence[float]) -> dict:
    """Mean over seeds with its Student t 95 % interval, the seed standard deviation and
    the smallest effect these seeds detect (95 %, 80 % power); NaN with fewer than 2."""
    x = np.asarray(values, dtype=float)
    mean, low, high = stats.mean_interval(x)
    sd = detectable = math.nan
    if len(x) < 2:
        low = high = math.nan
    else:
        sd = float(x.std(ddof=1))
        detectable = stats.detectable_effect(sd / math.sqrt(len(x)), len(x) - 1)
    return {"mean": mean, "ci_low": low, "ci_high": high, "seeds": len(x), "seed_sd": sd,
            "detectable_effect": detectable}


def preferred_action(means: Mapping[str, float]) -> str:
    """The action of the largest mean Q (the first of a tie); ``none`` when all are equal
    (nothing learned yet)."""
    names, values = list(means), np.array(list(means.values()), dtype=float)
    return names[int(np.argmax(values))] if np.ptp(values) > 0 else "none"


def preference(q_by_seed: Mapping[str, Sequence[float]], expected: str) -> dict:
    """What the Case 1 and 2 rules read at one trial: the preferred action of the seed
    means (``tied``: the actions sharing its mean, when several do), and over seeds
    Q(expected) - max Q(other) and Q(preferred) - Q(expected)."""
    q = {a: np.asarray(v, dtype=float) for a, v in q_by_seed.items()}
    means = {a: float(v.mean()) for a, v in q.items()}
    best = preferred_action(means)
    top = max(means.values())
    tied = [a for a, m in means.items() if m == top] if best != "none" else []
    others = np.max([v for a, v in q.items() if a != expected], axis=0)
    out = {"preferred": best, "tied": tied if len(tied) > 1 else [],
           "expected": expected, "q_mean": means,
           "expected_minus_best_other": seed_interval(q[expected] - others),
           "preferred_minus_expected": None}
    if best not in ("none", expected):
        out["preferred_minus_expected"] = seed_interval(q[best] - q[expected])
    return out


def _above_zero(interval: dict | None) -> bool:
    return interval is not None and interval["ci_low"] > 0  # NaN: False


# ---- the rules -------------------------------------------------------------------------
def case1_verdict(p: dict) -> str:
    """Case 1 (Fig. 6) on :func:`preference` of the final trial."""
    if p["preferred"] == p["expected"] and _above_zero(p["expected_minus_best_other"]):
        return REPRODUCED
    if _above_zero(p["preferred_minus_expected"]):
        return NOT_REPRODUCED
    return INCONCLUSIVE


def case2_verdict(before: dict, end: dict) -> str:
    """Case 2 (Fig. 7) on :func:`preference` before the switch and at the end; an action
    preferred only by the order of a tie (e.g. two actions never tried, both at 0) is
    not the paper's preference."""
    if all(p["preferred"] == p["expected"] and not p["tied"] for p in (before, end)):
        return REPRODUCED
    if _above_zero(before["preferred_minus_expected"]) or _above_zero(
            end["preferred_minus_expected"]):
        return NOT_REPRODUCED
    return INCONCLUSIVE


def detectable_difference(successes_a: int, trials_a: int, successes_b: int,
                          trials_b: int) -> float:
    """The smallest difference of two goal rates these trial counts detect (95 %, 80 %
    power), at the pooled rate of the two samples."""
    p = (successes_a + successes_b) / (trials_a + trials_b)
    return stats.detectable_effect(math.sqrt(p * (1 - p) * (1 / trials_a + 1 / trials_b)))


def welch_detectable(a: Sequence[float], b: Sequence[float]) -> dict:
    """Per-game standard deviations of two samples and the smallest difference of their
    means they detect (95 %, 80 % power; normal quantiles, the samples are large)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if min(len(a), len(b)) < 2:
        return {"sd_a": math.nan, "sd_b": math.nan, "detectable_effect": math.nan}
    sa, sb = float(a.std(ddof=1)), float(b.std(ddof=1))
    return {"sd_a": sa, "sd_b": sb, "detectable_effect": stats.detectable_effect(
        math.sqrt(sa * sa / len(a) + sb * sb / len(b)))}


def difference_verdict(low: float, high: float, margin: float = MARGIN_GOALS) -> str:
    """Section 4.2 on the interval of learning minus baseline (goals per game)."""
    if low > 0:
        return REPRODUCED
    if high < margin:
        return NOT_REPRODUCED
    return INCONCLUSIVE


def trend_verdict(slope_low: float, slope_high: float, games: int = TREND_GAMES,
                  margin: float = MARGIN_GOALS) -> str:
    """Section 4.3 on the interval of the slope (goals per game per game), read as the
    rise over ``games`` games."""
    return difference_verdict(slope_low * games, slope_high * games, margin)


def case1_premise_verdict(wait_minus: Mapping[str, dict], operator_alone_rate: float) -> str:
    """Case 1's premise: ``wait_minus`` maps each other action to the Newcombe interval
    (``low``) of wait_for_pass's goal rate minus its own."""
    if (all(d["low"] > 0 for d in wait_minus.values())
            and operator_alone_rate <= OPERATOR_ALONE_MAX):
        return HOLDS
    return DOES_NOT_HOLD


def case2_premise_verdict(before_wait_minus_blocking: dict,
                          after_blocking_minus_wait: dict) -> str:
    """Case 2's premise on the two Newcombe intervals (``low``, ``high``)."""
    if before_wait_minus_blocking["low"] > 0 and after_blocking_minus_wait["high"] >= 0:
        return HOLDS
    return DOES_NOT_HOLD


# ---- the keys ----------------------------------------------------------------------------
def as_declared(sizes: Mapping, declared: Mapping[str, tuple[str, object]]) -> bool:
    """The sizes run meet the declared ones (and the run was not ``--quick``)."""
    if sizes.get("quick"):
        return False
    for key, (op, value) in declared.items():
        if key not in sizes:
            return False
        ok = sizes[key] >= value if op == ">=" else sizes[key] == value
        if not ok:
            return False
    return True


def json_safe(value):
    """``value`` with every NaN (an interval that could not be formed) as ``None``: JSON
    has no NaN, and a reader should see "no interval", not a number."""
    if isinstance(value, dict):
        return {k: json_safe(x) for k, x in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(x) for x in value]
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def verdict_keys(name: str, measured, verdict, sizes: dict) -> dict:
    """The keys of ``name``'s summary.json that carry its pre-registered verdict."""
    declared = DECLARED[name]
    ok = as_declared(sizes, declared)
    out = {"expected": EXPECTED[name], "measured": json_safe(measured),
           "criterion": CRITERIA[name],
           "verdict": verdict, "sizes": sizes,
           "declared_sizes": {k: f"{op} {v}" for k, (op, v) in declared.items()},
           "size_as_declared": ok}
    if not ok:
        out["verdict_note"] = ("smaller than (or other than) the declared size: this "
                               "verdict is not the study's result")
    return out


def beyond_paper(sizes: dict, measured=None) -> dict:
    """The same keys for a study beyond the paper: its estimates, no claim, no verdict."""
    return {"expected": None, "measured": measured, "criterion": None,
            "verdict": BEYOND_PAPER, "sizes": sizes, "declared_sizes": None,
            "size_as_declared": None}
