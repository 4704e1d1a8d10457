"""``python -m sysid COMMAND``: parameters, recording, fitting and validation.

Bad arguments or an unusable input file print one line on stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

EXIT_USAGE = 2
COMMANDS = ("params", "record", "fit", "validate")


class UsageError(ValueError):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump, exit 2
        raise UsageError(message)


def main(argv: list[str] | None = None) -> int:
    parser = _Parser(prog="python -m sysid",
                     description="Fit wheel and ball parameters with mujoco.sysid.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    modules = {}
    for name in COMMANDS:
        modules[name] = importlib.import_module(f"sysid.{name}")
        modules[name].add_parser(sub)
    try:
        args = parser.parse_args(argv)
        return int(modules[args.command].run(args) or 0)
    except ValueError as e:  # RecordingError, ParameterError, UsageError, bad JSON ...
        print(f"sysid: error: {str(e).splitlines()[0] if str(e) else type(e).__name__}",
              file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
