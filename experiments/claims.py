"""``python -m experiments claims [DIR ...]``: the claims table of a study, read from its
runs' summary.json files.

    python -m experiments claims outputs/study          # every DIR/*/summary.json
    python -m experiments claims outputs/study/case1 outputs/study/sim_human

One row per run: the experiment, the paper's expected outcome, the quantities its
pre-registered criterion reads (each a mean with its 95 % interval and, where the run
estimated it, the smallest effect it detects, from ``measured``), the sizes run, whether
they are the declared sizes, and the verdict (:mod:`experiments._verdict`). It prints a
Markdown table, so a reader can set the claims table of docs/experiments.md beside the
study's own outputs. In a study folder, a run folder with checkpoints but no summary.json
yet is a row ``unfinished``; a summary without verdict keys (``skills``) is left out with a
note on stderr. A path named on the command line that holds no summary, or a summary that
is not an experiment's, is a one-line error (exit status 2).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

HELP = "the claims table of a study, from its runs' summary.json files"

#: The quantities each paper experiment's criterion reads (dotted paths into
#: ``measured``; ``{key}`` is that string of ``measured``); the studies beyond the paper
#: list every estimate they hold.
HEADLINE: dict[str, tuple[str, ...]] = {
    "case1": ("final.preferred", "final.tied", "final.expected_minus_best_other",
              "final.preferred_minus_expected"),
    "case2": ("before_switch.preferred", "before_switch.tied",
              "before_switch.expected_minus_best_other",
              "before_switch.preferred_minus_expected", "at_end.preferred", "at_end.tied",
              "at_end.expected_minus_best_other", "at_end.preferred_minus_expected"),
    "premise": ("case1.wait_for_pass_minus.blocking", "case1.wait_for_pass_minus.intercept",
                "case1.operator_alone_all_trials",
                "case2.before_switch.wait_for_pass_minus_blocking",
                "case2.after_switch.blocking_minus_wait_for_pass"),
    "sim-human": ("learning_minus_baseline_goal_difference_second_half",),
    "two-operators": ("rise_over_60_games",
                      "learning_minus_baseline_goal_difference_second_half"),
    "headroom": ("best_fixed", "policies.{best_fixed}", "policies.uniform"),
}
#: An estimate's point value, under the names the studies use, and its interval's ends.
POINT_KEYS = ("mean", "rate", "difference", "rise", "slope", "goal_difference")
END_KEYS = (("low", "high"), ("ci_low", "ci_high"))
#: Parts of ``measured`` too detailed for one table cell (the per-action breakdowns).
SKIPPED = ("per_action", "spread", "q_mean", "tied")
MAX_ESTIMATES = 6


class ClaimsError(ValueError):
    """A folder or file that holds no experiment's summary."""


def _number(x: Any, signed: bool = False) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, bool) or not isinstance(x, int | float):
        return str(x)
    if isinstance(x, int):
        return f"{x:+d}" if signed else str(x)
    return f"{x:+.2f}" if signed else f"{x:.2f}"


def estimate(value: Any, signed: bool = False) -> str | None:
    """``0.12 [-0.05, 0.29]`` for a dict holding a point value and its interval (signs
    shown for a difference, a rise or a slope, or with ``signed``), followed by ``(detects
    D)`` where it carries the smallest effect its run detects; None for anything else."""
    if not isinstance(value, Mapping):
        return None
    point = next((k for k in POINT_KEYS if k in value), None)
    ends = next((e for e in END_KEYS if all(k in value for k in e)), None)
    if point is None or ends is None:
        return None
    signed = signed or point in ("difference", "rise", "slope")
    low, high = (_number(value[k], signed) for k in ends)
    text = f"{_number(value[point], signed)} [{low}, {high}]"
    detects = value.get("detectable_effect")
    if isinstance(detects, int | float) and math.isfinite(detects):
        text += f" (detects {detects:.2f})"
    return text


def _estimates(measured: Any, prefix: str = "") -> Iterator[tuple[str, str]]:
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


MISSING = object()


def _at(measured: Any, path: str) -> Any:
    for key in path.split("."):
        if not isinstance(measured, Mapping) or key not in measured:
            return MISSING
        measured = measured[key]
    return measured


