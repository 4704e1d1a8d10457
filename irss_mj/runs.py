"""Checkpointed, resumable runs of many games (or trials), several runs in parallel.

A *run* is one sequence of games that share learning state: one seed of one arm of an
experiment (``learning`` seed 3, ``baseline`` seed 0, ...). The experiment describes it
with a :class:`RunSpec` whose ``setup`` builds the state (the teams, with their
Q-tables) and whose ``play`` plays game ``index`` and returns one row (a flat dict of
numbers and short strings). The runner

* seeds every game from ``(spec.seed, index)`` only (:func:`game_seed`), and resets the
  task's random state and observer before it (:func:`prepare_env`), so game ``index``
  does not depend on how the process got there;
* after every game writes ``DIR/runs/KEY.ckpt`` atomically: the rows so far, the games'
  timings and the learned part of the state, so ``resume=True`` after a kill replays
  nothing and gives, byte for byte, the rows of an uninterrupted run;
* runs the specs in a process pool (``workers``), showing one progress bar over all games.

A checkpoint is data, never code (:func:`write_checkpoint`, :func:`read_checkpoint`): a
JSON header (rows, configuration fingerprint, the state's JSON part) and raw numeric
arrays, sealed by a SHA-256 digest. The spec's ``state_arrays(state) -> (json, arrays)``
says what of the state persists (the teams' Q-tables, games played, ...); on resume
``setup`` builds the state afresh and ``restore(state, json, arrays)`` puts that back.
Reading one imports and calls nothing the file names; a damaged, foreign or old (pickle)
checkpoint is a :class:`CheckpointError` naming the file and what is wrong.

``setup``, ``play``, ``state_arrays`` and ``restore`` must be module-level functions (they
cross process boundaries by name); the environments a process needs are built once per
process and cached (:func:`environment`).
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
import platform
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from queue import Empty
from typing import Any

import numpy as np

from irss_mj.io import write_atomic

#: Version 1 was a pickle (refused: a pickle can run code when loaded); 2 is this format.
CHECKPOINT_VERSION = 2
CHECKPOINT_MAGIC = b"IRSS-MJ RUN CHECKPOINT\n"
#: Larger files are refused unread (a checkpoint of a 200-game run is a few hundred kB).
CHECKPOINT_MAX_BYTES = 1 << 30
#: The numeric dtypes an array may have (little-endian); nothing else is read.
ARRAY_DTYPES = frozenset({"|b1", "|i1", "|u1", "<i2", "<u2", "<i4", "<u4", "<i8", "<u8",
                          "<f4", "<f8"})


class CheckpointError(ValueError):
    """A checkpoint that cannot be resumed from: damaged, foreign, old or of another
    run. The message is one line that starts with the file's path."""


class CheckpointMismatch(CheckpointError):
    """A checkpoint written by a run with another configuration."""


class Interrupted(RuntimeError):
    """Raised by a run stopped on purpose (``stop_after``), as a kill would stop it."""


