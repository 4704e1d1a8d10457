"""``python -m experiments NAME --out DIR [--seed N] [--seeds K] [--games N] [--resume]
[--quick]``: run one experiment (``--help`` lists them)."""

from __future__ import annotations

import importlib
import sys

from experiments import EXPERIMENTS
from experiments._common import OneLineParser, add_common_arguments, run_experiment


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["sweep"]:  # its own command line: python -m experiments sweep CONFIG
        from experiments import sweep

        return sweep.main(argv[1:])
    parser = OneLineParser(prog="python -m experiments",
                                     description="Reproduce the paper's experiments (section "
                                                 "4) and the studies beyond it.",
                                     epilog="python -m experiments sweep CONFIG runs a grid "
                                            "of settings x seeds (see experiments/sweep.py)")
    sub = parser.add_subparsers(dest="name", required=True, metavar="NAME",
                                parser_class=OneLineParser)
    modules = {}
    for name, module_name in EXPERIMENTS.items():
        module = importlib.import_module(module_name)
        modules[name] = module
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        add_common_arguments(p, module)
        getattr(module, "add_arguments", lambda _: None)(p)  # its own options
    args = parser.parse_args(argv)
    return run_experiment(modules[args.name], args)


if __name__ == "__main__":
    sys.exit(main())
