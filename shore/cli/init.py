"""``tankpilot init model|tank``: write a commented profile a new hull or tank starts from.

The values and their comments come from :mod:`shore.cli.init_profile`; this module reads the
arguments, refuses bad ones in one line (exit 2) and writes the file, never over an
existing one without ``--force``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from shared.config.model.profile import NAME_PATTERN
from shore.cli.init_profile import (
    InitError,
    Particulars,
    TankDimensions,
    model_draft,
    tank_draft,
)


def register(sub: Any) -> None:
    p = sub.add_parser(
        "init",
        help="write a commented model profile or tank file to start from",
        description="Write a model profile from the hull's principal particulars (estimated "
        "hydrodynamics, starting gains designed on its Nomoto model, sonar mounts placed for "
        "the hull), or a tank file from its dimensions. Every value says where it comes from.",
    )
    what = p.add_subparsers(dest="init_what", metavar="WHAT", required=True)
    m = what.add_parser("model", help="a model profile from L, B, d and C_b")
    m.add_argument("name", help="the model's name (letters, digits, _ . -)")
    m.add_argument("--length", type=float, required=True, help="L_pp (m)")
    m.add_argument("--beam", type=float, required=True, help="B (m)")
    m.add_argument("--draught", type=float, required=True, help="d, mean draught (m)")
    m.add_argument("--cb", type=float, required=True, help="block coefficient C_b")
    m.add_argument("--tank", help="also check the model fits this tank (built-in name or path)")
    m.add_argument("--out", type=Path, help="file to write (default: NAME.toml)")
    m.add_argument("--force", action="store_true", help="overwrite an existing file")
    m.set_defaults(handler=run_model)
    t = what.add_parser("tank", help="a tank file from its dimensions")
    t.add_argument("name", help="the tank's name")
    t.add_argument("--length", type=float, required=True, help="length from the LRF end (m)")
    t.add_argument("--width", type=float, required=True, help="width at the waterline (m)")
    t.add_argument("--depth", type=float, required=True, help="water depth (m)")
    t.add_argument("--wall-top", type=float, default=0.6, help="wall top above water (m)")
    t.add_argument("--out", type=Path, help="file to write (default: NAME.toml)")
    t.add_argument("--force", action="store_true", help="overwrite an existing file")
    t.set_defaults(handler=run_tank)


def _target(args: argparse.Namespace) -> Path:
    import re

    if not re.match(NAME_PATTERN, args.name):
        raise InitError(
            f"name {args.name!r}: allowed letters, digits and _ . - (at most 64, "
            "starting with a letter or digit)"
        )
    out: Path = args.out if args.out is not None else Path(f"{args.name}.toml")
    if out.exists() and not args.force:
        raise InitError(f"{out} exists: give --force to overwrite it, or another --out")
    return out


def run_model(args: argparse.Namespace) -> int:
    out = _target(args)
    draft = model_draft(Particulars(args.name, args.length, args.beam, args.draught, args.cb))
    if args.tank:
        from shared.config import check_model_in_tank, load_tank

        tank = load_tank(args.tank)
        check_model_in_tank(draft.profile, tank, source=f"model {args.name} in tank {tank.name}")
    out.write_text(draft.text, encoding="utf-8")
    k, t = draft.nomoto.K_per_s, draft.nomoto.T_s
    print(f"wrote {out}: model {args.name}, Nomoto K = {k:.3g} 1/s, T = {t:.3g} s")
    print(f"next: tankpilot check --model {out}" + (f" --tank {args.tank}" if args.tank else ""))
    return 0


def run_tank(args: argparse.Namespace) -> int:
    out = _target(args)
    tank, text = tank_draft(
        TankDimensions(args.name, args.length, args.width, args.depth, args.wall_top)
    )
    out.write_text(text, encoding="utf-8")
    print(f"wrote {out}: tank {tank.name}, {tank.length_m:g} × {tank.width_m:g} m")
    return 0
