"""Agents: Table 2 states, eq. (1), Boltzmann selection, Q-table files, rule trees, roles."""

import math

import numpy as np
import pytest
import reference_agents as ref

from irss_mj import agents
from irss_mj.agents import qlearning, state
from irss_mj.agents.actions import ActionConfig
from irss_mj.agents.cooperative import CooperativeTeam
from irss_mj.agents.observation import TeamObservation
from irss_mj.agents.qlearning import LearningConfig, QTable, QTableFormatError
from irss_mj.agents.state import StateConfig

# ---- Table 2 ---------------------------------------------------------------------------

TABLE_2 = {
    "attacker": ["F M C", "Fr Le Ri Be", "F M C", "F M C", "Fr Le Ri Be", "Yes No", "F M C",
                 "Fr Le Ri Be", "Forward Backward"],
    "defender": ["F M C", "Fr Le Ri Be", "F M C", "LW Mid RW", "F M C", "LW Mid RW", "F M C",
                 "Fr Le Ri Be", "F M C", "LW Mid RW", "Forward Backward"],
}


@pytest.mark.parametrize("role,size", [("attacker", 20736), ("defender", 209952)])
def test_state_space_sizes_and_labels_are_table_2(role, size):
    assert agents.state_space_size(role) == size
    labels = [" ".join(levels) for _, levels in agents.STATE_VARIABLES[role]]
    assert labels == TABLE_2[role]
    assert math.prod(len(s.split()) for s in TABLE_2[role]) == size


def test_unknown_role_is_a_value_error():
    with pytest.raises(ValueError, match="unknown role"):
        agents.state_space_size("goalkeeper")


@pytest.mark.parametrize("role", ["attacker", "defender"])
def test_encode_decode_round_trip(role):
    rng = np.random.default_rng(0)
    sizes = [len(levels) for _, levels in agents.STATE_VARIABLES[role]]
    for _ in range(50):
        levels = tuple(int(rng.integers(n)) for n in sizes)
        index = state.encode(role, levels)
        assert 0 <= index < agents.state_space_size(role)
        assert state.decode(role, index) == levels
    assert state.encode(role, tuple(n - 1 for n in sizes)) == agents.state_space_size(role) - 1


def test_attacker_state_of_a_hand_placed_situation():
    cfg = StateConfig()
    robot = np.array([0.45, 0.0, 0.0])  # facing +x, 30 cm from the goal
    human = np.array([0.2, 0.3, -np.pi / 2])  # facing -y, 39 cm away at 130 degrees
    marker = np.array([0.2, 0.2])  # 10 cm in front of the human
    ball = np.array([0.55, 0.0])  # 10 cm in front of the attacker
    opponents = np.array([[0.6, 0.0], [0.2, 0.2]])  # one on the way to the goal
    levels = state.attacker_levels(robot, human, marker, ball, np.array([-0.3, 0.0]),
                                   opponents, cfg)
    labels = state.state_labels("attacker", state.encode("attacker", levels))
    assert labels == {"ball_distance": "C", "ball_angle": "Fr", "goal_distance": "C",
                      "human_distance": "M", "human_angle": "Le", "goal_clearance": "No",
                      "human_marker_distance": "C", "human_marker_angle": "Fr",
                      "ball_direction": "Backward"}


def test_defender_state_of_a_hand_placed_situation():
    cfg = StateConfig(wing_boundary_m=0.2)
    robot = np.array([-0.6, -0.3, np.pi])  # facing -x, on the right wing
    human = np.array([0.2, 0.0, 0.0])
    ball_opp = np.array([-0.6, 0.3])  # left wing, 60 cm from the defender
    ball = np.array([-0.2, -0.3])  # behind the defender
    levels = state.defender_levels(robot, human, ball_opp, ball, np.array([0.1, 0.0]), cfg)
    labels = state.state_labels("defender", state.encode("defender", levels))
    assert labels == {"ball_distance": "M", "ball_angle": "Be", "own_goal_distance": "C",
                      "lateral_position": "RW", "ball_opponent_goal_distance": "C",
                      "ball_opponent_lateral": "LW", "ball_opponent_distance": "F",
                      "ball_opponent_angle": "Ri", "human_goal_distance": "F",
                      "human_lateral": "Mid", "ball_direction": "Forward"}


