"""The shore station's configuration: ``shore.toml`` (``tankpilot shore --config shore.toml``).

One file per station, sections per concern: ``[link]`` (the telemetry radio), ``[server]``
(the web server and its operator token), ``[store]`` (the database and the data folder),
``[view]`` (the 3D tank view), ``[runs]`` (how long a silent run stays open). Every field
has a default, so an empty file is a station on the radio's udev name, on 127.0.0.1:8080,
with its data in ``/var/lib/tankpilot-shore``. ``deploy/examples/shore.toml`` is the example;
docs/SHORE.md, "Configuration", the reference.

What belongs to the model, not the station, is not here: the boat's system id, the ground
station's system id the boat listens to, and the signing key come from the model in the
store (``link.system_id``, ``link.gcs_system_id`` of its profile; the key the store keeps
for it).

Paths (``store.data_dir``) are relative to the configuration file that holds them
(:func:`resolve_shore_paths`).
"""

from __future__ import annotations

import socket
from pathlib import Path

from pydantic import ConfigDict, Field, model_validator

from shared.config.base import ConfigModel
from shared.config.onboard import LINK_SPEC_FORMS

#: Characters an operator token may use: it travels in an HTTP header and a JSON message.
TOKEN_PATTERN = r"^[A-Za-z0-9_\-.~]{16,256}$"


class ShoreLinkSettings(ConfigModel):
    """The shore's end of the telemetry link."""

    model_config = ConfigDict(json_schema_extra={"source": "rig"})

    transport: str = Field(default="serial:/dev/tankpilot/radio", min_length=1, max_length=4096)
    """The link transport: ``/dev/PORT`` or ``serial:/dev/PORT`` (the telemetry radio, at
    ``baud``), ``udpout:HOST:PORT`` (send to a boat listening there), ``udpin:HOST:PORT``
    (listen for a boat). The default is the udev name of the radio on the shore PC."""
    baud: int = Field(default=57_600, ge=1_200, le=3_000_000)
    """Serial rate of the shore's radio (bit/s); SiK radios ship at 57 600."""
    component_id: int = Field(default=190, ge=1, le=255)
    """MAVLink component id of the station (190 = MAV_COMP_ID_MISSIONPLANNER, the usual
    ground-station component)."""
    signing_link_id: int = Field(default=1, ge=0, le=255)
    """Link id the shore writes into its signatures: its own, so that its timestamp stream
    is not the boat's (which signs with ``link.signing_link_id`` of the profile, 0 by
    default)."""
    heartbeat_timeout_s: float = Field(default=3.0, gt=0.0, le=60.0)
    """The link counts as down when no boat heartbeat arrived for this long (s). Assumption:
    three missed 1 Hz heartbeats, as MAVLink ground stations usually judge a lost vehicle."""
    command_timeout_s: float = Field(default=3.0, gt=0.0, le=60.0)
    """How long a command waits for the boat's ACK, retries included (s)."""
    model: str | None = Field(default=None, min_length=1, max_length=64)
    """The model on the boat when the station starts (its name in the store): its key signs
    the link. When absent, the model of the newest run; with no run yet, the link waits until
    a run is created."""

    @model_validator(mode="after")
    def _valid(self) -> ShoreLinkSettings:
        spec = self.transport.strip()
        if not spec.startswith(("/", "serial:", "udpin:", "udpout:")):
            raise ValueError(
                f"transport = {self.transport!r} is not a transport "
                f"(allowed: {', '.join(LINK_SPEC_FORMS)})"
            )
        return self


class ShoreServerSettings(ConfigModel):
    """The web server: the API, the live WebSocket, the dashboard and the 3D view."""

    model_config = ConfigDict(json_schema_extra={"source": "choice"})

    host: str = Field(default="127.0.0.1", min_length=1, max_length=253)
    """Address to listen on. 127.0.0.1 (the default) reaches this PC only; ``0.0.0.0``
    opens the station to the lab's network (``tankpilot shore --host`` overrides it)."""
    port: int = Field(default=8080, ge=0, le=65_535)
    """TCP port (0: any free port, printed at start)."""
    token: str | None = Field(default=None, pattern=TOKEN_PATTERN)
    """The operator token every state-changing request needs (16–256 characters of
    ``A-Z a-z 0-9 _ - . ~``). When absent a new one is made at each start and printed."""


