"""``python -m experiments NAME --out DIR [--seed N] [--seeds K] [--games N] [--resume]
[--quick]``: run one experiment (``--help`` lists them).

An experiment module is imported only once its command line has parsed (it imports the
simulation): ``HELP`` and ``DEFAULTS``, all the parser needs, are read from the modules'
source, so ``--help`` and a bad argument answer at once.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import sys
from pathlib import Path
from types import SimpleNamespace

from experiments import EXPERIMENTS
from experiments._common import OneLineParser, add_common_arguments


def declared(module_name: str) -> SimpleNamespace:
    """An experiment module's ``HELP`` and ``DEFAULTS``, read from its source without
    importing it (what its command line needs), and whether it adds options of its own
    (an ``add_arguments(parser)`` function)."""
    tree = ast.parse(Path(importlib.util.find_spec(module_name).origin).read_text())
    values = {node.targets[0].id: ast.literal_eval(node.value) for node in tree.body
              if isinstance(node, ast.Assign) and len(node.targets) == 1
              and isinstance(node.targets[0], ast.Name)
              and node.targets[0].id in ("HELP", "DEFAULTS")}
    values["own_arguments"] = any(isinstance(node, ast.FunctionDef)
                                  and node.name == "add_arguments" for node in tree.body)
    return SimpleNamespace(**values)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["sweep"]:  # its own command line: python -m experiments sweep CONFIG
        from experiments import sweep

        return sweep.main(argv[1:])
    if argv[:1] == ["claims"]:  # python -m experiments claims [DIR ...]: reads summaries
        from experiments import claims

        return claims.main(argv[1:])
    parser = OneLineParser(prog="python -m experiments",
                           description="Reproduce the paper's experiments (section 4) and "
                                       "the studies beyond it.",
                           epilog="python -m experiments sweep CONFIG runs a grid of "
                                  "settings x seeds (see experiments/sweep.py); "
                                  "python -m experiments claims [DIR] prints the claims "
                                  "table of the summaries in DIR (experiments/claims.py)")
    sub = parser.add_subparsers(dest="name", required=True, metavar="NAME",
                                parser_class=OneLineParser)
    chosen = next((a for a in argv if not a.startswith("-")), None)
    for name, module_name in EXPERIMENTS.items():
        meta = declared(module_name)
        p = sub.add_parser(name, help=meta.HELP, description=meta.HELP)
        if name == chosen:
            add_common_arguments(p, meta)
            if meta.own_arguments:  # options of its own: only then is it imported here
                importlib.import_module(module_name).add_arguments(p)
    args = parser.parse_args(argv)
    from experiments._common import run_experiment

    return run_experiment(importlib.import_module(EXPERIMENTS[args.name]), args)


if __name__ == "__main__":
    sys.exit(main())
