"""Parameter sweeps: a grid of settings x seeds, run on a local process pool or on Ray.

A sweep config (YAML or JSON)::

    experiment: match            # games of teams by name (see below), or an experiment
                                 # name from `python -m experiments --help`
    grid:                        # every combination of these is one grid point
      ally: [learning, baseline]
      sensing: [ideal, physical]
    seeds: [0, 1, 2]             # or a count: 3 (seeds 0, 1, 2)
    games: 4                     # games (or trials) per run
    settings:                    # fixed for every run
      opponent: opponent_balanced
      game_seconds: 60

For ``experiment: match`` each run plays ``games`` games of ``ally`` against ``opponent``
(team names of :func:`irss_mj.agents.make_team`) with a learning team's state kept from game
to game; the other settings go to :func:`irss_mj.tasks.load` (``task``, ``game_seconds``,
``sensing``, ``n_ally``, ...). For an experiment name each run is
``python -m experiments NAME --out RUN_DIR --seed S --seeds 1 --games G --resume`` plus
``--KEY VALUE`` for every setting, and its rows come from the run's ``results.csv``. The
run's checkpoints are those of the same experiment run with ``--seeds K`` (seeds 0 to K-1
in one folder): copied into one folder, ``python -m experiments NAME --out DIR --seeds K
--resume`` writes the experiment's summary over all the seeds without replaying a game.

Each finished run is written to ``OUT/runs/<id>.json`` atomically; a sweep started again
skips them (resume). A failed run is recorded in ``OUT/failures.json`` with its error and
the others go on. Every row of every run is gathered into ``OUT/results.csv``.

Ray runs its workers at nice 15 (its ``worker_niceness``), so on a shared machine a Ray
sweep yields to everything else; to give its runs the priority of the command that starts
the cluster, start it with ``RAY_worker_niceness=0 ray start --head``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import os
import signal
import subprocess
import sys
import time
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from irss_mj import runs
from irss_mj.io import write_atomic, write_json

BACKENDS = ("local", "ray")


class SweepConfigError(ValueError):
    """A malformed sweep config (one line names the problem)."""


class RunInputError(RuntimeError):
    """A run refused its input (exit status 2: a damaged or foreign checkpoint, a bad
    option); its one-line message is the run's."""


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    experiment: str
    grid: dict[str, list]
    seeds: list[int]
    games: int
    settings: dict[str, Any]

    @classmethod
    def from_mapping(cls, raw: Any) -> SweepConfig:
        if not isinstance(raw, dict):
            raise SweepConfigError("a sweep config must be a mapping with 'experiment' and 'grid'")
        known = {"experiment", "grid", "seeds", "games", "settings"}
        unknown = sorted((k for k in raw if k not in known), key=repr)  # keys of any type
        if unknown:
            raise SweepConfigError(f"unknown sweep config keys: {', '.join(map(repr, unknown))}")
        experiment = raw.get("experiment")
        if not isinstance(experiment, str) or not experiment:
            raise SweepConfigError("'experiment' must be a name such as 'match' or 'sim-human'")
        grid = raw.get("grid", {}) or {}
        if not isinstance(grid, dict) or not all(isinstance(k, str) for k in grid):
            raise SweepConfigError("'grid' must map setting names to lists of values")
        grid = {k: (v if isinstance(v, list) else [v]) for k, v in grid.items()}
        if any(len(v) == 0 for v in grid.values()):
            raise SweepConfigError("every 'grid' entry needs at least one value")
        seeds = raw.get("seeds", 1)
        if isinstance(seeds, bool) or not isinstance(seeds, int | list):
            raise SweepConfigError("'seeds' must be a count or a list of integers")
        if isinstance(seeds, int):
            if seeds < 1:
                raise SweepConfigError("'seeds' must be at least 1")
            seeds = list(range(seeds))
        if not seeds or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                for s in seeds):
            raise SweepConfigError("'seeds' must be a non-empty list of integers >= 0")
        games = raw.get("games", 1)
        if isinstance(games, bool) or not isinstance(games, int) or games < 1:
            raise SweepConfigError("'games' must be an integer >= 1")
        settings = raw.get("settings", {}) or {}
        if not isinstance(settings, dict):
            raise SweepConfigError("'settings' must be a mapping")
        clash = sorted(set(settings) & set(grid), key=repr)
        if clash:
            raise SweepConfigError(f"settings both fixed and swept: {', '.join(map(repr, clash))}")
        return cls(experiment, grid, list(seeds), games, dict(settings))

    @classmethod
    def load(cls, path: str | os.PathLike) -> SweepConfig:
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as e:
            raise SweepConfigError(f"cannot read sweep config {path}: {e.strerror}") from None
        try:
            if path.suffix in (".yaml", ".yml"):
                import yaml

                raw = yaml.safe_load(text)
            else:
                raw = json.loads(text)
        except Exception as e:  # noqa: BLE001 - any parser error is a malformed config
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise SweepConfigError(f"malformed sweep config {path}: {first}") from None
        return cls.from_mapping(raw)

    def runs(self) -> list[dict]:
        """Every (grid point, seed) as ``{"id", "point", "seed"}``, in a stable order."""
        keys = sorted(self.grid)
        out = []
        for values in itertools.product(*(self.grid[k] for k in keys)):
            point = dict(zip(keys, values, strict=True))
            tag = json.dumps(point, sort_keys=True)
            digest = hashlib.sha1(tag.encode()).hexdigest()[:8]
            for seed in self.seeds:
                out.append({"id": f"p{digest}_s{seed}", "point": point, "seed": seed})
        return out


