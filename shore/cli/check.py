"""``tankpilot check``: validate model, tank and run files before a campaign."""

from __future__ import annotations

import argparse
from typing import Any

from shared.config import (
    ConfigError,
    builtin_model_names,
    builtin_tank_names,
    check_model_in_tank,
    check_run,
    load_model,
    load_run,
    load_tank,
    model_tank_warnings,
)


def register(sub: Any) -> None:
    p = sub.add_parser(
        "check",
        help="validate a model profile, a tank and a run file, alone or together",
        description="Load each file given, report every problem (file, field, value, allowed "
        "range), and check that the model fits the tank and the run is possible. Built-in "
        f"models: {', '.join(builtin_model_names())}; tanks: {', '.join(builtin_tank_names())}.",
    )
    p.add_argument("--model", help="model profile: a built-in name or a .toml path")
    p.add_argument("--tank", help="tank: a built-in name or a .toml path")
    p.add_argument("--run", help="run file (.toml); needs --model and --tank")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if not (args.model or args.tank or args.run):
        raise ConfigError.single("tankpilot check", "", None, "give --model, --tank or --run")
    model = load_model(args.model) if args.model else None
    tank = load_tank(args.tank) if args.tank else None
    if model is not None:
        print(f"model {model.name}: ok" + (" (illustrative values)" if model.illustrative else ""))
    if tank is not None:
        print(f"tank {tank.name}: ok" + (" (illustrative values)" if tank.illustrative else ""))
    if model is not None and tank is not None:
        check_model_in_tank(model, tank, source=f"model {model.name} in tank {tank.name}")
        print(f"model {model.name} fits tank {tank.name}")
        for w in model_tank_warnings(model, tank):
            print(f"warning: model {model.name} in tank {tank.name}: {w}")
    if args.run:
        if model is None or tank is None:
            raise ConfigError.single(args.run, "", None, "checking a run needs --model and --tank")
        from onboard.twin.checks import stop_distance  # the simulator: only for a run

        run_cfg = load_run(args.run)
        check_run(model, tank, run_cfg, source=args.run, stop_distance_m=stop_distance(model))
        print(f"run {args.run}: ok")
    return 0
