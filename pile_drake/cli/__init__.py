"""The ``pile-drake`` command: ``parser`` declares every subcommand and its flags, the
``*_commands`` modules run them, ``checks`` holds what they check first. Heavy imports
(Drake, torch) happen inside the commands, so ``pile-drake --help`` is instant."""

from __future__ import annotations

import errno
import os
import sys

from ..util import interrupts
from ..util.faults import HardwareFault, PileFault
from ..util.files import FULL_DISK
from .checks import Interrupted, name_flags
from .loop_commands import parse_seeds
from .parser import build_parser

__all__ = ["main", "build_parser", "parse_seeds"]


def main(argv=None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit code:
    0; 2 with a one-line error for bad input; 130 with one line saying what was kept when
    interrupted (Ctrl-C, or SIGTERM, which is handled the same way); 3 with the reason when
    a run against hardware stopped (a watchdog, a refused command); 4 with the push when the
    pile simulation failed (a piece through the board or flown off, a non-finite value)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    with interrupts.handling():
        try:
            return args.func(args)
        except HardwareFault as fault:
            print(f"pile-drake: stopped: {fault}; the arm was told to hold", file=sys.stderr)
            if argv is None:
                # As the command, exit now: the arm holds and the result is written, and
                # tearing down the interpreter (Drake, torch) would take another ~0.3 s.
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(3)
            return 3
        except PileFault as fault:
            print(f"pile-drake: stopped: {fault}", file=sys.stderr)
            return 4
        except Interrupted as stop:
            print(f"pile-drake: interrupted: {stop}", file=sys.stderr)
            return 130
        except BaseException as err:
            # Explicit, not interrupts.keep_finished: the last resort maps what is left to
            # an exit code, and the interrupt test must come between the handlers above
            # (a command's own Interrupted wins) and bad input's exit 2 (a ValueError that
            # an interrupt surfaced as is an interrupt).
            if interrupts.is_interrupt(err):
                print("pile-drake: interrupted before anything was finished; nothing was written", file=sys.stderr)
                return 130
            if isinstance(err, (ValueError, FileNotFoundError)):
                print(f"pile-drake: error: {name_flags(str(err), args)}", file=sys.stderr)
                return 2
            if isinstance(err, OSError) and err.errno in RESOURCE_ERRORS:
                print(f"pile-drake: error: {resource_message(err)}", file=sys.stderr)
                return 2
            raise


# A full disk, a quota or a read-only file system met mid-work: the user's to fix, not a
# bug. Every writer writes whole files or nothing (util/files.atomic_path), so what is on
# disk is still good and a rerun after freeing space carries on.
RESOURCE_ERRORS = (*FULL_DISK, errno.EROFS)


def resource_message(err: OSError) -> str:
    """One line for a write that the file system refused: what and where."""
    where = f" writing {err.filename!r}" if err.filename else ""
    cause = {errno.ENOSPC: "no space left on the device", errno.EDQUOT: "the disk quota is exceeded"}.get(
        err.errno, os.strerror(err.errno).lower()
    )
    return f"{cause}{where}; nothing half-written was left: free space and run the same command again"
