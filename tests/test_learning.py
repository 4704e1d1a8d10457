"""The learners beyond the paper: the linear learner's file form and checkpoints, the
temperature scaled to the spread of Q, the frozen greedy policy and its paired
evaluation games."""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

from experiments._match import restore_team, team_state
from irss_mj import runs
from irss_mj.agents import CooperativeTeam, LearningConfig, qlearning, state
from irss_mj.agents.qlearning import LinearQ, QTable, QTableFormatError
from irss_mj.agents.state import StateConfig

LINEAR = LearningConfig(model="linear", temperature_scale="spread", temperature=0.5)
ROLES = tuple(qlearning.ACTIONS)


def trained(model: str, updates: int = 80, seed: int = 0) -> dict:
    """One learner per role after ``updates`` eq. (1) updates of random pairs."""
    config = LINEAR if model == "linear" else LearningConfig()
    rng = np.random.default_rng(seed)
    learners = {role: qlearning.make_q(role, config) for role in ROLES}
    for q in learners.values():
        for _ in range(updates):
            q.update(int(rng.integers(q.n_states)), int(rng.integers(3)),
                     float(rng.choice([-1.0, 0.0, 1.0])), int(rng.integers(q.n_states)))
    return learners


def load(path, config: LearningConfig = LINEAR):
    return qlearning.load_qtables(path, StateConfig(), {r: config for r in ROLES})


def refusal(path, config: LearningConfig = LINEAR) -> str:
    with pytest.raises(QTableFormatError) as e:
        load(path, config)
    message = str(e.value)
    assert message.startswith(str(path)) and "\n" not in message
    return message


def rewrite(path, header_edit=None, **arrays_edit) -> None:
    """Rewrite a saved file with its header edited and arrays replaced (None: removed)."""
    with np.load(path, allow_pickle=False) as data:
        header = json.loads(str(data["header"]))
        arrays = {k: data[k] for k in data.files if k != "header"}
    if header_edit:
        header_edit(header)
    for k, v in arrays_edit.items():
        if v is None:
            arrays.pop(k)
        else:
            arrays[k] = v
    buffer = io.BytesIO()
    np.savez(buffer, header=np.array(json.dumps(header)), **arrays)
    path.write_bytes(buffer.getvalue())


# ---- the linear learner's file form ------------------------------------------------------
def test_linear_learners_round_trip_exactly_and_go_on_learning_alike(tmp_path):
    path = tmp_path / "q.npz"
    learners = trained("linear")
    qlearning.save_qtables(path, learners, StateConfig())
    back = load(path)
    rng = np.random.default_rng(3)
    for role, q in learners.items():
        assert isinstance(back[role], LinearQ) and len(back[role]) == len(q) > 0
        for k, a in q.to_arrays().items():
            b = back[role].to_arrays()[k]
            assert a.dtype == b.dtype and np.array_equal(a, b), k
        for s in rng.integers(q.n_states, size=20):
            assert np.array_equal(q.values(int(s)), back[role].values(int(s)))
        # the visits came back too: the next update moves both alike (eta from the visits)
        s, j = int(rng.integers(q.n_states)), int(rng.integers(q.n_states))
        assert q.update(s, 1, 1.0, j) == back[role].update(s, 1, 1.0, j)
        assert back[role].config == LINEAR


def test_the_file_holds_numbers_only_and_says_which_model(tmp_path):
    path = tmp_path / "q.npz"
    qlearning.save_qtables(path, trained("linear"), StateConfig())
    with np.load(path, allow_pickle=False) as data:
        header = json.loads(str(data["header"]))
        assert all(data[k].dtype.kind in "fiu" for k in data.files if k != "header")
        n_features = sum(len(levels) for _, levels in state.STATE_VARIABLES["defender"])
        assert data["defender_weights"].shape == (n_features, 3)
    assert header["version"] == qlearning.FORMAT_VERSION == 2
    assert {r: m["model"] for r, m in header["roles"].items()} == {r: "linear" for r in ROLES}
    assert header["roles"]["attacker"]["learning"]["temperature_scale"] == "spread"