def test_thresholds_are_configurable_and_checked():
    near = StateConfig(object_distance=state.DistanceBands(0.05, 0.08))
    bands = near.object_distance
    assert state.distance_level(0.1, bands.close_m, bands.far_m) == 0  # far when tighter
    bands = StateConfig().object_distance
    assert state.distance_level(0.1, bands.close_m, bands.far_m) == 2  # close by default
    with pytest.raises(ValueError):
        state.DistanceBands(0.5, 0.2)
    with pytest.raises(ValueError):
        StateConfig(front_half_angle_deg=100, behind_half_angle_deg=90)


# ---- eq. (1) and selection ---------------------------------------------------------------

@pytest.mark.parametrize("backup,future", [("max", 0.5), ("min", -0.3)])
def test_eq1_update_by_hand(backup, future):
    cfg = LearningConfig(gamma=0.9, backup=backup, eta0=0.5, eta_decay=1.0, eta_min=0.05)
    q = QTable("attacker", cfg)
    # Next state j holds Q(j, .) = (0.5, -0.3, 0.1): written with eta = 1 terminal updates.
    q._q[q._ensure_row(7)] = [0.5, -0.3, 0.1]
    q._q[q._ensure_row(3), 1] = 0.2
    q._visits[q._row[3], 1] = 1  # one earlier update: eta = 0.5 / (1 + 1) = 0.25
    new = q.update(3, 1, 1.0, next_state=7)
    eta = 0.25
    assert new == pytest.approx((1 - eta) * 0.2 + eta * (1.0 + 0.9 * future))
    assert q.values(3)[1] == pytest.approx(new)
    assert q.visits(3)[1] == 2
    # the next update of the same pair uses eta = 0.5 / 3
    again = q.update(3, 1, 0.0, next_state=None)
    assert again == pytest.approx((1 - 0.5 / 3) * new)


def test_learning_rate_decays_per_pair_to_its_floor():
    cfg = LearningConfig(eta0=0.5, eta_decay=0.5, eta_min=0.05)
    rates = [float(cfg.learning_rate(n)) for n in (0, 1, 3, 10_000)]
    assert rates[0] == pytest.approx(0.5) and rates[1] == pytest.approx(0.5 / math.sqrt(2))
    assert rates[2] == pytest.approx(0.25) and rates[3] == pytest.approx(0.05)
    q = QTable("defender", cfg)
    q.update(5, 0, 1.0, None)
    q.update(5, 0, 1.0, None)
    assert q.visits(5).tolist() == [2, 0, 0]  # other pairs keep their own count


def test_bad_learning_config_is_rejected():
    with pytest.raises(ValueError, match="backup"):
        LearningConfig(backup="mean")
    with pytest.raises(ValueError):
        LearningConfig(temperature=0)


def test_boltzmann_probabilities_order_as_q_values():
    q = np.array([0.1, -0.4, 0.6])
    p = qlearning.boltzmann_probabilities(q, temperature=0.2)
    assert p.sum() == pytest.approx(1.0)
    assert list(np.argsort(p)) == list(np.argsort(q))
    assert p[2] / p[0] == pytest.approx(math.exp((0.6 - 0.1) / 0.2))
    hot = qlearning.boltzmann_probabilities(q, temperature=100.0)
    assert np.allclose(hot, 1 / 3, atol=0.01)  # high temperature: nearly uniform


