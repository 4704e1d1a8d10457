"""The ``irss-mj`` command: the library's own jobs, one module each in
:mod:`irss_mj.commands`.

Bad arguments or input print one line naming the problem and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from irss_mj.commands import UsageError

EXIT_USAGE = 2

#: Subcommand name -> module in irss_mj.commands (with add_parser(sub) and run(args)).
COMMANDS = {"match": "irss_mj.commands.match",
            "render": "irss_mj.commands.render",
            "play": "irss_mj.commands.play",
            "bench": "irss_mj.commands.bench"}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump, exit 2
        raise UsageError(message)


def build_parser() -> tuple[argparse.ArgumentParser, dict]:
    parser = _Parser(prog="irss-mj", description="Interactive robot soccer in MuJoCo.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    modules = {name: importlib.import_module(path) for name, path in COMMANDS.items()}
    for module in modules.values():
        module.add_parser(sub)
    return parser, modules


def main(argv: list[str] | None = None) -> int:
    try:
        parser, modules = build_parser()
        args = parser.parse_args(argv)
        return int(modules[args.command].run(args) or 0)
    except (UsageError, ValueError) as e:
        print(f"irss-mj: error: {e}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