class Terminated(Interrupted):
    """The run was sent SIGTERM (its workers are stopped; the checkpoints hold)."""


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One sequence of games.

    key: unique name of the run inside its experiment (the checkpoint's file name).
    setup: ``"module:function"``; ``setup(config, seed) -> state``, the state before game 0.
    play: ``"module:function"``; ``play(state, config, index, seed) -> row`` (dict).
    config: the run's configuration (JSON-able); it is part of the checkpoint's identity.
    n_games: how many games.
    labels: columns prepended to every row (``{"arm": "learning", "seed": 0}``).
    state_arrays: ``"module:function"``; ``state_arrays(state) -> (json_dict, arrays)``,
      the part of the state that carries from game to game (JSON-able values and a
      ``{name: numeric ndarray}``); what a checkpoint keeps of the state.
    restore: ``"module:function"``; ``restore(state, json_dict, arrays)`` puts what
      ``state_arrays`` returned back into a state fresh from ``setup`` (in place).
    """

    key: str
    setup: str
    play: str
    config: dict
    seed: int
    n_games: int
    labels: dict = dataclasses.field(default_factory=dict)
    state_arrays: str = dataclasses.field(kw_only=True)
    restore: str = dataclasses.field(kw_only=True)

    @classmethod
    def in_module(cls, module: str, key: str, config: dict, seed: int, n_games: int,
                  labels: dict | None = None) -> RunSpec:
        """A spec whose four functions are ``module``'s ``setup``, ``play``,
        ``state_arrays`` and ``restore``."""
        return cls(key, f"{module}:setup", f"{module}:play", config, seed, n_games,
                   labels or {}, state_arrays=f"{module}:state_arrays",
                   restore=f"{module}:restore")

    def fingerprint(self) -> str:
        blob = json.dumps({"setup": self.setup, "play": self.play, "config": self.config,
                           "seed": self.seed, "labels": self.labels,
                           "state_arrays": self.state_arrays, "restore": self.restore},
                          sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def game_seed(seed: int, index: int) -> int:
    """The seed of game ``index`` of a run seeded ``seed`` (independent streams)."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0] & 0x7FFFFFFF)


#: Tags the seeds of evaluation games: a stream apart from every run's games.
EVALUATION_STREAM = 0x4556414C  # "EVAL"


def evaluation_seed(index: int) -> int:
    """The seed of evaluation game ``index`` (a frozen policy's games after learning): the
    same for every arm and every run, so that their evaluations are paired, and drawn from
    a stream of its own (entropy ``[EVALUATION_STREAM, index]`` spawned once), not from
    any run's :func:`game_seed` sequence; :func:`check_disjoint_seeds` checks a study's."""
    seq = np.random.SeedSequence([EVALUATION_STREAM, int(index)], spawn_key=(1,))
    return int(seq.generate_state(1)[0] & 0x7FFFFFFF)


def check_disjoint_seeds(learning: Sequence[tuple[int, int]], n_evaluation: int) -> list[int]:
    """The first ``n_evaluation`` evaluation seeds, after checking that none is the seed of
    a learning game ``(run seed, game index)`` in ``learning`` (ValueError naming both)."""
    seeds = [evaluation_seed(j) for j in range(n_evaluation)]
    played = {game_seed(s, i): (s, i) for s, i in learning}
    for j, seed in enumerate(seeds):
        if seed in played:
            s, i = played[seed]
            raise ValueError(f"evaluation game {j} would replay game {i} of the run seeded "
                             f"{s} (seed {seed}); choose another --seed")
    return seeds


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


# ---- checkpoints -------------------------------------------------------------------------
def checkpoint_path(out_dir: str | os.PathLike, key: str) -> Path:
    return Path(out_dir) / "runs" / f"{key}.ckpt"


@dataclasses.dataclass
class Checkpoint:
    """What a checkpoint holds: the rows of the games played, each game's wall and
    physics seconds, and the state's persistent part as ``state_arrays`` returned it."""

    key: str
    fingerprint: str
    rows: list[dict]
    wall_s: list[float]
    physics_s: list[float]
    state_json: dict
    state_arrays: dict[str, np.ndarray]


_FORMAT_LINE = b"format %d length %016d header %016d\n"
_LENGTHS = re.compile(rb"format (\d+) length (\d{16}) header (\d{16})\n")
_DIGEST_BYTES = 65  # SHA-256 in hex and a newline, at the end of the file


def encode_checkpoint(ck: Checkpoint) -> bytes:
    """The bytes of a checkpoint file (format :data:`CHECKPOINT_VERSION`).

    Layout: the line :data:`CHECKPOINT_MAGIC`; ``format 2 length L header H`` (L the file's
    length, H the header's, 16 digits each); the header, JSON (key, fingerprint, rows,
    the state's JSON part and a table of the arrays: name, dtype, shape, offset, bytes);
    a newline; the arrays' raw little-endian bytes one after another; the SHA-256 of all
    that in hex and a newline. ``head -c 2000 FILE`` shows the header.
    """
    arrays = {"wall_s": np.asarray(ck.wall_s, dtype="<f8"),
              "physics_s": np.asarray(ck.physics_s, dtype="<f8")}
    for name, a in ck.state_arrays.items():
        arrays[f"state.{name}"] = np.asarray(a)
    table, chunks, offset = [], [], 0
    for name, a in arrays.items():
        dtype = a.dtype.newbyteorder("<") if a.dtype.byteorder == ">" else a.dtype
        if dtype.str not in ARRAY_DTYPES:
            raise TypeError(f"checkpoint array {name!r} has dtype {a.dtype}; numbers only")
        data = np.ascontiguousarray(a, dtype=dtype).tobytes()
        table.append({"name": name, "dtype": dtype.str, "shape": list(a.shape),
                      "offset": offset, "bytes": len(data)})
        chunks.append(data)
        offset += len(data)
    header = json.dumps({"key": ck.key, "fingerprint": ck.fingerprint, "games": len(ck.rows),
                         "rows": ck.rows, "state": ck.state_json, "arrays": table},
                        default=_json_scalar).encode()
    fixed = len(CHECKPOINT_MAGIC) + len(_FORMAT_LINE % (CHECKPOINT_VERSION, 0, 0))
    length = fixed + len(header) + 1 + offset + _DIGEST_BYTES
    body = b"".join([CHECKPOINT_MAGIC, _FORMAT_LINE % (CHECKPOINT_VERSION, length, len(header)),
                     header, b"\n", *chunks])
    return body + hashlib.sha256(body).hexdigest().encode() + b"\n"


def _json_scalar(v: Any):
    """numpy scalars in rows and state as the Python numbers they are."""
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer | np.floating):
        return v.item()
    raise TypeError(f"{type(v).__name__} is not a checkpoint value (JSON data or numbers)")


