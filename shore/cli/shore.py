"""``tankpilot shore --config shore.toml``: the station for a real boat on a serial radio.

Loads ``shore.toml`` (one line naming the file, the setting and what is allowed when
anything is wrong, exit status 2), opens the store (migrating it to the newest schema),
starts the link and serves the API, the live WebSocket and the dashboard, printing the URL
and the operator token. Ctrl-C or SIGTERM stop it; a run in progress goes on on the boat and
is followed again at the next start (docs/SHORE.md).
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any

from shared.config import load_config
from shared.config.shore import ShoreConfig, resolve_shore_paths
from shore.api.app import build_app
from shore.api.security import new_token
from shore.cli.serve import StationServer


def register(sub: Any) -> None:
    p = sub.add_parser(
        "shore",
        help="run the shore station (the boat's radio, the run store, the API, the live view)",
        description="The shore station: talks MAVLink to the boat over the telemetry radio, "
        "records every run, serves the API and the dashboard. Binds 127.0.0.1 unless --host "
        "(or server.host) says otherwise. docs/SHORE.md.",
    )
    p.add_argument("--config", required=True, help="the station's shore.toml")
    add_server_options(p)
    p.set_defaults(handler=run)


def add_server_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", help="address to listen on (default: server.host, 127.0.0.1)")
    p.add_argument("--port", type=int, help="TCP port (default: server.port; 0: any free)")
    p.add_argument(
        "--log-level",
        default="info",
        choices=["debug", "info", "warning", "error"],
        help="what the station logs (default: info)",
    )


def with_overrides(cfg: ShoreConfig, host: str | None, port: int | None) -> ShoreConfig:
    """``cfg`` with ``--host`` and ``--port`` applied, re-validated."""
    server = cfg.server.model_dump()
    if host is not None:
        server["host"] = host
    if port is not None:
        server["port"] = port
    data = {**cfg.model_dump(), "server": server}
    from shared.config.loader import parse_config

    return parse_config(data, ShoreConfig, "command line")


def setup_logging(level: str) -> None:
    logging.basicConfig(
        level=getattr(logging, level.upper()),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )


def announce(url: str, token: str, generated: bool) -> None:
    print(f"tankpilot shore station: {url}", flush=True)
    where = "made for this start" if generated else "server.token"
    print(f"operator token ({where}): {token}", flush=True)


def run(args: argparse.Namespace) -> int:
    from onboard.twin.sim_twin import SimTwin
    from shore.runs.ground import LINK_ERRORS, ground_station

    path = Path(args.config)
    cfg = with_overrides(
        resolve_shore_paths(load_config(path, ShoreConfig), path), args.host, args.port
    )
    setup_logging(args.log_level)
    token = cfg.server.token or new_token()
    app = build_app(
        cfg, token, link_factory=ground_station, link_errors=LINK_ERRORS, twin=SimTwin()
    )
    server = StationServer(app, cfg.server.host, cfg.server.port)
    server.run(lambda url: announce(url, token, cfg.server.token is None))
    return 0
