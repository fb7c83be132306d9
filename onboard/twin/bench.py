"""``twin.preview_100s`` of ``tankpilot bench``: a 100 s run's preview, cold and warm.

The run: the trawler in the ETSIN tank at 0.5 m/s, released from rest at 5 m, the run's end
at 55 m (about 100 s of running), then the braking stop. Cold: the first preview of a profile
in a fresh process, which also works out the model's quantities (the Nomoto zig-zag, the
speed → rps table, the braking table; cached after). Warm: a second preview of the same
profile, as when a setpoint changes. The issue's figure: within 5 s. The CPU time beside
the wall time tells a loaded machine from a slow preview.
"""

from __future__ import annotations

import time

from onboard.twin.preview import predict
from shared.config import RunConfig, load_model, load_tank

#: The benchmark run (the module docstring).
SPEED_MPS = 0.5
START_X_M = 10.0
END_X_M = 55.0


def bench_preview_100s() -> dict[str, float]:
    profile, tank = load_model("trawler"), load_tank("etsin-upm")
    run = RunConfig(speed_mps=SPEED_MPS, start_x_m=START_X_M, end_x_m=END_X_M)
    t0, c0 = time.perf_counter(), time.process_time()
    first = predict(profile, tank, run)
    cold, cold_cpu = time.perf_counter() - t0, time.process_time() - c0
    t0, c0 = time.perf_counter(), time.process_time()
    predict(profile, tank, run)
    warm, warm_cpu = time.perf_counter() - t0, time.process_time() - c0
    running = sum(1 for s in first.series.state if s == "RUNNING") / first.series.rate_hz
    return {
        "running_s": running,
        "simulated_s": first.simulated_s,
        "wall_cold_s": cold,
        "wall_warm_s": warm,
        # CPU time of this process: what the wall time would be on an idle core (the
        # machine is shared; a loaded one stretches the wall time, not this)
        "cpu_cold_s": cold_cpu,
        "cpu_warm_s": warm_cpu,
        "within_5s": float(cold <= 5.0),
    }