def test_selection_frequencies_follow_probabilities():
    table = QTable("attacker", LearningConfig(temperature=0.3))
    table._q[table._ensure_row(11)] = [0.0, 0.5, -0.5]
    rng = np.random.default_rng(1)
    counts = np.bincount([table.select(11, rng) for _ in range(4000)], minlength=3)
    assert counts[1] > counts[0] > counts[2]
    assert np.allclose(counts / 4000, table.probabilities(11), atol=0.03)


def test_sparse_table_memory_grows_with_visited_states_only():
    table = QTable("defender")
    empty = table.memory_bytes()
    for s in range(0, 200_000, 1000):
        table.update(s, 2, -1.0, None)
    assert len(table) == 200
    grown = table.memory_bytes()
    assert grown > empty
    # far below a dense table of every defender state (209952 x 3 float64 = 5 MB)
    assert grown < 209952 * 3 * 8 / 20


# ---- files -------------------------------------------------------------------------------

def _trained_tables():
    tables = {role: QTable(role) for role in qlearning.ACTIONS}
    tables["attacker"].update(42, 1, 1.0, None)
    tables["defender"].update(9000, 2, -1.0, 17)
    return tables


def test_qtables_round_trip(tmp_path):
    path = tmp_path / "q.npz"
    tables = _trained_tables()
    qlearning.save_qtables(path, tables, StateConfig())
    back = qlearning.load_qtables(path, StateConfig(),
                                  {r: LearningConfig() for r in qlearning.ACTIONS})
    for role, table in tables.items():
        for a, b in zip(table.items(), back[role].items(), strict=True):
            assert np.array_equal(a, b)
    assert back["attacker"].values(42)[1] == pytest.approx(0.5)


@pytest.mark.parametrize("damage,needle", [
    ("garbage", "not a readable Q-table file"),
    ("thresholds", "other state thresholds"),
    ("backup", "backup 'max', not 'min'"),
])
def test_corrupt_or_mismatched_file_is_one_clear_error(tmp_path, damage, needle):
    path = tmp_path / "q.npz"
    if damage == "garbage":
        path.write_bytes(b"PK\x03\x04 not really a zip")
    else:
        qlearning.save_qtables(path, _trained_tables(), StateConfig())
    cfg = StateConfig(clear_width_m=0.1) if damage == "thresholds" else StateConfig()
    backup = "min" if damage == "backup" else "max"
    with pytest.raises(QTableFormatError, match=needle) as e:
        qlearning.load_qtables(path, cfg, {r: LearningConfig(backup=backup)
                                           for r in qlearning.ACTIONS})
    assert "\n" not in str(e.value)
    assert isinstance(e.value, ValueError)


# ---- actions, roles, rule trees ----------------------------------------------------------

def _obs(own, other, ball, ball_v=(0.0, 0.0), contact=-2):
    own, other = np.asarray(own, float), np.asarray(other, float)
    return TeamObservation("ally", own, np.zeros_like(own), other, np.zeros_like(other),
                           np.asarray(ball, float), np.asarray(ball_v, float), (0, 0), 60.0,
                           contact)


def test_action_names_are_snake_case_table_1():
    assert agents.ACTIONS == {"attacker": ("blocking", "wait_for_pass", "intercept"),
                              "defender": ("blocking", "intercept", "guard_the_goal")}


def test_roles_switch_when_positions_swap():
    team = CooperativeTeam()
    team.reset(3, seed=0)
    ball = [-0.1, 0.0]
    # robot 0 holds the ball (the operator's); robot 1 is nearer the opponent's goal
    team.act(_obs([[-0.15, 0, 0], [0.4, 0.3, 0], [-0.5, -0.2, 0]], [[0.6, 0, 0]], ball))
    assert team.operator.robot == 0
    assert [r.role for r in team.robots] == [None, "attacker", "defender"]
    for _ in range(3):  # now robot 2 is the forward one
        team.act(_obs([[-0.15, 0, 0], [-0.5, -0.2, 0], [0.4, 0.3, 0]], [[0.6, 0, 0]], ball))
    assert [r.role for r in team.robots] == [None, "defender", "attacker"]


