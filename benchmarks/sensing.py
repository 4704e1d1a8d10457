"""Cost of magnetic sensing + tracking for 6 robots per simulated second (wall seconds).

    python benchmarks/sensing.py [--seconds 5]

Runs the sensor the way a task does (60 Hz control ticks, 1 ms slots, true coil centres at
each slot's time) and splits the cost into front end (ADC model), locate and tracking.  The
raw-numpy baseline is the cheapest thing a sensor stage could do per tick at all: add
Gaussian noise to the true poses (one vectorised call per tick), so the ratio says what the
physical fidelity costs.  Relate the absolute numbers to raw physics (DESIGN section 9).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from irss_mj.sensing import FrontEnd, MagneticPoseSensor, locate_batch
from irss_mj.sensing.synthetic import coil_positions, random_trajectory


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--tick", type=float, default=1 / 60)
    args = ap.parse_args()
    fe = FrontEnd()
    rng = np.random.default_rng(0)
    trajs = [random_trajectory(args.seconds, rng) for _ in range(fe.n_robots)]
    sensor = MagneticPoseSensor(fe, seed=1)
    n_ticks = int(round(args.seconds / args.tick))
    # precompute the inputs so only the sensor is timed
    inputs = []
    for k in range(n_ticks):
        ts, ri, ci = sensor.slot_schedule(k * args.tick, (k + 1) * args.tick)
        st = np.empty((len(ts), 5))
        for r, tr in enumerate(trajs):
            st[ri == r] = tr.at(ts[ri == r])
        inputs.append((ts, ri, ci, coil_positions(st, fe.coil_offsets, ci), (k + 1) * args.tick))
    truth = [np.stack([tr.at(np.array([x[4]]))[0, :3] for tr in trajs]) for x in inputs]

    parts = {"front end": 0.0, "locate": 0.0, "tracking": 0.0}

    t_all = time.perf_counter()
    for ts, ri, ci, xyz, t1 in inputs:
        sensor.step(ts, ri, ci, xyz, t_now=t1)
    total = time.perf_counter() - t_all

    # split: repeat the stages on the same inputs
    cal = sensor.calibration
    for *_, xyz, _t1 in inputs:
        a = time.perf_counter()
        sx, sy = fe.measure(xyz, sensor.rng)
        cx, cy = cal.correct(sx, sy)
        b = time.perf_counter()
        locate_batch(cx, cy, fe.grid, frontend=fe, mask_x=cal.ok_x, mask_y=cal.ok_y)
        c = time.perf_counter()
        parts["front end"] += b - a
        parts["locate"] += c - b
    parts["tracking"] = max(total - parts["front end"] - parts["locate"], 0.0)

    noise = np.random.default_rng(2)
    t0 = time.perf_counter()
    for tr in truth:
        _ = tr + noise.normal(scale=3e-4, size=tr.shape)
    baseline = time.perf_counter() - t0

    per_s = 1.0 / args.seconds
    n_slots = sum(len(x[0]) for x in inputs)
    print(f"robots: {fe.n_robots}, slots/s: {n_slots * per_s:.0f}, "
          f"fixes/s per robot: {fe.fix_rate_hz:.1f}, ticks/s: {1 / args.tick:.0f}")
    print(f"sensing + tracking: {total * per_s * 1e3:.1f} ms wall per simulated second "
          f"({total / n_ticks * 1e6:.0f} us per tick)")
    for name, v in parts.items():
        print(f"  {name:10s} {v * per_s * 1e3:7.1f} ms/s")
    print(f"raw numpy baseline (noisy truth): {baseline * per_s * 1e3:.3f} ms/s "
          f"-> fidelity costs {total / max(baseline, 1e-12):.0f}x")


if __name__ == "__main__":
    main()
