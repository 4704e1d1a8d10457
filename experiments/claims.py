"""``python -m experiments claims [DIR ...]``: the claims table of a study, read from its
runs' summary.json files.

    python -m experiments claims outputs/study          # every DIR/*/summary.json
    python -m experiments claims outputs/study/case1 outputs/study/sim_human

One row per run: the experiment, the paper's expected outcome, the quantities its
pre-registered criterion reads (each a mean with its 95 % interval, from ``measured``), the
sizes run, whether they are the declared sizes, and the verdict (:mod:`experiments._verdict`).
It prints a Markdown table, so a reader can set the claims table of docs/experiments.md
beside the study's own outputs. A folder without a summary.json, or a summary.json that is
not an experiment's, is a one-line error (exit status 2).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path

HELP = "the claims table of a study, from its runs' summary.json files"

#: The quantities each paper experiment's criterion reads (dotted paths into
#: ``measured``); the studies beyond the paper list every estimate they hold.
HEADLINE: dict[str, tuple[str, ...]] = {
    "case1": ("final.preferred", "final.expected_minus_best_other"),
    "case2": ("before_switch.preferred", "before_switch.expected_minus_best_other",
              "at_end.preferred", "at_end.expected_minus_best_other"),
    "premise": ("case1.wait_for_pass_minus.blocking", "case1.wait_for_pass_minus.intercept",
                "case1.operator_alone_all_trials",
                "case2.before_switch.wait_for_pass_minus_blocking",
                "case2.after_switch.blocking_minus_wait_for_pass"),
    "sim-human": ("learning_minus_baseline_goal_difference_second_half",),
    "two-operators": ("rise_over_60_games",
                      "learning_minus_baseline_goal_difference_second_half"),
}
#: An estimate's point value, under the names the studies use, and its interval's ends.
POINT_KEYS = ("mean", "rate", "difference", "rise", "slope")
END_KEYS = (("low", "high"), ("ci_low", "ci_high"))
#: Parts of ``measured`` too detailed for one table cell (the per-action breakdowns).
SKIPPED = ("per_action", "spread", "q_mean", "tied")
MAX_ESTIMATES = 6


class ClaimsError(ValueError):
    """A folder or file that holds no experiment's summary."""


def _number(x, signed: bool = False) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, bool) or not isinstance(x, int | float):
        return str(x)
    return f"{x:+.2f}" if signed else f"{x:.2f}"


def estimate(value, signed: bool = False) -> str | None:
    """``0.12 [-0.05, 0.29]`` for a dict holding a point value and its interval (signs
    shown for a difference, a rise or a slope, or with ``signed``); None for anything
    else."""
    if not isinstance(value, Mapping):
        return None
    point = next((k for k in POINT_KEYS if k in value), None)
    ends = next((e for e in END_KEYS if all(k in value for k in e)), None)
    if point is None or ends is None:
        return None
    signed = signed or point in ("difference", "rise", "slope")
    low, high = (_number(value[k], signed) for k in ends)
    return f"{_number(value[point], signed)} [{low}, {high}]"


def _estimates(measured, prefix: str = "") -> Iterator[tuple[str, str]]:
    """Every estimate (and plain number) in ``measured``, depth first, as (dotted path,
    text)."""
    if not isinstance(measured, Mapping):
        return
    for key, value in measured.items():
        if key in SKIPPED:
            continue
        path = f"{prefix}{key}"
        text = estimate(value, "minus" in path)
        if text is not None:
            yield path, text
        elif isinstance(value, Mapping):
            yield from _estimates(value, path + ".")
        elif isinstance(value, int | float) and not isinstance(value, bool):
            yield path, _number(value)


def _at(measured, path: str):
    for key in path.split("."):
        if not isinstance(measured, Mapping) or key not in measured:
            return None
        measured = measured[key]
    return measured