def test_role_hysteresis_keeps_the_attacker_on_a_near_tie():
    team = CooperativeTeam()
    team.reset(3, seed=0)
    ball = [-0.1, 0.0]
    team.act(_obs([[-0.15, 0, 0], [0.20, 0.0, 0], [0.10, 0.0, 0]], [[0.6, 0, 0]], ball))
    assert team.robots[1].role == "attacker"
    team.act(_obs([[-0.15, 0, 0], [0.20, 0.0, 0], [0.22, 0.0, 0]], [[0.6, 0, 0]], ball))
    assert team.robots[1].role == "attacker"  # 2 cm is inside the 5 cm margin


def test_attacker_with_the_ball_shoots_when_clear_and_else_passes_to_the_operator():
    """Fig. 4 as printed: never a learned action with the ball at its feet."""
    team = CooperativeTeam()
    team.reset(3, seed=0)
    ball = [0.35, 0.0]
    own = [[0.2, 0.35, 0], [0.28, 0.0, 0], [-0.5, 0, 0]]
    team.operator.robot = 0
    team.operator.style = agents.OperatorStyle(switch_hold_s=10.0)
    team.act(_obs(own, [[0.0, -0.5, 0]], ball))
    attacker = team.robots[1]
    assert attacker.role == "attacker" and attacker.skill == "shoot"
    blocked = [[0.55, 0.0, 0]]  # on the ball-goal line; R_t (x = 0.2) behind the ball
    team.act(_obs(own, blocked, ball))
    assert attacker.skill == "pass"
    behind = [[0.2, 0.35, 0], [0.40, 0.0, 0], [-0.5, 0, 0]]  # the ball behind the attacker
    team.act(_obs(behind, blocked, ball))
    assert attacker.skill == "pass" and attacker.action < 0
    assert sum(team._log["started"]["attacker"]) == 0


def test_ball_coming_to_the_attackers_feet_evaluates_the_action_at_once():
    team = CooperativeTeam()
    team.reset(3, seed=0)
    team.operator.style = agents.OperatorStyle(switch_hold_s=10.0)
    own = [[-0.3, 0.3, 0], [0.2, 0.0, 0], [-0.5, -0.2, 0]]
    opp = [[0.55, 0.0, 0]]
    team.act(_obs(own, opp, [-0.3, 0.25]))
    attacker, counts = team.robots[1], team._log["learning"]["attacker"]
    assert attacker.action >= 0 and counts["evaluations"] == 0
    action = agents.ACTIONS["attacker"][attacker.action]
    team.act(_obs(own, opp, [0.27, 0.0]))  # 7 cm ahead of the attacker
    got_it = action in ("intercept", "wait_for_pass")  # Table 1: the ball is got
    assert counts["evaluations"] == 1
    assert counts["ended"]["completed" if got_it else "ball_at_feet"] == 1
    assert len(team.tables["attacker"]) == 1


def test_operator_takeover_ends_the_action_with_an_update():
    """The robot the operator takes over evaluates its action (g = 0, the state it had
    reached); an intercept that got the ball counts as completed (Table 1)."""
    team = CooperativeTeam()
    team.reset(3, seed=0)
    team.operator.style = agents.OperatorStyle(switch_hold_s=0.0, switch_margin_m=0.0)
    own = [[-0.3, 0.3, 0], [0.1, -0.3, 0], [-0.5, -0.2, 0]]
    opp = [[0.55, 0.0, 0]]
    team.act(_obs(own, opp, [-0.32, 0.28]))  # robot 0 is R_t
    moved = [i for i, r in enumerate(team.robots) if r.action >= 0]
    assert moved == [1, 2]
    r = team.robots[2]
    r.action = agents.ACTIONS[r.role].index("intercept")
    ball = [-0.45, -0.2]  # at robot 2's feet: it becomes R_t
    team.act(_obs([[-0.3, 0.3, 0], [0.1, -0.3, 0], [-0.5, -0.2, 0]], opp, ball))
    assert team.operator.robot == 2 and r.role is None and r.action < 0
    counts = team._log["learning"]["defender"]
    assert counts["evaluations"] == 1 and counts["ended"]["completed"] == 1
    assert r.last is not None and r.last[0] == "defender"  # a goal now would credit it
    team.observe(_obs(own, opp, ball, contact=2), 1.0)
    assert team._log["credited"] >= 1
    assert team._log["goal_log"] == [{"time_s": pytest.approx(2 / 60, abs=1e-4), "team": "ally",
                                      "last_touch": "operator"}]


