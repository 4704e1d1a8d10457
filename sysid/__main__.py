"""``python -m sysid COMMAND``: parameters, recording, fitting and validation.

Bad arguments or an unusable input file print one line on stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

EXIT_USAGE = 2
#: Command -> its one line of help; the module ``sysid.<command>`` (add_parser, run) is
#: imported only for the command asked for, so ``--help`` and ``params`` stay quick.
COMMANDS = {"params": "list the identifiable parameters",
            "record": "simulate the targeted experiments into a recording",
            "fit": "fit parameters to recordings",
            "validate": "RMSE on held-out recordings: fitted vs nominal"}


class UsageError(ValueError):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump, exit 2
        raise UsageError(message)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = _Parser(prog="python -m sysid",
                     description="Fit wheel and ball parameters with mujoco.sysid.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    chosen = next((a for a in argv if not a.startswith("-")), "")
    module = None
    for name, help_line in COMMANDS.items():
        if name == chosen:
            module = importlib.import_module(f"sysid.{name}")
            module.add_parser(sub)
        else:
            sub.add_parser(name, help=help_line)
    try:
        args = parser.parse_args(argv)
        return int(module.run(args) or 0)
    except ValueError as e:  # RecordingError, ParameterError, UsageError, bad JSON ...
        print(f"sysid: error: {str(e).splitlines()[0] if str(e) else type(e).__name__}",
              file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
