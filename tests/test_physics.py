"""Physical laws of the robot and ball models, measured in the simulator."""

import mujoco
import numpy as np
import pytest

from irss_mj import tasks
from irss_mj.field import FIELD

G = 9.81


@pytest.fixture()
def physics():
    """A 1 vs 1 scene; the opponent parked in a corner out of the way."""
    env = tasks.load("match", n_ally=1, n_opponent=1, random=0)
    env.reset()
    p = env.physics
    p.set_robot_poses([[-0.6, 0.45, 0.0], [0.6, -0.5, np.pi]])
    p.set_ball([0.5, 0.5])
    p.data.ctrl[:] = 0.0
    p.forward()
    return p


def run(p, seconds):
    n = int(round(seconds / p.timestep()))
    mujoco.mj_step(p.model.ptr, p.data.ptr, n)


def test_top_speed(physics):
    p = physics
    vmax = p.robot_geometry.max_wheel_speed
    p.set_robot_poses([[-0.65, 0.0, 0.0], [0.6, -0.5, np.pi]])
    p.set_ball([0.0, 0.55])
    p.set_wheel_commands([[vmax, vmax], [0, 0]])
    speeds = []
    for _ in range(60):  # 0.6 s: 0 to 2.5 m/s at 6 m/s^2 takes about 0.45 s
        run(p, 0.01)
        speeds.append(p.robot_velocity()[0, 0])
    top = max(speeds)
    assert top == pytest.approx(vmax, rel=0.10)
    assert p.robot_pose()[0, 0] < FIELD.half_length  # still on the field


def test_acceleration_respects_force_limit(physics):
    p = physics
    vmax = p.robot_geometry.max_wheel_speed
    p.set_wheel_commands([[vmax, vmax], [0, 0]])
    run(p, 0.1)
    v = p.robot_velocity()[0, 0]
    f = float(p.model.actuator("ally0/wheel_left").forcerange[1])
    mass = float(p.model.body("ally0/chassis").subtreemass[0])
    # Rim force limit: a <= 2 f / m; after 0.1 s the speed is at most 0.1 * 2 f / m.
    assert 0.5 * 0.1 * 2 * f / mass < v <= 1.02 * 0.1 * 2 * f / mass


def test_spin_rate_matches_wheel_kinematics(physics):
    p = physics
    p.set_robot_poses([[-0.3, 0.0, 0.0], [0.6, -0.5, np.pi]])
    v = 1.0
    p.set_wheel_commands([[-v, v], [0, 0]])
    run(p, 0.5)
    rates = []
    for _ in range(20):
        run(p, 0.01)
        rates.append(p.robot_velocity()[0, 2])
    predicted = 2 * v / p.robot_geometry.track_width_m
    assert np.median(rates) == pytest.approx(predicted, rel=0.10)
    assert np.linalg.norm(p.robot_pose()[0, :2] - [-0.3, 0.0]) < 0.01  # spins in place


@pytest.mark.parametrize("speed", [0.5, 1.0, 1.5])
def test_rolling_deceleration(physics, speed):
    p = physics
    p.set_robot_poses([[-0.6, -0.55, 0.0], [0.6, -0.55, np.pi]])
    p.set_ball([-0.7, 0.3], velocity=[speed, 0.0])
    p.forward()
    t, v = [], []
    for _ in range(60):
        run(p, 1 / 60)
        t.append(p.data.time)
        v.append(p.ball_velocity()[0])
    slope = np.polyfit(t[6:], v[6:], 1)[0]
    mu_roll = float(p.model.pair("ball_floor").friction[3])
    r = FIELD.ball_radius_m
    assert -slope == pytest.approx(5 / 7 * G * mu_roll / r, rel=0.05)


def test_wall_restitution(physics):
    p = physics
    p.set_robot_poses([[-0.6, -0.55, 0.0], [0.6, -0.55, np.pi]])
    p.set_ball([0.0, 0.45], velocity=[0.0, 1.0])  # rolling straight at the left wall
    p.forward()
    vy = []
    for _ in range(400):
        run(p, p.timestep())
        vy.append(p.ball_velocity()[1])
    vy = np.array(vy)
    bounce = int(np.argmax(vy < 0))
    assert bounce > 0
    v_in = vy[:bounce].max()
    v_out = -vy[bounce:bounce + 30].min()
    assert v_out / v_in == pytest.approx(FIELD.wall_restitution, rel=0.10)


def test_ball_properties(physics):
    m = physics.model
    assert float(m.geom("ball").size[0]) == pytest.approx(0.02135)
    assert float(m.body("ball").mass[0]) == pytest.approx(0.046)
    assert int(m.pair("ball_floor").dim[0]) == 6


def test_robot_fits_mirosot_cube(physics):
    m = physics.model
    half = m.geom("ally0/chassis").size
    np.testing.assert_allclose(half, [0.0375] * 3)
    spacing = np.linalg.norm(m.site("ally0/coil_left").pos - m.site("ally0/coil_right").pos)
    assert spacing == pytest.approx(0.065, abs=0.005)