def test_a_version_1_table_file_is_still_read(tmp_path):
    path = tmp_path / "q.npz"
    tables = trained("table")
    qlearning.save_qtables(path, tables, StateConfig())

    def as_version_1(h):
        h["version"] = 1
        for meta in h["roles"].values():
            del meta["model"]
            del meta["learning"]["temperature_scale"]
    rewrite(path, as_version_1)
    back = load(path, LearningConfig())
    for role, q in tables.items():
        for a, b in zip(q.items(), back[role].items(), strict=True):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("damage,config,needle", [
    ("version 3", LINEAR, "format version 3, this build reads versions 1 and 2"),
    ("version 0", LINEAR, "format version 0"),
    ("table file", LINEAR, "the attacker learner is a table (model 'table'), the team's is "
                           "model 'linear'"),
    ("linear file", LearningConfig(), "the attacker learner is a linear learner (model "
                                      "'linear'), the team's is model 'table'"),
    ("weights shape", LINEAR, "the attacker linear learner's arrays do not fit: weights of "
                              "shape (3, 3)"),
    ("NaN weight", LINEAR, "the attacker linear learner's arrays are inconsistent"),
    ("float visits", LINEAR, "the attacker linear learner's arrays are inconsistent"),
    ("seen out of range", LINEAR, "the attacker linear learner's arrays are inconsistent"),
    ("no weights", LINEAR, "missing array 'attacker_weights'"),
    ("object array", LINEAR, "not a readable Q-table file"),
    ("backup", LearningConfig(model="linear", backup="min"),
     "the attacker linear learner was learned with backup 'max', not 'min'"),
    ("no roles", LINEAR, "its header names no roles"),
])
def test_a_wrong_old_or_corrupt_file_is_one_clear_line(tmp_path, damage, config, needle):
    path = tmp_path / "q.npz"
    qlearning.save_qtables(path, trained("table" if damage == "table file" else "linear"),
                           StateConfig())
    with np.load(path, allow_pickle=False) as data:
        weights = data["attacker_weights"] if "attacker_weights" in data.files else None
    if damage.startswith("version"):
        rewrite(path, lambda h: h.update(version=int(damage.split()[1])))
    elif damage == "weights shape":
        rewrite(path, attacker_weights=np.zeros((3, 3)))
    elif damage == "NaN weight":
        weights[0, 0] = math.nan
        rewrite(path, attacker_weights=weights)
    elif damage == "float visits":
        rewrite(path, attacker_visits=np.zeros(weights.shape))
    elif damage == "seen out of range":
        rewrite(path, attacker_seen=np.array([state.state_space_size("attacker")]))
    elif damage == "no weights":
        rewrite(path, attacker_weights=None)
    elif damage == "object array":
        buffer = io.BytesIO()
        np.savez(buffer, header=np.array("{}"), attacker_weights=np.array([{"x": 1}]))
        path.write_bytes(buffer.getvalue())
    elif damage == "no roles":
        rewrite(path, lambda h: h.update(roles=[]))
    assert needle in refusal(path, config)


# ---- checkpoints of a linear learning team -------------------------------------------------
def linear_team() -> CooperativeTeam:
    team = CooperativeTeam(learning_config=LINEAR)
    team.tables = trained("linear", seed=4)
    team.games_played, team.game_log = 3, [{"evaluated": 2}]
    return team


def test_a_linear_team_restored_from_its_checkpoint_state_equals_the_team():
    team = linear_team()
    data, arrays = team_state(team)
    ck = runs.decode_checkpoint(runs.encode_checkpoint(runs.Checkpoint(
        "k", "f", [], [], [], {"ally": data}, {f"ally.{k}": v for k, v in arrays.items()})))
    fresh = CooperativeTeam(learning_config=LINEAR)
    restore_team(fresh, ck.state_json["ally"],
                 {k[len("ally."):]: v for k, v in ck.state_arrays.items()})
    for role, q in team.tables.items():
        for k, a in q.to_arrays().items():
            assert np.array_equal(a, fresh.tables[role].to_arrays()[k])
    assert fresh.memory_bytes() == team.memory_bytes()
    assert (fresh.games_played, fresh.game_log) == (team.games_played, team.game_log)
    with pytest.raises(ValueError, match="its Q-tables: the attacker learner is a linear"):
        restore_team(CooperativeTeam(), data, arrays)  # a table team refuses it