def test_role_change_ends_the_action_with_an_update():
    team = CooperativeTeam()
    team.reset(3, seed=0)
    ball = [-0.1, 0.0]
    team.act(_obs([[-0.15, 0, 0], [0.4, 0.3, 0], [-0.5, -0.2, 0]], [[0.6, 0, 0]], ball))
    assert team.robots[1].action >= 0 and team.robots[2].action >= 0
    for _ in range(2):  # robot 2 is now the forward one: both change role
        team.act(_obs([[-0.15, 0, 0], [-0.5, -0.2, 0], [0.4, 0.3, 0]], [[0.6, 0, 0]], ball))
    log = team._log["learning"]
    assert log["attacker"]["ended"]["role_change"] == 1
    assert log["defender"]["ended"]["role_change"] == 1


def test_goal_log_names_the_last_toucher_by_contact_with_its_role_at_the_touch():
    """The goal log follows the observation's contact (not who is near the ball), with the
    role the robot had on the tick that commanded the step of the touch."""
    team = CooperativeTeam()
    team.reset(3, seed=0)
    team.operator.robot = 0
    team.operator.style = agents.OperatorStyle(switch_hold_s=10.0)
    own = [[-0.5, 0.3, 0], [0.5, 0.0, 0], [-0.5, -0.3, 0]]
    opp = [[0.55, 0.05, 0]]  # an opponent nearer the ball than the attacker
    team.act(_obs(own, opp, [0.56, 0.0]))
    assert team.robots[1].role == "attacker"
    team.observe(_obs(own, opp, [0.56, 0.0], contact=1), 0.0)  # the attacker touched it
    team.act(_obs(own, opp, [0.6, 0.0]))
    team.observe(_obs(own, opp, [0.7, 0.0]), 1.0)  # rolled in untouched: the attacker's
    team.act(_obs(own, opp, [0.1, 0.1]))  # nobody touches it after the kickoff
    team.observe(_obs(own, opp, [0.1, 0.1]), -1.0)
    team.act(_obs(own, opp, [0.0, -0.45]))
    team.observe(_obs(own, opp, [0.0, -0.45], contact=-1), -1.0)  # an opponent's touch
    team.act(_obs(own, opp, [-0.45, 0.3]))
    team.observe(_obs(own, opp, [-0.45, 0.3], contact=0), 1.0)  # the operated robot's
    assert [(g["team"], g["last_touch"]) for g in team._log["goal_log"]] == [
        ("ally", "attacker"), ("opponent", "none"), ("opponent", "opponent"),
        ("ally", "operator")]


@pytest.mark.parametrize("role,action", [
    ("attacker", "blocking"), ("attacker", "wait_for_pass"), ("attacker", "intercept"),
    ("defender", "blocking"), ("defender", "intercept"), ("defender", "guard_the_goal")])
