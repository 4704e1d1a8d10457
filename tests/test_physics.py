"""Physical laws of the robot and ball models, measured in the simulator (irss_mj.probes)."""

import numpy as np
import pytest

from irss_mj import probes


@pytest.fixture()
def physics():
    return probes.probe_physics()


def test_top_speed(physics):
    p = probes.top_speed(physics)
    assert p.measured == pytest.approx(p.predicted, rel=0.10)
    assert physics.field.inside(physics.robot_pose()[:, :2]).all()


def test_acceleration_respects_force_limit(physics):
    p = physics
    vmax = p.robot_geometry.max_wheel_speed
    p.set_wheel_commands([[vmax, vmax], [0, 0]])
    probes._run(p, 0.1)
    v = p.robot_velocity()[0, 0]
    f = float(p.model.actuator("ally0/wheel_left").forcerange[1])
    mass = float(p.model.body("ally0/chassis").subtreemass[0])
    # Rim force limit: a <= 2 f / m, so after 0.1 s the speed is at most 0.1 * 2 f / m.
    assert 0.5 * 0.1 * 2 * f / mass < v <= 1.02 * 0.1 * 2 * f / mass


def test_spin_rate_matches_wheel_kinematics(physics):
    p = probes.spin_rate(physics)
    assert p.measured == pytest.approx(p.predicted, rel=0.10)
    assert np.linalg.norm(physics.robot_pose()[0, :2] - [-0.3, 0.0]) < 0.01  # spins in place


@pytest.mark.parametrize("speed", [0.5, 1.0, 1.5])
def test_rolling_deceleration(physics, speed):
    p = probes.rolling_deceleration(physics, speed)
    assert p.measured == pytest.approx(p.predicted, rel=0.05)


def test_rolling_deceleration_follows_an_override():
    p = probes.rolling_deceleration(probes.probe_physics({"ball.rolling_friction": 2e-3}))
    assert p.predicted == pytest.approx(2 * 5 / 7 * probes.G * 1e-3 / 0.02135)
    assert p.measured == pytest.approx(p.predicted, rel=0.05)


@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0])
def test_wall_restitution(physics, speed):
    p = probes.wall_restitution(physics, speed)
    assert p.measured == pytest.approx(p.predicted, rel=0.10)


def test_more_wall_damping_means_less_bounce():
    soft = probes.wall_restitution(probes.probe_physics({"ball.wall_damping": 200.0}))
    nominal = probes.wall_restitution(probes.probe_physics())
    assert soft.measured < nominal.measured - 0.2


def test_ball_properties(physics):
    m = physics.model
    assert float(m.geom("ball").size[0]) == pytest.approx(0.02135)
    assert float(m.body("ball").mass[0]) == pytest.approx(0.046)
    assert int(m.pair("ball_floor").dim[0]) == 6


def test_robot_fits_mirosot_cube(physics):
    m = physics.model
    np.testing.assert_allclose(m.geom("ally0/chassis").size, [0.0375] * 3)
    spacing = np.linalg.norm(m.site("ally0/coil_left").pos - m.site("ally0/coil_right").pos)
    assert spacing == pytest.approx(0.065, abs=0.005)
