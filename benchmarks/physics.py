"""What the physical probes (irss_mj.probes) measure, on the model as it is or on variants
of it (timestep, solver, contact filtering: benchmarks/profile_step.py's levers), each
probe against its pass criterion, and the raw cost of each variant, interleaved.

    python benchmarks/physics.py [--json]
    python benchmarks/physics.py --variants base,dt480,dt240 [--play] [--cost]

The first variant is the reference of the criteria that compare against one (the
ball-robot bounce, the robot's push into the wall): put ``dt960`` first to judge others
against 1/960 s (alone, a variant is its own reference). ``--play`` adds 2 minutes of random
3 vs 3 play per variant (about 30 s each); ``--cost`` the ms of bare ``mj_step`` per
simulated second of recorded 3 vs 3 play (profile_step.interleaved_cost);
``--wheel-response`` how far each variant's robot, spinning on the floor under sysid's
saturating ``spin_0.6`` command (sysid/record.py), turns from the same robot stepped at
1/7680 s with Euler (the converged response): the integration error of the wheel motors
that a match model carries into parameters fitted on it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
from profile_step import (
    apply_variant,
    interleaved_cost,
    recorded_play,
    scene_variant,
    variant_model,
)

from irss_mj import probes

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository's sysid/

# Pass criteria, written before the timestep sweep was run (docs/physics.md). Each takes
# the probe and the reference variant's probe of the same name.
Criterion = Callable[[probes.Probe, probes.Probe], bool]


def _within(rel: float) -> Criterion:
    return lambda p, ref: abs(p.relative_error) <= rel


def _near_reference(tol: float) -> Criterion:
    return lambda p, ref: abs(p.measured - ref.measured) <= tol


CRITERIA: dict[str, tuple[str, Criterion]] = {
    "top speed": ("within 10 % of the rim-speed limit", _within(0.10)),
    "spin rate": ("within 10 % of 2 v / track", _within(0.10)),
    "rolling deceleration": ("within 2 % of (5/7) g mu_roll / r", _within(0.02)),
    "wall restitution": ("within 10 % of 0.80", _within(0.10)),
    "robot pushed": ("no escape, upright; depth within 2 mm of the reference's",
                     _near_reference(0.002)),
    "ball pinned": ("no escape; depth under 5 mm", lambda p, ref: p.measured < 0.005),
    "goals": ("exactly the goals predicted", lambda p, ref: p.measured == p.predicted),
}


#: Bounces over 8 impact phases (probes.over_phases). The first sweep judged single impacts
#: (robot: within 0.03 of the reference's); one impact at 1/960 s itself ranges 0.50 to
#: 0.58 with its phase, so the criteria judge the mean and the range (docs/physics.md).
BounceCriterion = Callable[[probes.Bounce, probes.Bounce], bool]
BOUNCE_CRITERIA: dict[str, tuple[str, BounceCriterion]] = {
    "wall restitution": ("mean within 5 % of 0.80, every impact in 0.7-0.9",
                         lambda b, ref: abs(b.mean / b.predicted - 1) <= 0.05
                         and 0.7 <= b.low and b.high <= 0.9),
    "robot restitution": ("mean within 3 % of the reference's, every impact below 1",
                          lambda b, ref: abs(b.mean / ref.mean - 1) <= 0.03 and b.high < 1),
}


def bounce_criterion(name: str) -> tuple[str, BounceCriterion]:
    return next(c for prefix, c in BOUNCE_CRITERIA.items() if name.startswith(prefix))


def criterion(name: str) -> tuple[str, Criterion]:
    for prefix, c in CRITERIA.items():
        if name.startswith(prefix):
            return c
    raise KeyError(name)


def measure(variant: str, play: bool
            ) -> tuple[list[probes.Probe], list[probes.Bounce], probes.RandomPlay | None]:
    with scene_variant(variant):
        single = [p for p in probes.all_probes() if not p.name.startswith("robot restitution")]
        bounces = [probes.over_phases(f, s) for f in (probes.wall_restitution,
                                                      probes.robot_restitution)
                   for s in probes.BOUNCE_SPEEDS]
        return single, bounces, (probes.random_play() if play else None)


#: The converged reference of :func:`wheel_response_error`: the stand's step and integrator.
FINE_TIMESTEP_S = 1.0 / 7680.0


def spin_headings(variant: str, experiment: str = "spin_0.6") -> tuple[np.ndarray, np.ndarray]:
    """Heading (rad, unwrapped) of the sysid scene's measured robot at every 60 Hz sample
    of a wheels experiment of ``sysid/record.py``, for the variant (``fine``: 1/7680 s,
    Euler) and the sample times."""
    from irss_mj import identification as ident
    from sysid.record import wheel_experiments

    design = next(e for e in wheel_experiments() if e["name"] == experiment)
    spec = ident.sysid_spec()
    if variant == "fine":
        spec.option.timestep = FINE_TIMESTEP_S
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    else:
        apply_variant(spec, variant)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, ident.settled_state(model, design["robots"],
                                                        design["ball"]),
                       mujoco.mjtState.mjSTATE_FULLPHYSICS)
    idx = ident.SceneIndex.of(model)
    qa = idx.robots["ally0"][0]
    heading = []
    for k, t in enumerate(design["time"][1:]):
        data.ctrl[list(idx.ctrl)] = design["control"][k]
        while data.time < t - 1e-9:
            mujoco.mj_step(model, data)
        heading.append(float(ident.yaw(data.qpos[qa + 3:qa + 7])))
    return np.unwrap(heading), design["time"][1:]


def wheel_response_error(variants: list[str]) -> dict[str, float]:
    """Largest heading difference (mrad) of each variant's ``spin_0.6`` from the fine one."""
    fine, _ = spin_headings("fine")
    return {v: float(1e3 * np.abs(spin_headings(v)[0] - fine).max()) for v in variants}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--variants", default="base")
    parser.add_argument("--play", action="store_true", help="2 minutes of random play each")
    parser.add_argument("--cost", action="store_true", help="raw cost of each, interleaved")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--wheel-response", action="store_true",
                        help="heading error of a saturating spin against 1/7680 s")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    variants = args.variants.split(",")
    results = {}
    for v in variants:
        try:
            results[v] = measure(v, args.play)
        except RuntimeError as e:  # a probe's state went bad: the variant fails
            results[v] = ([], [], None)
            print(f"{v}: FAILED ({e})")
    ref = {p.name: p for p in results[variants[0]][0]}
    ref_bounce = {b.name: b for b in results[variants[0]][1]}
    cost = {}
    if args.cost:
        games = recorded_play(8.0, (0, 1, 2))
        cost = {k: c["ms_per_sim_s"] for k, c in interleaved_cost(
            {v: variant_model(v) for v in variants}, games, args.rounds).items()}
    wheel = wheel_response_error(variants) if args.wheel_response else {}
    rows = {}
    for v in variants:
        found, bounces, play = results[v]
        rows[v] = {"probes": [dataclasses.asdict(p) | {
            "relative_error": p.relative_error,
            "passed": bool(criterion(p.name)[1](p, ref.get(p.name, p)))} for p in found]}
        rows[v]["bounces"] = [dataclasses.asdict(b) | {"passed": bool(bounce_criterion(
            b.name)[1](b, ref_bounce.get(b.name, b)))} for b in bounces]
        if play is not None:
            rows[v]["random_play"] = dataclasses.asdict(play) | {"stable": play.stable}
        if v in cost:
            rows[v]["ms_per_sim_s"] = cost[v]
        if v in wheel:
            rows[v]["spin_heading_error_mrad"] = wheel[v]
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    for v in variants:
        print(f"== {v}" + (f"   raw {cost[v]:.1f} ms per simulated s "
                           f"({cost[v] / cost[variants[0]]:.3f} x {variants[0]})"
                           if v in cost else ""))
        for r in rows[v]["probes"]:
            error = (f"{100 * r['relative_error']:+7.2f}%" if r["predicted"] != 0
                     else f"{r['measured'] - r['predicted']:+8.4f}")
            print(f"  {r['name']:44s} {r['measured']:9.4f} predicted {r['predicted']:8.4f} "
                  f"{r['unit']:6s} {error}  "
                  f"{'pass' if r['passed'] else 'FAIL'} ({criterion(r['name'])[0]})")
        for b in rows[v]["bounces"]:
            print(f"  {b['name']:44s} mean {b['mean']:.3f} ({b['low']:.3f} to {b['high']:.3f} "
                  f"over {b['n']} impact phases)  {'pass' if b['passed'] else 'FAIL'} "
                  f"({bounce_criterion(b['name'])[0]})")
        if "random_play" in rows[v]:
            rp = rows[v]["random_play"]
            print(f"  2 min random play: {rp['steps']} steps, min uprightness "
                  f"{rp['min_uprightness']:.3f}, ball lift {1e3 * rp['max_ball_lift_m']:.2f} mm, "
                  f"ball out {rp['ball_left_field']}, robot out {rp['robot_left_field']}, "
                  f"warnings {rp['new_warnings']}  {'pass' if rp['stable'] else 'FAIL'}")
        if v in wheel:
            print(f"  spin_0.6 on the floor: heading within {wheel[v]:.1f} mrad of 1/7680 s "
                  "Euler's (no criterion)")


if __name__ == "__main__":
    main()
