"""Sweeps: grid expansion, gathering, failure isolation, resume, both backends."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from irss_mj.sweep import SweepConfig, SweepConfigError, gather, run_sweep

ROOT = Path(__file__).resolve().parents[1]

BASE = {"experiment": "match", "grid": {"ally": ["scripted", "no_such_team"]}, "seeds": 2,
        "games": 2, "settings": {"game_seconds": 1.0, "sensing": "ideal",
                                 "opponent": "opponent_balanced"}}


def test_grid_times_seeds_with_stable_ids():
    cfg = SweepConfig.from_mapping({**BASE, "grid": {"a": [1, 2], "b": ["x", "y", "z"]}})
    runs = cfg.runs()
    assert len(runs) == 2 * 3 * 2
    assert len({r["id"] for r in runs}) == len(runs)
    assert [r["id"] for r in runs] == [r["id"] for r in cfg.runs()]


@pytest.mark.parametrize("bad,needle", [
    ([1, 2], "mapping"), ({**BASE, "experiment": ""}, "experiment"),
    ({**BASE, "seeds": 0}, "seeds"), ({**BASE, "seeds": [-1]}, "seeds"),
    ({**BASE, "games": 1.5}, "games"), ({**BASE, "grid": {"ally": []}}, "grid"),
    ({**BASE, "colour": "red"}, "unknown sweep config keys"),
    ({**BASE, "settings": {"ally": "x"}}, "both fixed and swept"),
])
def test_malformed_configs(bad, needle):
    with pytest.raises(SweepConfigError, match=needle):
        SweepConfig.from_mapping(bad)


def test_malformed_file(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("experiment: [unclosed\n")
    with pytest.raises(SweepConfigError, match="malformed sweep config"):
        SweepConfig.load(path)
    with pytest.raises(SweepConfigError, match="cannot read"):
        SweepConfig.load(tmp_path / "missing.json")


def test_local_sweep_gathers_isolates_failures_and_resumes(tmp_path):
    cfg = SweepConfig.from_mapping(BASE)
    first = run_sweep(cfg, tmp_path, workers=2, progress=False)
    assert first.done == 2 and len(first.failures) == 2  # the bad team fails alone
    assert len(first.rows) == 2 * 2  # 2 seeds x 2 games of the good point
    assert {r["ally"] for r in first.rows} == {"scripted"}
    assert "unknown team 'no_such_team'" in first.failures[0]["error"]
    csv_before = (tmp_path / "results.csv").read_bytes()
    again = run_sweep(cfg, tmp_path, workers=1, progress=False)
    assert again.skipped == 2 and again.done == 2
    assert (tmp_path / "results.csv").read_bytes() == csv_before
    assert json.loads((tmp_path / "failures.json").read_text())[0]["point"] == {
        "ally": "no_such_team"}
    assert gather(cfg, tmp_path).rows == again.rows


def test_same_seed_same_rows(tmp_path):
    cfg = SweepConfig.from_mapping({**BASE, "grid": {"ally": ["scripted"]}, "seeds": 1})
    a = run_sweep(cfg, tmp_path / "a", workers=1, progress=False).rows
    b = run_sweep(cfg, tmp_path / "b", workers=1, progress=False).rows
    strip = [{k: v for k, v in r.items() if k != "wall_seconds"} for r in a]
    assert strip == [{k: v for k, v in r.items() if k != "wall_seconds"} for r in b]


@pytest.fixture(scope="session")
def local_ray():
    """One local Ray instance for the session (its start-up takes seconds): 2 CPUs, no
    dashboard. The sweep uses it rather than starting its own. ``address="local"``: a new
    instance even when a cluster started with ``ray start`` runs on this machine."""
    ray = pytest.importorskip("ray")  # in the dev extra: `make test` installs it
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join(
                 [str(ROOT), os.environ.get("PYTHONPATH", "")])}})
    yield ray
    ray.shutdown()


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_seconds"} for r in rows]


def test_ray_backend_on_a_local_ray(tmp_path, local_ray):
    cfg = SweepConfig.from_mapping({**BASE, "grid": {"ally": ["scripted", "learning"]},
                                    "seeds": 2, "games": 2})
    local = run_sweep(cfg, tmp_path / "local", workers=1, progress=False)
    ray = run_sweep(cfg, tmp_path / "ray", backend="ray", progress=False)
    assert local_ray.is_initialized()  # the sweep used the session's instance, left it up
    assert ray.done == 4 and not ray.failures and len(ray.rows) == 8
    assert _strip(ray.rows) == _strip(local.rows)
    assert (tmp_path / "ray" / "results.csv").read_bytes() != b""


def _damaged_case1_sweep(out: Path) -> tuple[SweepConfig, Path]:
    """A one-run case1 sweep whose run folder holds a truncated checkpoint."""
    from irss_mj import runs

    cfg = SweepConfig.from_mapping({"experiment": "case1", "grid": {}, "seeds": [0],
                                    "games": 1, "settings": {"quick": True}})
    (run,) = cfg.runs()
    path = runs.checkpoint_path(out / "runs" / run["id"], "seed0")
    path.parent.mkdir(parents=True)
    blob = runs.encode_checkpoint(runs.Checkpoint("seed0", "f", [], [], [], {}, {}))
    path.write_bytes(blob[:100])
    return cfg, path


def test_a_damaged_checkpoint_fails_its_run_with_its_line_and_exit_2(tmp_path):
    cfg, path = _damaged_case1_sweep(tmp_path / "out")
    config = tmp_path / "sweep.json"
    config.write_text(json.dumps(dataclasses.asdict(cfg)))
    p = subprocess.run([sys.executable, "-m", "experiments", "sweep", str(config), "--out",
                        str(tmp_path / "out"), "--workers", "1", "--no-progress"], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2, p.stderr
    assert f"exited 2: error: {path}: truncated: 100 of its" in p.stderr
    assert path.read_bytes()[:22] == b"IRSS-MJ RUN CHECKPOINT"  # left as it was


def test_a_damaged_checkpoint_on_ray_is_the_same_failure(tmp_path, local_ray):
    cfg, path = _damaged_case1_sweep(tmp_path)
    result = run_sweep(cfg, tmp_path, backend="ray", progress=False)
    (failure,) = result.failures
    assert failure["bad_input"] and f"{path}: truncated: 100 of its" in failure["error"]


def test_a_damaged_run_record_is_one_line(tmp_path):
    cfg = SweepConfig.from_mapping({**BASE, "grid": {"ally": ["scripted"]}, "seeds": 1})
    (run,) = cfg.runs()
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / f"{run['id']}.json").write_text('{"rows": [1, 2]')
    with pytest.raises(SweepConfigError, match=f"{run['id']}.json: not a sweep run record"):
        gather(cfg, tmp_path)


def test_unknown_backend(tmp_path):
    with pytest.raises(SweepConfigError, match="unknown backend"):
        run_sweep(SweepConfig.from_mapping(BASE), tmp_path, backend="slurm", progress=False)


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads /proc")
def test_sigterm_ends_a_local_sweep_and_its_workers(tmp_path):
    from test_experiments import _alive, _children

    cfg = {**BASE, "grid": {"ally": ["scripted"]}, "games": 1,
           "settings": {**BASE["settings"], "game_seconds": 3600.0}}
    path = tmp_path / "long.json"
    path.write_text(json.dumps(cfg))
    proc = subprocess.Popen([sys.executable, "-m", "experiments", "sweep", str(path),
                             "--out", str(tmp_path / "out"), "--workers", "2", "--no-progress"],
                            cwd=Path(__file__).resolve().parents[1], stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.monotonic() + 60
        workers: list[int] = []
        while time.monotonic() < deadline and len(workers) < 2:
            time.sleep(0.5)
            workers = [c for c in _children(proc.pid) if _alive(c)]
        assert len(workers) == 2
        time.sleep(3.0)  # both are playing their hour-long game
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 3, err
    assert "SIGTERM" in err and "sweep again" in err
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers)
