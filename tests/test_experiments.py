"""Experiments: command line, output schema, exact resume, statistics, qualitative results."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from irss_mj import runs, stats

ROOT = Path(__file__).resolve().parents[1]


def run_experiment(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "experiments", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


def test_help_lists_every_experiment():
    from experiments import EXPERIMENTS

    p = run_experiment("--help")
    assert p.returncode == 0
    for name in EXPERIMENTS:
        assert name in p.stdout
    for name in ("case1", "case2", "sim-human", "two-operators"):
        assert name in EXPERIMENTS


def _check_outputs(out: Path, name: str) -> tuple[list[dict], dict]:
    rows = runs.read_csv(out / "results.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["experiment"] == name
    for key in ("config", "seeds", "versions", "timing", "outputs"):
        assert key in summary
    assert summary["versions"]["mujoco"] and summary["versions"]["numpy"]
    for fig in summary["outputs"]["figures"]:
        data = (out / fig).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    return rows, summary


VERDICT_KEYS = ("expected", "measured", "criterion", "verdict", "sizes", "declared_sizes",
                "size_as_declared")


def check_verdict_keys(summary: dict, sizes: dict | None = None) -> None:
    """The pre-registered verdict's keys (experiments/_verdict.py); a smoke run is never
    taken for the study's result."""
    for key in VERDICT_KEYS:
        assert key in summary, key
    if sizes is not None:
        assert {k: summary["sizes"][k] for k in sizes} == sizes
    if summary["sizes"].get("quick"):
        assert summary["size_as_declared"] in (False, None)


def test_case1_quick_schema_and_resume_equality(tmp_path):
    full, part = tmp_path / "full", tmp_path / "part"
    p = run_experiment("case1", "--out", str(full), "--quick", "--games", "3",
                       "--workers", "1", "--no-progress")
    assert p.returncode == 0, p.stderr
    rows, summary = _check_outputs(full, "case1")
    assert len(rows) == 3 and [r["game"] for r in rows] == [0, 1, 2]
    for col in ("outcome", "q_blocking", "q_wait_for_pass", "q_intercept", "preferred"):
        assert col in rows[0]
    assert summary["final_preferred_action"] in ("blocking", "wait_for_pass", "intercept",
                                                 "none")
    assert summary["config"]["sensing"] == "ideal"
    check_verdict_keys(summary, {"seeds": 1, "trials_per_seed": 3, "quick": True})
    assert summary["verdict"] in ("reproduced", "not reproduced", "inconclusive")
    assert summary["measured"]["final"]["preferred"] == summary["final_preferred_action"]
    assert summary["verdict"] == "inconclusive"  # one seed: no interval over seeds
    assert summary["measured"]["final"]["expected_minus_best_other"]["ci_low"] is None
    # killed after 1 trial (the checkpoint stays), then resumed: the same bytes
    p = run_experiment("case1", "--out", str(part), "--quick", "--games", "3",
                       "--workers", "1", "--no-progress", "--stop-after", "1")
    assert p.returncode == 3
    assert not (part / "results.csv").exists()
    p = run_experiment("case1", "--out", str(part), "--quick", "--games", "3",
                       "--workers", "1", "--no-progress", "--resume")
    assert p.returncode == 0, p.stderr
    assert (part / "results.csv").read_bytes() == (full / "results.csv").read_bytes()
    a, b = (json.loads((d / "summary.json").read_text()) for d in (full, part))
    for s in (a, b):
        s.pop("timing")
    assert a == b


def spec(key, play, config, seed, n_games, labels=None):
    """A runner spec of this module's toy state (a random generator and a running sum)."""
    return runs.RunSpec(key, "test_experiments:_setup", f"test_experiments:{play}", config,
                        seed, n_games, labels or {}, state_arrays="test_experiments:_arrays",
                        restore="test_experiments:_restore")


def test_resume_refuses_a_checkpoint_of_another_configuration(tmp_path):
    first = spec("k", "_play", {"a": 1}, 0, 3)
    runs.run_one(first, tmp_path)
    other = spec("k", "_play", {"a": 2}, 0, 3)
    with pytest.raises(runs.CheckpointMismatch, match="another configuration"):
        runs.run_one(other, tmp_path, resume=True)


