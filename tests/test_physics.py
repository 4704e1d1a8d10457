"""Physical laws of the robot and ball models, measured in the simulator (irss_mj.probes)."""

import mujoco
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


@pytest.mark.parametrize("speed", probes.ROLL_SPEEDS)
def test_rolling_deceleration(physics, speed):
    p = probes.rolling_deceleration(physics, speed)
    assert p.measured == pytest.approx(p.predicted, rel=0.02)


def test_rolling_deceleration_follows_an_override():
    p = probes.rolling_deceleration(probes.probe_physics({"ball.rolling_friction": 2e-3}))
    assert p.predicted == pytest.approx(2 * 5 / 7 * probes.G * 1e-3 / 0.02135)
    assert p.measured == pytest.approx(p.predicted, rel=0.05)


@pytest.mark.parametrize("speed", probes.BOUNCE_SPEEDS)
def test_wall_restitution(physics, speed):
    p = probes.wall_restitution(physics, speed)
    assert p.measured == pytest.approx(p.predicted, rel=0.10)


@pytest.mark.parametrize("speed", probes.BOUNCE_SPEEDS)
def test_wall_bounce_over_impact_phases(speed):
    """Wherever in a timestep the contact begins, the bounce stays in a golf ball's range
    on a painted wooden wall (0.7 to 0.9), and on average within 5 % of the model's 0.8."""
    b = probes.over_phases(probes.wall_restitution, speed)
    assert b.mean == pytest.approx(b.predicted, rel=0.05)
    assert 0.7 <= b.low and b.high <= 0.9


#: The reference timestep for the timestep's own error: 1/960 s resolves the 10 ms ball
#: contacts in about 10 steps (docs/physics.md).
FINE_TIMESTEP_S = 1 / 960


@pytest.mark.parametrize("probe", [probes.wall_restitution, probes.robot_restitution],
                         ids=["wall", "robot"])
def test_mean_bounce_is_that_of_a_fine_timestep(probe):
    """The model's timestep returns the ball, on average over impact phases, as 1/960 s
    does (within 3 %), and no bounce off a robot returns it faster than it came."""
    coarse = probes.over_phases(probe, 1.0)
    fine = probes.over_phases(probe, 1.0, timestep_s=FINE_TIMESTEP_S)
    assert coarse.mean == pytest.approx(fine.mean, rel=0.03)
    assert coarse.high < 1.0


def test_robot_bounce_near_the_linear_contact():
    """The ball-robot bounce is the pair's spring-damper restitution (0.50) within 15 %:
    the wheels braking the robot during the contact add about 8 %."""
    b = probes.over_phases(probes.robot_restitution, 1.0)
    assert b.mean == pytest.approx(b.predicted, rel=0.15)
    assert b.high < 1.0


def test_robot_pushed_into_a_wall_stays_out_of_it(physics):
    p = probes.wall_push(physics)  # raises on a warning, a tipped robot, an escape
    assert p.measured < 0.015  # m: the soft chassis-wall contact (default solref) at 2.4 N


def test_ball_pinned_against_a_wall_by_a_robot_stays_in(physics):
    p = probes.wall_push(physics, pin_ball=True)
    assert p.measured < 0.005  # m, against a 25 mm wall


@pytest.mark.parametrize("speed", [1.2, 2.0])
def test_a_fast_ball_into_the_goal_counts_once(speed):
    p = probes.goal_detection(speed)
    assert p.measured == 1


def test_a_ball_beside_the_post_is_no_goal():
    assert probes.goal_detection(1.2, beside_post=True).measured == 0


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