# ---- one run -------------------------------------------------------------------------------
def run_match_games(point: dict, settings: dict, seed: int, games: int) -> list[dict]:
    """``games`` games of ``ally`` vs ``opponent``; a row per game."""
    from irss_mj import tasks
    from irss_mj.agents import DriveLimits, make_team
    from irss_mj.match import play_match

    cfg = {**settings, **point}
    ally_name = cfg.pop("ally", "scripted")
    opponent_name = cfg.pop("opponent", "scripted")
    task = cfg.pop("task", "match")
    rows = []
    ally = opponent = None
    for game in range(games):
        env = tasks.load(task, random=seed * 100_003 + game, **cfg)
        if ally is None:  # one team object for all games: learning carries over
            limits = DriveLimits.from_geometry(env.physics.robot_geometry)
            ally, opponent = make_team(ally_name, limits), make_team(opponent_name, limits)
        r = play_match(env, ally, opponent, seed=seed * 1000 + game)
        rows.append({"game": game, "ally_goals": r.score["ally"],
                     "opponent_goals": r.score["opponent"],
                     "ball_time_ally_half_s": r.stats["ball_time"]["ally_half"],
                     "ball_time_opponent_half_s": r.stats["ball_time"]["opponent_half"],
                     "sim_seconds": r.sim_seconds, "wall_seconds": r.wall_seconds})
    return rows


def run_experiment_cli(name: str, point: dict, settings: dict, seed: int, games: int,
                       out_dir: Path) -> list[dict]:
    """One run of ``python -m experiments NAME`` in its own folder; its results.csv rows."""
    from irss_mj.runs import read_csv

    cmd = [sys.executable, "-m", "experiments", name, "--out", str(out_dir), "--seed",
           str(seed), "--seeds", "1", "--games", str(games), "--no-progress", "--resume"]
    for key, value in {**settings, **point}.items():
        flag = "--" + key.replace("_", "-")
        if value is True:
            cmd.append(flag)
        elif value is not False:
            cmd += [flag, str(value)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _, err = proc.communicate()
    except BaseException:  # stopped: the experiment stops its own workers, keeps its games
        proc.terminate()
        try:
            proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
        raise
    if proc.returncode != 0:
        last = (err.strip().splitlines() or ["(no message)"])[-1]
        error = RunInputError if proc.returncode == 2 else RuntimeError
        raise error(f"experiment {name} exited {proc.returncode}: {last}")
    return read_csv(out_dir / "results.csv")


def execute(run: dict, config_json: str, out: str) -> dict:
    """Run one (point, seed) and return ``{"id", "rows" | "error", "wall_seconds"}``.

    Module-level (picklable) so process pools and Ray workers can call it.
    """
    config = SweepConfig.from_mapping(json.loads(config_json))
    start = time.perf_counter()
    try:
        if config.experiment == "match":
            rows = run_match_games(run["point"], config.settings, run["seed"], config.games)
        else:
            rows = run_experiment_cli(config.experiment, run["point"], config.settings,
                                      run["seed"], config.games, Path(out) / "runs" / run["id"])
        result = {"id": run["id"], "rows": rows}
    except Exception as e:  # noqa: BLE001 - one failed run must not sink the sweep
        result = {"id": run["id"], "error": f"{type(e).__name__}: {e}",
                  "bad_input": isinstance(e, RunInputError),
                  "traceback": traceback.format_exc(limit=5)}
    result["wall_seconds"] = time.perf_counter() - start
    return result


# ---- the sweep -----------------------------------------------------------------------------
@dataclasses.dataclass
class SweepResult:
    rows: list[dict]
    failures: list[dict]
    done: int
    skipped: int
    wall_seconds: float
    run_wall_seconds: dict[str, float]


def _map_local(fn: Callable, jobs: list, workers: int, inline: bool) -> Iterable[dict]:
    if inline:
        for job in jobs:
            yield fn(*job)
        return
    with runs.terminate_as_interrupt("finished runs are kept: run the sweep again to go on"):
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_exit_on_sigterm,
                                   initargs=(os.getpid(),))
        try:
            futures = [pool.submit(fn, *job) for job in jobs]
            for f in as_completed(futures):
                yield f.result()
        except (runs.Terminated, KeyboardInterrupt, GeneratorExit):
            runs.stop_workers(pool)  # nothing is left playing on unseen
            raise
        finally:
            pool.shutdown(wait=True)


