"""Run checkpoints are data: exact round trips, and every damaged, foreign or old file a
one-line CheckpointError before any game (never a traceback, never code run)."""

from __future__ import annotations

import hashlib
import json
import math
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from experiments._match import restore_team, team_state
from irss_mj import runs
from irss_mj.agents import CooperativeTeam, LearningConfig

ROOT = Path(__file__).resolve().parents[1]
FUZZ = settings(max_examples=300, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


def learned_team(updates: int = 60, seed: int = 0) -> CooperativeTeam:
    """A learning team whose Q-tables hold ``updates`` eq. (1) updates per role (no game:
    the table's own update), with two games and their log counted."""
    team = CooperativeTeam()
    rng = np.random.default_rng(seed)
    for table in team.tables.values():
        for _ in range(updates):
            table.update(int(rng.integers(table.n_states)), int(rng.integers(3)),
                         float(rng.choice([-1.0, 0.0, 1.0])), int(rng.integers(table.n_states)))
    team.games_played = 2
    team.game_log = [{"evaluated": 5, "started": {"attacker": [1, 2, 0]}}, {"evaluated": 7}]
    return team


def sample_checkpoint() -> runs.Checkpoint:
    data, arrays = team_state(learned_team())
    rows = [{"arm": "learning", "seed": 0, "game": g, "ally_goals": g % 3, "sim_seconds": 10.0,
             "ball_time_ally_half_s": 0.1 + 0.2 * g, "outcome": "ally_goal", "late": True}
            for g in range(3)]
    return runs.Checkpoint("learning_seed0", "0123456789abcdef", rows, [1.5, 2.25, 0.1],
                           [1.0, math.nan, 0.05], {"ally": data}, {f"ally.{k}": v
                                                                   for k, v in arrays.items()})


BLOB = runs.encode_checkpoint(sample_checkpoint())


def refused(data: bytes) -> str:
    """The CheckpointError message ``data`` gets (fails the test on anything else)."""
    with pytest.raises(runs.CheckpointError) as e:
        runs.decode_checkpoint(data, "DIR/runs/k.ckpt")
    message = str(e.value)
    assert message.startswith("DIR/runs/k.ckpt: ") and "\n" not in message
    return message


# ---- round trips -------------------------------------------------------------------------
def test_round_trip_is_exact():
    ck = sample_checkpoint()
    back = runs.decode_checkpoint(runs.encode_checkpoint(ck))
    assert back.rows == ck.rows and back.key == ck.key and back.fingerprint == ck.fingerprint
    assert [type(v) for v in back.rows[0].values()] == [type(v) for v in ck.rows[0].values()]
    assert back.wall_s == ck.wall_s
    assert back.physics_s[0] == 1.0 and math.isnan(back.physics_s[1])
    assert back.state_json == ck.state_json
    assert back.state_arrays.keys() == ck.state_arrays.keys()
    for k, a in ck.state_arrays.items():
        assert back.state_arrays[k].dtype == a.dtype
        np.testing.assert_array_equal(back.state_arrays[k], a)


def test_numeric_arrays_of_every_allowed_dtype_round_trip_and_others_are_refused():
    arrays = {d: (np.arange(6) % 2).astype(d).reshape(2, 3) for d in runs.ARRAY_DTYPES}
    arrays["big_endian"] = np.arange(4, dtype=">f8")
    ck = runs.Checkpoint("k", "f", [], [], [], {}, arrays)
    back = runs.decode_checkpoint(runs.encode_checkpoint(ck)).state_arrays
    for k, a in arrays.items():
        np.testing.assert_array_equal(back[k], a)
        assert back[k].dtype.byteorder in "=<|"
    for bad in (np.array([{"x": 1}], dtype=object), np.array(["text"])):
        with pytest.raises(TypeError, match="numbers only"):
            runs.encode_checkpoint(runs.Checkpoint("k", "f", [], [], [], {}, {"a": bad}))


def test_a_team_restored_from_its_state_equals_the_team():
    team = learned_team()
    data, arrays = team_state(team)
    fresh = CooperativeTeam()
    restore_team(fresh, json.loads(json.dumps(data)), arrays)
    for role, table in team.tables.items():
        for a, b in zip(table.items(), fresh.tables[role].items(), strict=True):
            np.testing.assert_array_equal(a, b)
        assert len(fresh.tables[role]) == len(table) > 0
    assert fresh.memory_bytes() == team.memory_bytes()  # q_memory_bytes is a result column
    assert (fresh.games_played, fresh.game_log) == (team.games_played, team.game_log)


def test_a_resumed_3v3_run_equals_one_run_to_the_q_memory(tmp_path):
    """The teams of experiments/_match.py through a checkpoint: the learning team's
    Q-tables, games played and log come back, so every column (Q rows, Q memory, goals)
    of the resumed games equals the uninterrupted run's."""
    config = {"sensing": "ideal", "game_seconds": 2.0, "opponent": "opponent_balanced",
              "operator": {}, "learning": {}, "ally": "learning"}
    spec = runs.RunSpec.in_module("experiments._match", "learning_seed0", config, 3, 3)
    whole, _, _ = runs.run_one(spec, tmp_path / "whole")
    with pytest.raises(runs.Interrupted):
        runs.run_one(spec, tmp_path / "part", stop_after=1)
    resumed, state, _ = runs.run_one(spec, tmp_path / "part", resume=True)
    assert resumed == whole and whole[-1]["q_states_defender"] > 0
    assert state["ally"].games_played == 3 and len(state["ally"].game_log) == 3


def test_a_trusted_format_1_pickle_is_converted_and_resumes_exactly(tmp_path, capsys):
    """A pickle checkpoint as format 1 wrote it (the whole state pickled beside the rows):
    refused by default; converted with trust_pickles (the command's
    --trust-pickle-checkpoints), after which the run goes on as if never interrupted."""
    config = {"sensing": "ideal", "game_seconds": 2.0, "opponent": "opponent_balanced",
              "operator": {}, "learning": {}, "ally": "learning"}
    spec = runs.RunSpec.in_module("experiments._match", "learning_seed0", config, 4, 3)
    whole = runs.run_all([spec], tmp_path / "whole", progress=False)["learning_seed0"][0]
    first = runs.RunSpec.in_module("experiments._match", "learning_seed0", config, 4, 1)
    rows, state, wall = runs.run_one(first, tmp_path / "scratch")
    path = runs.checkpoint_path(tmp_path / "old", spec.key)
    path.parent.mkdir(parents=True)
    old = {"version": 1, "fingerprint": runs._fingerprint_v1(spec), "rows": rows,
           "state": state, "wall_s": [wall], "physics_s": [0.5]}
    path.write_bytes(pickle.dumps(old, protocol=pickle.HIGHEST_PROTOCOL))
    with pytest.raises(runs.CheckpointError, match="--trust-pickle-checkpoints"):
        runs.run_all([spec], tmp_path / "old", resume=True, progress=False)
    other = runs.RunSpec.in_module("experiments._match", "learning_seed0", config, 5, 3)
    with pytest.raises(runs.CheckpointMismatch):
        runs.run_all([other], tmp_path / "old", resume=True, progress=False,
                     trust_pickles=True)
    resumed = runs.run_all([spec], tmp_path / "old", resume=True, progress=False,
                           trust_pickles=True)["learning_seed0"][0]
    assert resumed == whole
    assert "converted from format 1" in capsys.readouterr().err
    assert runs.read_checkpoint(path, spec).wall_s[0] == wall


def _same(a, b, path="team", seen=None) -> None:
    """Assert that ``a`` and ``b`` hold the same values all the way down (Q-tables by their
    contents, generators by their state, other objects attribute by attribute)."""
    from irss_mj.agents.qlearning import QTable

    seen = set() if seen is None else seen
    if id(a) in seen:
        return
    seen.add(id(a))
    assert type(a) is type(b), path
    if isinstance(a, QTable):
        for x, y in zip(a.items(), b.items(), strict=True):
            np.testing.assert_array_equal(x, y, err_msg=path)
        _same(a.config, b.config, f"{path}.config", seen)
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=path)
    elif isinstance(a, np.random.Generator):
        assert a.bit_generator.state == b.bit_generator.state, path
    elif isinstance(a, dict):
        assert list(a) == list(b), path
        for k in a:
            _same(a[k], b[k], f"{path}[{k!r}]", seen)
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{path}[{i}]", seen)
    elif hasattr(a, "__dict__") and not callable(a):
        _same(vars(a), vars(b), path, seen)
    else:
        assert a == b or (a != a and b != b), path  # NaN equals NaN here


