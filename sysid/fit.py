"""``python -m sysid fit {wheels,ball} --data FILE [FILE ...] --out DIR``: fit the group's
parameters to recordings with ``mujoco.sysid``.

Writes ``DIR/params.json`` (each parameter: value, 95% interval, nominal, identifiable and
why not), ``DIR/fitted_scene.xml`` (the sysid scene with the fitted values), the toolbox's
results and HTML report (``DIR/report.html``, ``params_x_hat.yaml`` ...) and
``DIR/trajectories.png`` (measured against simulated, nominal and fitted), and prints a
table.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from irss_mj import identification as ident
from irss_mj import params as registry
from irss_mj.identification import recording
from irss_mj.io import write_json


def add_parser(sub) -> None:
    p = sub.add_parser("fit", help="fit parameters to recordings")
    p.add_argument("kind", choices=recording.KINDS)
    p.add_argument("--data", nargs="+", required=True, help="recording files (.npz)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--only", help="comma-separated subset of the group's parameters")
    p.add_argument("--global-samples", type=int, default=32,
                   help="quasi-random starts tried before Gauss-Newton (default 32)")
    p.add_argument("--max-iters", type=int, default=100,
                   help="function evaluations per Gauss-Newton run; a run stops earlier once "
                        "converged (default 100)")
    p.add_argument("--ball-substeps", type=int, default=1,
                   help="ball: fit at the match's physics step divided by this (4 for "
                        "noisy bounces: docs/sysid.md, 'Noisy bounces')")
    p.add_argument("--no-report", action="store_true", help="skip the HTML report")
    p.add_argument("--quiet", action="store_true")


def run(args) -> int:
    recs = [recording.load(p) for p in args.data]
    wrong = [p for p, r in zip(args.data, recs, strict=True) if r.kind != args.kind]
    if wrong:
        raise ValueError(f"{wrong[0]}: a {recs[args.data.index(wrong[0])].kind} recording, "
                         f"not {args.kind}")
    names = [s for s in args.only.split(",") if s] if args.only else None
    if names:
        group = set(registry.SYSID_PARAMETERS[args.kind])
        bad = [n for n in names if n not in group]
        if bad:
            raise ValueError(f"{bad[0]!r} is not a {args.kind} parameter; "
                             f"known: {', '.join(sorted(group))}")
    ident.checked_substeps(args.ball_substeps, "--ball-substeps")
    say = (lambda _m: None) if args.quiet else (lambda m: print(m, flush=True))
    result = ident.fit(recs, names, global_samples=args.global_samples,
                       max_iters=args.max_iters, ball_substeps=args.ball_substeps,
                       progress=say)
    out = Path(args.out)
    write_outputs(result, out, report=not args.no_report, data=args.data)
    print(format_table(result))
    if not result.fits_to_noise:
        print(f"warning: residual variance {result.residual_variance:.3g} x the declared noise: "
              "the model does not explain the data to the noise level, so the intervals and "
              "identifiable flags are not reliable (try other experiments or parameters)")
    print(f"fit wall time {result.wall_s:.1f} s; outputs in {out}/")
    return 0


def format_table(result: ident.FitResult) -> str:
    rows = [f"{'parameter':24s} {'value':>11s} {'95% interval':>25s} {'nominal':>11s}  "
            f"identifiable"]
    for p in result.parameters.values():
        ci = (f"[{p.ci_low:.4g}, {p.ci_high:.4g}]" if math.isfinite(p.ci_high - p.ci_low)
              else "unbounded")
        flag = "yes" if p.identifiable else f"no: {p.reason}"
        rows.append(f"{p.name:24s} {p.value:11.5g} {ci:>25s} {p.nominal:11.5g}  {flag}")
    return "\n".join(rows)


def write_outputs(result: ident.FitResult, out: Path, report: bool = True,
                  data: list[str] | None = None) -> None:
    from mujoco import sysid

    out.mkdir(parents=True, exist_ok=True)
    prob = result.problem

    def finite(v: float) -> float | None:
        return v if math.isfinite(v) else None

    params = {n: {**p.as_dict(), "ci_low": finite(p.ci_low), "ci_high": finite(p.ci_high)}
              for n, p in result.parameters.items()}
    write_json(out / "params.json", {
        "kind": result.kind, "data": data or [], "parameters": params,
        "cost": {"initial": result.cost_initial, "global_start": result.cost_global,
                 "final": result.cost_final},
        "correlation": {"names": prob.names, "matrix": result.correlation.tolist()},
        "wall_s": result.wall_s, "residual_variance": result.residual_variance,
        "ball_substeps": prob.ball_substeps,
        "fits_to_noise": result.fits_to_noise,
    })
    # The fitted scene as MJCF, and the toolbox's own result files.
    values = result.values()
    spec = ident.sysid_spec(values)
    spec.compile()
    spec.to_file(str(out / "fitted_scene.xml"))
    initial = prob.params.copy()
    with ident.quiet():
        sysid.save_results(out, prob.model_sequences, initial, result.opt_params,
                           result.opt_result, prob.residual_fn)
    # save_results wrote candidates: write the fitted scenes
    for mount, ms in zip(prob.mounts, prob.model_sequences, strict=True):
        fitted = ident.sysid_spec(values, stand=mount == "stand",
                                  ball_substeps=prob.ball_substeps)
        fitted.compile()
        fitted.to_file(str(out / f"{ms.name}.xml"))
    plot_trajectories(result, out / "trajectories.png")
    if report:
        try:
            with ident.quiet():
                sysid.default_report(prob.model_sequences, initial, result.opt_params,
                                     prob.residual_fn, result.opt_result,
                                     title=f"irss-mj sysid: {result.kind}", save_path=out,
                                     build_model=prob.build_model, generate_videos=False)
        except Exception as e:  # the report is a convenience; the fit stands without it
            print(f"note: HTML report skipped ({type(e).__name__}: {e})")


def plot_trajectories(result: ident.FitResult, path: Path) -> None:
    """Measured samples against the nominal and fitted simulations, one panel per sequence."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    prob = result.problem
    nominal = {n: prob.nominal[n] for n in prob.names}
    pred_nom = ident.predictions(prob, nominal, result.opt_params)
    pred_fit = ident.predictions(prob, result.values(), result.opt_params)
    n = len(prob.sequences)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, seq, pn, pf in zip(axes.flat, prob.sequences, pred_nom, pred_fit, strict=False):
        meas = ident.measured_of(prob.kind, seq)
        if seq.on_stand:
            # Wheel speeds (rad/s) from the encoders' successive readings against time:
            # the spin-up and braking show the motor's limit, lag and loss.
            tm = 0.5 * (seq.time[1:] + seq.time[:-1])
            dt = np.diff(seq.time)
            for w, colour in ((0, "C0"), (1, "C3")):
                ax.plot(tm, np.diff(meas[:, w]) / dt, ".", ms=2,
                        color="k" if w == 0 else "0.5", label="measured" if w == 0 else None)
                ax.plot(tm, np.diff(pf[:, w]) / dt, "-", color=colour,
                        label="fitted" if w == 0 else None)
                ax.plot(tm, np.diff(pn[:, w]) / dt, "--", color=colour, alpha=0.6,
                        label="nominal" if w == 0 else None)
            ax.set_xlabel("time (s)")
            ax.set_ylabel("wheel speed on the stand (rad/s)\nleft blue, right red")
        elif prob.kind == "wheels":
            # Distance along the start heading (m) and heading change (rad) against time.
            th0 = meas[0, 2]
            u = (math.cos(th0), math.sin(th0))

            def along(a, _u=u, _m=meas):
                return (a[:, 0] - _m[0, 0]) * _u[0] + (a[:, 1] - _m[0, 1]) * _u[1]

            ax.plot(seq.time, along(meas), ".", ms=3, color="k", label="measured along")
            ax.plot(seq.time, along(pf), "-", color="C0", label="fitted")
            ax.plot(seq.time, along(pn), "--", color="C0", alpha=0.6, label="nominal")
            ax.set_xlabel("time (s)")
            ax.set_ylabel("distance along start heading (m)")
            ax2 = ax.twinx()
            for a, style, kw in ((meas, ".", {"ms": 3, "color": "0.5"}),
                                 (pf, "-", {"color": "C3"}),
                                 (pn, "--", {"color": "C3", "alpha": 0.6})):
                ax2.plot(seq.time, np.unwrap(a[:, 2]) - th0, style, **kw)
            ax2.set_ylabel("heading change (rad)", color="C3")
        else:
            ax.plot(meas[:, 0], meas[:, 1], ".", ms=3, color="k", label="measured")
            ax.plot(pf[:, 0], pf[:, 1], "-", color="C0", label="fitted")
            ax.plot(pn[:, 0], pn[:, 1], "--", color="C1", label="nominal")
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(seq.name, fontsize=9)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"{result.kind}: measured vs simulated (nominal dashed, fitted solid)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def load_params(path: str) -> tuple[dict[str, float], int]:
    """Read a fit's ``params.json``: the fitted values and the ``ball_substeps`` it ran at
    (1 when it does not say)."""
    try:
        obj = json.loads(Path(path).read_text())
        values = {n: float(v["value"]) for n, v in obj["parameters"].items()}
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ValueError(f"{path}: not a fit's params.json ({msg})") from None
    return values, ident.checked_substeps(obj.get("ball_substeps", 1),
                                          f"{path}: ball_substeps")