def measured_cell(experiment: str, measured: Any) -> str:
    """The criterion's quantities of one run, ``; ``-separated. A quantity that does not
    apply (``null``, such as Q(preferred) - Q(expected) when the expected action is the
    preferred one) and an empty ``tied`` list are left out; one the summary lacks shows
    as ``-``."""
    if measured is None:
        return "not measured"
    if experiment in HEADLINE:
        names = {k: v for k, v in measured.items() if isinstance(v, str)} \
            if isinstance(measured, Mapping) else {}
        parts = []
        for template in HEADLINE[experiment]:
            try:
                path = template.format(**names)
            except KeyError:
                path = template
            value = _at(measured, path)
            if value is None or (path.endswith(".tied") and not value):
                continue
            if value is MISSING:
                value = None
            text = (estimate(value, "minus" in path) if isinstance(value, Mapping)
                    else _plain(value) if isinstance(value, list) else value)
            parts.append(f"{path} {'-' if text is None else text}")
        return "; ".join(parts)
    found = list(_estimates(measured))
    more = len(found) - MAX_ESTIMATES
    cells = [f"{p} {t}" for p, t in found[:MAX_ESTIMATES]]
    return "; ".join(cells + ([f"(+{more} more)"] if more > 0 else [])) or "-"


def _plain(value: Any) -> str:
    if isinstance(value, Mapping):
        return ", ".join(f"{k}: {_plain(v)}" for k, v in value.items())
    if isinstance(value, list | tuple):
        return "/".join(map(str, value))
    return "-" if value is None else str(value)


def sizes_cell(sizes: Any) -> str:
    """``seeds 5, trials_per_seed 60``: the sizes run, ``(quick)`` for a smoke run."""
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
    if not isinstance(summary["experiment"], str):
        raise ClaimsError(f"{source}: 'experiment' is not a name")
    as_declared = summary.get("size_as_declared")
    return {"run": source, "experiment": str(summary["experiment"]),
            "expected": _plain(summary.get("expected")),
            "measured": measured_cell(summary["experiment"], summary["measured"]),
            "sizes": sizes_cell(summary.get("sizes")),
            "as declared": {True: "yes", False: "no", None: "-"}.get(as_declared, "-"),
            "verdict": _plain(summary["verdict"])}


UNFINISHED = "unfinished (checkpoints, no summary.json yet)"


def summaries(paths: list[Path]) -> list[tuple[Path, dict | None, bool]]:
    """(run folder, summary or None for an unfinished run, named on the command line) of
    each path: a run folder, a summary.json, or a study folder whose sub-folders are
    runs."""
    found: list[tuple[Path, bool]] = []
    for p in paths:
        if p.is_file():
            found.append((p, True))
        elif (p / "summary.json").is_file():
            found.append((p / "summary.json", True))
        elif p.is_dir():
            inside = [(d / "summary.json", False) for d in sorted(p.iterdir())
                      if (d / "summary.json").is_file() or any(d.glob("runs/*.ckpt"))]
            if not inside:
                raise ClaimsError(f"{p}: no summary.json in it or in its sub-folders")
            found.extend(inside)
        else:
            raise ClaimsError(f"{p}: no such file or folder")
    out: list[tuple[Path, dict | None, bool]] = []
    for f, named in found:
        if not f.is_file():
            out.append((f.parent, None, named))
            continue
        try:
            summary = json.loads(f.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise ClaimsError(f"{f}: unreadable summary ({e})") from None
        if not isinstance(summary, dict):
            raise ClaimsError(f"{f}: not a JSON object")
        out.append((f.parent, summary, named))
    return out


def progress(folder: Path) -> str:
    """``365 games or trials in 4 checkpoints``: how far an unfinished run has got (its
    checkpoints read as data, :func:`irss_mj.runs.read_checkpoint`)."""
    from irss_mj.runs import CheckpointError, read_checkpoint

    files = sorted(folder.glob("runs/*.ckpt"))
    try:
        done = sum(len(read_checkpoint(f).rows) for f in files)
    except CheckpointError as e:
        return f"unreadable checkpoint: {e}"
    return f"{done} games or trials in {len(files)} checkpoints"


def table(paths: list[Path]) -> str:
    """The Markdown claims table of ``paths``. A summary without the verdict keys found in
    a study folder (``skills``) is left out with a note on stderr; named, it is an error."""
    rows = []
    for folder, summary, named in summaries(paths):
        if summary is None:
            rows.append({"run": folder.name, "experiment": "-", "expected": "-",
                         "measured": progress(folder), "sizes": "-",
                         "as declared": "-", "verdict": UNFINISHED})
        elif "verdict" not in summary and not named:
            print(f"note: {folder.name}: no verdict keys, left out", file=sys.stderr)
        else:
            rows.append(row(summary, folder.name))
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