@pytest.mark.parametrize("learning", [
    LearningConfig(),
    LearningConfig(model="linear", temperature_scale="spread", temperature=0.5)])
def test_nothing_a_team_carries_between_games_is_left_out_of_its_state(learning):
    """After a game, a team restored from :func:`team_state` and reset for the next game is
    the played team reset for it, attribute by attribute: anything a team learns or counts
    from game to game outside what team_state keeps would show here."""
    from irss_mj import tasks
    from irss_mj.agents import DriveLimits, make_team
    from irss_mj.match import play_match

    env = tasks.load("match", random=0, game_seconds=5.0, sensing="ideal")
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    played = CooperativeTeam(limits, learning_config=learning)
    play_match(env, played, make_team("opponent_balanced", limits), seed=5)
    data, arrays = team_state(played)
    restored = CooperativeTeam(limits, learning_config=learning)
    restore_team(restored, json.loads(json.dumps(data)), arrays)
    for team in (played, restored):
        team.reset(3, seed=11)
    assert sum(len(t) for t in played.tables.values()) > 0 and played.games_played == 1
    _same(played, restored)


def test_a_team_refuses_q_tables_learned_otherwise():
    data, arrays = team_state(learned_team())
    other = CooperativeTeam(learning_config=LearningConfig(backup="min"))
    with pytest.raises(ValueError, match="its Q-tables: the attacker table was learned with "
                                         "backup 'max'"):
        restore_team(other, data, arrays)
    with pytest.raises(ValueError, match="not a readable Q-table file"):
        restore_team(CooperativeTeam(), data, {"qtables": np.frombuffer(b"PK junk", np.uint8)})
    with pytest.raises(ValueError, match="games_played"):
        restore_team(CooperativeTeam(), {**data, "games_played": -1}, arrays)