def decode_checkpoint(data: bytes, name: str = "checkpoint") -> Checkpoint:
    """Parse checkpoint bytes, or raise :class:`CheckpointError` ``"{name}: what is wrong"``.

    Nothing the file names is imported or called: the header is JSON, the arrays are
    numbers of the dtypes in :data:`ARRAY_DTYPES`, and the digest is checked before either
    is parsed, so a truncated or altered file is refused whole.
    """
    def bad(what: str) -> CheckpointError:
        return CheckpointError(f"{name}: {what}")

    if not data:
        raise bad("empty file (0 bytes), not a run checkpoint")
    if _is_pickle(data):
        raise bad("an old pickle checkpoint (format 1), which is not loaded (a pickle can run "
                  "code): delete it to replay that run's games, or if you wrote it yourself, "
                  "convert it by running again with --resume --trust-pickle-checkpoints")
    if not data.startswith(CHECKPOINT_MAGIC):
        raise bad("not a run checkpoint (it does not start with "
                  f"{CHECKPOINT_MAGIC.decode().strip()!r})")
    rest = data[len(CHECKPOINT_MAGIC):]
    version = re.match(rb"format (\d{1,9}) ", rest)
    if version is None:
        raise bad("damaged: no format line after the first line")
    if int(version[1]) != CHECKPOINT_VERSION:
        raise bad(f"format version {int(version[1])}; this build reads version "
                  f"{CHECKPOINT_VERSION} (written by another version of irss-mj)")
    lengths = _LENGTHS.match(rest)
    if lengths is None:
        raise bad("damaged: its format line is malformed")
    length, header_len = int(lengths[2]), int(lengths[3])
    if len(data) < length:
        raise bad(f"truncated: {len(data)} of its {length} bytes")
    if len(data) > length:
        raise bad(f"damaged: {len(data)} bytes where its format line says {length}")
    body, digest = data[:-_DIGEST_BYTES], data[-_DIGEST_BYTES:]
    if digest != hashlib.sha256(body).hexdigest().encode() + b"\n":
        raise bad("damaged: its SHA-256 digest does not match its contents")
    start = len(CHECKPOINT_MAGIC) + lengths.end()
    try:
        header = json.loads(body[start:start + header_len])
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise bad("damaged: its header is not JSON") from None
    try:
        return _checkpoint_from(header, memoryview(body)[start + header_len + 1:])
    except (KeyError, TypeError, ValueError, IndexError) as e:
        detail = " ".join(str(e).split())  # one line, whatever the file's values hold
        raise bad(f"not a valid run checkpoint ({type(e).__name__}: {detail})") from None


