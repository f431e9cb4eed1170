"""Fast evaluator: energy and checks of many speed triples at once (docs/model.md §3.4).

The closed-form event solution of the coal flow (:mod:`scraperflow.coalflow.events`, or
:mod:`scraperflow.coalflow.events_spill` for ``transport_model = flight_spill``) feeds
the same pass assembly as the dynamic model (:mod:`scraperflow.passmodel`), vectorised over
candidates in cache-sized chunks. Loss along the characteristics and the clearance run-out
are honoured; vane pulsation and the paper's unstable scheme are refused by name
(:class:`~scraperflow.errors.UnsupportedSettingError`). Verified against
:func:`scraperflow.model.run_pass` to ≤ 0.1 % over the settings matrix (tests/validation, V8).
"""

from __future__ import annotations

import numpy as np

from scraperflow import cutting
from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow import events
from scraperflow.coalflow.events_spill import check_supported_spill, event_history_spill
from scraperflow.coalflow.grid import Grid
from scraperflow.errors import UnsupportedSettingError
from scraperflow.heap import roomy_heap
from scraperflow.params import CutParams, MechParams, TransportModel
from scraperflow.passmodel import DirectionTotals, PassSummary, assemble_direction, summarise
from scraperflow.scenario import Scenario

#: The batch result is the pass summary of :mod:`scraperflow.passmodel` (one row per triple).
BatchResult = PassSummary

#: Default triples per chunk by transport model: the flight-spill events have ~4× the jumps of
#: the constant-ratio segments and their per-call overhead is amortised best at 1024
#: (benchmarks/bench_fast_evaluator.py, before the heap setting: 0.58 s at 1024 against 0.88 s at 256 for 20 000
#: triples; 0.32 s at 1024 with it).
CHUNK = {TransportModel.CONSTANT_RATIO: 256, TransportModel.FLIGHT_SPILL: 1024}


def evaluate_batch(scenario: Scenario, haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s, *,
                   chunk: int | None = None) -> PassSummary:
    """Evaluate many operating points at once with the closed-form event solution.

    Parameters
    ----------
    scenario : Scenario
    haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s : array_like
        v_q [m/s], v_j [m/s], n [r/s]; broadcast to a common shape (n,).
    chunk : int, optional
        Triples per vectorised chunk (cache-sized work arrays; default :data:`CHUNK` for the
        transport model).

    Returns
    -------
    PassSummary
        One row per triple; NaN (and g_cap = 10) where cutting with the chain and ξ v_j ≤ v_q.

    Raises
    ------
    UnsupportedSettingError
        ``shearer.pulsation = true`` or ``numerics.scheme = "paper_ftfs"``.
        With flight spill also ``coal.loss_coefficient_per_m`` > 0 and ``numerics.clearance``.
    ValueError
        Non-finite or non-positive speeds.

    Notes
    -----
    Energy by the provider's quadrature on the event times: exact without loss (F_z(t) is
    piecewise linear between events), composite Simpson with loss. The head load is averaged
    over the last cell of the scenario's grid, as in the finite volumes.
    """
    return evaluate_params_batch(cut_params(scenario), mech_params(scenario), haulage_speed_m_per_s,
                                 chain_speed_m_per_s, drum_speed_r_per_s, chunk=chunk)


def check_supported(c: CutParams) -> None:
    """Refuse, by name, what the closed form of ``c.transport_model`` cannot honour.

    Raises
    ------
    UnsupportedSettingError
        See :func:`scraperflow.coalflow.events.check_supported` (constant ratio) and
        :func:`scraperflow.coalflow.events_spill.check_supported_spill` (flight spill).
    """
    if c.flight_spill is not None and c.flight_spill.dispersion != "none":  # issue 22
        raise UnsupportedSettingError("coal.spill_dispersion", "the closed forms are non-dispersive; use the finite volumes")
    if c.transport_model is TransportModel.FLIGHT_SPILL:
        check_supported_spill(c)
    else:
        events.check_supported(c)


def evaluate_params_batch(c: CutParams, p: MechParams, haulage_speed_m_per_s, chain_speed_m_per_s,
                          drum_speed_r_per_s, *, chunk: int | None = None) -> PassSummary:
    """:func:`evaluate_batch` on SI parameter sets (the closed form of ``c.transport_model``).

    Notes
    -----
    Constant ratio: :func:`~scraperflow.coalflow.events.event_history`, feasible where
    ξ v_j > σ v_q. Flight spill: :func:`~scraperflow.coalflow.events_spill.event_history_spill`,
    feasible where β v_j > σ v_q (the load behind the shearer exists, §3.5).
    """
    vq, vj, nd = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float))
                                       for a in (haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s)))
    vq, vj, nd = (np.ascontiguousarray(a, dtype=float).ravel() for a in (vq, vj, nd))
    for name, arr in (("haulage_speed_m_per_s", vq), ("chain_speed_m_per_s", vj), ("drum_speed_r_per_s", nd)):
        if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise ValueError(f"{name} must be finite and > 0")
    check_supported(c)
    chunk = CHUNK[c.transport_model] if chunk is None else int(chunk)
    if chunk < 1:
        raise ValueError(f"chunk [-] must be >= 1, got {chunk}")
    dx = Grid.uniform(c.length_m, c.dx_m).dx_m
    rate = cutting.mean_cutting_rate_kg_per_s(vq, c.web_depth_m, c.mining_height_m, c.density_kg_per_m3,
                                              c.recovery_rate)
    if c.transport_model is TransportModel.FLIGHT_SPILL:
        speed = c.closure.surcharge_speed_ratio * vj  # the slowest characteristic, β v_j

        def history(sigma, sel):
            return event_history_spill(c, p, sigma, vq[sel], vj[sel], rate[sel], dx)
    else:
        speed = c.coal_velocity_ratio * vj

        def history(sigma, sel):
            return events.event_history(c, p, sigma, vq[sel], speed[sel], rate[sel], dx)
    n = vq.size
    totals = []
    with roomy_heap():  # thousands of 0.1–1 MB temporaries: keep the freed heap (scraperflow.heap)
        for sigma in c.directions:
            idx = np.nonzero((speed - sigma * vq) > 0)[0]
            if c.transport_model is TransportModel.FLIGHT_SPILL:
                # in τ = v_q t the waves depend on v_j/v_q only: chunks of similar ratios share their
                # node structure (fewer padded nodes, narrower in-transit ranges); rows are independent
                idx = idx[np.argsort(vj[idx] / vq[idx], kind="stable")]
            parts, where = [], []
            for s0 in range(0, idx.size, chunk):
                sel = idx[s0:s0 + chunk]
                parts.append(assemble_direction(history(sigma, sel), p, vj[sel]).totals)
                where.append(sel)
            totals.append(DirectionTotals.concatenate(parts, where, n))
    return summarise(totals, c, p, vq, vj, nd, rate)
