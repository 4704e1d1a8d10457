"""The ball's last touch from the simulator's contacts (irss_mj/tasks/soccer.py,
``Physics.ball_touch``), against hand-placed situations where the robot nearest the ball
is not the one that touched it, and the contact rule written out here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from irss_mj import tasks
from irss_mj.agents import make_team
from irss_mj.agents.observation import team_view
from irss_mj.match import Game
from irss_mj.tasks import _kernel

FAR = [(-0.55, 0.45, 0.0), (-0.55, -0.45, 0.0), (-0.2, 0.45, 0.0), (-0.2, -0.45, 0.0)]


def _reference_touch(contacts_per_substep):
    """The rule written out: a robot coming into contact becomes the last toucher (the
    highest index of several at once); the last toucher keeps it while in contact; when
    it has left and others stay, the lowest index of them."""
    last, before = -1, set()
    for robots in contacts_per_substep:
        now = set(robots)
        new = now - before
        if new:
            last = max(new)
        elif now and last not in now:
            last = min(now)
        before = now
    return last


@pytest.mark.parametrize("seed", range(20))
def test_touch_kernel_follows_the_rule_written_out(seed):
    rng = np.random.default_rng(seed)
    ball_geom, owner = 3, np.array([-1, -1, -1, -1, 0, 0, 1, 2, 3, 4, 5], dtype=np.int64)
    state = np.array([-1, 0, -1], dtype=np.int64)
    seen = []
    for _ in range(30):
        robots = sorted(set(rng.choice(6, size=rng.integers(0, 3), replace=True).tolist()))
        seen.append(robots)
        geoms = [[ball_geom, int(np.flatnonzero(owner == r)[0])] for r in robots]
        geoms += [[0, 5], [1, 3]]  # floor-wheel and ball-wall contacts: no robot touch
        rng.shuffle(geoms)
        pairs = np.array([g[::-1] if rng.random() < 0.5 else g for g in geoms], dtype=np.int32)
        _kernel.ball_touch(pairs, ball_geom, owner, state)
        assert state[_kernel.TOUCH_LAST] == _reference_touch(seen)


def _placed(ally0, ball, ball_v, opponent0, others=FAR):
    env = tasks.load("match", random=0, sensing="ideal", game_seconds=10.0)
    env.reset()
    p = env.physics
    poses = np.array([ally0, others[0], others[1], opponent0, others[2], others[3]], float)
    p.set_robot_poses(poses)
    p.set_ball(np.asarray(ball, float), np.asarray(ball_v, float))
    p.forward()
    return env


def _proximity_toucher(p, reach_m=0.09):
    """The old instrument: the robot whose centre is nearest the ball, within reach."""
    d = np.hypot(*(p.robot_pose()[:, :2] - p.ball_position()).T)
    return int(np.argmin(d)) if d.min() < reach_m else -1


def test_a_robot_that_pushes_the_ball_in_past_a_keeper_is_its_last_touch():
    """ally0 drives the ball forward, stops, and the ball rolls into the goal past the
    opponent's keeper, whose centre passes within 9 cm of it without contact."""
    f = tasks.load("match", random=0).physics.field
    r = f.ball_radius_m
    env = _placed((0.40, 0.0, 0.0), (0.40 + 0.0375 + r + 0.002, 0.0), (0.0, 0.0),
                  (f.half_length - 0.04, 0.076, math.pi / 2))
    p, task = env.physics, env.task
    drive = np.zeros((6, 2))
    drive[0] = 1.2
    proximity, contacts = [], []
    for step in range(240):
        ts = env.step(drive if step < 12 else np.zeros((6, 2)))
        contacts.append(int(ts.observation["ball_contact"][0]))
        if task.stats.goals["ally"]:
            break
        proximity.append(_proximity_toucher(p))
    assert task.stats.goals["ally"] == 1
    near = [w for w in proximity if w >= 0]
    assert near[-1] == 3  # the proximity test's last touch: the keeper
    assert 3 not in contacts and 0 in contacts
    assert task.stats.goal_last_touch == ["ally0"]
    view = team_view(ts.observation, "opponent", 3)
    assert view.ball_contact in (-2, -1)


