"""Throughput of the stack against raw MuJoCo on the same model, measured interleaved.

Three loops play the same 3 vs 3 model, round after round, so machine noise hits them
alike and the ratios hold even when absolute rates drift:

* ``raw``: bare ``mj_step`` (the model's substeps per control tick) with held random
  controls;
* ``env``: the dm_control environment (rules, statistics, observations), ideal sensing,
  the same controls;
* ``full``: the full high-fidelity match: physical sensing (magnetic pose system, tracking,
  ball camera), a learning team (simulated operator + Q-learning attacker and defender)
  against the pre-programmed opponent.

Each round also replays the full match's own wheel commands on a bare ``MjData`` from its
kickoff state (:func:`replay_rate`): ``full_over_raw_same_play`` compares the full match
with raw physics of its own play, whose contacts differ from the random commands'.

Inside the full match (:class:`irss_mj.match.Game`, the loop every front end drives) the
sensor's whole interval and the six controllers (both teams' ``act`` and ``observe``,
their views excluded) are timed and reported per simulated second. The sensor makes an
interval's fixes (slot schedule, coil positions, surrogate fixes), updates its filters and
estimates them in one compiled call; its time is split into sensing (fixes) and tracking
(filters) in the proportions of a replay of recorded intervals with and without the
filters (:func:`tracking_share`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import resource
import statistics
import sys
import time

import mujoco
import numpy as np


@contextlib.contextmanager
def _timed(obj, name: str, bucket: list[float]):
    """Accumulate the wall time of every call of ``obj.name`` into ``bucket[0]``."""
    original = getattr(obj, name)

    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            bucket[0] += time.perf_counter() - start

    own = name in vars(obj)  # an instance attribute already, not the class's method
    setattr(obj, name, wrapper)
    try:
        yield
    finally:
        if own:
            setattr(obj, name, original)
        else:
            delattr(obj, name)


def held_commands(steps: int, n_robots: int, seed: int, vmax: float = 2.5) -> np.ndarray:
    """Random wheel commands held for half a second each, (steps, n_robots, 2)."""
    rng = np.random.default_rng(seed)
    held = rng.uniform(-vmax, vmax, size=(steps // 30 + 1, n_robots, 2))
    return np.repeat(held, 30, axis=0)[:steps]


def raw_rate(env, actions: np.ndarray, n_sub: int) -> float:
    p = env.physics
    m, d = p.model.ptr, mujoco.MjData(p.model.ptr)
    env.reset()
    mujoco.mj_copyData(d, m, p.data.ptr)
    ctrl = p.layout.ctrl
    start = time.perf_counter()
    for a in actions:
        d.ctrl[ctrl] = a
        mujoco.mj_step(m, d, n_sub)
    return len(actions) * n_sub / (time.perf_counter() - start)


def env_rate(env, actions: np.ndarray, n_sub: int) -> float:
    env.reset()
    start = time.perf_counter()
    for a in actions:
        env.step(a)
    return len(actions) * n_sub / (time.perf_counter() - start)


class FullMatch:
    """The full match (:class:`irss_mj.match.Game`) as a resumable loop: ``run(steps)``
    plays on and accumulates the wall seconds of the whole and of its parts (the sensor's
    intervals, the two teams' ``act`` and ``observe``). ``start`` is the state after the
    kickoff and ``commands`` the wheel commands of every step played (as clipped into
    ``ctrl``), for :func:`replay_rate`."""

    def __init__(self, env, ally, opponent, seed: int) -> None:
        from irss_mj.match import Game

        self.game = Game(env, ally, opponent, seed)
        self.game.reset()
        p = env.physics
        self.start = mujoco.MjData(p.model.ptr)
        mujoco.mj_copyData(self.start, p.model.ptr, p.data.ptr)
        self.commands: list[np.ndarray] = []
        self.wall = 0.0
        self.steps = 0
        self.fixes, self.controllers = [0.0], [0.0]  # sensor interval, both teams

    def run(self, steps: int) -> None:
        game = self.game
        sensor = game.task.observer.sensor
        physics = game.env.physics
        set_wheels, ctrl, commands = physics.set_wheel_commands, physics.layout.ctrl, \
            self.commands
        data = physics.data.ptr

        def recording(c):  # about a microsecond per step, inside the timing
            set_wheels(c)
            commands.append(data.ctrl[ctrl])

        physics.set_wheel_commands = recording
        # the sensor's whole interval (slots, coil fixes, filters, estimate) into ``fixes``
        try:
            with _timed(sensor, "track_interval", self.fixes), \
                    _timed(game, "act", self.controllers), \
                    _timed(game, "observe", self.controllers):
                start = time.perf_counter()
                game.play(steps)
                self.wall += time.perf_counter() - start
        finally:
            del physics.set_wheel_commands
        self.steps += steps


def replay_rate(env, loop: FullMatch, n_sub: int) -> float:
    """Physics steps per second of bare ``mj_step`` replaying ``loop``'s commands from its
    kickoff state: raw physics of (nearly) the same play as the full match (a goal's
    kickoff is not replayed; the ball and robots play on instead). It steps ``loop.start``
    on: once per loop."""
    m, d = env.physics.model.ptr, loop.start
    ctrl = env.physics.layout.ctrl
    start = time.perf_counter()
    for u in loop.commands:
        d.ctrl[ctrl] = u
        mujoco.mj_step(m, d, n_sub)
    return len(loop.commands) * n_sub / (time.perf_counter() - start)


def record_intervals(env, ally, opponent, seed: int, steps: int) -> list[tuple]:
    """The arguments of ``steps`` calls of the sensor's ``track_interval`` in a full match
    (copies), for :func:`tracking_share`."""
    sensor = env.task.observer.sensor
    calls: list[tuple] = []
    original = sensor.track_interval

    def recording(*args):
        calls.append(tuple(np.array(a, copy=True) if isinstance(a, np.ndarray) else a
                           for a in args))
        return original(*args)

    sensor.track_interval = recording
    try:
        FullMatch(env, ally, opponent, seed).run(steps)
    finally:
        del sensor.track_interval
    return calls


def tracking_share(sensor, calls: list[tuple], repeats: int = 5) -> float:
    """The filters' share of the sensor's interval time: ``calls`` replayed through
    ``track_interval`` (fixes and filters in one compiled call) and through
    ``interval_fixes`` (the same fixes and draws, no filters), each from the filters reset
    to the first interval's true poses; one minus the ratio, the median of ``repeats``
    replays (the sensor's state is not the game's afterwards)."""
    shares = []
    t0, _, p0 = calls[0][:3]
    sensor.interval_fixes(*calls[0])  # compiled (or loaded from the cache) outside the timing
    for _ in range(repeats):
        sensor.reset(p0, t0)
        start = time.perf_counter()
        for args in calls:
            sensor.track_interval(*args)
        whole = time.perf_counter() - start
        sensor.reset(p0, t0)
        start = time.perf_counter()
        for args in calls:
            sensor.interval_fixes(*args)
        fixes = time.perf_counter() - start
        shares.append(min(max(1.0 - fixes / whole, 0.0), 1.0) if whole > 0 else 0.0)
    return statistics.median(shares)


def render_fps(model, frames: int = 30, width: int = 640, height: int = 480) -> float | None:
    """Offscreen frames per second, or None where no GL backend works."""
    try:
        from irss_mj.render import FrameRenderer, VideoSettings
        renderer = FrameRenderer(model, VideoSettings(width=width, height=height))
    except Exception:  # noqa: BLE001 - no GL here: report, don't fail the benchmark
        return None
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with renderer:
        renderer.render(data)
        start = time.perf_counter()
        for _ in range(frames):
            renderer.render(data)
        return frames / (time.perf_counter() - start)


@dataclasses.dataclass
class BenchResult:
    rounds: int
    sim_seconds_per_round: float
    timestep_s: float
    raw_steps_per_s: float
    env_steps_per_s: float
    full_steps_per_s: float
    env_over_raw: float
    full_over_raw: float
    #: the full match against bare ``mj_step`` of its own commands (:func:`replay_rate`)
    full_over_raw_same_play: float
    raw_realtime_factor: float
    full_realtime_factor: float
    sensing_ms_per_sim_s: float
    tracking_ms_per_sim_s: float
    controllers_ms_per_sim_s: float
    physics_ms_per_sim_s: float
    render_fps_640x480: float | None
    peak_memory_mb: float

    def table(self) -> str:
        lines = [
            f"3 vs 3, timestep {self.timestep_s * 1e3:.4f} ms, {self.rounds} interleaved rounds "
            f"of {self.sim_seconds_per_round:g} simulated s (medians)",
            f"  raw mj_step        {self.raw_steps_per_s:9.0f} steps/s  RTF "
            f"{self.raw_realtime_factor:6.1f}",
            f"  environment        {self.env_steps_per_s:9.0f} steps/s  x{self.env_over_raw:.3f} "
            "of raw  (target >= 0.9)",
            f"  full match         {self.full_steps_per_s:9.0f} steps/s  x{self.full_over_raw:.3f} "
            f"of raw  (target >= 0.7)  RTF {self.full_realtime_factor:.1f}",
            f"  full match / raw mj_step of its own commands   x"
            f"{self.full_over_raw_same_play:.3f}",
            "  per simulated second of the full match:",
            f"    raw physics      {self.physics_ms_per_sim_s:7.1f} ms",
            f"    sensing (fixes)  {self.sensing_ms_per_sim_s:7.1f} ms  "
            f"({self.sensing_ms_per_sim_s / self.physics_ms_per_sim_s:.0%} of physics)",
            f"    tracking filters {self.tracking_ms_per_sim_s:7.1f} ms  "
            f"({self.tracking_ms_per_sim_s / self.physics_ms_per_sim_s:.0%})",
            f"    6 controllers    {self.controllers_ms_per_sim_s:7.1f} ms  "
            f"({self.controllers_ms_per_sim_s / self.physics_ms_per_sim_s:.0%})",
            "  render 640x480     " + (f"{self.render_fps_640x480:.1f} frames/s"
                                       if self.render_fps_640x480 else "unavailable (no GL)"),
            f"  peak memory        {self.peak_memory_mb:.0f} MB",
        ]
        return "\n".join(lines)


def run(rounds: int = 5, seconds: float = 2.0, render: bool = True, seed: int = 0,
        progress: bool = False) -> BenchResult:
    from tqdm import tqdm

    from irss_mj import tasks
    from irss_mj.agents import make_team

    ideal = tasks.load("match", random=seed, game_seconds=1e6, sensing="ideal")
    full = tasks.load("match", random=seed, game_seconds=1e6, sensing="physical")
    n_sub = int(round(ideal.control_timestep() / ideal.physics.timestep()))
    steps = int(round(seconds / ideal.control_timestep()))
    ally, opponent = make_team("learning"), make_team("opponent_balanced")
    warm = FullMatch(full, ally, opponent, seed)
    warm.run(30)  # builds the sensor's tables and compiles its kernels outside the timing
    raw, env, whole, parts, same = [], [], [], [], []
    chunk = 30  # control steps: the three loops alternate every half simulated second
    for r in tqdm(range(rounds), desc="bench", disable=not progress):
        actions = held_commands(steps, ideal.physics.n_robots, seed=seed + r)
        loop = FullMatch(full, ally, opponent, seed + r)
        # raw and environment loops run on from one kickoff too, so all three meet the
        # contacts of ongoing play rather than of fresh kickoffs
        ideal.reset()
        p = ideal.physics
        m, d = p.model.ptr, mujoco.MjData(p.model.ptr)
        mujoco.mj_copyData(d, m, p.data.ptr)
        t_raw = t_env = 0.0
        for c in range(0, steps, chunk):
            a = actions[c:c + chunk]
            t0 = time.perf_counter()
            for u in a:
                d.ctrl[p.layout.ctrl] = u
                mujoco.mj_step(m, d, n_sub)
            t1 = time.perf_counter()
            for u in a:
                ideal.step(u)
            t2 = time.perf_counter()
            t_raw, t_env = t_raw + (t1 - t0), t_env + (t2 - t1)
            loop.run(len(a))
        raw.append(steps * n_sub / t_raw)
        env.append(steps * n_sub / t_env)
        whole.append(steps * n_sub / loop.wall)
        same.append(whole[-1] / replay_rate(full, loop, n_sub))
        parts.append({"sensor_s": loop.fixes[0], "controllers_s": loop.controllers[0]})
    sim_s = steps * ideal.control_timestep()
    share = tracking_share(full.task.observer.sensor,
                           record_intervals(full, ally, opponent, seed, steps=120))
    for p in parts:
        p["fixes_s"], p["tracking_s"] = (1 - share) * p["sensor_s"], share * p["sensor_s"]

    def per_sim_s(key: str) -> float:
        return 1e3 * statistics.median(p[key] for p in parts) / sim_s

    timestep = ideal.physics.timestep()
    raw_med = statistics.median(raw)
    fps = render_fps(ideal.physics.model.ptr) if render else None
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return BenchResult(
        rounds=rounds, sim_seconds_per_round=sim_s, timestep_s=timestep,
        raw_steps_per_s=raw_med, env_steps_per_s=statistics.median(env),
        full_steps_per_s=statistics.median(whole),
        env_over_raw=statistics.median(e / r for e, r in zip(env, raw, strict=True)),
        full_over_raw=statistics.median(f / r for f, r in zip(whole, raw, strict=True)),
        full_over_raw_same_play=statistics.median(same),
        raw_realtime_factor=raw_med * timestep,
        full_realtime_factor=statistics.median(whole) * timestep,
        sensing_ms_per_sim_s=per_sim_s("fixes_s"), tracking_ms_per_sim_s=per_sim_s("tracking_s"),
        controllers_ms_per_sim_s=per_sim_s("controllers_s"),
        physics_ms_per_sim_s=1e3 / (raw_med * timestep),
        render_fps_640x480=fps,
        peak_memory_mb=peak_kb / 1024 if sys.platform != "darwin" else peak_kb / 2**20,
    )
