"""The ``pile-drake`` command: ``parser`` declares every subcommand and its flags, the
``*_commands`` modules run them. Heavy imports (Drake, torch) happen inside the commands,
so ``pile-drake --help`` is instant."""

from __future__ import annotations

import sys

from .loop_commands import parse_seeds
from .parser import build_parser

__all__ = ["main", "build_parser", "parse_seeds"]


def main(argv=None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit code:
    0, or 2 with a one-line error for bad input."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as err:
        print(f"pile-drake: error: {err}", file=sys.stderr)
        return 2


