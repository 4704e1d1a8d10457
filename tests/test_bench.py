"""irss-mj bench runs and reports consistent figures (no wall-clock thresholds)."""

import json

from irss_mj import cli


def test_bench_json_is_consistent(capsys):
    assert cli.main(["bench", "--rounds", "1", "--seconds", "0.2", "--no-render", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("raw_steps_per_s", "env_steps_per_s", "full_steps_per_s"):
        assert out[key] > 0
    assert out["env_over_raw"] == out["env_steps_per_s"] / out["raw_steps_per_s"]
    parts = out["sensing_ms_per_sim_s"] + out["tracking_ms_per_sim_s"]
    # the parts of the full match fit inside it: its cost per simulated second
    full_ms = 1e3 / (out["full_steps_per_s"] * out["timestep_s"])
    assert 0 < parts + out["controllers_ms_per_sim_s"] < full_ms
    assert out["peak_memory_mb"] > 10


def test_bench_rejects_zero_rounds(capsys):
    assert cli.main(["bench", "--rounds", "0"]) == 2
    assert "--rounds" in capsys.readouterr().err


def test_agents_benchmark_reports_each_opponent(capsys):
    import importlib.util
    from pathlib import Path

    import pytest

    path = Path(__file__).parents[1] / "benchmarks" / "agents.py"
    spec = importlib.util.spec_from_file_location("bench_agents", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    results = bench.main(["--rounds", "1", "--seconds", "0.2", "--json",
                          "--opponent", "scripted,opponent_aggressive"])
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert lines == results and [r["opponent"] for r in results] == [
        "scripted", "opponent_aggressive"]
    for r in results:  # one round: the ratio is the parts' sum over the raw physics
        assert r["ratio"] == pytest.approx((r["ally_us"] + r["opponent_us"]) / r["raw_us"])
        assert r["qtable_bytes"] > 0 and r["ticks_per_round"] == 12
    with pytest.raises(SystemExit):
        bench.main(["--opponent", "nobody"])
    assert "unknown team 'nobody'" in capsys.readouterr().err
