"""Checkpointed, resumable runs of many games (or trials), several runs in parallel.

A *run* is one sequence of games that share learning state: one seed of one arm of an
experiment (``learning`` seed 3, ``baseline`` seed 0, ...). The experiment describes it
with a :class:`RunSpec` whose ``setup`` builds the state (the teams, with their
Q-tables) and whose ``play`` plays game ``index`` and returns one row (a flat dict of
numbers and short strings). The runner

* seeds every game from ``(spec.seed, index)`` only (:func:`game_seed`), and resets the
  task's random state and observer before it (:func:`prepare_env`), so game ``index``
  does not depend on how the process got there;
* after every game writes ``DIR/runs/KEY.ckpt`` atomically: the rows so far and the
  pickled state (the learning state included), so ``resume=True`` after a kill replays
  nothing and gives, byte for byte, the rows of an uninterrupted run;
* runs the specs in a process pool (``workers``), showing one progress bar over all games.

``setup`` and ``play`` must be module-level functions (they cross process boundaries by
name); the environments a process needs are built once per process and cached
(:func:`environment`).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import dataclasses
import hashlib
import importlib
import io
import json
import math
import multiprocessing as mp
import os
import pickle
import platform
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from queue import Empty
from typing import Any

import numpy as np
from tqdm import tqdm

from irss_mj.io import write_atomic

CHECKPOINT_VERSION = 1


class CheckpointMismatch(ValueError):
    """A checkpoint written by a run with another configuration."""


class Interrupted(RuntimeError):
    """Raised by a run stopped on purpose (``stop_after``), as a kill would stop it."""


class Terminated(Interrupted):
    """The run was sent SIGTERM (its workers are stopped; the checkpoints hold)."""


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One sequence of games.

    key: unique name of the run inside its experiment (the checkpoint's file name).
    setup: ``"module:function"``; ``setup(config, seed) -> state`` (picklable).
    play: ``"module:function"``; ``play(state, config, index, seed) -> row`` (dict).
    config: the run's configuration (JSON-able); it is part of the checkpoint's identity.
    n_games: how many games.
    labels: columns prepended to every row (``{"arm": "learning", "seed": 0}``).
    """

    key: str
    setup: str
    play: str
    config: dict
    seed: int
    n_games: int
    labels: dict = dataclasses.field(default_factory=dict)

    def fingerprint(self) -> str:
        blob = json.dumps({"setup": self.setup, "play": self.play, "config": self.config,
                           "seed": self.seed, "labels": self.labels}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def game_seed(seed: int, index: int) -> int:
    """The seed of game ``index`` of a run seeded ``seed`` (independent streams)."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0] & 0x7FFFFFFF)


def _resolve(name: str) -> Callable:
    module, _, func = name.partition(":")
    return getattr(importlib.import_module(module), func)


# ---- environments, one set per process ----------------------------------------------------
_ENVS: dict[str, Any] = {}


def environment(task: str, **kwargs):
    """``irss_mj.tasks.load(task, **kwargs)``, built once per process and reused."""
    from irss_mj import tasks

    key = json.dumps([task, kwargs], sort_keys=True, default=str)
    env = _ENVS.get(key)
    if env is None:
        env = _ENVS[key] = tasks.load(task, random=0, **kwargs)
    return env


def prepare_env(env, seed: int) -> None:
    """Make the next ``env.reset()`` depend on ``seed`` only: a fresh task random state
    (kickoff sides and jitter) and a fresh observer (sensor calibration, noise streams)."""
    env.task._random = np.random.RandomState(seed)
    env.task.observer = None


# ---- one run ------------------------------------------------------------------------------
def checkpoint_path(out_dir: str | os.PathLike, key: str) -> Path:
    return Path(out_dir) / "runs" / f"{key}.ckpt"


def _load_checkpoint(path: Path, spec: RunSpec
                     ) -> tuple[list[dict], Any, list[float], list[float]]:
    with open(path, "rb") as f:
        ck = pickle.load(f)
    if ck.get("version") != CHECKPOINT_VERSION or ck.get("fingerprint") != spec.fingerprint():
        raise CheckpointMismatch(f"{path}: written by a run with another configuration; "
                                 "use another --out or drop --resume")
    if len(ck["rows"]) > spec.n_games:
        raise CheckpointMismatch(f"{path}: holds {len(ck['rows'])} games, more than the "
                                 f"{spec.n_games} asked for")
    return ck["rows"], ck["state"], list(ck.get("wall_s", [])), _physics_times(ck)


def _physics_times(ck: dict) -> list[float]:
    """A checkpoint's per-game physics seconds, one per timed game (NaN for the games timed
    before physics time was recorded)."""
    kept = list(ck.get("physics_s", []))
    return [math.nan] * (len(ck.get("wall_s", [])) - len(kept)) + kept


def timing(out_dir: str | os.PathLike, keys: Sequence[str]) -> dict:
    """Wall time of the games of runs ``keys`` (from their checkpoints) and the part of it
    spent in MuJoCo's step (:func:`irss_mj.tasks.soccer.physics_seconds`), with the ratio
    of the two: the run's cost over raw physics on the same states."""
    wall = phys = 0.0
    games = 0
    for key in keys:
        path = checkpoint_path(out_dir, key)
        if not path.exists():
            continue
        with open(path, "rb") as f:
            ck = pickle.load(f)
        for w, p in zip(ck.get("wall_s", []), _physics_times(ck), strict=True):
            if math.isfinite(p):
                wall, phys, games = wall + w, phys + p, games + 1
    return {"games_with_physics_time": games, "wall_seconds": wall,
            "physics_seconds": phys, "wall_over_physics": wall / phys if phys else None}


