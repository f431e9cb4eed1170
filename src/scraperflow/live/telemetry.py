"""Telemetry samples from drive logs and from a simulated pass (replay, tests, benchmarks).

A drive log (any format :func:`scraperflow.calibrate.log.read_log` reads) maps row by row to
:class:`~scraperflow.live.advisor.Sample`; :func:`pass_log` writes the log a face would record on
one pass of ``scraperflow simulate`` (sampled at a fixed step, the pass end included), so a replay
can be compared with the simulation of the same pass.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from scraperflow.calibrate.log import MeasuredLog
from scraperflow.live.advisor import Sample


def samples_from_log(log: MeasuredLog, chain_speed_m_per_s: float) -> list[Sample]:
    """One sample per log row; ``chain_speed_m_per_s`` [m/s] where the log has no chain speed."""
    vj = log.chain_speed_m_per_s if log.chain_speed_m_per_s is not None else np.full(log.time_s.size,
                                                                                        chain_speed_m_per_s)
    return [Sample(float(t), float(x), float(v), float(p)) for t, x, v, p in
            zip(log.time_s, log.shearer_position_m, vj, log.power_w)]


def pass_log(scenario, dt_s: float = 1.0) -> pd.DataFrame:
    """The drive log of one simulated pass (``scraperflow simulate``, first direction) [SI columns of the reader].

    Parameters
    ----------
    scenario : Scenario
    dt_s : float
        Sampling step [s]; the pass end (the shearer at the face end) is always a sample.

    Returns
    -------
    DataFrame
        ``time_s``, ``shearer_position_m``, ``chain_speed_m_per_min``, ``power_kw`` (the simulated
        electrical input power P_el at the sample times).
    """
    from scraperflow.model import run_pass

    if not (np.isfinite(dt_s) and dt_s > 0):
        raise ValueError(f"dt_s [s] must be finite and > 0, got {dt_s}")
    r = run_pass(scenario)
    ps = r.passes[0]
    t_end = float(ps.t_s[-1])
    t_pass = r.pass_time_s
    t = np.unique(np.concatenate([np.arange(0.0, t_end, dt_s), [min(t_pass, t_end), t_end]]))
    x = np.interp(t, ps.t_s, ps.shearer_position_m)
    p_kw = np.interp(t, ps.t_s, ps.electrical_power_w) / 1e3
    return pd.DataFrame({"time_s": t, "shearer_position_m": x,
                         "chain_speed_m_per_min": np.full(t.size, r.speeds.chain_speed_m_per_s * 60.0),
                         "power_kw": p_kw})
