"""Calibration of a scenario to a measured drive log: the one-call entry point.

read log → shearer path pieces → (fit the transport's speed ratio on the delivered flow: ξ of
the constant ratio, β of flight spill with M* and δ held) → load integrals at the log times with
the scenario's transport model → bounded linear fit of θ = (f, f1, κ) on the power →
prewhitened HAC intervals → identifiability → a :class:`CalibrationResult` and the calibrated scenario.

This module runs the steps in order and owns the log's path (pieces, tolerance, stages) and the
self-check; the steps live beside it: :mod:`~scraperflow.calibrate.transport` (ξ or β on the
delivered flow), :mod:`~scraperflow.calibrate.fit` (θ on the power, intervals),
:mod:`~scraperflow.calibrate.identify` (what is identified, held and written) and
:mod:`~scraperflow.calibrate.result` (the result dataclasses).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from scraperflow.adapter import cut_params, mech_params
from scraperflow.calibrate import fit as F
from scraperflow.calibrate import shares as S
from scraperflow.calibrate.drive import DrivenLoads, PathPiece, drive_path, pieces_from_samples
from scraperflow.calibrate.identify import _FAILED, _rel_half, calibrated_scenario, fit_with_holds
from scraperflow.calibrate.log import MeasuredLog
from scraperflow.calibrate.result import (IDENTIFIED, MIN_PATH_TOLERANCE_M, PRIOR, SELF_CHECK_LIMIT,
                                          CalibrationResult, ParameterEstimate, PassEnergy, SelfCheck, SelfCheckError)
from scraperflow.calibrate.transport import TransportParameter, fit_speed_ratio, transport_parameter
from scraperflow.errors import InputError
from scraperflow.params import CutParams
from scraperflow.scenario import Scenario, scenario_from_dict
from scraperflow.scenario_toml import scenario_to_toml

__all__ = ["calibrate", "log_pieces", "path_power_w", "path_tolerance_m", "position_noise_m", "self_check",
           "CalibrationResult", "ParameterEstimate", "PassEnergy", "SelfCheck", "SelfCheckError",
           "TransportParameter", "calibrated_scenario", "fit_speed_ratio", "fit_with_holds", "transport_parameter"]


def position_noise_m(log: MeasuredLog) -> float:
    """Robust estimate of the white noise on the logged shearer position σ_x [m].

    Notes
    -----
    e_i = x_i − x̂_i, x̂_i the linear interpolation between the neighbours (zero for a path linear
    between samples); var e = σ²(1 + w² + (1 − w)²) ≈ 1.5 σ² for even sampling, so
    σ_x = 1.4826 MAD(e)/√1.5. Breakpoints are few and do not move the median.
    """
    t, x = log.time_s, log.shearer_position_m
    if t.size < 3:
        return 0.0
    w = (t[1:-1] - t[:-2]) / (t[2:] - t[:-2])
    e = x[1:-1] - (x[:-2] + w * (x[2:] - x[:-2]))
    return float(1.4826 * np.median(np.abs(e - np.median(e))) / math.sqrt(1.5))


def path_tolerance_m(log: MeasuredLog) -> float:
    """Default piece tolerance: max(0.01 m, 4 σ_x), so that position noise does not make the path zig-zag."""
    return max(MIN_PATH_TOLERANCE_M, 4.0 * position_noise_m(log))


def log_pieces(log: MeasuredLog, chain_speed_m_per_s: float, *, tolerance_m: float | None = None) -> list[PathPiece]:
    """The shearer path of a log as pieces of constant velocity (chain speed logged or constant).

    ``tolerance_m`` None: :func:`path_tolerance_m`. A tolerance below the position noise makes the
    path reverse at every sample, swapping the drums and the side of the snake bend: the loads
    are then wrong (a 5 cm noise halved f1 in a test).
    """
    if tolerance_m is None:
        tolerance_m = path_tolerance_m(log)
    vj = log.chain_speed_m_per_s if log.chain_speed_m_per_s is not None else np.full(log.time_s.size,
                                                                                      chain_speed_m_per_s)
    return pieces_from_samples(log.time_s, log.shearer_position_m, vj, tolerance_m=tolerance_m)


def _passes(pieces: list[PathPiece], log: MeasuredLog, predicted_w, no_load_w, c: CutParams
            ) -> tuple[PassEnergy, ...]:
    """Energy per stage (passes named MG→TG / TG→MG, BIDI, stops: :func:`scraperflow.calibrate.segment.segment`)."""
    from scraperflow.calibrate.segment import segment

    t = log.time_s
    stages = segment(pieces, c)
    starts = np.array([st.t0_s for st in stages])
    which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(stages) - 1)
    out = []
    for k, st in enumerate(stages):
        idx = np.flatnonzero(which == k)
        meas = pred = empty = 0.0
        for sg in np.unique(log.segment[idx]):
            j = idx[log.segment[idx] == sg]
            if j.size > 1:
                meas += float(np.trapezoid(log.power_w[j], t[j]))
                pred += float(np.trapezoid(predicted_w[j], t[j]))
                empty += float(np.trapezoid(no_load_w[j], t[j]))
        out.append(PassEnergy(k, st.direction, float(st.t0_s), float(st.t1_s), meas / 3.6e6, pred / 3.6e6,
                              empty / 3.6e6, kind=st.kind, pattern=st.pattern, coal_t=st.coal_kg / 1e3))
    return tuple(out)


def calibrate(log: MeasuredLog, scenario: Scenario, *, rng: np.random.Generator, n_boot: int = 400,
              fit_until_s: float | None = None, fit_transport: bool | None = None,
              tolerance_m: float | None = None) -> CalibrationResult:
    """Fit the scenario's friction-type coefficients (and the transport's speed ratio) to a drive log.

    Parameters
    ----------
    log : MeasuredLog
    scenario : Scenario
        The conveyor (geometry, chain, drives, coal); its coefficients are the priors.
    rng : numpy.random.Generator
        For the draws of θ and the drive-split bootstrap.
    n_boot : int
        Draws of θ from its covariance (intervals of λ and the derived shares) and drive-split bootstrap
        replicates.
    fit_until_s : float, optional
        Fit only rows with t ≤ this [s]; the rest are predicted (held out).
    fit_transport : bool, optional
        Fit the speed ratio of the scenario's transport model on the delivered flow (default: when
        ``delivered_t_per_h`` is logged): ξ with the constant ratio, β with flight spill (M* and δ
        held at the scenario's values; :func:`transport_parameter`).

    Notes
    -----
    The load history always runs the scenario's transport model (``coal.transport_model``).
    tolerance_m : float, optional
        Path-piece tolerance [m] (:func:`~scraperflow.calibrate.drive.pieces_from_samples`);
        default :func:`path_tolerance_m` from the position noise.
    """
    timings = {}
    t0 = time.perf_counter()
    c, p = cut_params(scenario), mech_params(scenario)
    vj_const = scenario.speeds.chain_speed_m_per_min / 60.0
    tol = path_tolerance_m(log) if tolerance_m is None else float(tolerance_m)
    pieces = log_pieces(log, vj_const, tolerance_m=tol)
    span = (log.shearer_position_m.min(), log.shearer_position_m.max())
    messages = []
    on_face = (log.shearer_position_m >= -1.0) & (log.shearer_position_m <= c.length_m + 1.0)
    if not on_face.any():
        from scraperflow.calibrate.log import LogError

        raise LogError("shearer_position_m", f"every logged position lies outside the face 0–{c.length_m:g} m of the "
                                             f"scenario ({span[0]:.1f}–{span[1]:.1f} m): another conveyor, or the "
                                             "wrong scenario (face.length_m)")
    if span[0] < -1.0 or span[1] > c.length_m + 1.0:
        messages.append(f"shearer_position_m [m] spans {span[0]:.1f}–{span[1]:.1f} m, outside the face "
                        f"0–{c.length_m:g} m of the scenario: is this the right conveyor?")
    tp = transport_parameter(c)
    sym = tp.symbol
    ratio_est = None
    if fit_transport is None:
        fit_transport = log.delivered_kg_per_s is not None
    if fit_transport and log.delivered_kg_per_s is None:
        raise InputError(f"log column delivered_t_per_h [t/h]: missing column, needed to fit {sym} ({tp.key})")
    if fit_transport:
        ratio_est = fit_speed_ratio(pieces, c, p, log, tp)
        timings[f"{tp.name}_fit"] = time.perf_counter() - t0
        t0 = time.perf_counter()
    ratio = ratio_est[0] if ratio_est and ratio_est[3] else tp.prior
    d: DrivenLoads = drive_path(pieces, c, p, log.time_s, **{tp.keyword: ratio})
    timings["model"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    mask = np.ones(log.time_s.size, bool) if fit_until_s is None else log.time_s <= fit_until_s
    if mask.sum() < 20:
        raise InputError(f"--fit-until-s [s]: only {int(mask.sum())} rows to fit on; need ≥ 20")
    lf, boot, est, held, fit_messages = fit_with_holds(p, d, log, mask, rng, n_boot)
    fit_ok = all(e.reason != _FAILED for e in est)
    if not fit_ok and ratio != tp.prior:  # nothing is written, the fitted ratio neither: the loads at the prior's
        ratio = tp.prior
        d = drive_path(pieces, c, p, log.time_s, **{tp.keyword: ratio})
        lf, boot, est, held, fit_messages = fit_with_holds(p, d, log, mask, rng, n_boot)
    messages += fit_messages
    timings["fit"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    reps = boot.replicates
    weights = S.energy_weights(log.time_s, log.segment, mask)
    no_load, p0_w = S.no_load_share(p, lf, d, reps, weights)
    split, split_messages = S.drive_split(log.drive_power_w, log.power_w, log.segment, mask, p, rng, n_boot=n_boot)
    timings["shares"] = time.perf_counter() - t0
    if ratio_est is not None:
        v, lo, hi, ident, why = ratio_est
        if not fit_ok:
            ident, why = False, "power fit failed (R² too low)"
        est.append(ParameterEstimate(tp.name, tp.key, v if ident else tp.prior, lo, hi, tp.prior, ident, why,
                                     _rel_half(v, lo, hi), status=IDENTIFIED if ident else PRIOR))
    transport = {"model": tp.model.value, "parameter": tp.name, "key": tp.key, "fitted": ratio_est is not None,
                 "value": float(ratio), "held": dict(tp.held), "description": tp.describe(ratio_est is not None)}
    messages += split_messages
    sel = mask
    mae = float(np.mean(np.abs(lf.residual_w[sel])))
    cal = calibrated_scenario(scenario, est)
    t0 = time.perf_counter()
    check, scenario_w = self_check(cal, pieces, log, mask, lf.predicted_w, prior=scenario)
    timings["self_check"] = time.perf_counter() - t0
    if check.held_out_not_worse is False:
        messages.append("the calibrated scenario predicts the held-out rows' energy further from the measured than the "
                        f"prior does ({check.describe().split('; held-out rows: ')[1]}): the fitted rows may not "
                        "represent the held-out ones")
    passes = tuple(dataclasses.replace(pe, scenario_kwh=sk) for pe, sk in zip(
        _passes(pieces, log, lf.predicted_w, p0_w, c), _pass_energies_kwh(pieces, log, scenario_w, c)))
    result = CalibrationResult(
        parameters=tuple(est), r2=float(lf.r2), residual_lag1=boot.lag1, hac_lags=boot.hac_lags,
        residual_ar1=boot.ar1,
        n_boot=n_boot,
        condition_number=lf.hold.condition_number if isinstance(lf.hold, F.PriorProjection) else lf.condition_number,
        singular_values=tuple(float(s) for s in lf.singular_values),
        fit_ok=fit_ok, messages=tuple(messages), time_s=log.time_s, measured_power_w=log.power_w,
        predicted_power_w=lf.predicted_w, fitted=mask, segment=log.segment,
        passes=passes, mae_w=mae,
        mae_fraction=mae / float(np.mean(log.power_w[sel])),
        scenario=cal, path_tolerance_m=tol, path_pieces=len(pieces),
        timings_s=timings, derived=(no_load, *split), no_load_power_w=p0_w, transport=transport,
        self_check=check, held=tuple(sorted(held)),
        projection=lf.hold if isinstance(lf.hold, F.PriorProjection) else None, theta_covariance=boot.cov)
    return result


def path_power_w(scenario: Scenario, pieces: list[PathPiece], at_t_s) -> np.ndarray:
    """Electrical input power of all drives of ``scenario`` along a logged path [W].

    The finite volumes run along ``pieces`` with the scenario's own transport parameters
    (:func:`~scraperflow.calibrate.drive.drive_path`), and the resistance of §4 takes the scenario's
    coefficients as they are (no θ applied): what ``simulate`` would do along that path.
    """
    from scraperflow.mechanics import electrical_power_w, loop_resistances

    c, p = cut_params(scenario), mech_params(scenario)
    d = drive_path(pieces, c, p, at_t_s)
    res = loop_resistances(p, d.bend_lo_m, d.bend_hi_m, d.loads)
    return np.asarray(electrical_power_w(res.total_n, d.chain_speed_m_per_s, drive_efficiency=p.drive_efficiency))


def self_check(calibrated: Scenario, pieces: list[PathPiece], log: MeasuredLog, mask, fitted_w,
               prior: Scenario | None = None):
    """Run the calibrated scenario, as written to TOML and read back, along the log's path (MODEL §15).

    With held-out rows (``mask`` not all true) and ``prior``, the held-out energy of the calibrated
    scenario and of the prior is compared with the measured one too (a warning when the calibrated
    scenario is further off).

    Returns
    -------
    (SelfCheck, power_w)
        The energies over the fitted rows and the scenario's power at the log times [W].
    """
    import tomllib

    back = scenario_from_dict(tomllib.loads(scenario_to_toml(calibrated)))
    power = path_power_w(back, pieces, log.time_s)
    w = S.energy_weights(log.time_s, log.segment, mask)
    e_fit, e_sc, e_meas = (float(w @ np.asarray(v, float)) / 3.6e6 for v in (fitted_w, power, log.power_w))
    rel = e_sc / e_fit - 1.0 if e_fit > 0 else math.inf
    held = {}
    if prior is not None and not np.all(mask):
        wh = S.energy_weights(log.time_s, log.segment, ~np.asarray(mask, bool))
        if wh.sum() > 0:
            prior_w = path_power_w(prior, pieces, log.time_s)
            held = {"held_out_measured_kwh": float(wh @ log.power_w) / 3.6e6,
                    "held_out_scenario_kwh": float(wh @ power) / 3.6e6,
                    "held_out_prior_kwh": float(wh @ prior_w) / 3.6e6}
    return SelfCheck(e_fit, e_sc, e_meas, rel, SELF_CHECK_LIMIT, bool(abs(rel) <= SELF_CHECK_LIMIT), **held), power


def _pass_energies_kwh(pieces, log: MeasuredLog, power_w, c) -> list[float]:
    return [pe.predicted_kwh for pe in _passes(pieces, log, power_w, power_w, c)]
