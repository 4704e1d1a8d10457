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


#: What --help and argument errors must not import: the simulation stack and its helpers.
SIMULATION = {"mujoco", "dm_control", "numba", "scipy", "filterpy", "gymnasium", "matplotlib",
              "OpenGL"}


def imported(*argv: str) -> tuple[int, set[str]]:
    """Exit status and the top-level packages a command imported (python -X importtime)."""
    from pathlib import Path

    r = subprocess.run([sys.executable, "-X", "importtime", *argv], capture_output=True,
                       text=True, timeout=300, cwd=Path(__file__).parents[1])
    names = {line.rsplit("|", 1)[1].strip().split(".")[0] for line in r.stderr.splitlines()
             if line.startswith("import time:") and line.count("|") == 2}
    return r.returncode, names - {"imported package"}


@pytest.mark.parametrize("argv,status,allowed", [
    (["-m", "irss_mj.cli", "--help"], 0, set()),
    (["-m", "irss_mj.cli", "match", "--seconds", "-1"], 2, set()),
    (["-m", "irss_mj.cli", "match", "--help"], 0, set()),
    (["-m", "irss_mj.cli", "bench", "--rounds", "x"], 2, set()),
    (["-m", "irss_mj.cli", "render", "--fps", "0", "--out", "a.mp4"], 2, {"numpy"}),
    (["-m", "experiments", "--help"], 0, set()),
    (["-m", "experiments", "case1", "--seeds", "x", "--out", "o"], 2, set()),
])
def test_help_and_argument_errors_import_no_simulation(argv, status, allowed):
    code, names = imported(*argv)
    assert code == status
    assert not names & (SIMULATION | {"numpy"}) - allowed, sorted(names)


def test_experiments_command_line_reads_what_each_module_declares():
    import importlib

    from experiments import EXPERIMENTS
    from experiments.__main__ import declared

    for module_name in EXPERIMENTS.values():
        meta, module = declared(module_name), importlib.import_module(module_name)
        assert (meta.HELP, meta.DEFAULTS) == (module.HELP, module.DEFAULTS)