def run_one(spec: RunSpec, out_dir: str | os.PathLike, resume: bool = False,
            stop_after: int | None = None, report: Callable[[int], None] | None = None
            ) -> tuple[list[dict], Any, float]:
    """Play ``spec`` to its end (or ``stop_after`` games in this call); return the rows,
    the final state and the wall time of all its games, earlier calls included (seconds;
    kept in the checkpoint beside the rows, never in them)."""
    path = checkpoint_path(out_dir, spec.key)
    setup, play = _resolve(spec.setup), _resolve(spec.play)
    if resume and path.exists():
        rows, state, walls, physics = _load_checkpoint(path, spec)
        if report:
            report(len(rows))
    else:
        rows, state, walls, physics = [], setup(spec.config, spec.seed), [], []
    from irss_mj.tasks.soccer import physics_seconds

    played = 0
    while len(rows) < spec.n_games:
        if stop_after is not None and played >= stop_after:
            raise Interrupted(f"{spec.key}: stopped after {played} games")
        index = len(rows)
        start, clock = time.perf_counter(), physics_seconds()
        row = play(state, spec.config, index, game_seed(spec.seed, index))
        walls.append(time.perf_counter() - start)
        physics.append(physics_seconds() - clock)
        rows.append({**spec.labels, "game": index, **row})
        blob = pickle.dumps({"version": CHECKPOINT_VERSION, "fingerprint": spec.fingerprint(),
                             "rows": rows, "state": state, "wall_s": walls,
                             "physics_s": physics},
                            protocol=pickle.HIGHEST_PROTOCOL)
        write_atomic(path, blob)
        played += 1
        if report:
            report(1)
    return rows, state, float(sum(walls))


def _run_pool(specs, out_dir, resume, workers, stop_after, bar, results) -> None:
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()  # games played, for the progress bar (no manager process to outlive us)
    ex = cf.ProcessPoolExecutor(workers, mp_context=ctx, initializer=_pool_init,
                                initargs=(os.getpid(), queue))
    try:
        futures = {ex.submit(_worker, s, str(out_dir), resume, stop_after): s.key
                   for s in specs}
        pending = set(futures)
        while pending:
            done, pending = cf.wait(pending, timeout=0.5)
            _drain(queue, bar)
            for f in done:
                results[futures[f]] = f.result()
        _drain(queue, bar)
    except (Terminated, KeyboardInterrupt):
        stop_workers(ex)
        raise
    finally:
        ex.shutdown(wait=True)  # a failed run lets the others finish
        queue.close()


def _drain(queue, bar) -> None:
    while True:
        try:
            bar.update(queue.get_nowait())
        except Empty:
            return


_PROGRESS = None  # in a pool worker: the queue its games are reported to


def _pool_init(parent: int, queue) -> None:
    global _PROGRESS
    _PROGRESS = queue
    exit_when_orphaned(parent)


def _worker(spec: RunSpec, out_dir: str, resume: bool, stop_after: int | None):
    return run_one(spec, out_dir, resume, stop_after, _PROGRESS.put)