def _setup(config, seed):
    return {"rng": np.random.default_rng(seed), "total": 0.0}


def _arrays(state):
    """The generator's state as its plain dict, the sum as a JSON number."""
    return {"rng": state["rng"].bit_generator.state, "total": state["total"]}, {}


def _restore(state, data, arrays):
    state["rng"].bit_generator.state = data["rng"]
    state["total"] = data["total"]


def _play(state, config, index, seed):
    state["total"] += float(state["rng"].random()) + np.random.default_rng(seed).random()
    return {"total": state["total"]}


def test_runner_resume_is_exact_and_seeds_depend_on_index_only(tmp_path):
    spec_ = spec("k", "_play", {}, 7, 6, {"seed": 7})
    rows, _, _ = runs.run_one(spec_, tmp_path / "a")
    with pytest.raises(runs.Interrupted):
        runs.run_one(spec_, tmp_path / "b", stop_after=4)
    rows_b, _, _ = runs.run_one(spec_, tmp_path / "b", resume=True)
    assert rows == rows_b
    assert runs.game_seed(7, 3) == runs.game_seed(7, 3) != runs.game_seed(7, 4)
    assert runs.game_seed(7, 3) != runs.game_seed(8, 3)


def test_csv_round_trip_keeps_floats_exact(tmp_path):
    rows = [{"a": 1, "b": 0.1 + 0.2, "c": "x"}, {"a": 2, "b": 1e-17, "c": "y"}]
    runs.write_csv(tmp_path / "r.csv", rows)
    assert runs.read_csv(tmp_path / "r.csv") == rows


def test_sim_human_quick_schema(tmp_path):
    out = tmp_path / "sim"
    p = run_experiment("sim-human", "--out", str(out), "--quick", "--workers", "1",
                       "--no-progress")
    assert p.returncode == 0, p.stderr
    rows, summary = _check_outputs(out, "sim-human")
    assert {r["arm"] for r in rows} == {"learning", "baseline"}
    assert len(rows) == 4
    for r in rows:
        assert r["ball_time_ally_half_s"] + r["ball_time_opponent_half_s"] <= 10.0 + 1e-6
    for arm in ("learning", "baseline"):  # the summary is computed from these rows
        goals = [r["ally_goals"] for r in rows if r["arm"] == arm]
        assert summary["arms"][arm]["ally_goals"]["mean"] == pytest.approx(np.mean(goals))
    assert len(summary["outputs"]["figures"]) == 4
    assert summary["config"]["sensing"] == "ideal"
    assert "trend_per_game" in summary["arms"]["learning"]["ally_goals"]
    check_verdict_keys(summary, {"seeds": 1, "learning_games_per_run": 2, "quick": True})
    # one second-half game per arm: no Welch interval, so nothing to judge
    assert "learning_vs_baseline_goal_difference_second_half" not in summary
    assert summary["verdict"] == "not measured" and summary["measured"] is None
    assert summary["size_as_declared"] is False and summary["verdict_note"]


@pytest.mark.slow  # about a minute each on a loaded machine
@pytest.mark.parametrize("name,args,paper", [
    ("case2", ("--games", "4"), True),
    ("two-operators", (), True),
    ("backup", (), False),
    ("state-reduction", ("--games", "4"), False),  # 2 second-half games: the interval
    ("adaptation", (), False),
    ("sensing", (), False),
    ("headroom", ("--seconds", "2"), False),
    ("skills", ("--trials", "2"), False),
])
def test_every_experiment_carries_the_verdict_keys(tmp_path, name, args, paper):
    p = run_experiment(name, "--out", str(tmp_path), "--quick", "--no-progress", *args)
    assert p.returncode == 0, p.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    check_verdict_keys(summary)
    if paper:
        assert summary["verdict"] in ("reproduced", "not reproduced", "inconclusive")
        assert summary["expected"] and summary["size_as_declared"] is False
    else:
        assert summary["verdict"] == "no claim (beyond the paper)"
        assert summary["expected"] is None and summary["measured"]


