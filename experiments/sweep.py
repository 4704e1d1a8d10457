"""``python -m experiments sweep CONFIG``: a grid of settings x seeds on a process pool or Ray.

    python -m experiments sweep sweep.yaml --out outputs/sweep [--backend local|ray]
           [--address ADDR] [--workers N]

The config format is documented in :mod:`irss_mj.sweep` (YAML or JSON). Results gather into
``OUT/results.csv``; a failed run is listed in ``OUT/failures.json`` without losing the
others; running the same command again resumes (finished runs are skipped). Exit status 1
when a run failed, 2 when a run refused its input (a damaged or foreign checkpoint in its
folder: the run's one-line error is printed) or the config is malformed.
"""

from __future__ import annotations

import sys
from pathlib import Path

HELP = "a grid of settings x seeds, locally or on a Ray cluster (resumable)"


def main(argv: list[str] | None = None) -> int:
    from experiments._common import OneLineParser
    from irss_mj.runs import Terminated, terminate_as_interrupt
    from irss_mj.sweep import BACKENDS, SweepConfig, SweepConfigError, run_sweep

    p = OneLineParser(prog="python -m experiments sweep", description=HELP)
    p.add_argument("config", type=Path, help="sweep config, .yaml/.yml or .json")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default outputs/sweeps/<config name>)")
    p.add_argument("--backend", choices=BACKENDS, default="local")
    p.add_argument("--address", default=None,
                   help="Ray cluster address (default $RAY_ADDRESS, else a local Ray)")
    p.add_argument("--workers", type=int, default=None,
                   help="local processes (default: one per core)")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    try:
        config = SweepConfig.load(args.config)
        out = args.out or Path("outputs/sweeps") / args.config.stem
        with terminate_as_interrupt("finished runs are kept: run the sweep again to go on"):
            result = run_sweep(config, out, backend=args.backend, workers=args.workers,
                               address=args.address, progress=not args.no_progress)
    except SweepConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except Terminated as e:
        print(f"interrupted: {e}", file=sys.stderr)
        return 3
    print(f"sweep: {result.done} runs done ({result.skipped} from before), "
          f"{len(result.failures)} failed, {len(result.rows)} rows in {out / 'results.csv'}")
    for f in result.failures:
        print(f"  failed {f['id']} {f['point']} seed {f['seed']}: {f['error']}",
              file=sys.stderr)
    if any(f.get("bad_input") for f in result.failures):
        return 2  # a run refused its input (a damaged checkpoint, ...): fix it and rerun
    return 1 if result.failures else 0


if __name__ == "__main__":
    sys.exit(main())