# ---- fuzz: every damaged file is refused with one line -------------------------------------
@FUZZ
@given(st.integers(0, len(BLOB) - 1))
def test_truncation_at_any_point(n):
    message = refused(BLOB[:n])
    if n >= 100:  # past the format line: it says how much is missing
        assert f"truncated: {n} of its {len(BLOB)} bytes" in message


@FUZZ
@given(st.integers(0, 8 * len(BLOB) - 1))
def test_any_single_bit_flip(bit):
    data = bytearray(BLOB)
    data[bit // 8] ^= 1 << (bit % 8)
    refused(bytes(data))


@FUZZ
@given(st.dictionaries(st.integers(0, len(BLOB) - 1), st.integers(1, 255), min_size=1,
                       max_size=8))
def test_any_bytes_overwritten(edits):
    data = bytearray(BLOB)
    for at, xor in edits.items():
        data[at] ^= xor
    refused(bytes(data))


@FUZZ
@given(st.binary(max_size=400))
def test_arbitrary_bytes_and_junk_after_a_whole_checkpoint(junk):
    if junk:
        refused(junk)
        assert "bytes where its format line says" in refused(BLOB + junk)


def _sealed(header_bytes: bytes, arrays: bytes = b"") -> bytes:
    """A file with a correct length and digest around any header: what a crafted file that
    passes the integrity checks looks like."""
    fixed = len(runs.CHECKPOINT_MAGIC) + len(b"format 2 length %016d header %016d\n" % (0, 0))
    length = fixed + len(header_bytes) + 1 + len(arrays) + 65
    body = (runs.CHECKPOINT_MAGIC + b"format 2 length %016d header %016d\n"
            % (length, len(header_bytes)) + header_bytes + b"\n" + arrays)
    return body + hashlib.sha256(body).hexdigest().encode() + b"\n"


JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
                    lambda inner: st.lists(inner, max_size=4)
                    | st.dictionaries(st.text(max_size=8), inner, max_size=4), max_leaves=20)


@FUZZ
@given(JSON, st.binary(max_size=64))
def test_a_sealed_file_with_any_json_header_is_refused_or_read(header, arrays):
    data = _sealed(json.dumps(header).encode(), arrays)
    try:
        runs.decode_checkpoint(data, "DIR/runs/k.ckpt")
    except runs.CheckpointError as e:
        assert str(e).startswith("DIR/runs/k.ckpt: ") and "\n" not in str(e)