def _exit_on_sigterm(parent: int) -> None:
    """A sweep worker ends on SIGTERM by SystemExit, which no run's error handling takes
    for a failed run, and which stops the experiment it is running (see
    :func:`run_experiment_cli`); it ends by itself when its parent ``parent`` is killed."""
    signal.signal(signal.SIGTERM, _raise_exit)
    runs.exit_when_orphaned(parent)


def _raise_exit(signum, frame):
    raise SystemExit(128 + signum)


def _map_ray(fn: Callable, jobs: list, address: str | None) -> Iterable[dict]:
    try:
        import ray
    except ImportError:
        raise SweepConfigError("the ray backend needs the optional extra: "
                               "pip install 'irss-mj[ray]'") from None
    address = address or os.environ.get("RAY_ADDRESS")
    started_here = not ray.is_initialized()
    if started_here:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False,
                 include_dashboard=False)
    try:
        remote = ray.remote(fn)
        pending = [remote.remote(*job) for job in jobs]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])
    finally:
        if started_here:
            ray.shutdown()


def run_sweep(config: SweepConfig, out: str | os.PathLike, backend: str = "local",
              workers: int | None = None, address: str | None = None,
              progress: bool = True, inline: bool | None = None) -> SweepResult:
    """Run every (grid point, seed) not already done in ``out``; gather all rows.

    ``inline`` runs the local backend in this process (default: when ``workers`` is 1).
    """
    from tqdm import tqdm

    if backend not in BACKENDS:
        raise SweepConfigError(f"unknown backend {backend!r}; choose {' or '.join(BACKENDS)}")
    out = Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    write_json(out / "sweep_config.json", dataclasses.asdict(config))
    runs = config.runs()
    todo = [r for r in runs if not (out / "runs" / f"{r['id']}.json").exists()]
    config_json = json.dumps(dataclasses.asdict(config))
    jobs = [(r, config_json, str(out)) for r in todo]
    workers = workers or min(len(jobs), os.cpu_count() or 1) or 1
    start = time.perf_counter()
    results = (_map_ray(execute, jobs, address) if backend == "ray"
               else _map_local(execute, jobs, workers,
                               workers <= 1 if inline is None else inline))
    by_id = {r["id"]: r for r in runs}
    for result in tqdm(results, total=len(jobs), desc="sweep", disable=not progress):
        run = by_id[result["id"]]
        record = {**run, **result}
        if "error" in result:
            failures_path = out / "failures.json"
            failures = _read_failures(failures_path)
            failures = [f for f in failures if f["id"] != run["id"]] + [record]
            write_json(failures_path, failures)
        else:
            write_json(out / "runs" / f"{run['id']}.json", record)
    return gather(config, out, skipped=len(runs) - len(todo),
                  wall_seconds=time.perf_counter() - start)


def gather(config: SweepConfig, out: Path, skipped: int = 0,
           wall_seconds: float = 0.0) -> SweepResult:
    """Every finished run's rows in one table ``OUT/results.csv`` (grid values as columns)."""
    from irss_mj.runs import write_csv

    rows, walls = [], {}
    done_ids = set()
    for run in config.runs():
        path = out / "runs" / f"{run['id']}.json"
        if not path.exists():
            continue
        record = _read_record(path)
        done_ids.add(run["id"])
        walls[run["id"]] = record.get("wall_seconds", 0.0)
        for row in record["rows"]:
            rows.append({"run": run["id"], **run["point"], "seed": run["seed"], **row})
    failures_path = out / "failures.json"
    failures = _read_failures(failures_path)
    failures = [f for f in failures if f["id"] not in done_ids]
    if failures_path.exists():  # runs that have since succeeded leave the list
        write_json(failures_path, failures)
    if rows:
        write_csv(out / "results.csv", rows)
    else:
        write_atomic(out / "results.csv", "")
    return SweepResult(rows, failures, len(done_ids), skipped, wall_seconds, walls)


def _read_record(path: Path) -> dict:
    """A finished run's record (JSON data only), or :class:`SweepConfigError` naming it."""
    try:
        record = json.loads(path.read_text())
        if not (isinstance(record, dict) and isinstance(record.get("rows"), list)
                and all(isinstance(r, dict) for r in record["rows"])):
            raise ValueError("no list of rows")
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise SweepConfigError(f"{path}: not a sweep run record ({e}); delete it to run "
                               "that run again") from None
    return record


def _read_failures(path: Path) -> list[dict]:
    if not path.exists():
        return []
    try:
        failures = json.loads(path.read_text())
        if not (isinstance(failures, list)
                and all(isinstance(f, dict) and "id" in f for f in failures)):
            raise ValueError("not a list of failed runs")
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise SweepConfigError(f"{path}: not a sweep failure list ({e}); delete it") from None
    return failures