class ShoreStoreSettings(ConfigModel):
    """Where the runs are kept."""

    model_config = ConfigDict(json_schema_extra={"source": "choice"})

    data_dir: str = Field(default="/var/lib/tankpilot-shore", min_length=1, max_length=4096)
    """Folder of the station's data (created if missing): the SQLite database when
    ``database_url`` is absent, log downloads in progress, the link's signing state. Relative
    to the configuration file."""
    database_url: str | None = Field(default=None, min_length=1, max_length=4096)
    """SQLAlchemy database URL, e.g. ``postgresql+psycopg://tank@labserver/tankpilot`` for
    several tank PCs sharing one archive. When absent: ``sqlite:///<data_dir>/shore.sqlite3``
    (WAL mode)."""
    station: str | None = Field(default=None, pattern=r"^[A-Za-z0-9_.-]{1,64}$")
    """This station's name in a shared archive (1–64 of ``A-Z a-z 0-9 _ . -``): the runs it
    creates carry it, and at start it follows again and fetches the logs of its own runs
    only, never another station's. Give every station sharing a ``database_url`` its own.
    When absent: the machine's host name."""
    live_flush_interval_s: float = Field(default=0.5, gt=0.0, le=10.0)
    """Live telemetry is written in one batch this often (s). Assumption: at ≈ 50 values a
    second, half a second keeps batches large enough to cost little, and a shore crash loses
    at most this much of the live preview (the onboard log still has everything)."""

    @model_validator(mode="after")
    def _valid(self) -> ShoreStoreSettings:
        url = self.database_url
        if url is not None and "://" not in url:
            raise ValueError(
                f"database_url = {url!r} is not a database URL "
                "(allowed: sqlite:///PATH, postgresql+psycopg://USER@HOST/DB, ...)"
            )
        return self


class ShoreViewSettings(ConfigModel):
    """The 3D tank view (viser), served through the station's own port."""

    model_config = ConfigDict(json_schema_extra={"source": "choice"})

    enabled: bool = True
    """Run the view (it costs a few % of a core while telemetry flows)."""
    port: int = Field(default=0, ge=0, le=65_535)
    """Port of viser's own server on 127.0.0.1, which the station proxies under ``/view``
    (0: any free port)."""


class ShoreRunSettings(ConfigModel):
    """The run's life on the shore."""

    model_config = ConfigDict(json_schema_extra={"source": "choice"})

    silent_close_s: float = Field(default=900.0, ge=10.0, le=86_400.0)
    """A run whose boat has not been heard for this long is closed as aborted, its data kept
    (s); its onboard log is still fetched when the boat comes back. Assumption: a quarter of
    an hour covers a radio out of range while the model is recovered by hand."""
    log_download_timeout_s: float = Field(default=600.0, gt=0.0, le=86_400.0)
    """Longest a run-log download may take before it is given up and retried later (s).
    A 2-minute run's log of ≈ 700 kB takes ≈ 8 minutes at the ≈ 1.5 kB/s a 57 600-baud
    radio leaves for it (docs/LINK.md)."""


class ShoreConfig(ConfigModel):
    """A shore station (``shore.toml``)."""

    link: ShoreLinkSettings = ShoreLinkSettings()
    server: ShoreServerSettings = ShoreServerSettings()
    store: ShoreStoreSettings = ShoreStoreSettings()
    view: ShoreViewSettings = ShoreViewSettings()
    runs: ShoreRunSettings = ShoreRunSettings()


def resolve_shore_paths(config: ShoreConfig, config_file: str | Path | None) -> ShoreConfig:
    """``config`` with ``store.data_dir`` made absolute against the folder of ``config_file``
    (the current folder when None)."""
    base = Path(config_file).resolve().parent if config_file is not None else Path.cwd()
    data_dir = Path(config.store.data_dir).expanduser()
    if not data_dir.is_absolute():
        data_dir = base / data_dir
    store = config.store.model_copy(update={"data_dir": str(data_dir)})
    return config.model_copy(update={"store": store})


def station_name(config: ShoreConfig) -> str:
    """``store.station``, or the machine's host name (its first 64 characters)."""
    return config.store.station or socket.gethostname()[:64] or "station"


def database_url(config: ShoreConfig) -> str:
    """The database URL in force: the configured one, or the SQLite file in the data folder."""
    if config.store.database_url is not None:
        return config.store.database_url
    return f"sqlite:///{Path(config.store.data_dir) / 'shore.sqlite3'}"