@pytest.mark.parametrize("speed", [2.0, 3.0])
def test_a_struck_ball_slides_without_leaving_the_floor(speed):
    """A ball at rest struck at its centre's height (no spin, as off a robot's face)
    slides on: it must not rise. The ball-floor pair's friction rows with the normal's
    5 ms reference raised the normal force while it slid and lifted it 2.9 and 6.7 mm at
    1/720 s (0.05 and 0.12 mm at 1/5760 s): enough to tip a robot that then squeezed it
    (docs/physics.md)."""
    p = probes.probe_physics()
    m, d = p.model.ptr, p.data.ptr
    r = float(m.geom("ball").size[0])
    p.set_ball([-0.7, 0.0], velocity=[speed, 0.0], rolling=False)  # 1.45 m to the goal
    mujoco.mj_forward(m, d)
    z = m.joint("ball").qposadr[0] + 2
    highest = 0.0
    for _ in range(int(round(0.4 / m.opt.timestep))):  # it rolls after 2 v / (7 mu g)
        mujoco.mj_step(m, d)
        highest = max(highest, float(d.qpos[z]))
    assert highest - r < 0.0005  # m
    # and it has rolled: 5/7 of its speed, less the rolling resistance (law of a solid sphere)
    spin = float(d.qvel[m.joint("ball").dofadr[0] + 4])
    assert spin * r == pytest.approx(float(d.qvel[m.joint("ball").dofadr[0]]), rel=0.05)
    assert float(d.qvel[m.joint("ball").dofadr[0]]) < 5 / 7 * speed

#: The hand-placed pinch of docs/physics.md ("Tipping: a ball pinched between two robots"):
#: the headroom control's "tipped" incidents, a ball between two robots driving at it.
PINCH_GAP_M = 0.002  # ball to each face at the start


def _pinch(speed_ally_m_s: float, speed_opponent_m_s: float, ball_centre_m: float,
           timestep_s: float | None = None, seconds: float = 0.6) -> dict[str, float]:
    """ally0 (heading +x) and opponent0 (heading -x) drive at full command toward each other
    (wheels rolling, motor filters at the command) with the ball between them, its centre at
    ``ball_centre_m`` above the floor; the lowest cosine of each robot's tilt."""
    p = probes.probe_physics(timestep_s=timestep_s)
    m, d = p.model.ptr, p.data.ptr
    r = float(m.geom("ball").size[0])
    half = float(m.geom("ally0/chassis").size[0])
    wheel_r = float(m.geom("ally0/wheel_left").size[0])
    x_ally = -0.1
    ball_x = x_ally + half + PINCH_GAP_M + r
    p.set_robot_poses([[x_ally, 0.0, 0.0], [ball_x + r + PINCH_GAP_M + half, 0.0, np.pi]])
    p.set_ball([ball_x, 0.0])
    d.qpos[m.joint("ball").qposadr[0] + 2] = ball_centre_m
    for name, vx in (("ally0", speed_ally_m_s), ("opponent0", -speed_opponent_m_s)):
        dof = m.joint(f"{name}/root").dofadr[0]
        d.qvel[dof] = vx
        for wheel in ("wheel_left", "wheel_right"):
            d.qvel[m.joint(f"{name}/{wheel}").dofadr[0]] = abs(vx) / wheel_r
    full = p.robot_geometry.max_wheel_speed
    p.set_wheel_commands(np.full((2, 2), full))
    d.act[:] = full
    mujoco.mj_forward(m, d)
    bodies = {name: m.body(f"{name}/chassis").id for name in ("ally0", "opponent0")}
    lowest = dict.fromkeys(bodies, 1.0)
    for _ in range(int(round(seconds / m.opt.timestep))):
        mujoco.mj_step(m, d)
        for name, b in bodies.items():  # body z axis . world z = cos(tilt)
            lowest[name] = min(lowest[name], float(d.xmat[b, 8]))
    return lowest


def test_a_ball_on_the_floor_pinched_between_robots_tips_neither():
    """Its centre 1.35 mm above the robots' centres of mass: closing at 4 m/s (1.25 N s
    through the ball) pitches them by a few degrees."""
    r = 0.02135
    assert min(_pinch(2.0, 2.0, r).values()) > 0.95


@pytest.mark.parametrize("timestep_s", [None, 1 / 5760], ids=["model", "1/5760"])
def test_a_hopping_ball_pinched_between_robots_tips_them(timestep_s):
    """The same squeeze with the ball 6 mm up (its centre 7.5 mm above the centres of mass,
    as in the headroom incidents) throws both robots onto their backs at 3.2 m/s (0.97 N s
    through the ball): the lever of the ball's hop, the same at an 8 times finer timestep
    (not the integration)."""
    lowest = _pinch(1.6, 1.6, 0.02135 + 0.006, timestep_s)
    assert max(lowest.values()) < 0.5  # the task's "tipped" (soccer.Physics.FAULT_TILT)
