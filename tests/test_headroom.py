"""The headroom control: its policies, its paired and resumable runs, its summary."""

from __future__ import annotations

import json

import numpy as np
import pytest

from experiments import headroom
from experiments.__main__ import main
from irss_mj import runs
from irss_mj.agents import ACTIONS, OPPONENT_STYLES

SMALL = ["--games", "2", "--seconds", "1.5", "--workers", "1", "--no-progress"]


def test_policies_are_the_nine_fixed_pairs_and_uniform():
    names = [n for n, _, _ in headroom.policies()]
    assert len(names) == 10 and names[-1] == "uniform" and len(set(names)) == 10
    pairs = {(a, d) for _, a, d in headroom.policies()[:-1]}
    assert pairs == {(a, d) for a in ACTIONS["attacker"] for d in ACTIONS["defender"]}


def test_every_policy_plays_the_same_paired_games():
    s = {"seed_list": [3, 4], "games": 5}
    specs = headroom.make_specs("opponent_defensive", 2.0, s)
    assert len(specs) == 20 and len({sp.key for sp in specs}) == 20
    for name, _, _ in headroom.policies():
        own = [sp for sp in specs if sp.labels["policy"] == name]
        assert [(sp.seed, sp.n_games) for sp in own] == [(3, 5), (4, 5)]
    assert {sp.config["opponent"] for sp in specs} == {"opponent_defensive"}
    fixed = next(sp for sp in specs if sp.labels["policy"] == "wait_for_pass+intercept")
    assert fixed.config["fixed_policy"] == {"attacker": "wait_for_pass",
                                            "defender": "intercept"}


def test_headroom_summary_and_a_resumed_run_equal_one_run(tmp_path):
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert main(["headroom", "--out", str(whole), *SMALL]) == 0
    assert main(["headroom", "--out", str(part), *SMALL, "--stop-after", "1"]) == 3
    assert len(list((part / "runs").glob("*.ckpt"))) == 1
    assert main(["headroom", "--out", str(part), *SMALL, "--resume"]) == 0
    assert (whole / "results.csv").read_bytes() == (part / "results.csv").read_bytes()
    summary = json.loads((whole / "summary.json").read_text())
    assert json.loads((part / "summary.json").read_text())["policies"] == summary["policies"]
    policies = summary["policies"]
    assert set(policies) == {n for n, _, _ in headroom.policies()}
    rows = runs.read_csv(whole / "results.csv")
    for name, entry in policies.items():
        assert set(entry) == {"goal_difference", "ci_low", "ci_high", "games"}
        assert entry["games"] == 2
        gd = [r["ally_goals"] - r["opponent_goals"] for r in rows if r["policy"] == name]
        assert entry["goal_difference"] == pytest.approx(np.mean(gd))
        assert entry["ci_low"] <= entry["goal_difference"] <= entry["ci_high"]
    assert summary["best_fixed"] == max(
        (n for n in policies if n != "uniform"), key=lambda n: policies[n]["goal_difference"])
    assert (summary["opponent"], summary["games_per_seed"], summary["seeds"]) == (
        "opponent_balanced", 2, [0])


@pytest.mark.parametrize("opponent", list(OPPONENT_STYLES))
def test_each_opponent_is_played(tmp_path, opponent):
    spec = headroom.make_specs(opponent, 1.0, {"seed_list": [0], "games": 1})[0]
    rows, state, _ = runs.run_one(spec, tmp_path)
    assert rows[0]["policy"] == "blocking+blocking" and rows[0]["evaluations"] >= 0
    assert rows[0]["goal_difference"] == rows[0]["ally_goals"] - rows[0]["opponent_goals"]
    assert sum(len(t) for t in state["ally"].tables.values()) == 0  # nothing learns
    assert state["opponent"].style == OPPONENT_STYLES[opponent]


def test_an_unknown_opponent_is_one_line_and_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["headroom", "--out", str(tmp_path), "--opponent", "nobody", *SMALL])
    err = capsys.readouterr().err
    assert e.value.code == 2 and "unknown team 'nobody'" in err and err.count("\n") == 1


def test_minus_uniform_pairs_each_policy_game_with_the_uniform_game_of_the_same_seed():
    """The paired difference is taken game by game (seed, game), not between the means."""
    names = [n for n, _, _ in headroom.policies()]
    rows = []
    for seed in (0, 1):
        for game in range(3):
            base = float(game + 10 * seed)  # a game effect that pairing must cancel
            for i, n in enumerate(names):
                offset = 0.0 if n == "uniform" else (1.0 if i == 0 else 0.5 * (game % 2))
                rows.append({"policy": n, "seed": seed, "game": game,
                             "goal_difference": base + offset})
    d = headroom.minus_uniform(rows)
    assert set(d) == set(names) - {"uniform"}
    first = d[names[0]]
    assert first["games"] == 6
    assert first["difference"] == pytest.approx(1.0)
    assert first["ci_low"] == pytest.approx(1.0) and first["ci_high"] == pytest.approx(1.0)
    other = d[names[1]]  # differences 0, 0.5, 0 per seed: mean 1/6, interval across 0
    assert other["difference"] == pytest.approx(1 / 6)
    assert other["ci_low"] < 0 < other["ci_high"]
