"""``python -m experiments premise``: the forced trials force, the seeds pair, the summary
reads the rows, and a run killed and resumed gives the same rows."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from irss_mj import runs, stats

ROOT = Path(__file__).resolve().parents[1]
ACTIONS = ("blocking", "wait_for_pass", "intercept")


def premise(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "experiments", "premise", *args], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("premise")
    p = premise("--out", str(out), "--quick", "--trials", "2", "--workers", "1",
                "--no-progress")
    assert p.returncode == 0, p.stderr
    return runs.read_csv(out / "results.csv"), json.loads((out / "summary.json").read_text()), out


def test_every_decision_of_a_forced_trial_is_the_forced_action(quick_run):
    rows, _, _ = quick_run
    assert len(rows) == 3 * 3 * 2  # (case 1, case 2 before, case 2 after) x actions x trials
    for r in rows:
        started = {a: r[f"started_{a}"] for a in ACTIONS}
        assert started[r["action"]] >= 1, r  # the attacker decided at least once
        assert all(n == 0 for a, n in started.items() if a != r["action"]), r
        assert r["started_defender"] == 0  # 2 vs 2: the one autonomous robot attacks


def test_trials_are_paired_across_actions():
    from experiments import premise as m

    s = {"seed_list": [4], "games": 5}
    specs = m.make_specs(s)
    assert len(specs) == 9 and {sp.seed for sp in specs} == {4}
    assert all(sp.n_games == 5 for sp in specs)
    for case, phase, _ in m.conditions():  # per condition, the actions differ only there
        configs = [sp.config for sp in specs
                   if sp.labels["case"] == case and sp.labels["phase"] == phase]
        assert [c["forced"]["attacker"] for c in configs] == list(ACTIONS)
        assert len({json.dumps({**c, "forced": None}, sort_keys=True) for c in configs}) == 1
    styles = {(c, p): o["pass_bias"] for c, p, o in m.conditions()}
    assert styles == {("case1", "trial"): 0.0, ("case2", "before_switch"): 1.0,
                      ("case2", "after_switch"): 0.0}


def test_summary_is_computed_from_the_rows(quick_run):
    rows, summary, out = quick_run
    for key in ("expected", "measured", "criterion", "verdict", "sizes", "declared_sizes",
                "size_as_declared"):
        assert key in summary
    assert summary["expected"] == {"case1": "holds", "case2": "holds"}
    assert set(summary["verdict"].values()) <= {"holds", "does not hold"}
    assert summary["size_as_declared"] is False and summary["sizes"]["quick"] is True
    assert summary["sizes"]["trials_per_action_and_phase"] == 2

    def sel(case, phase, action):
        return [r for r in rows if (r["case"], r["phase"], r["action"]) == (case, phase,
                                                                            action)]

    c1 = summary["measured"]["case1"]
    for a in ACTIONS:
        k = sum(r["ally_goal"] for r in sel("case1", "trial", a))
        assert c1["per_action"][a]["ally_goal_rate"] == stats.wilson(k, 2).as_dict()
    alone = sum(r["operator_alone"] for r in rows if r["case"] == "case1")
    assert c1["operator_alone_all_trials"]["successes"] == alone
    assert c1["operator_alone_all_trials"]["trials"] == 6
    for r in rows:  # operator alone: an ally goal last touched by the operator
        assert r["operator_alone"] == int(r["ally_goal"] == 1
                                          and r["last_touch"] == "operator")
    k_b = sum(r["ally_goal"] for r in sel("case2", "after_switch", "blocking"))
    k_w = sum(r["ally_goal"] for r in sel("case2", "after_switch", "wait_for_pass"))
    d = summary["measured"]["case2"]["after_switch"]["blocking_minus_wait_for_pass"]
    assert {k: d[k] for k in ("difference", "low", "high", "n_a", "n_b")} == {
        k: v for k, v in stats.newcombe_difference(k_b, 2, k_w, 2).as_dict().items()
        if k in ("difference", "low", "high", "n_a", "n_b")}
    png = (out / "premise_goal_rates.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000


def test_bad_trial_count_is_one_line_and_exit_2(tmp_path):
    p = premise("--out", str(tmp_path), "--trials", "0", "--no-progress")
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "--trials" in p.stderr


@pytest.mark.slow
def test_premise_killed_and_resumed_gives_the_same_rows(tmp_path, quick_run):
    _, _, full = quick_run
    part = tmp_path / "part"
    args = ("--out", str(part), "--quick", "--trials", "2", "--workers", "1", "--no-progress")
    assert premise(*args, "--stop-after", "1").returncode == 3
    p = premise(*args, "--resume")
    assert p.returncode == 0, p.stderr
    assert (part / "results.csv").read_bytes() == (full / "results.csv").read_bytes()
