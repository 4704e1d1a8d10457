"""The claims table (experiments/claims.py) read from hand-made summaries: the criterion's
quantities with their intervals, the declared-size column, and one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from experiments import _verdict as v
from experiments import claims, headroom, premise, sim_human, two_operators
from experiments.__main__ import main as experiments_main
from irss_mj import runs


def _case1_summary(seeds: int, q_wait_minus: list[float]) -> dict:
    p = v.preference({"blocking": [0.3] * seeds, "wait_for_pass": q_wait_minus,
                      "intercept": [0.1] * seeds}, "wait_for_pass")
    sizes = {"seeds": seeds, "trials_per_seed": 60, "quick": False}
    return {"experiment": "case1", **v.verdict_keys("case1", {"final": p}, v.case1_verdict(p),
                                                    sizes)}


def _write(folder, summary) -> None:
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text(json.dumps(summary))


def test_estimate_formats_point_and_interval():
    assert claims.estimate({"mean": 0.5, "ci_low": 0.25, "ci_high": 0.75}) == \
        "0.50 [0.25, 0.75]"
    assert claims.estimate({"difference": -0.074, "low": -0.26, "high": 0.117}) == \
        "-0.07 [-0.26, +0.12]"
    assert claims.estimate({"rise": 0.01, "low": -0.86, "high": 0.88,
                            "detectable_effect": 1.245}) == "+0.01 [-0.86, +0.88] (detects 1.25)"
    assert claims.estimate({"goal_difference": -1, "ci_low": -2.0, "ci_high": 0.5}) == \
        "-1 [-2.00, 0.50]"
    # an interval that could not be formed (one seed): its ends are null in summary.json
    assert claims.estimate({"rise": None, "low": None, "high": None}) == "- [-, -]"
    assert claims.estimate({"mean": 1.0}) is None and claims.estimate(3.0) is None


def test_table_reads_each_runs_criterion_and_size(tmp_path):
    _write(tmp_path / "study" / "case1", _case1_summary(5, [0.5, 0.6, 0.55, 0.7, 0.65]))
    _write(tmp_path / "study" / "case1_small", _case1_summary(2, [0.5, 0.6]))
    _write(tmp_path / "study" / "skills", {"experiment": "skills", "pass_completion": 0.8})
    (tmp_path / "study" / "sim_human" / "runs").mkdir(parents=True)  # a run under way
    (tmp_path / "study" / "sim_human" / "runs" / "learning_seed0.ckpt").write_bytes(b"x")
    (tmp_path / "study" / "sensing" / "runs").mkdir(parents=True)  # another, readable
    rows = [{"arm": "ideal", "seed": 0, "game": g} for g in range(3)]
    runs.write_checkpoint(tmp_path / "study" / "sensing" / "runs" / "ideal_seed0.ckpt",
                          runs.Checkpoint("ideal_seed0", "0123456789abcdef", rows,
                                          [1.0] * 3, [0.5] * 3, {}, {}))
    (tmp_path / "study" / "notes").mkdir()  # neither a run nor a summary: not a row
    text = claims.table([tmp_path / "study"])
    lines = text.splitlines()
    # header, rule, two case1 runs, sensing and sim_human (skills has no verdict keys)
    assert len(lines) == 2 + 4
    assert lines[-2].startswith("| sensing |") and claims.UNFINISHED in lines[-2]
    assert "3 games or trials in 1 checkpoints" in lines[-2]
    assert lines[-1].startswith("| sim_human |") and claims.UNFINISHED in lines[-1]
    assert "unreadable checkpoint" in lines[-1]  # a damaged one is named, not counted
    full, small = (dict(zip([c.strip() for c in lines[0].strip("|").split("|")],
                            [c.strip() for c in row.strip("|").split("|")], strict=True))
                   for row in lines[2:4])
    summary = _case1_summary(5, [0.5, 0.6, 0.55, 0.7, 0.65])
    d = summary["measured"]["final"]["expected_minus_best_other"]
    assert full["run"] == "case1" and full["expected"] == "wait_for_pass"
    assert (f"final.expected_minus_best_other {d['mean']:+.2f} [{d['ci_low']:+.2f}, "
            f"{d['ci_high']:+.2f}]") in full["measured"]
    assert "final.preferred wait_for_pass" in full["measured"]
    assert full["verdict"] == summary["verdict"] == "reproduced"
    assert full["as declared"] == "yes" and small["as declared"] == "no"
    assert full["sizes"] == "seeds 5, trials_per_seed 60"


def test_beyond_paper_lists_every_estimate(tmp_path):
    measured = {"full": {"mean": -1.25, "low": -1.5, "high": -1.0, "games": 60},
                "comparisons": {"full_minus_baseline": {"mean": 0.5, "low": 0.1, "high": 0.9}}}
    _write(tmp_path / "sr", {"experiment": "state-reduction",
                             **v.beyond_paper({"seeds": 2, "quick": True}, measured)})
    cells = claims.row(json.loads((tmp_path / "sr" / "summary.json").read_text()), "sr")
    assert cells["measured"] == ("full -1.25 [-1.50, -1.00]; "
                                 "comparisons.full_minus_baseline +0.50 [+0.10, +0.90]")
    assert cells["sizes"] == "seeds 2 (quick)" and cells["verdict"] == v.BEYOND_PAPER


@pytest.mark.parametrize("make, message", [
    (lambda p: p.mkdir(), "no summary.json in it"),
    (lambda p: (p.mkdir(), (p / "summary.json").write_text("{not json")), "unreadable summary"),
    (lambda p: (p.mkdir(), (p / "summary.json").write_text('{"experiment": "skills"}')),
     "not an experiment's summary with a verdict (no verdict, measured)"),
    (lambda p: (p.mkdir(), (p / "summary.json").write_text(
        '{"experiment": ["case1"], "verdict": "reproduced", "measured": null}')),
     "'experiment' is not a name"),
    (lambda p: None, "no such file or folder"),
])
def test_bad_input_is_one_line_error(tmp_path, capsys, make, message):
    target = tmp_path / "run"
    make(target)
    assert experiments_main(["claims", str(target)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and err.startswith("error: ")


def test_summary_without_verdict_named_explicitly_is_refused():
    with pytest.raises(claims.ClaimsError, match="x.json: not an experiment's summary"):
        claims.row({"experiment": "skills"}, "x.json")


# ---- the headline paths against what each experiment's own functions write -----------
def _games(arms, seeds=2, games=8, rng=None):
    rng = rng or np.random.default_rng(0)
    return [{"arm": arm, "seed": seed, "game": g, "ally_operator": "AB"[(g // 2) % 2],
             "ally_goals": int(rng.poisson(1.3)), "opponent_goals": int(rng.poisson(1.4)),
             "ball_time_ally_half_s": 50.0, "ball_time_opponent_half_s": 70.0,
             "q_states_attacker": 10, "q_states_defender": 12}
            for arm in arms for seed in range(seeds) for g in range(games)]


def _measured_by_experiment() -> dict[str, dict]:
    rng = np.random.default_rng(1)
    out = {}
    rows = _games(("learning", "baseline"), rng=rng)
    head = sim_human.headline(rows, [0, 1], ("learning", "baseline"), 8)
    sizes = {"arms": ["learning", "baseline"], "seeds": 2, "learning_games_per_run": 8}
    out["sim-human"] = sim_human.second_half_verdict(rows, head, sizes)["measured"]
    out["two-operators"] = two_operators.trend_verdict(
        rows, {"games": 8, "seed_list": [0, 1]}, {"game_seconds": 120.0, "swap_every": 2},
        False)["measured"]
    q = {"blocking": [0.3, 0.2, 0.4], "wait_for_pass": [0.1, 0.0, 0.2], "intercept": [0, 0, 0]}
    out["case1"] = {"final": v.preference(q, "wait_for_pass")}
    out["case2"] = {"before_switch": v.preference(q, "wait_for_pass"),
                    "at_end": v.preference(q, "blocking")}
    trials = [{"case": case, "phase": phase, "action": a, "ally_goal": int(rng.random() < .3),
               "operator_alone": 0, "outcome": "dead_ball"}
              for case, phases in (("case1", ("trial",)),
                                   ("case2", ("before_switch", "after_switch")))
              for phase in phases for a in ("blocking", "wait_for_pass", "intercept")
              for _ in range(10)]
    out["premise"] = {"case1": premise.case1_measured(trials)[0],
                      "case2": premise.case2_measured(trials)[0]}
    games = [{"policy": name, "seed": 0, "game": g, "goal_difference": int(rng.integers(-3, 3)),
              "ally_goals": 1, "autonomous_ally_goals": 0, "dropped": 0}
             for name, _, _ in headroom.policies() for g in range(5)]
    summary = headroom.summarise(games)
    out["headroom"] = {"policies": summary["policies"], "best_fixed": summary["best_fixed"]}
    return out


def test_every_headline_path_is_in_what_its_experiment_writes():
    measured = _measured_by_experiment()
    assert set(measured) == set(claims.HEADLINE)
    for experiment, m in measured.items():
        cell = claims.measured_cell(experiment, json.loads(json.dumps(v.json_safe(m))))
        for part in cell.split("; "):
            assert not part.endswith(" -"), (experiment, part)  # a path it does not write
        assert cell.count("[") >= 1, (experiment, cell)


def test_beyond_paper_cell_is_cut_after_six_estimates():
    measured = {f"arm{i}": {"mean": float(i), "low": i - 1.0, "high": i + 1.0}
                for i in range(9)}
    cell = claims.measured_cell("backup", measured)
    assert cell.count("[") == claims.MAX_ESTIMATES and cell.endswith("(+3 more)")
