"""The soccer task: rules, statistics, specs, determinism and the dm_env contract."""

import dm_env
import mujoco
import numpy as np
import pytest
from absl.testing import absltest  # noqa: F401  (dm_env.test_utils needs absl)
from dm_env import test_utils

from irss_mj import tasks
from irss_mj.field import FIELD
from irss_mj.tasks import _kernel


def test_registry_and_unknown_task():
    assert "match" in tasks.TASKS
    with pytest.raises(ValueError, match="unknown task 'nope'; known tasks: match, "):
        tasks.load("nope")


def test_registry_names_each_task_of_its_module_suite_and_imports_nothing():
    import importlib
    import subprocess
    import sys

    suites = {}
    for module in ("soccer", "cases"):
        suite = importlib.import_module(f"irss_mj.tasks.{module}").SUITE
        suites.update(dict.fromkeys(suite, module))
    assert suites == tasks._MODULES  # every factory reachable, none listed twice
    assert set(tasks.TASKS) == {"match", "match_2v2", "case1", "case2"}
    # the package alone loads no task module (and so no MuJoCo)
    code = ("import sys, irss_mj.tasks as t; print(t.TASKS); "
            "print([m for m in ('irss_mj.tasks.soccer', 'irss_mj.tasks.cases', 'mujoco') "
            "if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert out[1] == "[]"
    assert tasks.load("case2", random=0).task.placement.ball == (0.41, 0.07)


@pytest.mark.parametrize("n_ally,n_opponent", [(3, 3), (2, 2), (1, 3)])
def test_observation_and_action_shapes(n_ally, n_opponent):
    env = tasks.load("match", n_ally=n_ally, n_opponent=n_opponent, random=0)
    ts = env.reset()
    n = n_ally + n_opponent
    assert env.action_spec().shape == (n, 2)
    assert ts.observation["robot_pose"].shape == (n, 3)
    assert ts.observation["ball_position"].shape == (2,)
    # ally robots first, in their own half at kickoff
    pose = ts.observation["robot_pose"]
    assert np.all(pose[:n_ally, 0] < 0) and np.all(pose[n_ally:, 0] > 0)
    assert env.physics.n_robots == n


def test_control_rate_is_60_hz():
    env = tasks.load("match", random=0)
    assert env.control_timestep() == pytest.approx(1 / 60)


@pytest.mark.parametrize("direction,scorer,reward", [(1.0, "ally", 1.0), (-1.0, "opponent", -1.0)])
def test_ball_rolled_into_goal_counts_once_and_restarts(direction, scorer, reward):
    env = tasks.load("match", random=0)
    env.reset()
    p = env.physics
    # Clear the robots off the ball's path: park them along the side walls.
    p.set_robot_poses([[x, 0.55, 0.0] for x in np.linspace(-0.5, 0.5, 6)])
    p.set_ball([direction * 0.5, 0.05], velocity=[direction * 1.2, 0.0])
    p.forward()
    rewards = []
    for _ in range(120):
        ts = env.step(np.zeros((6, 2)))
        rewards.append(ts.reward)
    task = env.task
    assert task.stats.goals[scorer] == 1
    assert sum(task.stats.goals.values()) == 1
    assert rewards.count(reward) == 1 and rewards.count(-reward) == 0
    # Play restarted: kickoff formation with the ball back near the centre spot.
    assert np.linalg.norm(p.ball_position()) < 0.1
    assert ts.observation["score"].tolist() == ([1, 0] if scorer == "ally" else [0, 1])


def test_ball_hitting_the_post_side_is_no_goal():
    env = tasks.load("match", random=0)
    env.reset()
    p = env.physics
    p.set_robot_poses([[x, 0.55, 0.0] for x in np.linspace(-0.5, 0.5, 6)])
    p.set_ball([0.5, 0.35], velocity=[1.2, 0.0])  # into the end wall beside the goal
    p.forward()
    for _ in range(120):
        env.step(np.zeros((6, 2)))
    assert sum(env.task.stats.goals.values()) == 0


def test_a_placed_robot_is_at_rest_wheels_and_motors_included():
    """A kickoff places every robot at rest: after full-speed driving, every dof velocity
    (the free joint and both wheels) and every wheel motor's filtered command is zero, so
    with the motors off each robot stays where it was put (wheels left spinning from full
    -speed spins turned every placed robot by 15 mrad in the first control step)."""
    env = tasks.load("match", random=0)
    env.reset()
    p = env.physics
    for _ in range(30):
        env.step(np.tile([2.5, -2.5], (6, 1)))  # full-speed spins
    lay = p.layout
    assert lay.robot_dofs.shape == (6, 8)  # free joint (6) + two wheels
    wheels = lay.robot_dofs[:, 6:]
    assert np.abs(p.data.qvel[wheels]).min() > 10.0  # rad/s: spinning
    assert np.abs(p.data.act[lay.wheel_act]).min() > 1.0  # filtered commands, m/s
    env.task.kickoff(p, "ally")
    assert not p.data.qvel[lay.robot_dofs].any()
    assert not p.data.act[lay.wheel_act].any()
    placed = p.robot_pose()
    ball = p.ball_position()
    p.step(int(round(env.control_timestep() / p.model.opt.timestep)))  # motors off
    moved = p.robot_pose() - placed
    assert np.abs(moved[:, :2]).max() < 1e-4 and np.abs(moved[:, 2]).max() < 1e-3
    assert np.linalg.norm(p.ball_position() - ball) < 1e-4


def test_goal_rule_geometry():
    r = FIELD.ball_radius_m
    assert FIELD.goal_scored(np.array([0.75 + r + 1e-4, 0.0])) == "ally"
    assert FIELD.goal_scored(np.array([0.75 + r - 1e-4, 0.0])) is None  # not wholly past
    assert FIELD.goal_scored(np.array([-0.75 - r - 1e-4, 0.19])) == "opponent"
    assert FIELD.goal_scored(np.array([0.80, 0.21])) is None  # outside the mouth


def test_free_ball_when_stuck():
    env = tasks.load("match", random=0, free_ball_seconds=2.0)
    env.reset()
    p = env.physics
    p.set_robot_poses([[x, 0.55, 0.0] for x in np.linspace(-0.5, 0.5, 6)])
    p.set_ball([0.1, -0.3])
    p.forward()
    for _ in range(int(2.5 * 60)):
        env.step(np.zeros((6, 2)))
    assert env.task.stats.free_balls == 1
    np.testing.assert_allclose(p.ball_position(), FIELD.free_ball_spot(np.array([0.1, -0.3])),
                               atol=1e-3)


def test_ball_time_and_possession_add_up():
    env = tasks.load("match", random=1, game_seconds=5.0)
    ts = env.reset()
    rng = np.random.default_rng(0)
    while not ts.last():
        ts = env.step(rng.uniform(-1, 1, (6, 2)))
    s = env.task.stats
    assert sum(s.ball_time.values()) == pytest.approx(5.0, abs=0.05)
    assert sum(s.possession.values()) == pytest.approx(5.0, abs=0.05)


def rollout(seed, steps=240):
    env = tasks.load("match", random=seed)
    rng = np.random.default_rng(seed)
    ts = env.reset()
    out = [ts.observation["robot_pose"].copy()]
    for _ in range(steps):
        ts = env.step(rng.uniform(-2.5, 2.5, (6, 2)))
        out.append(np.concatenate([ts.observation["robot_pose"].ravel(),
                                   ts.observation["ball_position"]]))
    return out


def test_same_seed_same_trajectory():
    a, b = rollout(7), rollout(7)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    c = rollout(8)
    assert not np.array_equal(a[0], c[0])  # the seed moves the kickoff jitter


def test_bad_task_arguments():
    with pytest.raises(ValueError, match="n_ally must be 1 to 3"):
        tasks.load("match", n_ally=4)
    with pytest.raises(ValueError, match="game_seconds must be positive"):
        tasks.load("match", game_seconds=-1)


class MatchEnvironmentTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        return tasks.load("match", random=0, game_seconds=2.0)

    def make_action_sequence(self):
        spec = self.environment.action_spec()
        rng = np.random.default_rng(0)
        for _ in range(200):
            yield rng.uniform(spec.minimum, spec.maximum, spec.shape).astype(spec.dtype)


def test_last_step_after_game_seconds():
    env = tasks.load("match", random=0, game_seconds=1.0)
    ts = env.reset()
    n = 0
    while not ts.last():
        ts = env.step(np.zeros((6, 2)))
        n += 1
    assert n == 60 and ts.step_type == dm_env.StepType.LAST


#: The candidate physics timesteps of docs/physics.md, written as models/field.xml writes
#: them (15 significant digits): 1/480 s so written is a little under 1/480, and
#: dm_control's float step limit, 120 / (timestep x 8) = 7200.000000000001, played a
#: 7201st step.
CANDIDATE_TIMESTEPS = [float(f"{1 / (60 * n):.15g}") for n in (16, 12, 8, 6, 4)]


def play_to_the_end(env):
    ts = env.reset()
    steps, time_left = 0, [ts.observation["time_left"][0]]
    while not ts.last():
        ts = env.step(np.zeros((6, 2)))
        steps += 1
        time_left.append(ts.observation["time_left"][0])
    return steps, time_left, ts


def test_the_float_step_limit_would_overrun_at_1_480():
    dt = CANDIDATE_TIMESTEPS[2]
    assert 120.0 / (dt * 8) > 7200  # why the game counts its steps in integers


@pytest.mark.parametrize("timestep", CANDIDATE_TIMESTEPS)
def test_a_game_is_a_whole_number_of_control_steps_at_every_timestep(timestep):
    env = tasks.load("match", random=0, game_seconds=2.0, sensing="ideal",
                     physics_timestep_s=timestep)
    steps, time_left, ts = play_to_the_end(env)
    assert steps == 120 and env.task.control_step == 120
    assert ts.step_type == dm_env.StepType.LAST and ts.discount == 1.0
    assert time_left[-1] == 0.0  # exactly
    assert time_left == [(120 - k) / 60 for k in range(121)]
    assert env.task.game_time_s == 2.0


@pytest.mark.slow  # ~40 s: five 2-minute games
@pytest.mark.parametrize("timestep", CANDIDATE_TIMESTEPS)
def test_a_two_minute_game_is_7200_control_steps_at_every_timestep(timestep):
    env = tasks.load("match", random=0, sensing="ideal", physics_timestep_s=timestep)
    steps, time_left, _ = play_to_the_end(env)
    assert steps == 7200 and time_left[-1] == 0.0


def test_free_ball_timer_counts_control_steps():
    """A ball held still trips the free-ball rule on the control step that completes
    free_ball_seconds, not one later or earlier (the timer is an integer count)."""
    env = tasks.load("match", random=0, free_ball_seconds=0.5, sensing="ideal",
                     physics_timestep_s=CANDIDATE_TIMESTEPS[2])
    env.reset()
    p = env.physics
    p.set_robot_poses([[x, 0.55, 0.0] for x in np.linspace(-0.5, 0.5, 6)])
    p.forward()
    counts = []
    for _ in range(31):
        env.step(np.zeros((6, 2)))
        counts.append(env.task.stats.free_balls)
    assert counts.index(1) == 29  # the 30th step: 30 steps since the kickoff at step 0


def test_a_timestep_that_does_not_divide_the_control_step_is_refused():
    with pytest.raises(ValueError, match="does not divide the 60 Hz control step"):
        tasks.load("match", physics_timestep_s=1 / 500)


def test_ideal_observation_is_the_state_after_the_step():
    """The observation reuses the state the rules read after the step; it must be what
    the accessors read, also on the steps where play restarts (a goal, a free ball)."""
    env = tasks.load("match", random=0, sensing="ideal", free_ball_seconds=0.5)
    env.reset()
    p = env.physics
    p.set_robot_poses([[x, 0.55, 0.0] for x in np.linspace(-0.5, 0.5, 6)])
    p.set_ball([0.6, 0.05], velocity=[1.5, 0.0])  # a goal within the first steps
    p.forward()
    rng = np.random.default_rng(1)
    for k in range(90):
        ts = env.step(rng.uniform(-0.3, 0.3, (6, 2)) if k > 40 else np.zeros((6, 2)))
        o = ts.observation
        np.testing.assert_array_equal(o["robot_pose"], p.robot_pose())
        np.testing.assert_array_equal(o["robot_velocity"], p.robot_velocity())
        np.testing.assert_array_equal(o["ball_position"], p.ball_position())
        np.testing.assert_array_equal(o["ball_velocity"], p.ball_velocity())
    assert env.task.stats.goals["ally"] == 1 and env.task.stats.free_balls >= 1


@pytest.mark.parametrize("sensing", ["ideal", "physical"])
def test_an_observation_keeps_its_values_after_later_steps(sensing):
    """The step path reads the state and the sensed estimates into the same arrays every
    step; what an observation hands out must stay as it was when later steps run."""
    env = tasks.load("match", random=0, sensing=sensing)
    env.reset()
    rng = np.random.default_rng(2)
    kept = []
    for _ in range(20):
        ts = env.step(rng.uniform(-1.0, 1.0, (6, 2)))
        kept.append((ts.observation, {k: np.array(v, copy=True)
                                      for k, v in ts.observation.items()}))
    for observation, values in kept:
        for key, value in values.items():
            np.testing.assert_array_equal(observation[key], value)
    first, last = kept[0][1], kept[-1][1]
    assert not np.array_equal(first["robot_pose"], last["robot_pose"])  # play moved


def test_snapshot_into_given_arrays_reads_the_same_state():
    env = tasks.load("match", random=0, sensing="ideal")
    env.reset()
    env.step(np.full((6, 2), 0.5))
    p = env.physics
    out = (np.full((6, 3), np.nan), np.full((6, 3), np.nan), np.full(4, np.nan))
    status, *fresh = p.snapshot()
    filled_status, *filled = p.snapshot(out)
    assert filled_status == status
    for a, b, given in zip(filled, fresh, out, strict=True):
        assert a is given
        np.testing.assert_array_equal(a, b)


def test_step_reads_the_state_at_both_ends_and_hands_the_end_out_once():
    """``Physics.step`` reads the state before and after ``mj_step`` (with its warning
    check); the end is handed to the task once, and not after a placement."""
    env = tasks.load("match", random=0, sensing="ideal")
    env.reset()
    env.step(np.full((6, 2), 0.5))
    p = env.physics
    status0, *before = p.snapshot()
    t0 = float(p.data.time)
    p.set_wheel_commands(np.full((6, 2), -0.8))
    p.step(12)
    assert p.step_start_time == t0 and p.data.time > t0
    for a, b in zip(p.step_start, before, strict=True):
        np.testing.assert_array_equal(a, b)
    status1, *after = p.snapshot()
    assert not np.array_equal(after[0], before[0])  # the robots moved
    end = p.fresh_step_end()
    assert end[0] == status1
    for a, b in zip(end[1:], after, strict=True):
        np.testing.assert_array_equal(a, b)
    assert p.fresh_step_end() is None  # taken
    p.step(12)
    p.set_ball(np.zeros(2))
    assert p.fresh_step_end() is None  # the state changed since the step


def test_the_contact_view_is_mujoco_s_contact_array_every_substep():
    """Physics.contact_geom_view: its first ncon rows are data.contact.geom after every
    substep of play (kickoffs and goals included), on the same MjData."""
    from irss_mj.agents import make_team
    from irss_mj.match import Game

    env = tasks.load("match", random=2, sensing="ideal", game_seconds=30.0)
    game = Game(env, make_team("learning"), make_team("opponent_balanced"), 2)
    game.reset()
    p = env.physics
    m, d = p.model.ptr, p.data.ptr
    view = p.contact_geom_view()
    assert view is not None and view.shape[1] == 2
    ncon = p._native_step[3]  # the compiled substep loop's view of the contact count
    compared = 0
    for _ in range(300):
        game.step()
        for _ in range(3):
            mujoco.mj_step(m, d, 1)
            np.testing.assert_array_equal(view[:d.ncon], d.contact.geom)
            assert ncon[0] == d.ncon
            compared += d.ncon
    assert p.contact_geom_view() is view  # built once per MjData
    assert compared > 1000


def test_touches_from_the_contact_view_equal_the_per_substep_reads(monkeypatch):
    """The last touch, the step's touch, passes, shots and goals' last touches of a game,
    and its trajectory, are the same when the substeps run one ``mujoco.mj_step`` at a
    time from Python with their contacts read through data.contact instead of in the
    compiled substep loop (``_kernel.substeps_touch``)."""

    def play():
        from irss_mj.agents import make_team
        from irss_mj.match import Game

        env = tasks.load("match", random=4, sensing="ideal", game_seconds=12.0)
        game = Game(env, make_team("learning"), make_team("opponent_balanced"), 4)
        game.reset()
        seq = []
        while not game.over:
            ts = game.step()
            seq.append((int(ts.observation["ball_contact"][0]),
                        int(env.physics.ball_touch[_kernel.TOUCH_LAST])))
        s = env.task.stats
        return seq, s.passes, s.shots, s.goal_last_touch, env.physics.data.qpos.copy()

    viewed = play()
    monkeypatch.setattr(tasks.soccer.Physics, "contact_geom_view", lambda self: None)
    read = play()
    assert any(step >= 0 for step, _ in viewed[0])
    assert viewed[0] == read[0]
    assert viewed[1:4] == read[1:4]
    np.testing.assert_array_equal(viewed[4], read[4])


def _reference_rules(inputs, n_ally, radius, stuck_m, free_ball_steps, f, dt):
    """The rules written out, step by step over recorded inputs (step, poses, ball, the
    step's touches, and the anchor set by restarts): each step's outcome and the tally."""
    tally = {"half": {"ally": 0.0, "opponent": 0.0},
             "possession": {"ally": 0.0, "opponent": 0.0, "none": 0.0},
             "passes": {"ally": 0, "opponent": 0}, "shots": {"ally": 0, "opponent": 0}}
    outcomes = []

    def team(i):
        return "ally" if i < n_ally else "opponent"

    for step, pose, ball, step_touch, last_touch, *recorded in inputs:
        if not outcomes or outcomes[-1] != "play":  # a restart of play set these
            anchor, since, counted, prev = recorded
        bx, by, vx, vy = ball
        if abs(by) < f.half_goal_width and abs(bx) > f.half_length + f.ball_radius_m:
            outcomes.append("ally goal" if bx > 0 else "opponent goal")
            continue
        tally["half"]["ally" if bx < 0 else "opponent"] += dt
        dist = np.hypot(pose[:, 0] - bx, pose[:, 1] - by)
        nearest = int(np.argmin(dist))
        tally["possession"][team(nearest) if dist[nearest] < radius else "none"] += dt
        if step_touch < 0:
            toward = f.half_length if prev >= 0 and team(prev) == "ally" else -f.half_length
            if (prev >= 0 and not counted and abs(vx) >= 0.3 and (toward - bx) * vx > 0
                    and abs(by + vy * (toward - bx) / vx) < f.half_goal_width):
                tally["shots"][team(prev)] += 1
                counted = True
        else:
            if prev >= 0 and prev != last_touch and team(prev) == team(last_touch):
                tally["passes"][team(prev)] += 1
            if prev != last_touch:
                counted = False
            prev = last_touch
        if np.hypot(bx - anchor[0], by - anchor[1]) > stuck_m:
            anchor, since = (bx, by), step
        outcomes.append("free ball" if step - since >= free_ball_steps else "play")
    return outcomes, tally


@pytest.mark.parametrize("seed,sensing", [(1, "ideal"), (7, "physical")])
def test_the_rules_kernel_follows_the_rules_written_out(seed, sensing, monkeypatch):
    """play_rules against the rule tree written out here, on every step of a game: the
    outcome of each step, and the halves, possession, passes and shots it tallies."""
    from irss_mj.agents import make_team
    from irss_mj.match import Game

    inputs, outcomes = [], []
    original = _kernel.play_rules

    def recording(step, pose, ball, touch, tally, play, rules):
        s = play.view(_kernel.PLAY)[0]
        inputs.append((step, pose.copy(), ball.tolist(), int(touch[_kernel.TOUCH_STEP]),
                       int(touch[_kernel.TOUCH_LAST]), (s["stuck_x_m"], s["stuck_y_m"]),
                       int(s["stuck_since"]), bool(s["shot_counted"]), int(s["last_touch"])))
        outcome = original(step, pose, ball, touch, tally, play, rules)
        outcomes.append({_kernel.RULE_PLAY: "play", _kernel.RULE_GOAL_ALLY: "ally goal",
                         _kernel.RULE_GOAL_OPPONENT: "opponent goal",
                         _kernel.RULE_FREE_BALL: "free ball"}[outcome])
        return outcome

    monkeypatch.setattr(_kernel, "play_rules", recording)
    env = tasks.load("match", random=seed, sensing=sensing, game_seconds=40.0,
                     free_ball_seconds=3.0)
    game = Game(env, make_team("learning"), make_team("opponent_balanced"), seed)
    game.reset()
    game.play()
    task = env.task
    expected, tally = _reference_rules(
        inputs, task.scene.n_ally, task.possession_radius_m, task.stuck_distance_m,
        task.free_ball_steps, env.physics.field, 1.0 / 60)
    assert outcomes == expected
    assert {"play", "free ball"} <= set(outcomes)
    s = task.stats
    assert s.free_balls == outcomes.count("free ball")
    assert sum(s.goals.values()) == sum(o.endswith("goal") for o in outcomes)
    assert s.ball_time == pytest.approx({f"{k}_half": v for k, v in tally["half"].items()},
                                        abs=1e-9)
    assert s.possession == pytest.approx(tally["possession"], abs=1e-9)
    assert s.passes == tally["passes"] and s.shots == tally["shots"]
    assert sum(s.passes.values()) > 0 and sum(s.shots.values()) > 0
    assert not any(s.incidents.values())
    assert s.as_dict()["possession"] == s.possession


def test_a_copied_physics_steps_its_own_data_in_the_compiled_substep_loop():
    """Physics.copy(): the compiled substep loop addresses the copy's own MjData (and the
    original's stays where it was), and both step alike from the same state."""
    env = tasks.load("match", random=0, sensing="ideal")
    env.reset()
    p = env.physics
    u = np.full((p.n_robots, 2), 0.6)
    p.set_wheel_commands(u)
    p.watch_ball = True
    p.step(12)
    q = p.copy()
    q.watch_ball = True
    assert p._native_step[2] == p.data.ptr._address
    for _ in range(5):
        p.step(12)
        q.step(12)
    assert q._native_step is not None and q._native_step[2] == q.data.ptr._address
    assert q._native_step[2] != p._native_step[2]
    np.testing.assert_array_equal(p.data.qpos, q.data.qpos)
    assert p.data.time == q.data.time > 0


def test_a_moved_contact_array_or_count_is_refused_at_the_kickoff():
    """check_contact_view (run at each kickoff) raises when MuJoCo's contacts or their
    count are no longer where the compiled substep loop reads them."""
    env = tasks.load("match", random=0, sensing="ideal")
    env.reset()
    p = env.physics
    assert p.contact_geom_view() is not None and p._native_step is not None
    p.check_contact_view()  # where they are
    base = p._contact_base
    p._contact_base = base + 320
    with pytest.raises(RuntimeError, match="contact array moved"):
        env.task.kickoff(p, "ally")
    p._contact_base = base
    step, model, data, ncon = p._native_step
    p.__dict__["_native_step"] = (step, model, data, np.array([ncon[0] + 1], np.int32))
    with pytest.raises(RuntimeError, match="contact count"):
        env.task.kickoff(p, "ally")


def test_the_compiled_step_is_mujoco_s_own_step():
    """Physics.step's compiled call (MuJoCo's C ``mj_step`` called at its address,
    ``_kernel.call_mj_step``) gives bit for bit the trajectory of ``mujoco.mj_step`` on a
    copy of the same state and commands."""
    env = tasks.load("match", random=3, sensing="ideal")
    env.reset()
    p = env.physics
    m = p.model.ptr
    rng = np.random.default_rng(3)
    p.set_wheel_commands(np.full((p.n_robots, 2), 0.8))
    for _ in range(3):  # until the contacts exist and the compiled call is decided
        p.step(12)
    assert p._physics_step_args, "the compiled step did not engage"
    reference = mujoco.MjData(m)
    mujoco.mj_copyData(reference, m, p.data.ptr)
    for k in range(20):
        u = rng.uniform(-1.0, 1.0, (p.n_robots, 2))
        p.set_wheel_commands(u)
        reference.ctrl[:] = p.data.ctrl
        p.watch_ball = bool(k % 2)
        p.step(12)
        mujoco.mj_step(m, reference, 12)
        np.testing.assert_array_equal(p.data.qpos, reference.qpos)
        np.testing.assert_array_equal(p.data.qvel, reference.qvel)
    assert p.data.time == reference.time
