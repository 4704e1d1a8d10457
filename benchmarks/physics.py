"""Print what the physical probes measure on the default model (irss_mj.probes).

    python benchmarks/physics.py [--json]
"""

import argparse
import dataclasses
import json

from irss_mj import probes

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    results = probes.all_probes()
    if args.json:
        print(json.dumps([dataclasses.asdict(r) | {"relative_error": r.relative_error}
                          for r in results]))
    else:
        for r in results:
            print(f"{r.name:34s} measured {r.measured:8.4f}  predicted {r.predicted:8.4f} "
                  f"{r.unit:6s} error {100 * r.relative_error:+6.2f}%")
