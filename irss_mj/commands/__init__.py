"""Subcommands of ``irss-mj``: one module each, with ``add_parser(sub)`` and ``run(args)``.

A command raises :class:`UsageError` (or ``ValueError``) for bad input; ``irss_mj.cli``
turns either into one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import math


class UsageError(Exception):
    """A bad argument or input: one line to the user, exit status 2."""


def positive_float(name: str):
    """An argparse type: a finite number > 0, named in the error."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(value) or value <= 0:
            raise argparse.ArgumentTypeError(f"{name} must be positive, got {text!r}")
        return value
    return parse


def non_negative_int(name: str):
    """An argparse type: an integer >= 0, named in the error."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if value < 0:
            raise argparse.ArgumentTypeError(f"{name} must be >= 0, got {text!r}")
        return value
    return parse