def test_each_action_reaches_its_completion_in_a_scripted_situation(role, action, match_2v2):
    """Drive one robot by the action in real physics until its completion condition holds.

    Ally 0 is R_t at (-0.2, 0.3), ally 1 the robot under test; the opponents stand still;
    for ``wait_for_pass`` the ball is rolled to the robot once it is at its spot (or after
    2.5 s).
    """
    env = match_2v2
    p = env.physics
    cfg = ActionConfig()
    env.reset()
    p.set_robot_poses([[-0.2, 0.3, 0.0], [-0.4, -0.3, 1.0], [0.3, 0.2, np.pi],
                       [-0.1, -0.4, np.pi]])
    p.set_ball([0.1, 0.0] if action != "wait_for_pass" else [-0.5, -0.5])
    p.forward()
    limits = agents.DriveLimits.from_geometry(p.robot_geometry)
    steps = int(cfg.limit(action) * 60)
    done_at = None
    rolled = False
    for k in range(steps):
        pose, ball = p.robot_pose(), p.ball_position()
        other = pose[2:]
        s = ref.Situation.of(pose[:2], other, ball, p.ball_velocity(), 0)
        target, speed = ref.action_target(role, action, 1, s, cfg)
        if ref.action_complete(action, 1, s, target, k / 60, cfg):
            done_at = k
            break
        if action == "wait_for_pass" and not rolled and (
                k >= 60 and np.hypot(*(pose[1, :2] - target)) < 0.03 or k == 150):
            v = (pose[1, :2] - ball) / np.linalg.norm(pose[1, :2] - ball) * 1.0
            p.set_ball(ball, velocity=v)
            rolled = True
        command = np.zeros((4, 2))
        command[1] = agents.go_to_point(pose[1:2], np.array([target]), limits, speed=speed)[0]
        env.step(command)
    assert done_at is not None, f"{role} {action} did not complete in {cfg.limit(action)} s"


@pytest.fixture(scope="module")
def match_2v2():
    from irss_mj import tasks
    return tasks.load("match_2v2", random=0, game_seconds=30.0, free_ball_seconds=30.0,
                      sensing="ideal")


# ---- the linear learner (beyond the paper) -----------------------------------------------

def test_linear_q_moves_the_updated_pair_by_eq1_and_generalises():
    cfg = LearningConfig(model="linear", eta0=0.5, eta_decay=0.0, eta_min=0.5)
    q = qlearning.LinearQ("attacker", cfg)
    sizes = [len(levels) for _, levels in agents.STATE_VARIABLES["attacker"]]
    seen = state.encode("attacker", tuple([0] * len(sizes)))
    near = state.encode("attacker", tuple([0] * (len(sizes) - 1) + [1]))  # one level off
    far = state.encode("attacker", tuple(n - 1 for n in sizes))  # no level shared
    assert q.update(seen, 2, 1.0, None) == pytest.approx(0.5)  # (1 - eta) 0 + eta 1
    assert q.values(near)[2] == pytest.approx(0.5 * (len(sizes) - 1) / len(sizes))
    assert q.values(far)[2] == 0.0 and q.values(near)[0] == 0.0
    table = QTable("attacker", LearningConfig())
    table.update(seen, 2, 1.0, None)
    assert table.values(near)[2] == 0.0  # the table shares nothing
    assert len(q) == 1 and q.memory_bytes() > 0


def test_linear_learning_team_plays_and_saves_its_weights(tmp_path):
    from irss_mj import tasks
    from irss_mj.match import play_match

    team = agents.make_team("learning", learning_config=LearningConfig(model="linear"))
    env = tasks.load("match", random=1, game_seconds=5.0, sensing="ideal")
    play_match(env, team, agents.make_team("opponent_balanced"), seed=1)
    assert isinstance(team.tables["attacker"], qlearning.LinearQ)
    assert team.game_log[-1]["learning"]["attacker"]["dropped"] == 0
    team.save(tmp_path / "q.npz")
    back = agents.make_team("learning", learning_config=LearningConfig(model="linear"))
    back.load(tmp_path / "q.npz")
    s = next(iter(team.tables["attacker"]._seen))
    assert np.array_equal(back.tables["attacker"].values(s), team.tables["attacker"].values(s))
    with pytest.raises(ValueError, match="model must be"):
        LearningConfig(model="tiles")