@contextlib.contextmanager
def terminate_as_interrupt(message: str = "the games played so far are checkpointed: run "
                                          "again with --resume"):
    """SIGTERM (``kill``, a batch system's time limit) raises :class:`Terminated` here
    instead of ending the process on the spot, so that worker processes can be stopped
    too (:func:`stop_workers`). Only in the main thread (elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Terminated(f"terminated (SIGTERM); {message}")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


def exit_when_orphaned(parent: int, period_s: float = 1.0) -> None:
    """In a worker process: end it when its parent ``parent`` is gone (killed outright,
    SIGKILL, so that it could not stop its workers), instead of playing on unseen or
    waiting forever for work. A pool initializer; the checkpoints are written atomically,
    so a worker ended mid-game loses only that game."""
    def watch() -> None:
        while True:
            time.sleep(period_s)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="exit-when-orphaned", daemon=True).start()


def stop_workers(ex: cf.ProcessPoolExecutor, timeout_s: float = 30.0) -> None:
    """End a pool's worker processes now (SIGTERM, then SIGKILL after ``timeout_s``): a
    worker left running plays on, unseen, through its whole run and into the checkpoints
    that a resumed run is writing. Further SIGTERMs are ignored meanwhile."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # terminate_as_interrupt restores it
    procs = list((getattr(ex, "_processes", None) or {}).values())  # shutdown() drops them
    ex.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()
    deadline = time.monotonic() + timeout_s
    for proc in procs:
        proc.join(max(deadline - time.monotonic(), 0.0))
        if proc.is_alive():
            proc.kill()


def run_all(specs: Sequence[RunSpec], out_dir: str | os.PathLike, resume: bool = False,
            workers: int | None = None, progress: bool = True,
            stop_after: int | None = None) -> dict[str, tuple[list[dict], Any, float]]:
    """Run every spec (in ``workers`` processes; 1 runs them here) with one progress bar.

    Returns ``{key: (rows, final state, wall seconds)}`` in the order of ``specs``.
    """
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise ValueError("run keys must be unique")
    total = sum(s.n_games for s in specs)
    workers = max(1, min(workers or os.cpu_count() or 1, len(specs)))
    bar = tqdm(total=total, desc=Path(out_dir).name or "runs", unit="game",
               disable=not progress, file=sys.stderr)
    results: dict[str, tuple] = {}
    try:
        with terminate_as_interrupt():
            if workers == 1:
                for s in specs:
                    results[s.key] = run_one(s, out_dir, resume, stop_after, bar.update)
            else:
                _run_pool(specs, out_dir, resume, workers, stop_after, bar, results)
    finally:
        bar.close()
    return {k: results[k] for k in keys}


# ---- outputs ------------------------------------------------------------------------------
def _cell(v: Any) -> str:
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float | np.floating):
        return repr(float(v))
    return str(v)


def write_csv(path: str | os.PathLike, rows: Sequence[dict]) -> Path:
    """Rows (dicts) to CSV, atomically; columns in first-seen order, floats exact (repr)."""
    columns: list[str] = []
    for r in rows:
        columns.extend(k for k in r if k not in columns)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_cell(r.get(c, "")) for c in columns])
    return write_atomic(path, buf.getvalue())


def read_csv(path: str | os.PathLike) -> list[dict]:
    """Rows of a CSV written by :func:`write_csv`, numbers parsed."""
    def parse(v: str):
        for t in (int, float):
            try:
                return t(v)
            except ValueError:
                pass
        return v
    with open(path, newline="") as f:
        return [{k: parse(v) for k, v in r.items()} for r in csv.DictReader(f)]


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a result depends on."""
    from importlib import metadata

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for name in ("irss-mj", "mujoco", "dm-control", "numpy", "scipy", "matplotlib"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def column(rows: Sequence[dict], name: str, **where) -> np.ndarray:
    """Values of column ``name`` of the rows matching ``where`` (in row order)."""
    return np.array([r[name] for r in rows if all(r.get(k) == v for k, v in where.items())],
                    dtype=float)


def by_run(rows: Sequence[dict], name: str, seeds: Sequence[int], **where) -> np.ndarray:
    """(n_seeds, n_games) array of column ``name``, one row per seed."""
    return np.stack([column(rows, name, seed=s, **where) for s in seeds])
