"""``tankpilot keygen``: make a signing key file for a model's link, random or from a
passphrase (the key MAVProxy's ``signing key PASSPHRASE`` makes, so a lab can sign from
MAVProxy too)."""

from __future__ import annotations

import argparse
import getpass
import sys
from pathlib import Path
from typing import Any

from shared.protocol.signing import (
    KeyFileError,
    PassphraseError,
    generate_key_file,
    passphrase_key,
    write_key_file,
)

#: Below this length a passphrase is warned of (not refused): an overheard frame lets anyone
#: test guesses offline, and 20 random letters or digits are about 100 bits (assumption: the
#: lab picks it at random; a phrase of words needs to be longer).
SHORT_PASSPHRASE = 20


def register(sub: Any) -> None:
    p = sub.add_parser(
        "keygen",
        help="write a 32-byte MAVLink signing key file (mode 0600), random or from a passphrase",
        description="Write a signing key as 64 hex characters, readable by its owner only. "
        "Copy the same file to the boat and the shore station; the profile's "
        "link.signing_key_file names it. By default the key is random. With --passphrase "
        "(asked for twice, not echoed) or --passphrase-stdin (the first line of standard "
        "input) it is the SHA-256 of the passphrase: the key MAVProxy's "
        "'signing key PASSPHRASE' command makes, so MAVProxy can sign for the boat too.",
    )
    p.add_argument("path", help="where to write the key")
    p.add_argument("--force", action="store_true", help="overwrite an existing key file")
    source = p.add_mutually_exclusive_group()
    source.add_argument(
        "--passphrase",
        action="store_true",
        help="make the key from a passphrase asked for at the terminal",
    )
    source.add_argument(
        "--passphrase-stdin",
        action="store_true",
        help="make the key from the passphrase on the first line of standard input",
    )
    p.set_defaults(handler=run)


def _read_passphrase(args: argparse.Namespace) -> str:
    if args.passphrase_stdin:
        line = sys.stdin.readline()
        return line[:-1] if line.endswith("\n") else line
    first = getpass.getpass("passphrase: ")
    if getpass.getpass("the same passphrase again: ") != first:
        raise PassphraseError("the two passphrases differ; nothing was written")
    return first


def run(args: argparse.Namespace) -> int:
    if not (args.passphrase or args.passphrase_stdin):
        generate_key_file(args.path, overwrite=args.force)
        print(f"wrote signing key {args.path}")
        return 0
    if Path(args.path).exists() and not args.force:  # before asking for anything
        raise KeyFileError(f"{args.path}: exists; refusing to overwrite a signing key")
    passphrase = _read_passphrase(args)
    key = passphrase_key(passphrase)
    write_key_file(args.path, key, overwrite=args.force)
    print(f"wrote signing key {args.path} from the passphrase (MAVProxy: signing key ...)")
    if len(passphrase) < SHORT_PASSPHRASE:
        print(
            f"tankpilot: warning: the passphrase is {len(passphrase)} characters; anyone who "
            "overhears the radio can test guesses against a signed frame, so use at least "
            f"{SHORT_PASSPHRASE} random characters",
            file=sys.stderr,
        )
    return 0