def _checkpoint_from(header: Any, blob: memoryview) -> Checkpoint:
    """The checkpoint a digest-checked header and array region describe (KeyError,
    TypeError or ValueError on anything out of shape)."""
    if not isinstance(header, dict):
        raise TypeError("the header is not a mapping")
    arrays, end = {}, 0
    for entry in header["arrays"]:
        name, dtype, shape = str(entry["name"]), entry["dtype"], entry["shape"]
        offset, size = entry["offset"], entry["bytes"]
        if dtype not in ARRAY_DTYPES:
            raise ValueError(f"array {name!r} has dtype {dtype!r}")
        if not (isinstance(shape, list) and all(type(n) is int and n >= 0 for n in shape)):
            raise ValueError(f"array {name!r} has shape {shape!r}")
        if offset != end or size != math.prod(shape) * np.dtype(dtype).itemsize:
            raise ValueError(f"array {name!r} does not fit its table entry")
        end = offset + size
        if end > len(blob):
            raise ValueError(f"array {name!r} runs past the end of the data")
        arrays[name] = np.frombuffer(blob, dtype=dtype, count=math.prod(shape),
                                     offset=offset).reshape(shape).copy()
    if end != len(blob):
        raise ValueError("bytes after the last array")
    rows, games = header["rows"], header["games"]
    if not (isinstance(rows, list) and all(isinstance(r, dict) for r in rows)):
        raise TypeError("its rows are not a list of mappings")
    if not all(isinstance(v, int | float | str | None) for r in rows for v in r.values()):
        raise TypeError("a row holds a value that is not a number or a string")
    if any(r.get("game") != i for i, r in enumerate(rows)):
        raise ValueError("its rows are not games 0, 1, 2, ... in order")
    wall, physics = arrays.pop("wall_s"), arrays.pop("physics_s")
    if not (wall.ndim == physics.ndim == 1 and games == len(rows) == len(wall)
            == len(physics)):
        raise ValueError(f"{len(rows)} rows and {len(wall)} timings for {games!r} games")
    state, key, fingerprint = header["state"], header["key"], header["fingerprint"]
    if not isinstance(state, dict):
        raise TypeError("the state's JSON part is not a mapping")
    if not (isinstance(key, str) and isinstance(fingerprint, str)):
        raise TypeError("its key and fingerprint are not strings")
    if not all(k.startswith("state.") for k in arrays):
        raise ValueError("arrays other than the timings and the state's")
    return Checkpoint(key, fingerprint, rows,
                      wall.tolist(), physics.tolist(), state,
                      {k[len("state."):]: a for k, a in arrays.items()})


def _is_pickle(data: bytes) -> bool:
    """Whether ``data`` starts as a pickle of protocol 2 to 5 does (format 1 used 5)."""
    return data[:1] == b"\x80" and data[1:2] in (b"\x02", b"\x03", b"\x04", b"\x05")