def test_a_ball_deflected_by_a_second_robot_is_that_robot_s_touch():
    """ally0 strikes the ball at the goal; opponent0's corner turns it; the ball then
    rolls past ally1, within 9 cm of its centre, untouched."""
    along = math.atan2(-0.604, 0.797)  # ally1 square to the turned ball's path
    others = [(0.557, -0.045, along)] + FAR[1:]
    env = _placed((0.05, 0.0, 0.0), (0.05 + 0.0375 + 0.0214 + 0.002, 0.0), (0.0, 0.0),
                  (0.42, 0.055, 0.0), others)
    p = env.physics
    drive = np.zeros((6, 2))
    drive[0] = 1.5
    contacts, proximity, heading = [], [], []
    for step in range(120):
        ts = env.step(drive if step < 10 else np.zeros((6, 2)))
        contacts.append(int(ts.observation["ball_contact"][0]))
        proximity.append(_proximity_toucher(p))
        v = p.ball_velocity()
        if np.hypot(*v) > 0.1:
            heading.append(math.atan2(v[1], v[0]))
    assert 0 in contacts and 3 in contacts and 1 not in contacts
    assert contacts.index(0) < contacts.index(3)
    assert min(heading) < -math.radians(20)  # the ball was turned
    near = [w for w in proximity if w >= 0]
    assert near[-1] == 1  # the proximity test's last touch: ally1, which never touched it
    assert p.ball_touch[_kernel.TOUCH_LAST] == 3


def _touches(seconds, every_substep=False):
    env = tasks.load("match", random=3, sensing="ideal", game_seconds=seconds)
    game = Game(env, make_team("learning"), make_team("opponent_balanced"), 3)
    game.reset()
    if every_substep:  # the gate held open: the contacts read in every step
        env.physics.watch_ball = True
    seq, watched = [], 0
    while not game.over:
        ts = game.step()
        watched += env.physics.watched
        seq.append(int(ts.observation["ball_contact"][0]))
    return seq, watched, env.task.stats.goal_last_touch, env.physics.data.qpos.copy()


def test_the_contact_gate_misses_no_touch():
    """Reading the contacts only in steps where a robot can reach the ball
    (``touch_possible``, inside the compiled step) gives the same touches as reading them
    in every substep."""
    gated, watched, goals, qpos = _touches(8.0)
    always, every, goals_always, qpos_always = _touches(8.0, every_substep=True)
    assert every == len(always) and 0 < watched < every  # the gate was shut sometimes
    assert sum(w >= 0 for w in gated) > 10  # touches happened
    assert gated == always and goals == goals_always
    np.testing.assert_array_equal(qpos, qpos_always)


def test_the_gate_opens_where_a_robot_can_reach_the_ball():
    """The compiled step's gate (``watch_ball`` None, as the task sets it) reads the
    contacts in exactly the steps where some robot's centre is within the reach plus twice
    the distance the ball and that robot (at no less than the top wheel speed) can close in
    the step, on the state at the step's start (the rule written out here with numpy)."""
    env = tasks.load("match", random=5, sensing="ideal", game_seconds=6.0)
    game = Game(env, make_team("learning"), make_team("opponent_balanced"), 5)
    game.reset()
    p = env.physics
    lay = p.layout
    reach, vmax, dt = p.touch_reach
    assert p.watch_ball is None and reach > 0 and dt == pytest.approx(1 / 60)
    seen = {True: 0, False: 0}
    while not game.over:
        q, v = p.data.qpos, p.data.qvel
        ball = q[lay.ball_qpos:lay.ball_qpos + 2]
        ball_speed = np.hypot(*v[lay.ball_qvel:lay.ball_qvel + 2])
        robots = q[lay.root_qpos[:, None] + np.arange(2)]
        speeds = np.maximum(np.hypot(v[lay.root_qvel], v[lay.root_qvel + 1]), vmax)
        expected = bool(np.any(np.hypot(*(robots - ball).T)
                               <= reach + 2.0 * (ball_speed + speeds) * dt))
        game.step()
        assert p.watched == expected
        seen[expected] += 1
    assert seen[True] > 0 and seen[False] > 0
