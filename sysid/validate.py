"""``python -m sysid validate --params DIR/params.json --data FILE``: trajectory RMSE of the
fitted model on held-out recordings, against the nominal model's.

Both models get the same treatment, since a held-out log never records where a sequence
starts exactly: the start (wheel sequences: pose and encoder zero offsets; ball sequences:
launch position and velocity offsets) is fitted for each model with its physical
parameters held.
"""

from __future__ import annotations

import json

from irss_mj import identification as ident
from irss_mj.identification import recording
from sysid.fit import load_params


def add_parser(sub) -> None:
    p = sub.add_parser("validate", help="RMSE on held-out recordings: fitted vs nominal")
    p.add_argument("--params", required=True, help="a fit's params.json")
    p.add_argument("--data", nargs="+", required=True, help="held-out recordings")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def validate(values: dict[str, float], recs: list[recording.Recording],
             ball_substeps: int = 1) -> dict:
    """RMSE of the nominal and the fitted model on ``recs`` (ball recordings at the match's
    step / ``ball_substeps``, as the fit ran)."""
    prob = ident.Problem(recs, list(values), ball_substeps=ball_substeps)
    nominal = {n: prob.nominal[n] for n in prob.names}
    out = {}
    for label, vals in (("nominal", nominal), ("fitted", dict(values))):
        start = ident.fit_nuisance(prob, vals)
        pred = ident.predictions(prob, vals, start)
        meas = [ident.measured_of(prob.kind, s) for s in prob.sequences]
        out[label] = ident.rmse(prob.kind, prob.sequences, meas, pred)
    out["kind"] = prob.kind
    out["sequences"] = len(prob.sequences)
    return out


def run(args) -> int:
    values, ball_substeps = load_params(args.params)
    recs = [recording.load(p) for p in args.data]
    result = validate(values, recs, ball_substeps)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{result['sequences']} held-out {result['kind']} sequences")
    for key in result["nominal"]:
        nom, fit = result["nominal"][key], result["fitted"][key]
        unit = "mm" if key.endswith("_m") else "mrad"
        print(f"  RMSE {key[:-2] if key.endswith('_m') else key[:-4]:11s} nominal "
              f"{1e3 * nom:8.3f} {unit}   fitted {1e3 * fit:8.3f} {unit}   "
              f"({fit / nom if nom else float('nan'):.2f} x)")
    return 0