def _fingerprint_v1(spec: RunSpec) -> str:
    """The configuration fingerprint format 1 recorded (before ``state_arrays``/``restore``
    were part of a spec)."""
    blob = json.dumps({"setup": spec.setup, "play": spec.play, "config": spec.config,
                       "seed": spec.seed, "labels": spec.labels}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def convert_pickle_checkpoint(path: str | os.PathLike, spec: RunSpec) -> Checkpoint:
    """Rewrite the format-1 checkpoint (a pickle) at ``path`` of run ``spec`` as format 2.

    Unpickling runs whatever code the file holds: this is only for files the user says
    they trust (the experiments' ``--trust-pickle-checkpoints``); :func:`read_checkpoint`
    never does it. Games timed before format 1 recorded wall times count 0 s, as they did.
    """
    import pickle

    path = Path(path)
    data = path.read_bytes()
    if not _is_pickle(data):
        raise CheckpointError(f"{path}: not a format-1 (pickle) checkpoint")
    try:
        old = pickle.loads(data)  # trusted by the caller
    except Exception as e:  # noqa: BLE001 - whatever a broken pickle raises
        raise CheckpointError(f"{path}: a pickle that does not load ({type(e).__name__})"
                              ) from None
    if not (isinstance(old, dict) and old.get("version") == 1 and "rows" in old):
        raise CheckpointError(f"{path}: a pickle, but not a format-1 run checkpoint")
    if old.get("fingerprint") != _fingerprint_v1(spec):
        raise CheckpointMismatch(f"{path}: written by a run with another configuration; "
                                 "use another --out or drop --resume")
    rows = list(old["rows"])
    walls = [float(w) for w in old.get("wall_s", [])]
    physics = [float(p) for p in old.get("physics_s", [])]
    walls = [0.0] * (len(rows) - len(walls)) + walls
    physics = [math.nan] * (len(rows) - len(physics)) + physics
    state_json, arrays = _resolve(spec.state_arrays)(old["state"])
    ck = Checkpoint(spec.key, spec.fingerprint(), rows, walls, physics, state_json, arrays)
    write_checkpoint(path, ck)
    return ck


def write_checkpoint(path: str | os.PathLike, ck: Checkpoint) -> Path:
    """Write ``ck`` to ``path`` atomically (a reader or a kill never sees half a file)."""
    return write_atomic(path, encode_checkpoint(ck))


def read_checkpoint(path: str | os.PathLike, spec: RunSpec | None = None) -> Checkpoint:
    """The checkpoint at ``path``; with ``spec``, also check that it is that run's (its
    configuration fingerprint, no more games than ``spec.n_games``).

    Raises :class:`CheckpointError` (one line naming the file) when it cannot be read or
    is not a whole checkpoint of this format, :class:`CheckpointMismatch` when it is
    another run's. Nothing the file names is imported or called (see
    :func:`decode_checkpoint`).
    """
    path = Path(path)
    try:
        if path.is_dir():
            raise CheckpointError(f"{path}: a directory, not a run checkpoint")
        size = path.stat().st_size
        if size > CHECKPOINT_MAX_BYTES:
            raise CheckpointError(f"{path}: {size} bytes, too large to be a run checkpoint")
        data = path.read_bytes()
    except OSError as e:
        raise CheckpointError(f"{path}: cannot be read ({e.strerror})") from None
    ck = decode_checkpoint(data, str(path))
    if spec is not None:
        check_checkpoint(ck, spec, path)
    return ck


def check_checkpoint(ck: Checkpoint, spec: RunSpec, path: str | os.PathLike) -> None:
    """Raise :class:`CheckpointMismatch` unless ``ck`` is a checkpoint of ``spec``'s run."""
    if ck.fingerprint != spec.fingerprint() or ck.key != spec.key:
        raise CheckpointMismatch(f"{path}: written by a run with another configuration; "
                                 "use another --out or drop --resume")
    if len(ck.rows) > spec.n_games:
        raise CheckpointMismatch(f"{path}: holds {len(ck.rows)} games, more than the "
                                 f"{spec.n_games} asked for")


def check_checkpoints(specs: Sequence[RunSpec], out_dir: str | os.PathLike,
                      resume: bool, trust_pickles: bool = False) -> None:
    """Before any game: every checkpoint a resumed run would read is whole and its run's,
    and nothing but a file stands where a checkpoint will be written. With
    ``trust_pickles``, format-1 checkpoints are converted first
    (:func:`convert_pickle_checkpoint`), each with a line on stderr."""
    for spec in specs:
        path = checkpoint_path(out_dir, spec.key)
        if resume and trust_pickles and path.is_file() and _is_pickle(path.read_bytes()[:2]):
            convert_pickle_checkpoint(path, spec)
            print(f"{path}: converted from format 1 (a pickle, loaded because "
                  "--trust-pickle-checkpoints says it is trusted) to format 2", file=sys.stderr)
        if resume and (path.exists() or path.is_symlink()):
            read_checkpoint(path, spec)
        elif path.exists() and not path.is_file():
            raise CheckpointError(f"{path}: not a regular file, so no checkpoint can be "
                                  "written there")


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
        ck = read_checkpoint(path)
        for w, p in zip(ck.wall_s, ck.physics_s, strict=True):
            if math.isfinite(p):
                wall, phys, games = wall + w, phys + p, games + 1
    return {"games_with_physics_time": games, "wall_seconds": wall,
            "physics_seconds": phys, "wall_over_physics": wall / phys if phys else None}


# ---- one run ------------------------------------------------------------------------------
def _restored(spec: RunSpec, path: Path) -> tuple[Checkpoint, Any]:
    """The checkpoint at ``path`` and the state it continues: ``setup`` afresh, then the
    checkpoint's persistent part put back by ``spec.restore``."""
    ck = read_checkpoint(path, spec)
    state = _resolve(spec.setup)(spec.config, spec.seed)
    try:
        _resolve(spec.restore)(state, ck.state_json, ck.state_arrays)
    except CheckpointError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, MemoryError) as e:
        first = (str(e).splitlines() or [""])[0]
        raise CheckpointError(f"{path}: its state does not fit this run "
                              f"({type(e).__name__}: {first})") from None
    return ck, state


