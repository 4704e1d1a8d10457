"""The package works from its wheel, not only from the checkout: build the wheel, install
it into a fresh venv and play a 3-second match from a directory outside the repository.

The fresh venv sees the dev venv's third-party packages through a ``.pth`` file that
lists the dev venv's site-packages (found from ``sys.prefix``); ``.pth`` files inside a
directory added that way are not processed, so the checkout's editable install does not
leak in, and the test checks that ``irss_mj`` is imported from the fresh venv. The build
runs with pip's build isolation (setuptools from the configured package index): the dev
venv's setuptools cannot build a wheel without the ``wheel`` package.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]



def run(*cmd, **kwargs) -> str:
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kwargs)
    assert proc.returncode == 0, f"{cmd} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def test_package_data_carries_every_model_the_scene_reads():
    """The fast half: the wheel's package data (pyproject.toml) matches every file of
    models/, which the package reaches through its link irss_mj/models."""
    import tomllib

    from irss_mj import scene

    patterns = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"]["irss_mj"]
    package = REPO / "irss_mj"
    shipped = {p.resolve() for pattern in patterns for p in package.glob(pattern)}
    models = {p.resolve() for p in (REPO / "models").iterdir() if p.is_file()}
    assert shipped == models and scene.FIELD_XML.resolve() in models
    assert scene.MODELS_DIR.parent == Path(scene.__file__).resolve().parent  # in the package


@pytest.mark.slow  # about two minutes on the shared machine: a build, a venv, a compile
def test_wheel_installs_and_plays_a_match_outside_the_repository(tmp_path):
    # the sources a wheel is built from, copied: the build leaves nothing in the checkout
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, src / name)
    shutil.copytree(REPO / "models", src / "models")
    shutil.copytree(REPO / "irss_mj", src / "irss_mj", symlinks=True,
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    run(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", tmp_path / "dist", src)
    (wheel,) = (tmp_path / "dist").glob("irss_mj-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert {"irss_mj/models/field.xml", "irss_mj/models/robot.xml"} <= set(names)

    venv = tmp_path / "venv"
    run(sys.executable, "-m", "venv", "--without-pip", venv)
    python = venv / "bin" / "python"
    site = Path(run(python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))")
                .strip())
    dev_site = {sysconfig.get_path("purelib"), sysconfig.get_path("platlib")}  # sys.prefix's
    (site / "dev_packages.pth").write_text("".join(f"{p}\n" for p in sorted(dev_site)))
    run(sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index",
        "-q", wheel)

    play = tmp_path / "elsewhere"
    play.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    where = run(python, "-c", "import irss_mj.scene as s; print(s.__file__); "
                "print(s.FIELD_XML)", cwd=play, env=env).split()
    assert all(Path(p).is_relative_to(venv) for p in where), where
    out = json.loads(run(venv / "bin" / "irss-mj", "match", "--seconds", "3", "--json",
                         cwd=play, env=env))
    assert out["steps"] == 180 and out["sim_seconds"] == pytest.approx(3.0)
    assert set(out["score"]) == {"ally", "opponent"}
    assert out["ball_time"]["ally_half"] + out["ball_time"]["opponent_half"] == pytest.approx(3.0)
    assert not any(play.iterdir())  # the match wrote nothing where it was run
