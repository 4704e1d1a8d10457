"""The claims table (experiments/claims.py) read from hand-made summaries: the criterion's
quantities with their intervals, the declared-size column, and one-line errors."""

from __future__ import annotations

import json

import pytest

from experiments import _verdict as v
from experiments import claims
from experiments.__main__ import main as experiments_main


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
    assert claims.estimate({"difference": -0.075, "low": -0.26, "high": 0.117}) == \
        "-0.07 [-0.26, +0.12]"
    # an interval that could not be formed (one seed): its ends are null in summary.json
    assert claims.estimate({"rise": None, "low": None, "high": None}) == "- [-, -]"
    assert claims.estimate({"mean": 1.0}) is None and claims.estimate(3.0) is None


def test_table_reads_each_runs_criterion_and_size(tmp_path):
    _write(tmp_path / "study" / "case1", _case1_summary(5, [0.5, 0.6, 0.55, 0.7, 0.65]))
    _write(tmp_path / "study" / "case1_small", _case1_summary(2, [0.5, 0.6]))
    _write(tmp_path / "study" / "skills", {"experiment": "skills", "pass_completion": 0.8})
    text = claims.table([tmp_path / "study"])
    lines = text.splitlines()
    assert len(lines) == 2 + 2  # header, rule, the two case1 runs (skills has no verdict)
    full, small = (dict(zip([c.strip() for c in lines[0].strip("|").split("|")],
                            [c.strip() for c in row.strip("|").split("|")], strict=True))
                   for row in lines[2:])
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
     "no summary with a verdict"),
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
