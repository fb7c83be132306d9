"""``tankpilot``: the operator's command line.

Each subcommand lives in its own module with a ``register(subparsers)`` function. Errors a user
can fix (a bad configuration file, a bad argument) print one message and exit with status 2,
never a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from onboard.sim.errors import SimulationDiverged
from shared.config import ConfigError
from shared.protocol.signing import KeyFileError, PassphraseError
from shore.cli import bench, check, demo, docs, identify, init, keygen, shore, sim, tune
from shore.cli.demo import DemoError
from shore.cli.init_profile import InitError


class UsageError(Exception):
    """A command-line mistake the user can fix; the message says how."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tankpilot",
        description="Free-running ship model tests in a towing tank: simulator, tuner, "
        "shore station.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in (check, init, keygen, sim, bench, tune, identify, shore, demo, docs):
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    handler = getattr(args, "handler", None)
    if handler is None:
        parser.print_help()
        return 2
    try:
        return int(handler(args))
    except (
        ConfigError,
        KeyFileError,
        PassphraseError,
        UsageError,
        SimulationDiverged,
        DemoError,
        InitError,
    ) as exc:
        print(f"tankpilot: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tankpilot: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of our output went away (`... --json | head`): not an error of ours;
        # point stdout at /dev/null so the interpreter's final flush does not complain
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, what a shell reports for a program killed by it
    except OSError as exc:  # a file or folder the user named cannot be read or written
        where = f" {exc.filename}" if exc.filename else ""
        print(f"tankpilot:{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
