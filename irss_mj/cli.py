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


def build_parser(argv: list[str] | None = None) -> tuple[argparse.ArgumentParser, dict]:
    """The parser and the command modules. With ``argv`` only the command it names gets
    its full parser (the others a line of help), so ``irss-mj --help`` and a command's
    argument errors import nothing of the simulation: a command imports what it needs in
    ``run``."""
    parser = _Parser(prog="irss-mj", description="Interactive robot soccer in MuJoCo.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    chosen = None if argv is None else next((a for a in argv if not a.startswith("-")), "")
    modules = {name: importlib.import_module(path) for name, path in COMMANDS.items()}
    for name, module in modules.items():
        if chosen is None or name == chosen:
            module.add_parser(sub)
        else:
            sub.add_parser(name, help=module.HELP)
    return parser, modules


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        parser, modules = build_parser(argv)
        args = parser.parse_args(argv)
        return int(modules[args.command].run(args) or 0)
    except (UsageError, ValueError) as e:
        print(f"irss-mj: error: {e}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
