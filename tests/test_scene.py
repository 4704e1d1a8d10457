"""Scene assembly, parameter overrides and the field geometry."""

import numpy as np
import pytest

from irss_mj import params, scene
from irss_mj.agents.observation import team_view
from irss_mj.field import FIELD, FieldGeometry, kickoff_positions


def test_names_are_prefixed_by_team_and_index():
    m = scene.build_model(scene.SceneConfig(n_ally=2, n_opponent=3))
    names = [m.body(i).name for i in range(m.nbody)]
    for prefix in ["ally0", "ally1", "opponent0", "opponent1", "opponent2"]:
        assert f"{prefix}/chassis" in names
    assert "ally2/chassis" not in names
    assert m.nu == 10
    assert m.npair == 17 + 5  # ball with floor and 16 wall pieces, plus one per robot


def test_robot_mass_and_default_parameters():
    values = params.read_parameters(scene.build_spec())
    assert values["robot.mass"] == pytest.approx(0.4)
    assert values["ball.mass"] == pytest.approx(0.046)
    assert values["wheel.speed_limit"] == pytest.approx(2.5)


def test_overrides_reach_the_compiled_model():
    cfg = scene.SceneConfig(overrides={"ball.mass": 0.05, "ball.rolling_friction": 2e-3,
                                       "wheel.kv": 5.0, "robot.mass": 0.5,
                                       "ball.wall_damping": 30.0})
    m = scene.build_model(cfg)
    assert m.body("ball").mass[0] == pytest.approx(0.05)
    assert m.pair("ball_floor").friction[3] == pytest.approx(2e-3)
    a = m.actuator("opponent2/wheel_right")
    assert a.gainprm[0] == pytest.approx(5.0) and a.biasprm[2] == pytest.approx(-5.0)
    assert m.body("ally1/chassis").subtreemass[0] == pytest.approx(0.5)
    assert m.pair("ball_corner_ne").solref[1] == pytest.approx(-30.0)


def test_unknown_override_is_rejected():
    with pytest.raises(params.ParameterError, match="unknown parameter 'ball.colour'"):
        scene.build_model(scene.SceneConfig(overrides={"ball.colour": 1.0}))


@pytest.mark.parametrize("value", [-1.0, 1e9, float("nan"), "heavy"])
def test_out_of_range_override_is_rejected(value):
    with pytest.raises(params.ParameterError, match="ball.mass"):
        scene.build_model(scene.SceneConfig(overrides={"ball.mass": value}))


@pytest.mark.parametrize("n", [0, 4, 2.5, True])
def test_bad_robot_count(n):
    with pytest.raises(ValueError, match="n_ally"):
        scene.SceneConfig(n_ally=n)


def test_field_constants_match_the_model():
    m = scene.build_model()
    read = FieldGeometry.from_model(m)
    for f in ("length_m", "width_m", "wall_height_m", "wall_thickness_m", "corner_leg_m",
              "goal_width_m", "goal_depth_m", "ball_radius_m"):
        assert getattr(read, f) == pytest.approx(getattr(FIELD, f), abs=1e-6), f


def test_penalty_areas():
    # 35 cm deep and 80 cm wide in front of each goal line
    assert FIELD.in_penalty_area(np.array([-0.60, 0.35]), "ally")
    assert not FIELD.in_penalty_area(np.array([-0.30, 0.0]), "ally")  # 45 cm out
    assert not FIELD.in_penalty_area(np.array([-0.60, 0.45]), "ally")  # beside it
    assert not FIELD.in_penalty_area(np.array([-0.60, 0.0]), "opponent")  # the other end
    assert FIELD.in_penalty_area(np.array([0.50, -0.1]), "opponent")


def test_lateral_zones_turn_with_the_team():
    y = np.array([0.5, 0.0, -0.5])
    assert FIELD.lateral_zone(y, "ally").tolist() == [0, 1, 2]
    assert FIELD.lateral_zone(y, "opponent").tolist() == [2, 1, 0]


def test_kickoff_keeps_teams_in_their_halves():
    for kicker in ("ally", "opponent"):
        poses = kickoff_positions(3, kicker)
        assert np.all(poses["ally"][:, 0] < 0) and np.all(poses["opponent"][:, 0] > 0)
        receiver = poses["opponent" if kicker == "ally" else "ally"]
        assert np.all(np.linalg.norm(receiver[:, :2], axis=1) >= 0.2)  # off the centre circle


def test_team_view_turns_the_opponent_side():
    obs = {"robot_pose": np.array([[-0.5, 0.2, 0.1], [0.4, -0.1, 3.0]]),
           "robot_velocity": np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.0]]),
           "ball_position": np.array([0.3, 0.2]), "ball_velocity": np.array([1.0, -1.0]),
           "score": np.array([2.0, 1.0]), "time_left": np.array([10.0])}
    mine = team_view(obs, "opponent", 1)
    np.testing.assert_allclose(mine.own_pose[0, :2], [-0.4, 0.1])
    assert mine.own_pose[0, 2] == pytest.approx(3.0 - np.pi)
    np.testing.assert_allclose(mine.ball_position, [-0.3, -0.2])
    assert mine.score == (1, 2)
    ally = team_view(obs, "ally", 1)
    np.testing.assert_allclose(ally.other_pose, obs["robot_pose"][1:])
