"""Malformed and extreme input gets one clear line naming the problem, never a traceback."""

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from irss_mj import cli, params, scene, tasks
from irss_mj.commands import UsageError

ANY_TEXT = st.text(min_size=0, max_size=12)
NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12))


@settings(max_examples=200, deadline=None)
@given(name=st.sampled_from(sorted(params.registry())), value=st.one_of(NUMBERS, ANY_TEXT))
def test_override_values_are_checked(name, value):
    p = params.get_parameter(name)
    try:
        v = p.check(value)
    except params.ParameterError as e:
        msg = str(e)
        assert name in msg and "\n" not in msg
        return
    assert math.isfinite(v) and p.min <= v <= p.max


@settings(max_examples=100, deadline=None)
@given(name=ANY_TEXT)
def test_unknown_parameter_names_are_rejected(name):
    if name in params.registry():
        return
    with pytest.raises(params.ParameterError, match="unknown parameter"):
        params.get_parameter(name)


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(seconds=ANY_TEXT, seed=ANY_TEXT)
def test_match_arguments_parse_or_fail_cleanly(seconds, seed):
    parser, _ = cli.build_parser()
    try:
        args = parser.parse_args(["match", "--seconds", seconds, "--seed", seed])
    except UsageError as e:
        assert "\n" not in str(e) and ("--seconds" in str(e) or "--seed" in str(e)
                                       or "expected one argument" in str(e))
        return
    assert args.seconds > 0 and math.isfinite(args.seconds)
    assert isinstance(args.seed, int) and args.seed >= 0


@pytest.mark.parametrize("argv", [
    ["match", "--seconds", "nan"], ["match", "--seconds", "inf"], ["match", "--seconds", "0"],
    ["match", "--seed", "-1"], ["match", "--seed", "1e3"], ["match", "--frobnicate"],
    ["match", "--task"], [],
])
def test_cli_exit_2_one_line(argv, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("irss-mj: error:") and "\n" not in err


@settings(max_examples=40, deadline=None)
@given(n_ally=st.one_of(st.integers(-5, 8), st.floats(), st.text(max_size=3), st.booleans()))
def test_robot_counts_are_checked(n_ally):
    try:
        cfg = scene.SceneConfig(n_ally=n_ally)
    except ValueError as e:
        assert "n_ally" in str(e)
        return
    assert 1 <= cfg.n_ally <= 3


@settings(max_examples=40, deadline=None)
@given(game_seconds=st.floats(allow_nan=True, allow_infinity=True))
def test_game_length_is_checked(game_seconds):
    if math.isfinite(game_seconds) and game_seconds > 0:
        return  # valid: building the environment here would only be slow
    with pytest.raises(ValueError, match="game_seconds"):
        tasks.soccer.Soccer(game_seconds=game_seconds)


FILE_BYTES = st.one_of(st.binary(max_size=300), st.text(max_size=200).map(str.encode))


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=FILE_BYTES)
def test_corrupt_qtable_files_fail_with_one_line(tmp_path, data):
    from irss_mj.agents import LearningConfig, StateConfig, load_qtables
    from irss_mj.agents.qlearning import QTableFormatError

    path = tmp_path / "q.npz"
    path.write_bytes(data)
    with pytest.raises(QTableFormatError) as e:
        load_qtables(path, StateConfig(), {"attacker": LearningConfig(),
                                           "defender": LearningConfig()})
    assert "\n" not in str(e.value)


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=FILE_BYTES)
def test_corrupt_recordings_fail_with_one_line(tmp_path, data):
    from irss_mj.identification import recording

    path = tmp_path / "r.npz"
    path.write_bytes(data)
    with pytest.raises(recording.RecordingError) as e:
        recording.load(path)
    assert "\n" not in str(e.value)


JSONISH = st.recursive(st.one_of(st.none(), st.booleans(), st.integers(-5, 5), st.floats(),
                                 st.text(max_size=5)),
                       lambda inner: st.one_of(st.lists(inner, max_size=3),
                                               st.dictionaries(st.text(max_size=8), inner,
                                                               max_size=4)), max_leaves=12)


@settings(max_examples=150, deadline=None)
@given(raw=st.one_of(JSONISH, st.fixed_dictionaries(
    {"experiment": JSONISH, "grid": JSONISH}, optional={"seeds": JSONISH, "games": JSONISH,
                                                        "settings": JSONISH})))
def test_malformed_sweep_configs_fail_cleanly(raw):
    from irss_mj.sweep import SweepConfig, SweepConfigError

    try:
        cfg = SweepConfig.from_mapping(raw)
    except SweepConfigError as e:
        assert "\n" not in str(e)
        return
    assert cfg.games >= 1 and cfg.seeds and isinstance(cfg.experiment, str)
    cfg.runs()  # a valid config always expands


@pytest.mark.parametrize("argv,needle", [
    (["case1", "--out", "OUT", "--games", "abc"], "--games"),
    (["case1", "--out", "OUT", "--seeds", "0"], "--seeds and --games"),
    (["no-such-experiment"], "invalid choice"),
    (["sweep"], "config"),
    (["sweep", "missing.yaml"], "cannot read sweep config"),
])
def test_experiments_cli_exit_2_one_line(argv, needle, tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    argv = [str(tmp_path / "out") if a == "OUT" else a for a in argv]
    r = subprocess.run([sys.executable, "-m", "experiments", *argv], capture_output=True,
                       text=True, cwd=Path(__file__).resolve().parents[1], timeout=120)
    assert r.returncode == 2
    err = r.stderr.strip()
    assert needle in err and "\n" not in err and "Traceback" not in err
