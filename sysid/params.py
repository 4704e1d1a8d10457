"""``python -m sysid params [--json]``: the identifiable parameters and their ranges."""

from __future__ import annotations

import json

from irss_mj import params as registry
from irss_mj.identification import sysid_spec


def table() -> dict[str, dict]:
    """Name -> {nominal, min, max, unit, group} for every parameter sysid fits."""
    spec = sysid_spec()
    return {p.name: {"nominal": p.get(spec), "min": p.min, "max": p.max, "unit": p.unit,
                     "group": p.group} for p in registry.sysid_parameters()}


def add_parser(sub) -> None:
    p = sub.add_parser("params", help="list the identifiable parameters")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def run(args) -> int:
    rows = table()
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'parameter':24s} {'group':7s} {'nominal':>11s} {'min':>10s} {'max':>10s}  unit")
    for name, r in rows.items():
        print(f"{name:24s} {r['group']:7s} {r['nominal']:11.4g} {r['min']:10.3g} "
              f"{r['max']:10.3g}  {r['unit']}")
        print(f"{'':24s} {registry.get_parameter(name).doc}")
    return 0
