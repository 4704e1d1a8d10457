"""The irss-mj command line: JSON output and clear errors."""

import json
import subprocess
import sys

import pytest

from irss_mj import cli


def run(*args):
    return subprocess.run([sys.executable, "-m", "irss_mj.cli", *args], capture_output=True,
                          text=True, timeout=300)


def test_match_json_parses(tmp_path):
    r = run("match", "--seconds", "3", "--seed", "2", "--json", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert set(out["score"]) == {"ally", "opponent"}
    assert set(out["ball_time"]) == {"ally_half", "opponent_half"}
    assert out["sim_seconds"] == pytest.approx(3.0, abs=1e-6)
    assert out["wall_seconds"] > 0
    assert json.loads((tmp_path / "match.json").read_text())["score"] == out["score"]


@pytest.mark.parametrize("args,needle", [
    (["match", "--task", "nope"], "unknown task"),
    (["match", "--seconds", "-3"], "--seconds must be positive"),
    (["match", "--seconds", "abc"], "--seconds must be a number"),
    (["match", "--seed", "1.5"], "--seed must be an integer"),
    (["bogus"], "invalid choice"),
])
def test_bad_arguments_exit_2_with_one_line(args, needle, capsys):
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err and "Traceback" not in err


def test_same_seed_same_match():
    a = json.loads(run("match", "--seconds", "2", "--seed", "5", "--json").stdout)
    b = json.loads(run("match", "--seconds", "2", "--seed", "5", "--json").stdout)
    for key in ("score", "ball_time", "possession"):
        assert a[key] == b[key]
