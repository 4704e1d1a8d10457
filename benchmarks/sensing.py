"""Cost of magnetic sensing + tracking for 6 robots per simulated second, against raw physics.

    python benchmarks/sensing.py [--seconds 3] [--rounds 5]

Runs the sensor the way a task does (60 Hz control ticks, 1 ms slots, true coil centres at
each slot's time, ``step`` then ``states`` per tick) in both fix models, and the raw MuJoCo
physics of the 3v3 model (``mj_step(m, d, 16)`` per control tick, random ctrl in
[-2.5, 2.5]).  The three are interleaved, ``--rounds`` times, and the medians are reported,
so the ratios hold on a loaded machine.  The ADC model is also split into front end
(voltages + calibration), locate, and tracking.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from irss_mj.scene import build_model
from irss_mj.sensing import FrontEnd, MagneticPoseSensor, locate_batch
from irss_mj.sensing.synthetic import coil_positions, random_trajectory


def _inputs(fe: FrontEnd, seconds: float, tick: float):
    rng = np.random.default_rng(0)
    trajs = [random_trajectory(seconds, rng) for _ in range(fe.n_robots)]
    out = []
    for k in range(int(round(seconds / tick))):
        ts, ri, ci = fe.slot_schedule(k * tick, (k + 1) * tick)
        st = np.empty((len(ts), 5))
        for r, tr in enumerate(trajs):
            st[ri == r] = tr.at(ts[ri == r])
        out.append((ts, ri, ci, coil_positions(st, fe.coil_offsets, ci), (k + 1) * tick))
    return out


def _sensor_run(fe: FrontEnd, fix_model: str, inputs) -> float:
    sensor = MagneticPoseSensor(fe, seed=1, fix_model=fix_model)
    a = time.perf_counter()
    for ts, ri, ci, xyz, t1 in inputs:
        sensor.step(ts, ri, ci, xyz, t_now=t1)
        sensor.states(t1)
    return time.perf_counter() - a


def _adc_split(fe: FrontEnd, inputs) -> tuple[float, float]:
    """Front end and locate seconds of the ADC model on the same inputs (cold start)."""
    sensor = MagneticPoseSensor(fe, seed=1, fix_model="adc")
    cal = sensor.calibration
    front = loc = 0.0
    for *_, xyz, _t1 in inputs:
        a = time.perf_counter()
        cx, cy = cal.correct(*fe.measure(xyz, sensor.rng))
        b = time.perf_counter()
        locate_batch(cx, cy, fe.grid, frontend=fe, mask_x=cal.ok_x, mask_y=cal.ok_y)
        front += b - a
        loc += time.perf_counter() - b
    return front, loc


def _physics_run(m, n_ticks: int, substeps: int, rng) -> float:
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    ctrl = rng.uniform(-2.5, 2.5, (n_ticks, m.nu))
    a = time.perf_counter()
    for k in range(n_ticks):
        d.ctrl[:] = ctrl[k]
        mujoco.mj_step(m, d, substeps)
    return time.perf_counter() - a


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per run")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--tick", type=float, default=1 / 60)
    args = ap.parse_args()
    fe = FrontEnd()
    inputs = _inputs(fe, args.seconds, args.tick)
    n_ticks = len(inputs)
    m = build_model()
    substeps = int(round(args.tick / m.opt.timestep))
    rng = np.random.default_rng(3)
    MagneticPoseSensor(fe, seed=1)  # build the surrogate table outside the timing
    _physics_run(m, 30, substeps, rng)  # warm up
    runs: dict[str, list[float]] = {"physics": [], "surrogate": [], "adc": [], "front": [],
                                    "locate": []}
    for _ in range(args.rounds):
        runs["physics"].append(_physics_run(m, n_ticks, substeps, rng))
        runs["surrogate"].append(_sensor_run(fe, "surrogate", inputs))
        runs["adc"].append(_sensor_run(fe, "adc", inputs))
        front, loc = _adc_split(fe, inputs)
        runs["front"].append(front)
        runs["locate"].append(loc)
    med = {k: float(np.median(v)) / args.seconds for k, v in runs.items()}  # s per sim s
    phys = med["physics"]
    n_slots = sum(len(x[0]) for x in inputs) / args.seconds
    print(f"robots: {fe.n_robots}, slots/s: {n_slots:.0f}, ticks/s: {1 / args.tick:.0f}, "
          f"mj_step x{substeps} per tick, medians of {args.rounds} interleaved rounds")
    print(f"{'':28s}{'ms per sim s':>14s}{'us per tick':>13s}{'of physics':>12s}")

    def row(name: str, v: float) -> None:
        print(f"{name:28s}{v * 1e3:14.1f}{v * args.tick * 1e6:13.0f}{v / phys:11.0%}")

    row("raw physics (3v3 mj_step)", phys)
    row("sensing, surrogate (default)", med["surrogate"])
    row("sensing, adc", med["adc"])
    row("  adc front end (cold)", med["front"])
    row("  adc locate (cold start)", med["locate"])


if __name__ == "__main__":
    main()