def _parts(blob: bytes) -> tuple[dict, bytes]:
    """A checkpoint's header (parsed) and its array region."""
    start = blob.index(b"\n", len(runs.CHECKPOINT_MAGIC)) + 1
    header_len = int(blob[len(runs.CHECKPOINT_MAGIC):start].split()[-1])
    return json.loads(blob[start:start + header_len]), blob[start + header_len + 1:-65]


@FUZZ
@given(st.sampled_from(["arrays", "rows", "games", "key"]), JSON)
@example("games", "\n")  # found by the fuzzing: a value's newline once reached the message
def test_a_sealed_checkpoint_with_one_header_field_replaced_is_refused_or_read(field, value):
    """Past the digest a crafted file is judged by its structure: an array table or game
    count that does not fit is refused; rows and key are refused or read as written."""
    header, arrays = _parts(BLOB)
    if header[field] == value:
        return
    data = _sealed(json.dumps({**header, field: value}).encode(), arrays)
    if field in ("arrays", "games"):
        refused(data)
        return
    try:
        ck = runs.decode_checkpoint(data, "DIR/runs/k.ckpt")
    except runs.CheckpointError as e:
        assert str(e).startswith("DIR/runs/k.ckpt: ") and "\n" not in str(e)
    else:
        assert (ck.rows if field == "rows" else ck.key) == value


def test_rows_must_be_the_games_in_order():
    header, arrays = _parts(BLOB)
    for rows in ([{}, {}, {}], [{"game": 0}, {"game": 2}, {"game": 1}]):
        assert "not games 0, 1, 2" in refused(_sealed(json.dumps({**header, "rows": rows})
                                                      .encode(), arrays))


def test_every_kind_of_file_is_named_in_its_error(tmp_path):
    assert "empty file" in refused(b"")
    assert "not a run checkpoint" in refused(b"PK\x03\x04 a zip file, an npz")
    assert "not a run checkpoint" in refused(pickle.dumps({"version": 1}, protocol=0))
    for protocol in range(2, pickle.HIGHEST_PROTOCOL + 1):
        assert "old pickle checkpoint" in refused(pickle.dumps({"rows": []}, protocol))
    newer = BLOB.replace(b"format 2 ", b"format 3 ", 1)
    assert "format version 3; this build reads version 2" in refused(newer)
    assert "damaged: its SHA-256 digest" in refused(BLOB[:-2] + b"0\n")
    (tmp_path / "d.ckpt").mkdir()
    with pytest.raises(runs.CheckpointError, match="d.ckpt: a directory"):
        runs.read_checkpoint(tmp_path / "d.ckpt")
    with pytest.raises(runs.CheckpointError, match="cannot be read"):
        runs.read_checkpoint(tmp_path / "missing.ckpt")