def measured_cell(experiment: str, measured) -> str:
    """The criterion's quantities of one run, ``; ``-separated."""
    if measured is None:
        return "not measured"
    if experiment in HEADLINE:
        parts = []
        for path in HEADLINE[experiment]:
            value = _at(measured, path)
            text = estimate(value, "minus" in path) if isinstance(value, Mapping) else value
            parts.append(f"{path} {'-' if text is None else text}")
        return "; ".join(parts)
    found = list(_estimates(measured))
    more = len(found) - MAX_ESTIMATES
    cells = [f"{p} {t}" for p, t in found[:MAX_ESTIMATES]]
    return "; ".join(cells + ([f"(+{more} more)"] if more > 0 else [])) or "-"


def _plain(value) -> str:
    if isinstance(value, Mapping):
        return ", ".join(f"{k}: {_plain(v)}" for k, v in value.items())
    if isinstance(value, list | tuple):
        return "/".join(map(str, value))
    return "-" if value is None else str(value)


def sizes_cell(sizes) -> str:
    if not isinstance(sizes, Mapping):
        return "-"
    return ", ".join(f"{k} {_plain(v)}" for k, v in sizes.items() if k != "quick"
                     and not isinstance(v, bool)) + (" (quick)" if sizes.get("quick") else "")


def row(summary: Mapping, source: str) -> dict[str, str]:
    """One run's cells; a summary without the verdict keys is a :class:`ClaimsError`."""
    missing = [k for k in ("experiment", "verdict", "measured") if k not in summary]
    if missing:
        raise ClaimsError(f"{source}: not an experiment's summary with a verdict "
                          f"(no {', '.join(missing)})")
    as_declared = summary.get("size_as_declared")
    return {"run": source, "experiment": str(summary["experiment"]),
            "expected": _plain(summary.get("expected")),
            "measured": measured_cell(summary["experiment"], summary["measured"]),
            "sizes": sizes_cell(summary.get("sizes")),
            "as declared": {True: "yes", False: "no", None: "-"}.get(as_declared, "-"),
            "verdict": _plain(summary["verdict"])}


def summaries(paths: list[Path]) -> list[tuple[str, dict]]:
    """(run name, summary) of each path: a run folder, a summary.json, or a study folder
    whose sub-folders are runs."""
    found: list[Path] = []
    for p in paths:
        if p.is_file():
            found.append(p)
        elif (p / "summary.json").is_file():
            found.append(p / "summary.json")
        elif p.is_dir():
            inside = sorted(p.glob("*/summary.json"))
            if not inside:
                raise ClaimsError(f"{p}: no summary.json in it or in its sub-folders")
            found.extend(inside)
        else:
            raise ClaimsError(f"{p}: no such file or folder")
    out = []
    for f in found:
        try:
            summary = json.loads(f.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise ClaimsError(f"{f}: unreadable summary ({e})") from None
        if not isinstance(summary, dict):
            raise ClaimsError(f"{f}: not a JSON object")
        out.append((f.parent.name, summary))
    return out


def table(paths: list[Path], skip_without_verdict: bool = True) -> str:
    """The Markdown claims table of ``paths`` (summaries without a verdict, such as
    ``skills``, are left out unless ``skip_without_verdict`` is False, then an error)."""
    rows = []
    for name, summary in summaries(paths):
        if skip_without_verdict and "verdict" not in summary:
            continue
        rows.append(row(summary, name))
    if not rows:
        raise ClaimsError("no summary with a verdict in " + ", ".join(map(str, paths)))
    columns = list(rows[0])
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(r[c].replace("|", "/") for c in columns) + " |" for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from experiments._common import OneLineParser

    p = OneLineParser(prog="python -m experiments claims", description=HELP)
    p.add_argument("paths", type=Path, nargs="*", default=[Path("outputs/study")],
                   help="study folders, run folders or summary.json files "
                        "(default outputs/study)")
    args = p.parse_args(argv)
    try:
        print(table(args.paths))
    except ClaimsError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