@pytest.mark.slow  # 33 s; fast: the linear round trip above and the table's resumed run
def test_a_resumed_linear_3v3_run_equals_one_run(tmp_path):
    """Stopped after one game and resumed from its checkpoint, a linear learning run gives
    the rows of the uninterrupted run and the same weights at the end."""
    config = {"sensing": "ideal", "game_seconds": 3.0, "opponent": "opponent_balanced",
              "operator": {}, "learning": dict(LINEAR.__dict__), "ally": "learning"}
    spec = runs.RunSpec.in_module("experiments._match", "linear_seed0", config, 2, 3)
    whole, end, _ = runs.run_one(spec, tmp_path / "whole")
    with pytest.raises(runs.Interrupted):
        runs.run_one(spec, tmp_path / "part", stop_after=1)
    resumed, state_, _ = runs.run_one(spec, tmp_path / "part", resume=True)
    assert resumed == whole
    for role in ROLES:
        assert isinstance(state_["ally"].tables[role], LinearQ)
        w = end["ally"].tables[role].to_arrays()["weights"]
        assert np.array_equal(w, state_["ally"].tables[role].to_arrays()["weights"])
    assert sum(len(end["ally"].tables[r]) for r in ROLES) > 0  # it did learn


# ---- temperature ---------------------------------------------------------------------------
@pytest.mark.parametrize("k", [1e-3, 0.37, 1.0, 25.0, 1e4])
def test_spread_temperature_is_scale_and_shift_free(k):
    rng = np.random.default_rng(int(k * 1000) % 97)
    for _ in range(50):
        q = rng.normal(size=3) * rng.uniform(0.01, 2.0)
        p = LINEAR.probabilities(q)
        np.testing.assert_allclose(LINEAR.probabilities(k * q), p, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(LINEAR.probabilities(q + 3.0 * k), p, rtol=1e-9,
                                   atol=1e-12)
        # best over worst is exp(1 / temperature) whatever the scale
        assert p.max() / p.min() == pytest.approx(math.exp(1 / LINEAR.temperature))


def test_fixed_temperature_is_the_papers_and_depends_on_the_scale():
    config = LearningConfig()
    assert (config.temperature, config.temperature_scale) == (0.2, "fixed")
    q = np.array([0.1, 0.0, -0.05])
    assert not np.allclose(config.probabilities(10 * q), config.probabilities(q), atol=0.05)
    np.testing.assert_allclose(config.probabilities(q),
                               qlearning.boltzmann_probabilities(q, 0.2))


def test_spread_temperature_is_uniform_where_q_are_equal_and_selection_follows_it():
    assert np.array_equal(LINEAR.probabilities(np.zeros(3)), np.full(3, 1 / 3))
    assert np.array_equal(LINEAR.probabilities(np.full(3, 0.7)), np.full(3, 1 / 3))
    table = QTable("attacker", LearningConfig(temperature_scale="spread", temperature=0.5))
    table._q[table._ensure_row(5)] = [1e-3, 0.0, -1e-3]  # tiny Q, a strong preference
    rng = np.random.default_rng(2)
    counts = np.bincount([table.select(5, rng) for _ in range(4000)], minlength=3) / 4000
    expected = np.exp(np.array([1.0, 0.0, -1.0]) / 1.0)  # (q / spread) / temperature
    np.testing.assert_allclose(counts, expected / expected.sum(), atol=0.03)
    with pytest.raises(ValueError, match="temperature_scale"):
        LearningConfig(temperature_scale="annealed")


# ---- the frozen greedy policy --------------------------------------------------------------
def test_greedy_takes_the_best_action_and_draws_ties_uniformly():
    rng = np.random.default_rng(0)
    assert qlearning.greedy_action(np.array([0.1, 0.3, -0.2]), rng) == 1
    picks = np.bincount([qlearning.greedy_action(np.array([0.5, -1.0, 0.5]), rng)
                         for _ in range(3000)], minlength=3)
    assert picks[1] == 0 and abs(picks[0] - picks[2]) < 200
    unseen = np.bincount([QTable("defender").greedy(123, rng) for _ in range(3000)],
                         minlength=3)
    assert unseen.min() > 850  # a state never updated: uniform


def test_frozen_team_does_not_learn_and_plays_greedy():
    from experiments._match import ReducedStateTeam
    from irss_mj import tasks
    from irss_mj.agents import DriveLimits, make_team
    from irss_mj.match import play_match

    env = tasks.load("match", random=0, game_seconds=4.0, sensing="ideal")
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    team = ReducedStateTeam(limits, learning_config=LINEAR)
    team.tables = trained("linear", seed=9)
    before = {r: q.to_arrays() for r, q in team.tables.items()}
    chosen = []
    team.frozen = True
    select = team._select

    def spy(role, s):
        a = select(role, s)
        chosen.append((role, s, a))
        return a
    team._select = spy
    play_match(env, team, make_team("opponent_balanced", limits), seed=3)
    assert chosen and team.game_log[-1]["learning"]["attacker"]["evaluations"] > 0
    for role, arrays in before.items():
        for k, a in arrays.items():
            assert np.array_equal(a, team.tables[role].to_arrays()[k]), (role, k)
    for role, s, a in chosen:
        q = team.tables[role].values(s)
        assert q[a] == q.max()


def test_evaluation_seeds_are_paired_and_apart_from_the_learning_games(monkeypatch):
    seeds = [runs.evaluation_seed(j) for j in range(50)]
    assert seeds == [runs.evaluation_seed(j) for j in range(50)] and len(set(seeds)) == 50
    learning = {runs.game_seed(k, g) for k in range(5) for g in range(200)}
    assert not learning & set(seeds)
    assert runs.check_disjoint_seeds([(k, g) for k in range(5) for g in range(200)], 50) == \
        seeds
    # a learning game whose seed is an evaluation seed is refused (a clash forced by hand)
    real = runs.game_seed
    monkeypatch.setattr(runs, "game_seed",
                        lambda s, i: seeds[7] if (s, i) == (4, 0) else real(s, i))
    with pytest.raises(ValueError, match="evaluation game 7 would replay game 0 of the run "
                                         "seeded 4"):
        runs.check_disjoint_seeds([(3, 0), (4, 0)], 50)


# ---- sim-human's arms and evaluation options -------------------------------------------------
@pytest.mark.parametrize("argv,needle", [
    (["--arms", "learning,tables"], "--arms: learning,tables is not a list of distinct arms"),
    (["--arms", "baseline,baseline"], "is not a list of distinct arms"),
    (["--arms", "fixed"], "--fixed-policy goes with the arm 'fixed'"),
    (["--fixed-policy", "intercept+guard_the_goal"], "--fixed-policy goes with the arm"),
    (["--arms", "fixed", "--fixed-policy", "intercept"], "is not ATTACKER+DEFENDER"),
    (["--arms", "fixed", "--fixed-policy", "guard_the_goal+intercept"], "not ATTACKER+DEF"),
    (["--evaluate-games", "-1"], "--evaluate-games must be at least 0"),
])
def test_sim_human_refuses_bad_arms_in_one_line(tmp_path, capsys, argv, needle):
    from experiments.__main__ import main

    with pytest.raises(SystemExit) as e:
        main(["sim-human", "--out", str(tmp_path), "--quick", "--no-progress", *argv])
    err = capsys.readouterr().err
    assert e.value.code == 2 and needle in err and err.count("\n") == 1
    assert not (tmp_path / "runs").exists()  # nothing played


def test_arms_and_evaluation_go_into_the_runs_configuration():
    from experiments import sim_human

    s = {"seed_list": [0, 1], "games": 4}
    extra = sim_human.arm_extra("wait_for_pass+blocking")
    specs = sim_human.make_specs(sim_human.base_config(True), s, sim_human.ALL_ARMS, extra, 3)
    assert len(specs) == 8 and all(sp.n_games == 7 for sp in specs)
    assert all(sp.config["evaluation"] == {"after": 4, "games": 3} for sp in specs)
    by_arm = {sp.labels["arm"]: sp.config for sp in specs}
    assert by_arm["linear"]["ally"] == "learning"
    assert LearningConfig(**by_arm["linear"]["learning"]) == LINEAR
    assert by_arm["fixed"]["fixed_policy"] == {"attacker": "wait_for_pass",
                                               "defender": "blocking"}
    # without evaluation games a run's configuration is as before (no evaluation key)
    plain = sim_human.make_specs(sim_human.base_config(True), s)
    assert all("evaluation" not in sp.config for sp in plain)


def check_evaluation(rows: list[dict], ev: dict) -> None:
    """The evaluation games of a learning and a baseline run of 2 + 2 games, and their
    summary: frozen, paired, summarised from the rows."""
    assert ev["evaluation_seeds"] == [runs.evaluation_seed(0), runs.evaluation_seed(1)]
    learned = [r for r in rows if r["arm"] == "learning"]
    assert [r["phase"] for r in learned] == ["learning"] * 2 + ["evaluation"] * 2
    assert [r["evaluation_game"] for r in learned[2:]] == [0, 1]
    # frozen: no update, so the learner holds no new state during its evaluation games
    assert learned[1]["q_states_attacker"] > 0
    assert {r["q_states_attacker"] for r in learned[2:]} == {learned[1]["q_states_attacker"]}
    gd = {(r["arm"], r["evaluation_game"]): r["ally_goals"] - r["opponent_goals"]
          for r in rows if r["phase"] == "evaluation"}
    for arm in ("learning", "baseline"):
        entry = ev["arms"][arm]
        assert entry["games"] == 2
        assert entry["goal_difference"] == pytest.approx((gd[arm, 0] + gd[arm, 1]) / 2)
    paired = ev["minus_baseline_paired"]["learning"]
    assert paired["pairs"] == 2 and paired["difference"] == pytest.approx(
        sum(gd["learning", j] - gd["baseline", j] for j in (0, 1)) / 2)


def test_evaluation_games_are_frozen_paired_and_summarised(tmp_path):
    from experiments import sim_human

    config = {**sim_human.base_config(True), "game_seconds": 3.0}
    s = {"seed_list": [0], "games": 2}
    specs = sim_human.make_specs(config, s, evaluate_games=2)
    results = runs.run_all(specs, tmp_path, workers=1, progress=False)
    rows = [r for rr, _, _ in results.values() for r in rr]
    check_evaluation(rows, sim_human.evaluation_summary(rows, sim_human.ARMS, [0], 2, 2))


@pytest.mark.slow  # about a minute; the test above checks the same through the runner
def test_sim_human_evaluate_games_on_the_command_line(tmp_path):
    from experiments.__main__ import main

    out = tmp_path / "sh"
    assert main(["sim-human", "--out", str(out), "--quick", "--games", "2", "--no-progress",
                 "--workers", "1", "--evaluate-games", "2"]) == 0
    rows = runs.read_csv(out / "results.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sizes"] == {"arms": ["learning", "baseline"], "seeds": 1,
                                "learning_games_per_run": 2, "evaluation_games_per_run": 2,
                                "game_seconds": 10.0, "has_learning_and_baseline": True,
                                "quick": True}
    check_evaluation(rows, summary["evaluation"])
    # the learning curve and headline use the learning games only
    learned = [r for r in rows if r["arm"] == "learning"]
    assert summary["arms"]["learning"]["ally_goals"]["mean"] == pytest.approx(
        np.mean([r["ally_goals"] for r in learned[:2]]))