def test_mean_band_and_trend():
    rng = np.random.default_rng(0)
    runs_ = 2.0 + rng.normal(0, 1, size=(50, 40))
    mean, lo, hi = stats.mean_band(runs_)
    assert np.all(lo < mean) and np.all(mean < hi)
    assert 0.85 < np.mean((lo < 2.0) & (2.0 < hi)) <= 1.0  # about 95% coverage
    x = np.arange(200.0)
    t = stats.trend(x, 0.01 * x + rng.normal(0, 0.2, 200))
    assert t.low < 0.01 < t.high and t.significant
    d = stats.difference(rng.normal(1, 1, 400), rng.normal(0, 1, 400))
    assert d.low > 0 and d.p_value < 1e-6
    assert np.allclose(stats.moving_average(np.arange(5.0), 2), [0, 0.5, 1.5, 2.5, 3.5])


def test_window_band_pools_seeds_and_games():
    rng = np.random.default_rng(1)
    runs_ = 1.0 + rng.normal(0, 1, size=(2, 400))  # two seeds, as in a short study
    mean, lo, hi = stats.window_band(runs_, 10)
    np.testing.assert_allclose(mean[9:], stats.moving_average(runs_, 10).mean(axis=0)[9:])
    y = runs_[:, 190:200].ravel()  # game 199's sample: 2 seeds x 10 games
    half = hi[199] - mean[199]
    assert half == pytest.approx(2.093 * y.std(ddof=1) / np.sqrt(20), rel=1e-3)  # t(19)
    covered = (lo[9:] < 1.0) & (1.0 < hi[9:])
    assert 0.85 < covered.mean() <= 1.0  # about 95 %
    assert np.all(hi[9:] - lo[9:] < 1.5)  # the over-seeds t band (t = 12.7) is ~10 wide
    _, lo1, hi1 = stats.window_band(runs_[:1], 10)  # one seed still has a band
    assert np.all(hi1[1:] > lo1[1:])


@pytest.mark.slow
@pytest.mark.xfail(reason="not reproduced: the simulated operator's passes rarely reach the "
                   "attacker from the case1 placement; see docs/experiments.md, Case 1",
                   strict=False)
def test_case1_attacker_prefers_wait_for_pass(tmp_path):
    """Fig. 6: after 60 trials (3 seeds) the attacker prefers waiting for the pass."""
    p = run_experiment("case1", "--out", str(tmp_path), "--seeds", "3", "--no-progress")
    assert p.returncode == 0, p.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["final_preferred_action"] == "wait_for_pass"


@pytest.mark.slow
def test_case2_attacker_switches_to_blocking(tmp_path):
    """Fig. 7: wait for pass while the operator passes, blocking after it plays alone."""
    p = run_experiment("case2", "--out", str(tmp_path), "--seeds", "3", "--no-progress")
    assert p.returncode == 0, p.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["preferred_before_switch"] == "wait_for_pass"
    assert summary["preferred_at_end"] == "blocking"


def _play_physics(state, config, index, seed):
    env = runs.environment("match", sensing="ideal", game_seconds=1.0)
    env.reset()
    for _ in range(config["ticks"]):
        env.step(np.zeros((6, 2)))
    return {"ticks": config["ticks"]}


def test_runner_times_the_physics_inside_each_game_and_keeps_it_across_resume(tmp_path):
    physics = spec("p", "_play_physics", {"ticks": 20}, 0, 3)
    with pytest.raises(runs.Interrupted):
        runs.run_one(physics, tmp_path, stop_after=2)
    runs.run_one(physics, tmp_path, resume=True)
    t = runs.timing(tmp_path, ["p", "missing"])
    assert t["games_with_physics_time"] == 3
    assert 0 < t["physics_seconds"] < t["wall_seconds"]
    assert t["wall_over_physics"] == pytest.approx(t["wall_seconds"] / t["physics_seconds"])
    idle = spec("q", "_play", {}, 0, 2)
    runs.run_one(idle, tmp_path)  # games without physics
    assert runs.timing(tmp_path, ["q"])["wall_over_physics"] is None


