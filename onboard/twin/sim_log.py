"""The onboard log a closed-loop run would have written: its loop steps as the agent's
``heading``, ``speed``, ``control`` and ``run_state`` records, through the real writer with
the agent's registry and its header metadata (model profile, tank, run settings).

For the twin's tests, which learn from simulated runs as the station learns from real ones:
the log holds the pilot's own estimates of ψ, δ, r and u and its commands, as a boat's does;
x is the simulator's true x (the closed loop keeps no record of the estimate's).
"""

from __future__ import annotations

import math
from pathlib import Path

from onboard.agent.records import AGENT_REGISTRY
from onboard.agent.synthetic_log import agent_metadata
from onboard.clock import SteppedClock
from onboard.runlog.writer import RunLogWriter
from onboard.sim.closed_loop import RunResult

#: The boat's clock at the first record (s since boot): any positive value.
T0_S = 100.0


def write_closed_loop_log(path: str | Path, result: RunResult, *, log_id: int = 1) -> Path:
    """Write ``result``'s loop steps as the onboard log (module docstring)."""
    s, sc = result.series, result.scenario
    meta = agent_metadata(
        result.profile,
        result.tank,
        boot_utc_s=1.7e9,
        speed_setpoint_mps=sc.speed_mps,
        track_offset_m=sc.track_offset_m,
        run_end_x_m=sc.run_end_x_m if sc.run_end_x_m is not None else result.tank.length_m,
    )
    clock = SteppedClock(T0_S + float(s.t[0]))
    w = RunLogWriter(path, clock, AGENT_REGISTRY, metadata=meta, log_id=log_id,
                     max_queued_blocks=10**6)  # fmt: skip
    state = -1
    for i in range(s.t.size):
        t = T0_S + float(s.t[i])
        clock.set(t)
        valid = bool(s.est_valid[i] > 0.5)
        w.write("heading", t_s=t, psi_rad=float(s.est_psi[i]), delta_m=float(s.est_delta[i]),
                r_rad_s=float(s.est_r[i]), sd_psi_rad=math.nan, sd_delta_m=math.nan,
                valid=valid, reason="" if valid else "not valid", diagnostics={})  # fmt: skip
        u = float(s.est_u[i]) if math.isfinite(s.est_u[i]) else 0.0
        w.write("speed", t_s=t, x_m=float(s.x[i]), u_mps=u, valid=math.isfinite(s.est_u[i]),
                reason="", sd_u_mps=math.nan, diagnostics={})  # fmt: skip
        w.write("control", t_s=t, rudder_cmd_rad=float(s.rudder_cmd[i]),
                rps_cmd=float(s.rps_cmd[i]), speed_ref_mps=sc.speed_mps,
                track_ref_m=sc.track_offset_m, psi_ref_rad=0.0, internals={})  # fmt: skip
        if int(s.state[i]) != state:
            state = int(s.state[i])
            w.write("run_state", t_s=t, state=state, reason=0, failsafe=False)
    clock.set(T0_S + float(s.t[-1]) + 0.02)
    w.close()
    return Path(path)
