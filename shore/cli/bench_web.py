"""``tankpilot bench --only web.live``: the dashboard's live page in headless Chromium while
the station streams a run at the boat's full telemetry rate.

The station (``shore.api.app.build_app``, a SQLite store in a temporary folder, no link) runs
on uvicorn on 127.0.0.1 (an ephemeral port), with the trawler, the ETSIN tank and a run
stored; the live page at 1280×800 shows that run. This thread plays the link: it puts the
boat's full-rate stream (``shore.live.telemetry_load``: ≈ 49 values a second) into the live
hub in real time, each value stamped with the wall time it is handed over, as the link
stamps its arrival.

- **Browser CPU**: the CPU time of every Chromium process of this run (the browser, the
  renderer, the GPU process in software, the utility processes; from ``/proc``) over
  :data:`WINDOW_S` of wall time, as a share of one core, :data:`REPEATS` times.
- **Sample to chart**: for each LOCAL_POSITION_NED, the time from its hand-over to the hub
  to the end of the animation frame that drew it on the speed chart (the page notes it when
  ``window.__tankpilotDelays`` is an array: ``web/js/chart.js``), p50 / p95 / max. Both
  times are this machine's clock. Compositing the frame to the screen comes after.

Needs Playwright (the test extra) and Chromium at ``/usr/bin/chromium``.
"""

from __future__ import annotations

import dataclasses
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

WINDOW_S = 10.0
REPEATS = 3
#: The system Chromium (Debian's package) and its flags for a headless run on a machine
#: without a GPU or a sandbox; the dashboard's browser tests (tests/web) launch it the same way.
CHROMIUM = Path("/usr/bin/chromium")
FLAGS = [
    "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--no-first-run",
]  # fmt: skip
_TOKEN = "bench-operator-token-000000000000000000000"


def _chromium_cpu_s() -> float:
    """CPU seconds (user + system) of every Chromium process below this one."""
    tick = os.sysconf("SC_CLK_TCK")
    parent: dict[int, int] = {}
    cpu: dict[int, float] = {}
    names: dict[int, str] = {}
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            stat = Path(entry.path, "stat").read_text()
        except OSError:
            continue
        pid = int(entry.name)
        name_end = stat.rindex(")")
        names[pid] = stat[stat.index("(") + 1 : name_end]
        fields = stat[name_end + 2 :].split()
        parent[pid] = int(fields[1])
        cpu[pid] = (int(fields[11]) + int(fields[12])) / tick
    me = os.getpid()

    def below_me(pid: int) -> bool:
        while pid > 1:
            pid = parent.get(pid, 0)
            if pid == me:
                return True
        return False

    return sum(c for pid, c in cpu.items() if "chrom" in names[pid] and below_me(pid))


class _Feeder(threading.Thread):
    """The link's part: the full stream into the hub in real time, stamped at hand-over."""

    def __init__(self, station: Any, seconds: int) -> None:
        super().__init__(name="bench-feeder", daemon=True)
        self.station = station
        self.seconds = seconds
        self.stop = threading.Event()

    def run(self) -> None:
        from shore.live.keys import TextLog, as_json, key_of
        from shore.live.telemetry_load import samples

        texts = TextLog()
        stream = samples(self.seconds)
        t0 = next(s.boat_t_s for s in stream if s.boat_t_s is not None)
        last = t0
        start = time.monotonic()
        for smp in stream:
            # values without a boat time (the radio's status) go with the one before
            last = smp.boat_t_s if smp.boat_t_s is not None else last
            due = start + last - t0
            if self.stop.wait(max(0.0, due - time.monotonic())):
                return
            now = time.time()
            smp = dataclasses.replace(smp, recv_utc_s=now, utc_s=now)
            key = key_of(smp.value)
            if key == "texts":
                self.station.hub.publish(key, texts.add(smp))
            elif key is not None:
                self.station.hub.publish(key, as_json(smp))


def bench_web(window_s: float = WINDOW_S, repeats: int = REPEATS) -> dict[str, float]:
    import httpx
    import uvicorn
    from playwright.sync_api import sync_playwright

    from shared.config import loads_config
    from shared.config.builtin import resolve_model_path, resolve_tank_path
    from shared.config.shore import ShoreConfig, resolve_shore_paths
    from shore.api.app import build_app

    if not CHROMIUM.exists():
        raise RuntimeError(f"web.live needs Chromium at {CHROMIUM}")
    folder = Path(tempfile.mkdtemp(prefix="tankpilot-bench-web-"))
    config = resolve_shore_paths(
        loads_config(f'[store]\ndata_dir = "{folder}"\n', ShoreConfig), folder / "shore.toml"
    )
    app = build_app(config, _TOKEN)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning"))
    thread = threading.Thread(target=server.run, name="bench-uvicorn", daemon=True)
    thread.start()
    while not server.started:
        if not thread.is_alive():
            raise RuntimeError("uvicorn did not start")
        time.sleep(0.02)
    url = f"http://127.0.0.1:{server.servers[0].sockets[0].getsockname()[1]}"
    toml = {"Authorization": f"Bearer {_TOKEN}", "Content-Type": "application/toml"}
    with httpx.Client(base_url=url, timeout=30.0) as c:
        mid = c.post("/api/models", content=resolve_model_path("trawler").read_text(), headers=toml)
        tid = c.post("/api/tanks", content=resolve_tank_path("etsin-upm").read_text(), headers=toml)
        settings = {"speed_mps": 0.8, "start_x_m": 2.0, "end_x_m": 90.0}
        run = c.post(
            "/api/runs",
            json={"model_id": mid.json()["id"], "tank_id": tid.json()["id"], "settings": settings},
            headers={"Authorization": f"Bearer {_TOKEN}"},
        ).json()
    feeder = _Feeder(app.state.station, seconds=int(2 + repeats * (window_s + 2) + 10))
    cpu: list[float] = []
    delays: list[float] = []
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=FLAGS, headless=True)
            try:
                page = browser.new_page(viewport={"width": 1280, "height": 800})
                page.add_init_script(
                    f"window.__tankpilotDelays = []; "
                    f"sessionStorage.setItem('tankpilot.run', '{run['id']}');"
                )
                page.goto(f"{url}/#/live")
                page.wait_for_selector("#run-status")
                feeder.start()
                page.wait_for_function("window.__tankpilotDelays.length > 5")
                for _ in range(repeats):
                    page.evaluate("window.__tankpilotDelays.length = 0")
                    cpu0, wall0 = _chromium_cpu_s(), time.monotonic()
                    time.sleep(window_s)  # the window measured: wall time is the denominator
                    cpu1, wall1 = _chromium_cpu_s(), time.monotonic()
                    cpu.append(100.0 * (cpu1 - cpu0) / (wall1 - wall0))
                    delays.extend(page.evaluate("window.__tankpilotDelays.slice()"))
            finally:
                browser.close()
    finally:
        feeder.stop.set()
        server.should_exit = True
        thread.join(timeout=30.0)
    ms = sorted(1000.0 * d for d in delays)
    return dict(
        browser_cpu_pct_of_core_min=min(cpu),
        browser_cpu_pct_of_core_median=statistics.median(cpu),
        browser_cpu_pct_of_core_max=max(cpu),
        sample_to_chart_ms_p50=ms[len(ms) // 2],
        sample_to_chart_ms_p95=ms[min(len(ms) - 1, int(0.95 * len(ms)))],
        sample_to_chart_ms_max=ms[-1],
        samples_drawn=float(len(ms)),
    )