def _play_slowly(state, config, index, seed):
    # once the marker exists every game lasts a minute: a worker not stopped outright is
    # still in it when the test looks
    time.sleep(60.0 if Path(config["marker"]).exists() else 0.05)
    return {"index": index}


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_sigterm_stops_the_worker_processes_and_keeps_the_checkpoints(tmp_path):
    """A run sent SIGTERM exits 3 with one line, leaves no worker playing on (a worker
    left running would write into the checkpoints of a resumed run) and the games played
    stay checkpointed."""
    marker = tmp_path / "slow"
    config = {"marker": str(marker)}
    script = textwrap.dedent(f"""
        import sys
        from irss_mj import runs
        from irss_mj.runs import Terminated
        from test_experiments import spec
        specs = [spec(k, "_play_slowly", {config!r}, 0, 100000) for k in ("a", "b")]
        try:
            runs.run_all(specs, {str(tmp_path)!r}, workers=2, progress=False)
        except Terminated as e:
            print(e, file=sys.stderr)
            sys.exit(3)
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent),
                                                        os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, stderr=subprocess.PIPE,
                            text=True)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not all(
                runs.checkpoint_path(tmp_path, k).exists() for k in ("a", "b")):
            time.sleep(0.2)
        workers = [c for c in _children(proc.pid) if _alive(c)]
        assert len(workers) >= 2  # the pool's two workers (and the resource tracker)
        marker.touch()
        time.sleep(0.5)  # both workers are in a minute-long game now
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)  # not waiting for the games to end
    finally:
        proc.kill()
        for w in workers:  # the pool's workers end by themselves once their parent is gone
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and _alive(w):
                time.sleep(0.1)
    assert proc.returncode == 3
    assert "SIGTERM" in err and "--resume" in err
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers)
    for k in ("a", "b"):  # what was played is there, whole
        ck = runs.read_checkpoint(runs.checkpoint_path(tmp_path, k),
                                  spec(k, "_play_slowly", config, 0, 100000))
        assert len(ck.rows) == len(ck.wall_s) >= 1


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_workers_end_by_themselves_when_the_run_is_killed_outright(tmp_path):
    """SIGKILL gives the parent no chance to stop its workers: they notice and exit."""
    script = textwrap.dedent(f"""
        from irss_mj import runs
        from test_experiments import spec
        specs = [spec(k, "_play_slowly", {{"marker": {str(tmp_path / "never")!r}}}, 0, 100000)
                 for k in ("a", "b")]
        runs.run_all(specs, {str(tmp_path)!r}, workers=2, progress=False)
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent),
                                                        os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-c", script], env=env)
    try:
        deadline = time.monotonic() + 60
        workers: list[int] = []
        while time.monotonic() < deadline and not all(
                runs.checkpoint_path(tmp_path, k).exists() for k in ("a", "b")):
            time.sleep(0.2)
        workers = [c for c in _children(proc.pid) if _alive(c)]
        assert len(workers) >= 2
    finally:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.2)
    assert not any(_alive(w) for w in workers)


def test_reduced_state_team_holds_dropped_variables_at_their_first_level():
    """The ablation's team learns on states with the dropped variables removed (its
    ``state_index`` hook), while the full team's states use them."""
    from experiments._match import ReducedStateTeam
    from irss_mj import agents, tasks
    from irss_mj.agents.state import decode
    from irss_mj.match import play_match

    env = tasks.load("match", random=0, game_seconds=20.0, sensing="ideal")
    limits = agents.DriveLimits.from_geometry(env.physics.robot_geometry)
    dropped = {"attacker": ["ball_distance", "ball_direction"], "defender": ["ball_angle"]}
    levels = {}
    for name, team in (("full", ReducedStateTeam(limits)),
                       ("reduced", ReducedStateTeam(limits, dropped=dropped))):
        play_match(env, team, agents.make_team("opponent_balanced", limits), seed=3)
        levels[name] = {role: np.array([decode(role, int(s)) for s in t.items()[0]])
                        for role, t in team.tables.items()}
    for role, columns in (("attacker", [0, 8]), ("defender", [1])):
        assert len(levels["reduced"][role]) > 0
        assert np.all(levels["reduced"][role][:, columns] == 0)
        assert np.any(levels["full"][role][:, columns] != 0)


def test_band_shades_from_its_start_index():
    from irss_mj import figures

    fig, ax = figures.figure()
    x = np.arange(1, 21)
    figures.band(ax, x, np.ones(20), np.zeros(20), np.full(20, 2.0), label="a", start=9)
    (poly,) = ax.collections
    xs = poly.get_paths()[0].vertices[:, 0]
    assert xs.min() == 10 and xs.max() == 20
    assert ax.lines[0].get_xdata()[0] == 1  # the mean line still starts at game 1
