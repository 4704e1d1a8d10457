"""The pre-registered verdict rules (experiments/_verdict.py) on hand-made rows, and the
intervals they read (Wilson, Newcombe) against independent references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments import _verdict as v
from irss_mj import stats

ACTIONS = ("blocking", "wait_for_pass", "intercept")


# ---- the intervals ---------------------------------------------------------------------
@pytest.mark.parametrize("k,n", [(0, 10), (1, 3), (7, 40), (20, 40), (39, 40), (40, 40),
                                 (263, 1000)])
def test_wilson_matches_scipy(k, n):
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(method="wilson")
    p = stats.wilson(k, n)
    assert (p.low, p.high) == pytest.approx((ci.low, ci.high), abs=1e-9)
    assert p.rate == k / n and (p.successes, p.trials) == (k, n)


# Newcombe (1998), Statistics in Medicine 17:873, Table II, method 10 (score, no continuity
# correction): (a - b) and its 95 % interval as printed to 4 decimals.
NEWCOMBE_TABLE_II = [
    ((56, 70, 48, 80), (0.0524, 0.3339)),
    ((9, 10, 3, 10), (0.1705, 0.8090)),
    ((5, 56, 0, 29), (-0.0381, 0.1926)),
    ((0, 10, 0, 20), (-0.1611, 0.2775)),
    ((0, 10, 0, 10), (-0.2775, 0.2775)),
    ((10, 10, 0, 20), (0.6791, 1.0000)),
    ((10, 10, 0, 10), (0.6075, 1.0000)),
]


@pytest.mark.parametrize("counts,interval", NEWCOMBE_TABLE_II)
def test_newcombe_difference_matches_the_published_table(counts, interval):
    d = stats.newcombe_difference(*counts)
    assert (d.low, d.high) == pytest.approx(interval, abs=6e-5)
    assert d.difference == pytest.approx(counts[0] / counts[1] - counts[2] / counts[3])


def test_newcombe_difference_is_antisymmetric():
    a, b = stats.newcombe_difference(12, 40, 25, 40), stats.newcombe_difference(25, 40, 12, 40)
    assert (a.low, a.high) == pytest.approx((-b.high, -b.low))


@pytest.mark.parametrize("k,n", [(1, 0), (-1, 5), (6, 5)])
def test_proportions_refuse_impossible_counts(k, n):
    with pytest.raises(ValueError, match="successes"):
        stats.wilson(k, n)


# ---- Case 1 and Case 2 -----------------------------------------------------------------
def q(blocking, wait, intercept) -> dict:
    return dict(zip(ACTIONS, (np.array(blocking, float), np.array(wait, float),
                              np.array(intercept, float)), strict=True))


def case1(blocking, wait, intercept) -> tuple[str, dict]:
    p = v.preference(q(blocking, wait, intercept), "wait_for_pass")
    return v.case1_verdict(p), p


def test_case1_reproduced_when_wait_leads_in_every_seed():
    verdict, p = case1([0.1, 0.2, 0.1, 0.0, 0.1], [0.5, 0.6, 0.4, 0.5, 0.55],
                       [0.2, 0.1, 0.0, 0.1, 0.2])
    assert p["preferred"] == "wait_for_pass" and verdict == v.REPRODUCED
    assert p["expected_minus_best_other"]["ci_low"] > 0
    assert p["expected_minus_best_other"]["seeds"] == 5


def test_case1_not_reproduced_when_another_action_leads_beyond_noise():
    verdict, p = case1([0.5, 0.6, 0.4, 0.5, 0.55], [0.1, 0.2, 0.1, 0.0, 0.1],
                       [0.2, 0.1, 0.0, 0.1, 0.2])
    assert p["preferred"] == "blocking" and verdict == v.NOT_REPRODUCED
    assert p["preferred_minus_expected"]["ci_low"] > 0


def test_case1_inconclusive_when_the_preferred_action_is_within_noise():
    # blocking leads at the mean, but by less than its seed-to-seed spread
    verdict, p = case1([0.5, 0.0, 0.4, 0.0, 0.3], [0.1, 0.3, 0.0, 0.2, 0.1],
                       [0.0, 0.0, 0.0, 0.0, 0.0])
    assert p["preferred"] == "blocking" and verdict == v.INCONCLUSIVE
    verdict, p = case1([0.0, 0.3, 0.0, 0.2, 0.1], [0.5, 0.0, 0.4, 0.0, 0.3],
                       [0.0, 0.0, 0.0, 0.0, 0.0])
    assert p["preferred"] == "wait_for_pass" and verdict == v.INCONCLUSIVE


def test_case1_margin_is_per_seed_against_the_best_other_action():
    # wait leads both others at the mean, but in every seed one other action beats it:
    # Q(wait) - max Q(other) = -0.5 in every seed
    verdict, p = case1([1.5, 0.0, 1.5, 0.0, 1.5], [1.0] * 5, [0.0, 1.5, 0.0, 1.5, 0.0])
    assert p["preferred"] == "wait_for_pass"
    assert p["expected_minus_best_other"]["mean"] == pytest.approx(-0.5)
    assert verdict == v.INCONCLUSIVE


def test_case1_needs_two_seeds_and_something_learned():
    verdict, p = case1([0.0], [0.9], [0.1])  # one seed: no interval over seeds
    assert p["preferred"] == "wait_for_pass" and verdict == v.INCONCLUSIVE
    assert math.isnan(p["expected_minus_best_other"]["ci_low"])
    verdict, p = case1([0.0] * 3, [0.0] * 3, [0.0] * 3)  # nothing learned yet
    assert p["preferred"] == "none" and verdict == v.INCONCLUSIVE


def test_case2_reproduced_by_the_preferred_actions_alone():
    # as declared: wait before and blocking at the end, whatever the intervals
    before = v.preference(q([0.1, 0.3], [0.2, 0.25], [0.0, 0.0]), "wait_for_pass")
    end = v.preference(q([0.6, 0.2], [0.1, 0.5], [0.0, 0.0]), "blocking")
    assert before["preferred"] == "wait_for_pass" and end["preferred"] == "blocking"
    assert v.case2_verdict(before, end) == v.REPRODUCED


def test_case2_not_reproduced_when_either_point_excludes_the_paper():
    before = v.preference(q([0.1] * 4, [0.3, 0.35, 0.3, 0.32], [0.0] * 4), "wait_for_pass")
    end = v.preference(q([0.1, 0.12, 0.1, 0.11], [0.6, 0.5, 0.55, 0.6], [0.0] * 4),
                       "blocking")
    assert end["preferred"] == "wait_for_pass"
    assert v.case2_verdict(before, end) == v.NOT_REPRODUCED
    # the same at the switch: blocking surely above wait before it
    before = v.preference(q([0.6, 0.5, 0.55, 0.6], [0.1, 0.12, 0.1, 0.11], [0.0] * 4),
                          "wait_for_pass")
    end = v.preference(q([0.6, 0.5, 0.55, 0.6], [0.1, 0.12, 0.1, 0.11], [0.0] * 4),
                       "blocking")
    assert v.case2_verdict(before, end) == v.NOT_REPRODUCED


def test_case2_a_preference_by_the_order_of_a_tie_is_not_the_papers():
    # blocking and intercept never tried (both 0), wait punished: blocking is first only
    # by the order of the tie
    before = v.preference(q([0.1, 0.2], [0.3, 0.4], [0.0, 0.0]), "wait_for_pass")
    end = v.preference(q([0.0, 0.0], [-0.2, -0.1], [0.0, 0.0]), "blocking")
    assert end["preferred"] == "blocking" and end["tied"] == ["blocking", "intercept"]
    assert v.case2_verdict(before, end) == v.INCONCLUSIVE
    end = v.preference(q([0.01, 0.0], [-0.2, -0.1], [0.0, 0.0]), "blocking")
    assert end["tied"] == [] and v.case2_verdict(before, end) == v.REPRODUCED


def test_case2_inconclusive_when_the_wrong_preference_is_within_noise():
    before = v.preference(q([0.4, 0.0, 0.3, 0.0], [0.1, 0.2, 0.0, 0.1], [0.0] * 4),
                          "wait_for_pass")
    end = v.preference(q([0.6, 0.5, 0.55, 0.6], [0.1] * 4, [0.0] * 4), "blocking")
    assert before["preferred"] == "blocking"
    assert v.case2_verdict(before, end) == v.INCONCLUSIVE
    nothing = v.preference(q([0.0] * 4, [0.0] * 4, [0.0] * 4), "wait_for_pass")
    assert v.case2_verdict(nothing, end) == v.INCONCLUSIVE


# ---- sections 4.2 and 4.3 --------------------------------------------------------------
@pytest.mark.parametrize("low,high,expected", [
    (0.05, 0.8, v.REPRODUCED),
    (0.05, 0.2, v.REPRODUCED),        # a small effect, surely positive: the first clause
    (0.0, 0.8, v.INCONCLUSIVE),       # "above 0" is strict
    (-0.4, 0.8, v.INCONCLUSIVE),
    (-0.4, 0.3, v.INCONCLUSIVE),      # "below 0.3" is strict
    (-0.4, 0.2999, v.NOT_REPRODUCED),
    (0.0, 0.1, v.NOT_REPRODUCED),
    (-0.9, -0.2, v.NOT_REPRODUCED),
    (math.nan, math.nan, v.INCONCLUSIVE),
])
def test_second_half_goal_difference_rule(low, high, expected):
    assert v.difference_verdict(low, high) == expected


@pytest.mark.parametrize("low,high,expected", [
    (0.001, 0.03, v.REPRODUCED),
    (-0.02, 0.03, v.INCONCLUSIVE),         # rise up to 1.8 goals: not excluded
    (-0.02, 0.3 / 60 + 1e-6, v.INCONCLUSIVE),
    (-0.02, 0.3 / 60 - 1e-6, v.NOT_REPRODUCED),  # rise < 0.3 goals over 60 games
    (-0.05, -0.01, v.NOT_REPRODUCED),
    (math.nan, math.nan, v.INCONCLUSIVE),  # fewer than 3 games: no slope
])
def test_two_operator_slope_rule_reads_the_rise_over_60_games(low, high, expected):
    assert v.trend_verdict(low, high) == expected


def test_two_operator_slope_rule_on_a_fitted_trend():
    rng = np.random.default_rng(3)
    games = np.tile(np.arange(60), 3)
    rising = 0.05 * games + rng.normal(0, 1.8, games.size)  # +3 goals over 60 games
    flat = rng.normal(0, 1.8, games.size)
    t = stats.trend(games, rising)
    assert v.trend_verdict(t.low, t.high) == v.REPRODUCED
    t = stats.trend(games, flat)
    assert v.trend_verdict(t.low, t.high) == v.INCONCLUSIVE  # 180 games cannot exclude 0.3


def test_detectable_effects_match_the_pre_registration_power_column():
    # section 4.2: sd 1.8 goals per game, 300 second-half games per arm -> 0.41
    assert stats.detectable_effect(1.8 * math.sqrt(2 / 300)) == pytest.approx(0.41, abs=0.005)
    # section 4.3: slope over 3 x 60 games, sd 1.8 -> a rise of 1.3 goals over 60 games
    x = np.tile(np.arange(60.0), 3)
    se = 1.8 / math.sqrt(((x - x.mean()) ** 2).sum())
    assert 60 * stats.detectable_effect(se) == pytest.approx(1.3, abs=0.01)
    # Cases 1 and 2: 5 seeds, t at 4 degrees of freedom -> 1.6 seed standard deviations
    one_sd = v.seed_interval([0.0, 1.0, 2.0, 3.0, 4.0])
    assert one_sd["detectable_effect"] / one_sd["seed_sd"] == pytest.approx(1.66, abs=0.005)


def test_slope_standard_error_is_the_ols_one():
    rng = np.random.default_rng(5)
    x = np.arange(40.0)
    y = 0.1 * x + rng.normal(0, 1, 40)
    resid = y - np.polyval(np.polyfit(x, y, 1), x)
    se = math.sqrt((resid ** 2).sum() / 38 / ((x - x.mean()) ** 2).sum())
    assert stats.slope_standard_error(stats.trend(x, y)) == pytest.approx(se, rel=1e-9)


# ---- the premises ----------------------------------------------------------------------
def newcombe(a, b, n=40):
    return stats.newcombe_difference(a, n, b, n).as_dict()


@pytest.mark.parametrize("wait,blocking,intercept,alone,expected", [
    (30, 10, 8, 0.20, v.HOLDS),
    (30, 10, 8, 0.25, v.HOLDS),           # "at most 25 %"
    (30, 10, 8, 0.26, v.DOES_NOT_HOLD),   # the operator scores alone too often
    (30, 25, 8, 0.10, v.DOES_NOT_HOLD),   # wait not surely above blocking
    (30, 10, 30, 0.10, v.DOES_NOT_HOLD),  # nor above intercept
])
def test_case1_premise_rule(wait, blocking, intercept, alone, expected):
    diffs = {"blocking": newcombe(wait, blocking), "intercept": newcombe(wait, intercept)}
    assert v.case1_premise_verdict(diffs, alone) == expected


def test_case2_premise_rule():
    before, after_equal = newcombe(25, 8), newcombe(30, 30)
    assert before["low"] > 0 and after_equal["high"] > 0
    assert v.case2_premise_verdict(before, after_equal) == v.HOLDS
    assert v.case2_premise_verdict(before, newcombe(5, 35)) == v.DOES_NOT_HOLD  # below 0
    assert v.case2_premise_verdict(newcombe(20, 20), after_equal) == v.DOES_NOT_HOLD
    # the boundaries: after, an upper end of exactly 0 is "not below 0"; before, a lower
    # end of exactly 0 is not "above 0"
    assert v.case2_premise_verdict({"low": 0.01}, {"high": 0.0}) == v.HOLDS
    assert v.case2_premise_verdict({"low": 0.0}, {"high": 0.5}) == v.DOES_NOT_HOLD


# ---- the keys --------------------------------------------------------------------------
def test_size_as_declared_only_at_the_declared_size_and_never_quick():
    full = {"seeds": 5, "trials_per_seed": 60, "quick": False}
    assert v.as_declared(full, v.DECLARED["case1"])
    assert v.as_declared({**full, "seeds": 8}, v.DECLARED["case1"])  # "at least 5 seeds"
    assert not v.as_declared({**full, "seeds": 3}, v.DECLARED["case1"])
    assert not v.as_declared({**full, "trials_per_seed": 61}, v.DECLARED["case1"])
    assert not v.as_declared({**full, "quick": True}, v.DECLARED["case1"])
    assert not v.as_declared({"seeds": 5}, v.DECLARED["case1"])  # a size not recorded


def test_verdict_keys_carry_the_rule_and_flag_a_small_run():
    keys = v.verdict_keys("sim-human", {"x": 1}, v.INCONCLUSIVE,
                          {"seeds": 1, "learning_games_per_run": 2, "game_seconds": 10.0,
                           "has_learning_and_baseline": True, "quick": True})
    assert keys["expected"] == v.EXPECTED["sim-human"]
    assert "0.3" in keys["criterion"] and keys["verdict"] == v.INCONCLUSIVE
    assert keys["size_as_declared"] is False and "not the study's result" in keys[
        "verdict_note"]
    full = v.verdict_keys("sim-human", {}, v.REPRODUCED,
                          {"seeds": 3, "learning_games_per_run": 200, "game_seconds": 120.0,
                           "has_learning_and_baseline": True, "quick": False})
    assert full["size_as_declared"] is True and "verdict_note" not in full
    beyond = v.beyond_paper({"seeds": 2})
    assert set(full) == set(beyond) and beyond["verdict"] == v.BEYOND_PAPER
    assert beyond["expected"] is None


# ---- the experiments' own use of the rules, on hand-made rows --------------------------
def game_rows(arm: str, seeds: int, games: int, goal_difference) -> list[dict]:
    """Rows of sim-human / two-operators games whose goal difference is
    ``goal_difference(seed, game)`` (ally goals 2 + gd, opponent goals 2)."""
    out = []
    for seed in range(seeds):
        for g in range(games):
            gd = int(goal_difference(seed, g))
            out.append({"arm": arm, "seed": seed, "game": g, "ally_goals": 2 + gd,
                        "opponent_goals": 2, "ball_time_ally_half_s": 60.0,
                        "ball_time_opponent_half_s": 60.0, "q_states_attacker": 1,
                        "q_states_defender": 1})
    return out


def sim_human_sizes(seeds, games, **kw):
    return {"arms": ["learning", "baseline"], "seeds": seeds, "learning_games_per_run": games,
            "evaluation_games_per_run": 0, "game_seconds": 120.0,
            "has_learning_and_baseline": True, "quick": False, **kw}


def test_sim_human_verdict_on_hand_made_games():
    from experiments import sim_human

    noise = np.random.default_rng(0)
    draws = {k: noise.integers(-2, 3, size=(3, 200)) for k in ("a", "b")}
    better = (game_rows("learning", 3, 200, lambda s, g: 1 + draws["a"][s, g])
              + game_rows("baseline", 3, 200, lambda s, g: draws["b"][s, g]))
    head = sim_human.headline(better, [0, 1, 2], ("learning", "baseline"), 200)
    keys = sim_human.second_half_verdict(better, head, sim_human_sizes(3, 200))
    d = keys["measured"]["learning_minus_baseline_goal_difference_second_half"]
    assert d["n_a"] == d["n_b"] == 300  # games 101-200 of 3 seeds
    spread = keys["measured"]["spread"]  # integers -2..2: variance 2
    assert spread["sd_a"] == pytest.approx(math.sqrt(2), rel=0.1)
    assert spread["detectable_effect"] == pytest.approx(2.8 * math.sqrt(4 / 300), rel=0.1)
    assert d["low"] > 0 and keys["verdict"] == v.REPRODUCED
    assert keys["size_as_declared"] is True
    same = (game_rows("learning", 3, 200, lambda s, g: draws["a"][s, g])
            + game_rows("baseline", 3, 200, lambda s, g: draws["a"][s, g]))
    head = sim_human.headline(same, [0, 1, 2], ("learning", "baseline"), 200)
    keys = sim_human.second_half_verdict(same, head, sim_human_sizes(3, 200))
    d = keys["measured"]["learning_minus_baseline_goal_difference_second_half"]
    assert d["difference"] == 0 and 0 < d["high"] < 0.3
    assert keys["verdict"] == v.NOT_REPRODUCED  # identical games: an effect of 0.3 excluded
    # without the baseline arm there is nothing to judge; a small run is flagged
    only = sim_human.headline(game_rows("learning", 1, 4, lambda s, g: 0), [0],
                              ("learning",), 4)
    keys = sim_human.second_half_verdict([], only, sim_human_sizes(
        1, 4, has_learning_and_baseline=False))
    assert keys["verdict"] == v.NOT_MEASURED and keys["size_as_declared"] is False


def test_two_operators_verdict_on_hand_made_games():
    from experiments import two_operators

    config = {"game_seconds": 120.0, "swap_every": 10}
    s = {"seed_list": [0, 1, 2], "games": 60}
    noise = np.random.default_rng(1).integers(-1, 2, size=(3, 60))
    rising = (game_rows("learning", 3, 60, lambda k, g: g // 12 + noise[k, g])  # +4 goals
              + game_rows("baseline", 3, 60, lambda k, g: noise[k, g]))
    keys = two_operators.trend_verdict(rising, s, config, quick=False)
    t = keys["measured"]["goal_difference_trend_per_game"]
    assert t["n"] == 180 and t["low"] > 0
    assert keys["measured"]["rise_over_60_games"]["rise"] == pytest.approx(60 * t["slope"])
    assert keys["verdict"] == v.REPRODUCED and keys["size_as_declared"] is True
    falling = (game_rows("learning", 3, 60, lambda k, g: -(g // 12) + noise[k, g])
               + game_rows("baseline", 3, 60, lambda k, g: noise[k, g]))
    keys = two_operators.trend_verdict(falling, s, config, quick=False)
    assert keys["measured"]["rise_over_60_games"]["high"] < 0.3
    assert keys["verdict"] == v.NOT_REPRODUCED
    flat = (game_rows("learning", 3, 60, lambda k, g: noise[k, g])
            + game_rows("baseline", 3, 60, lambda k, g: noise[k, g]))
    keys = two_operators.trend_verdict(flat, s, config, quick=True)
    assert keys["verdict"] == v.INCONCLUSIVE  # +-0.8 goals of noise: 0.3 not excluded
    assert keys["size_as_declared"] is False


def test_json_safe_turns_missing_intervals_into_null():
    import json

    out = v.json_safe({"a": [1.0, math.nan], "b": {"c": math.nan, "d": "x"}, "e": (2,)})
    assert out == {"a": [1.0, None], "b": {"c": None, "d": "x"}, "e": [2]}
    json.dumps(out, allow_nan=False)