def run_one(spec: RunSpec, out_dir: str | os.PathLike, resume: bool = False,
            stop_after: int | None = None, report: Callable[[int], None] | None = None
            ) -> tuple[list[dict], Any, float]:
    """Play ``spec`` to its end (or ``stop_after`` games in this call); return the rows,
    the final state and the wall time of all its games, earlier calls included (seconds;
    kept in the checkpoint beside the rows, never in them)."""
    path = checkpoint_path(out_dir, spec.key)
    play, state_arrays = _resolve(spec.play), _resolve(spec.state_arrays)
    if resume and (path.exists() or path.is_symlink()):
        ck, state = _restored(spec, path)
        rows, walls, physics = ck.rows, ck.wall_s, ck.physics_s
        if report:
            report(len(rows))
    else:
        rows, state, walls, physics = [], _resolve(spec.setup)(spec.config, spec.seed), [], []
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
        state_json, arrays = state_arrays(state)
        write_checkpoint(path, Checkpoint(spec.key, spec.fingerprint(), rows, walls, physics,
                                          state_json, arrays))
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
            stop_after: int | None = None, trust_pickles: bool = False
            ) -> dict[str, tuple[list[dict], Any, float]]:
    """Run every spec (in ``workers`` processes; 1 runs them here) with one progress bar.

    Returns ``{key: (rows, final state, wall seconds)}`` in the order of ``specs``.
    ``trust_pickles`` converts format-1 checkpoints before resuming (see
    :func:`check_checkpoints`); without it they are refused.
    """
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise ValueError("run keys must be unique")
    from tqdm import tqdm  # here: a pool worker needs no progress bar

    check_checkpoints(specs, out_dir, resume, trust_pickles)  # a bad one: before any game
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
    if isinstance(v, bool | np.bool_):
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
