"""Long runs survive SIGKILL at random points: resume gives the uninterrupted results byte
for byte, and no checkpoint is ever left corrupt."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["case2", "--quick", "--games", "18", "--no-progress"]
#: The fast test's run: the same study, fewer games.
SHORT_ARGS = ["case2", "--quick", "--games", "6", "--no-progress"]


#: A linear learner's run with frozen evaluation games after its learning games.
LINEAR_ARGS = ["sim-human", "--quick", "--arms", "linear", "--games", "5", "--evaluate-games",
               "2", "--workers", "1", "--no-progress"]


def run(out: Path, *extra: str, kill_after: float | None = None, args=ARGS,
        kill_at_checkpoint: bool = False) -> int | None:
    """Run the study; kill it after ``kill_after`` seconds, or as soon as it has written
    a checkpoint (``kill_at_checkpoint``), or let it finish."""
    cmd = [sys.executable, "-m", "experiments", *args, "--out", str(out), *extra]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    if kill_after is None and not kill_at_checkpoint:
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err.decode()
        return proc.returncode
    if kill_at_checkpoint:
        while proc.poll() is None and not any((out / "runs").glob("*.ckpt")):
            time.sleep(0.02)
    else:
        time.sleep(kill_after)
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    return proc.returncode


def checkpoints_are_whole(out: Path) -> None:
    from irss_mj.runs import read_checkpoint

    for path in (out / "runs").glob("*.ckpt"):
        read_checkpoint(path)  # a torn write would fail its length and digest checks


def comparable(summary: dict) -> dict:
    summary = dict(summary)
    summary.pop("timing", None)
    summary.pop("versions", None)
    return summary


def kill_and_resume(tmp_path: Path, args, kill_s: tuple[float, float]) -> None:
    """One uninterrupted run, and one killed (SIGKILL) at random points and resumed until
    it ends: the same results.csv byte for byte, the same summary."""
    whole = tmp_path / "whole"
    run(whole, args=args)
    killed = tmp_path / "killed"
    rng = np.random.default_rng(7)
    kills = 0
    for _ in range(4):
        rc = run(killed, "--resume", kill_after=float(rng.uniform(*kill_s)), args=args)
        if rc == -signal.SIGKILL:
            kills += 1
            if (killed / "runs").exists():
                checkpoints_are_whole(killed)
    run(killed, "--resume", args=args)
    assert kills >= 1, "the run finished before any kill: make it longer"
    assert_same_results(whole, killed)


def assert_same_results(whole: Path, killed: Path) -> None:
    assert (whole / "results.csv").read_bytes() == (killed / "results.csv").read_bytes()
    a = json.loads((whole / "summary.json").read_text())
    b = json.loads((killed / "summary.json").read_text())
    assert comparable(a) == comparable(b)


def test_sigkill_after_the_first_checkpoint_then_resume_equals_one_run(tmp_path):
    """The fast version: one SIGKILL right after the first checkpoint is on disk."""
    whole = tmp_path / "whole"
    run(whole, args=SHORT_ARGS)
    killed = tmp_path / "killed"
    rc = run(killed, args=SHORT_ARGS, kill_at_checkpoint=True)
    assert rc == -signal.SIGKILL, "the run finished before the kill: make it longer"
    checkpoints_are_whole(killed)
    assert not (killed / "results.csv").exists()
    run(killed, "--resume", args=SHORT_ARGS)
    assert_same_results(whole, killed)


@pytest.mark.slow
def test_sigkill_at_random_points_then_resume_equals_one_run(tmp_path):
    kill_and_resume(tmp_path, ARGS, (1.5, 5.0))


@pytest.mark.slow  # about 2 minutes; tests/test_learning.py resumes one in-process
def test_a_killed_linear_run_with_evaluation_games_resumes_to_one_run(tmp_path):
    """The linear learner's weights through SIGKILLed checkpoints, and the frozen
    evaluation games after them."""
    kill_and_resume(tmp_path, LINEAR_ARGS, (6.0, 20.0))
    rows = (tmp_path / "whole" / "results.csv").read_text().splitlines()
    assert sum(",evaluation," in r for r in rows) == 2