class _Trap:
    """A pickle that creates a file when loaded (what a crafted checkpoint would do)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return open, (str(self.marker), "w")


def test_a_pickle_that_would_create_a_file_creates_nothing(tmp_path):
    marker = tmp_path / "pwned"
    trap = pickle.dumps({"version": 1, "rows": [], "state": _Trap(marker)}, protocol=5)
    pickle.loads(pickle.dumps(_Trap(tmp_path / "control")))  # the trap works when unpickled
    assert (tmp_path / "control").exists()
    path = tmp_path / "runs" / "k.ckpt"
    path.parent.mkdir()
    path.write_bytes(trap)
    with pytest.raises(runs.CheckpointError, match="old pickle checkpoint"):
        runs.read_checkpoint(path)
    assert not marker.exists()


# ---- the runner: a bad checkpoint stops everything before any game -------------------------
def _spec(key: str, marker: str) -> runs.RunSpec:
    return runs.RunSpec(key, "test_checkpoints:_setup", "test_checkpoints:_play",
                        {"marker": marker}, 0, 3, state_arrays="test_checkpoints:_arrays",
                        restore="test_checkpoints:_restore")


def _setup(config, seed):
    return {"games": 0}


def _play(state, config, index, seed):
    with open(config["marker"], "a") as f:  # every game played leaves a line
        f.write(f"{index}\n")
    state["games"] += 1
    return {"index": index}


def _arrays(state):
    return {"games": state["games"]}, {"played": np.arange(state["games"])}


def _restore(state, data, arrays):
    if len(arrays["played"]) != data["games"]:
        raise ValueError("played and games disagree")
    state["games"] = data["games"]


DAMAGES = {
    "truncated": lambda blob, tmp: blob[: len(blob) // 2],
    "bit flip": lambda blob, tmp: blob[:70] + bytes([blob[70] ^ 4]) + blob[71:],
    "empty": lambda blob, tmp: b"",
    "foreign pickle": lambda blob, tmp: pickle.dumps(_Trap(tmp / "pwned")),
    "directory": None,
}


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("damage", list(DAMAGES))
def test_a_damaged_checkpoint_stops_the_run_before_any_game(tmp_path, damage, workers):
    marker = tmp_path / "games.txt"
    specs = [_spec(k, str(marker)) for k in ("a", "b")]
    with pytest.raises(runs.Interrupted):
        runs.run_all(specs, tmp_path, workers=1, progress=False, stop_after=1)
    with pytest.raises(runs.Interrupted):  # one game each: a, then b
        runs.run_all(specs[1:], tmp_path, resume=True, workers=1, progress=False,
                     stop_after=1)
    played = marker.read_text()
    good = runs.checkpoint_path(tmp_path, "b").read_bytes()
    bad = runs.checkpoint_path(tmp_path, "a")
    if DAMAGES[damage] is None:
        bad.unlink()
        bad.mkdir()
    else:
        bad.write_bytes(DAMAGES[damage](bad.read_bytes(), tmp_path))
    with pytest.raises(runs.CheckpointError) as e:
        runs.run_all(specs, tmp_path, resume=True, workers=workers, progress=False)
    assert str(e.value).startswith(str(bad)) and "\n" not in str(e.value)
    assert marker.read_text() == played  # no game was played
    assert runs.checkpoint_path(tmp_path, "b").read_bytes() == good
    assert not (tmp_path / "pwned").exists()


def test_a_sealed_checkpoint_whose_state_does_not_fit_fails_in_its_worker(tmp_path):
    """Past the integrity checks (a crafted file with a correct digest), restore() judges
    the state: the error comes back through the process pool as one line."""
    marker = tmp_path / "games.txt"
    specs = [_spec(k, str(marker)) for k in ("a", "b")]
    with pytest.raises(runs.Interrupted):
        runs.run_all(specs, tmp_path, workers=1, progress=False, stop_after=1)
    path = runs.checkpoint_path(tmp_path, "a")
    ck = runs.read_checkpoint(path)
    ck.state_json["games"] = 5
    runs.write_checkpoint(path, ck)
    with pytest.raises(runs.CheckpointError, match=r"a.ckpt: its state does not fit this run "
                                                   r"\(ValueError: played and games disagree"):
        runs.run_all(specs, tmp_path, resume=True, workers=2, progress=False)
    assert len(runs.read_checkpoint(runs.checkpoint_path(tmp_path, "b")).rows) == 3  # b ran on
    assert len(runs.read_checkpoint(path).rows) == 1


def test_no_checkpoint_can_be_written_where_a_directory_stands(tmp_path):
    marker = tmp_path / "games.txt"
    runs.checkpoint_path(tmp_path, "a").mkdir(parents=True)
    with pytest.raises(runs.CheckpointError, match="not a regular file"):
        runs.run_all([_spec("a", str(marker))], tmp_path, progress=False)
    assert not marker.exists()


# ---- the command line: one line, exit 2, nothing run ---------------------------------------
@pytest.mark.parametrize("damage", ["truncated", "foreign pickle", "directory"])
def test_the_experiment_command_refuses_a_damaged_checkpoint(tmp_path, damage):
    out = tmp_path / "out"
    path = runs.checkpoint_path(out, "learning_seed0")
    path.parent.mkdir(parents=True)
    other = runs.checkpoint_path(out, "baseline_seed0")
    other.write_bytes(BLOB)
    if damage == "directory":
        path.mkdir()
    else:
        path.write_bytes(DAMAGES[damage](BLOB, tmp_path))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-m", "experiments", "sim-human", "--quick", "--out",
                        str(out), "--resume", "--no-progress"], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: "), p.stderr
    assert sorted(x.name for x in out.rglob("*")) == sorted(["runs", path.name, other.name])
    assert other.read_bytes() == BLOB
    assert not (tmp_path / "pwned").exists()
