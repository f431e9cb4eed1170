"""Calibration of a scenario to a measured drive log: the one-call entry point.

read log → shearer path pieces → (fit the transport's speed ratio on the delivered flow: ξ of
the constant ratio, β of flight spill with M* and δ held) → load integrals at the log times with
the scenario's transport model → bounded linear fit of θ = (f, f1, κ) on the power →
moving-block bootstrap → identifiability → a :class:`CalibrationResult` and the calibrated scenario.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from scraperflow.adapter import cut_params, mech_params
from scraperflow.calibrate import fit as F
from scraperflow.calibrate import shares as S
from scraperflow.calibrate.drive import DrivenLoads, PathPiece, drive_path, pieces_from_samples
from scraperflow.calibrate.log import MeasuredLog
from scraperflow.errors import InputError, ScraperflowError
from scraperflow.params import CutParams, TransportModel
from scraperflow.scenario import Scenario, scenario_from_dict
from scraperflow.scenario_toml import scenario_to_toml

#: cell width of the finite volumes while the speed ratio (ξ or β) is scanned on the delivered flow [m]
XI_FIT_DX_M = 1.0
#: range of the fitted speed ratio ξ or β [-] (the scenario's admitted range of both keys)
RATIO_RANGE = (0.5, 1.0)


@dataclass(frozen=True)
class TransportParameter:
    """The transport parameter the calibration fits on the delivered flow, per transport model.

    Attributes
    ----------
    model : TransportModel
    name : str
        Symbol in the results: ``xi`` (constant ratio) or ``beta`` (flight spill).
    key : str
        Scenario key: ``coal.coal_velocity_ratio`` or ``coal.surcharge_speed_ratio``.
    keyword : str
        Keyword of :func:`~scraperflow.calibrate.drive.drive_path` that sets it.
    prior : float
        The scenario's value [-].
    held : tuple of (str, float)
        Transport parameters held at the scenario's values while it is fitted: M* and δ
        [kg/m] with flight spill, none with the constant ratio.
    """

    model: TransportModel
    name: str
    key: str
    keyword: str
    prior: float
    held: tuple = ()

    @property
    def symbol(self) -> str:
        """ξ or β."""
        return {"xi": "ξ", "beta": "β"}[self.name]

    def describe(self, fitted: bool) -> str:
        """One line for the output: the transport model and what is fitted or held."""
        sym = self.symbol
        what = (f"{sym} ({self.key}) fitted on the delivered flow" if fitted
                else f"{sym} ({self.key}) = {self.prior:.4g} from the scenario (not fitted)")
        held = ", ".join(f"{k} = {v:.4g} kg/m" for k, v in self.held)
        return f"transport {self.model.value}: {what}" + (
            f"; held at the scenario's values: {held}" if held else "")


def transport_parameter(c: CutParams) -> TransportParameter:
    """The speed ratio of ``c``'s transport model that the delivered flow determines (MODEL §15).

    Constant ratio: ξ. Flight spill: β, with M* (``coal.flight_held_load_kg_per_m``) and δ
    (``coal.spill_transition_kg_per_m``) held at the scenario's values (given or derived from the
    flight geometry, ``scenario.flight_spill_loads_kg_per_m``).
    """
    if c.transport_model is TransportModel.FLIGHT_SPILL:
        fs = c.flight_spill
        return TransportParameter(c.transport_model, "beta", "coal.surcharge_speed_ratio", "surcharge_speed_ratio",
                                  fs.surcharge_speed_ratio,
                                  (("coal.flight_held_load_kg_per_m", fs.flight_held_load_kg_per_m),
                                   ("coal.spill_transition_kg_per_m", fs.spill_transition_kg_per_m)))
    return TransportParameter(c.transport_model, "xi", "coal.coal_velocity_ratio", "coal_velocity_ratio",
                              c.coal_velocity_ratio)
#: smallest path-piece tolerance [m] (a clean position signal)
MIN_PATH_TOLERANCE_M = 0.01


@dataclass(frozen=True)
class ParameterEstimate:
    """One fitted parameter.

    Attributes
    ----------
    name : str
        Symbol: f, f1, lambda, kappa = f1 λ, and the transport's speed ratio, xi (constant ratio)
        or beta (flight spill).
    key : str
        Scenario key (dotted) the value goes to, or "" for a derived quantity.
    value, ci_low, ci_high : float
        Estimate and 95 % interval [-].
    prior : float
        The scenario's value [-].
    identifiable : bool
        False when the log cannot determine it (then the scenario keeps ``prior``).
    reason : str
        Why it is not identifiable ("" when it is).
    rel_half_width : float
        Half the 95 % interval relative to the value, (hi − lo)/(2 |value|) [-]: how well the log
        determines it.
    variance_inflation : float
        Of its regressor among the others (unit-norm columns) [-]: 1 orthogonal, > 1000
        unidentifiable; NaN for derived parameters (λ) and the speed ratio (ξ, β).
    """

    name: str
    key: str
    value: float
    ci_low: float
    ci_high: float
    prior: float
    identifiable: bool
    reason: str = ""
    rel_half_width: float = math.nan
    variance_inflation: float = math.nan
    status: str = ""

    def __post_init__(self):
        if not self.status:
            object.__setattr__(self, "status", IDENTIFIED if self.identifiable else PRIOR)
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")


#: the log determines the parameter by itself
IDENTIFIED = "identified"
#: fitted with a collinear partner held at its prior: the value carries the combination the log fixes
COMBINED = "combined"
#: not fitted: the prior's value is written
PRIOR = "prior"
STATUSES = (IDENTIFIED, COMBINED, PRIOR)
#: largest relative difference between the calibrated scenario's energy along the log's path and the fit's [-]
SELF_CHECK_LIMIT = 0.005


@dataclass(frozen=True)
class SelfCheck:
    """The calibrated scenario run along the log's own path, against the fit (MODEL §15).

    Attributes
    ----------
    fitted_kwh : float
        ∫P(θ̂) dt of the fit over the fitted rows [kWh].
    scenario_kwh : float
        The same integral of the calibrated scenario (written TOML read back, finite volumes
        along the log's pieces, resistance of §4 with the scenario's coefficients) [kWh].
    measured_kwh : float
        ∫P dt of the log over the fitted rows [kWh].
    relative_difference : float
        scenario_kwh/fitted_kwh − 1 [-].
    limit : float
        [-].
    passed : bool
    """

    fitted_kwh: float
    scenario_kwh: float
    measured_kwh: float
    relative_difference: float
    limit: float
    passed: bool
    held_out_measured_kwh: float = math.nan
    held_out_scenario_kwh: float = math.nan
    held_out_prior_kwh: float = math.nan

    @property
    def held_out_not_worse(self) -> bool | None:
        """The calibrated scenario's held-out energy no further from the measured than the prior's (None: no
        held-out rows)."""
        if not math.isfinite(self.held_out_measured_kwh):
            return None
        return bool(abs(self.held_out_scenario_kwh - self.held_out_measured_kwh)
                    <= abs(self.held_out_prior_kwh - self.held_out_measured_kwh))

    def describe(self) -> str:
        """One line for the output."""
        verdict = "passed" if self.passed else "FAILED"
        text = (f"self-check {verdict}: the calibrated scenario along the log's path takes {self.scenario_kwh:.2f} kWh, "
                f"the fit {self.fitted_kwh:.2f} kWh ({100 * self.relative_difference:+.3f} %, limit "
                f"±{100 * self.limit:.1f} %); measured {self.measured_kwh:.2f} kWh")
        if math.isfinite(self.held_out_measured_kwh):
            m = self.held_out_measured_kwh
            text += (f"; held-out rows: measured {m:.2f} kWh, calibrated scenario "
                     f"{100 * (self.held_out_scenario_kwh / m - 1):+.2f} %, prior {100 * (self.held_out_prior_kwh / m - 1):+.2f} %")
        return text


class SelfCheckError(ScraperflowError):
    """The calibrated scenario does not reproduce the fitted energy (exit code 1)."""


@dataclass(frozen=True)
class PassEnergy:
    """Energy of one shearer pass (rows of one direction of travel), measured and predicted.

    Attributes
    ----------
    index, direction : int
        Pass number and σ.
    start_s, end_s : float
        [s].
    measured_kwh, predicted_kwh : float
        ∫P dt over the logged rows of the pass (trapezoid within segments) [kWh].
    no_load_kwh : float
        ∫P₀ dt, the predicted power of the empty conveyor at the same chain speeds [kWh].
    scenario_kwh : float
        The calibrated scenario's energy along the log's path over the pass (the self-check) [kWh].
    kind, pattern : str
        ``MG→TG``, ``TG→MG`` or ``stop``; ``BIDI``, ``partial`` or "" (:mod:`scraperflow.calibrate.segment`).
    coal_t : float
        Coal cut in the stage [t].
    """

    index: int
    direction: int
    start_s: float
    end_s: float
    measured_kwh: float
    predicted_kwh: float
    no_load_kwh: float = math.nan
    scenario_kwh: float = math.nan
    kind: str = ""
    pattern: str = ""
    coal_t: float = math.nan

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    @property
    def measured_kwh_per_t(self) -> float:
        """Measured specific energy [kWh/t] (NaN without coal)."""
        return self.measured_kwh / self.coal_t if self.coal_t > 0 else math.nan

    @property
    def predicted_kwh_per_t(self) -> float:
        """Specific energy of the calibrated scenario along the log's path [kWh/t]."""
        return self.scenario_kwh / self.coal_t if self.coal_t > 0 else math.nan


@dataclass(frozen=True)
class CalibrationResult:
    """Everything a calibration found (series are 1-D arrays over the usable log rows).

    Attributes
    ----------
    parameters : tuple of ParameterEstimate
    r2 : float
        Of the power fit on the fitted rows [-].
    residual_lag1 : float
        Lag-1 autocorrelation of the power residuals [-].
    block_length : int
        Of the moving-block bootstrap [samples].
    n_boot : int
    condition_number : float
        Of the regressors with unit-norm columns [-].
    singular_values : tuple of float
    fit_ok : bool
        False when R² < :data:`~scraperflow.calibrate.fit.R2_LIMIT` (the log does not look like
        this conveyor): no parameter is then taken as identified.
    messages : tuple of str
    time_s, measured_power_w, predicted_power_w : ndarray
    fitted : ndarray of bool
        Rows used in the fit (others: held out) [-].
    segment : ndarray of int
    passes : tuple of PassEnergy
    mae_w, mae_fraction : float
        Mean absolute error of the power on the fitted rows [W] and relative to the mean power [-].
    scenario : Scenario
        The calibrated scenario: the θ of the final fit (identified and combined parameters; the
        held ones at the prior) and the fitted transport ratio.
    path_tolerance_m : float
        Tolerance the logged path was cut into pieces with [m].
    path_pieces : int
        Number of constant-velocity pieces of the path.
    timings_s : dict
        Seconds spent per stage (model, fit, bootstrap, ...).
    derived : tuple of DerivedEstimate
        No-load share of the energy and the head/tail split of the power, with intervals
        (:mod:`scraperflow.calibrate.shares`).
    no_load_power_w : ndarray or None
        Predicted power of the empty conveyor at the logged chain speeds [W].
    transport : dict
        The transport model the load history ran (``model``), its speed ratio's name and key
        (``parameter``, ``key``), whether it was fitted (``fitted``), the value used (``value``) and
        the parameters held at the scenario's values (``held``: key → value [kg/m]).
    self_check : SelfCheck
        The calibrated scenario along the log's path against the fit.
    held : tuple of str
        Parameters the final fit held at the prior (``lambda``, ``f1``, ``f``).
    """

    parameters: tuple
    r2: float
    residual_lag1: float
    block_length: int
    n_boot: int
    condition_number: float
    singular_values: tuple
    fit_ok: bool
    messages: tuple
    time_s: np.ndarray
    measured_power_w: np.ndarray
    predicted_power_w: np.ndarray
    fitted: np.ndarray
    segment: np.ndarray
    passes: tuple
    mae_w: float
    mae_fraction: float
    scenario: Scenario
    path_tolerance_m: float = MIN_PATH_TOLERANCE_M
    path_pieces: int = 0
    timings_s: dict = field(default_factory=dict)
    derived: tuple = ()
    no_load_power_w: np.ndarray | None = None
    transport: dict = field(default_factory=dict)
    self_check: SelfCheck | None = None
    held: tuple = ()

    def derived_value(self, name: str):
        """The derived estimate ``name`` (e.g. ``no_load_share``, ``head_share``)."""
        for d in self.derived:
            if d.name == name:
                return d
        raise KeyError(name)

    def parameter(self, name: str) -> ParameterEstimate:
        """The estimate of symbol ``name``."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)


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


def fit_speed_ratio(pieces, c, p, log: MeasuredLog, tp: TransportParameter | None = None):
    """The transport's speed ratio (ξ or β, :func:`transport_parameter`) by nonlinear least squares on
    the delivered flow (scipy.optimize.least_squares) [-].

    Returns
    -------
    (value, ci_low, ci_high, identifiable, reason)

    Notes
    -----
    The misfit is Q_out(t; r) − Q_measured(t) with Q_out the head flux of the model along the
    logged path: ξ v_j M(L, t) (constant ratio) or f(M(L, t)) = v_j [M − (1 − β) G(M)] (flight
    spill, M* and δ held). The interval is ±1.96 s √((JᵀJ)⁻¹) with the variance inflated by
    (1 + ρ)/(1 − ρ) for residuals of lag-1 autocorrelation ρ (AR(1) effective sample size).
    """
    tp = transport_parameter(c) if tp is None else tp
    sym = tp.symbol
    q = log.delivered_kg_per_s
    ok = np.isfinite(q)
    t = log.time_s
    # The misfit is flat and rough in the ratio (the flow carries it only through its transients):
    # scan first on a coarse grid (at CFL = 1 the transport is an exact shift on any grid, plus the
    # spill correction with flight spill; the grid changes only the resolution, ~16x cheaper),
    # then refine on the scenario's grid with least_squares from the best scanned value.
    coarse = dataclasses.replace(c, dx_m=max(c.dx_m, XI_FIT_DX_M)) if c.cfl == 1.0 else c

    def resid(x, cp=c):
        d = drive_path(pieces, cp, p, t, **{tp.keyword: float(x[0])})
        return (d.delivered_kg_per_s - q)[ok]

    r_lo, r_hi = RATIO_RANGE
    scan = np.linspace(r_lo, r_hi, 21)
    cost = [float(np.sum(resid([x], coarse) ** 2)) for x in scan]
    best = float(scan[int(np.argmin(cost))])
    lo, hi = max(r_lo, best - 0.05), min(r_hi, best + 0.05)
    sol = least_squares(resid, x0=[best], bounds=([lo], [hi]), diff_step=0.02, x_scale=[0.05], xtol=1e-3,
                        max_nfev=8)
    r = sol.fun
    n = r.size
    s2 = float(r @ r) / max(1, n - 1)
    jtj = float(sol.jac[:, 0] @ sol.jac[:, 0])
    rho = min(max(F.lag1_autocorrelation(r, log.segment[ok]), 0.0), 0.99)
    if jtj <= 0:
        return float(sol.x[0]), -math.inf, math.inf, False, f"the delivered flow does not depend on {sym} over this log"
    half = 1.96 * math.sqrt(s2 / jtj * (1 + rho) / (1 - rho))
    value = float(sol.x[0])
    ident = half < 0.5 * value
    return value, value - half, value + half, ident, "" if ident else "interval wider than ±50 % of the value"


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
        For the bootstrap.
    n_boot : int
        Bootstrap replicates.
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
        parameters=tuple(est), r2=float(lf.r2), residual_lag1=boot.lag1, block_length=boot.block_length,
        n_boot=n_boot, condition_number=lf.condition_number, singular_values=tuple(float(s) for s in lf.singular_values),
        fit_ok=fit_ok, messages=tuple(messages), time_s=log.time_s, measured_power_w=log.power_w,
        predicted_power_w=lf.predicted_w, fitted=mask, segment=log.segment,
        passes=passes, mae_w=mae,
        mae_fraction=mae / float(np.mean(log.power_w[sel])),
        scenario=cal, path_tolerance_m=tol, path_pieces=len(pieces),
        timings_s=timings, derived=(no_load, *split), no_load_power_w=p0_w, transport=transport,
        self_check=check, held=tuple(sorted(held)))
    return result


#: symbol, scenario key and index into θ of the friction-type parameters
_SPEC = (("f", "resistance.chain_pan_friction", 0), ("f1", "resistance.coal_pan_friction", 1), ("kappa", "", 2))
_FAILED = "power fit failed (R² too low)"


def _reasons(lf: F.LinearFit, reps: np.ndarray, fit_ok: bool) -> dict[str, str]:
    """Why each free parameter of a fit is not identified ("" when it is); λ needs f1 and κ."""
    out = {}
    free = lf.hold.free() if lf.hold is not None else (0, 1, 2)
    for name, _key, k in _SPEC:
        if k not in free and not (k == 2 and 1 in free):
            continue
        lo, hi = np.percentile(reps[:, k], [2.5, 97.5])
        v = float(lf.theta[k])
        out[name] = _unidentified(v, lo, hi, float(lf.vif[k]), fit_ok,
                                  at_bound=(v <= F.THETA_LOWER[k] + 1e-9 or v >= F.THETA_UPPER[k] - 1e-9))
    if "kappa" in out and 2 in free:
        lam = float(lf.theta[2] / lf.theta[1]) if lf.theta[1] > 0 else math.nan
        why = "" if not out["f1"] and not out["kappa"] else "needs both f1 and κ = f1 λ identified"
        if not why and lam > 1.0:
            why = "λ = κ/f1 > 1, outside the admitted range [0, 1]"
        out["lambda"] = why
    return out


def fit_with_holds(p, d: DrivenLoads, log: MeasuredLog, mask, rng: np.random.Generator, n_boot: int):
    """Fit θ, holding at the prior what the log cannot identify, and label every parameter (MODEL §15).

    Returns
    -------
    (fit, bootstrap, estimates, held, messages)

    Notes
    -----
    First all of θ = (f, f1, κ) is fitted. When f1 and κ cannot be told apart (collinear
    regressors, a bound, an interval wider than the value, λ > 1), λ is held at its prior
    (κ = λ₀ f1) and the rest refitted: f1 then carries the coal weight and the lateral pressure
    together, the combination the log fixes, and is labelled *combined*; λ is *prior*. A parameter
    still not determined in the reduced fit (f1 with no coal on the conveyor, f) is held too. A
    parameter the first fit identified and the final fit still determines is *identified*. With
    R² < 0.5 everything is held (*prior*). The written θ is always the final fit's, so the
    calibrated scenario reproduces the fitted power: a fitted member of a collinear pair is never
    written beside prior values of the others.
    """
    y = log.power_w
    prior = F.theta_of(p)
    lf0 = F.fit_power(p, d, y, mask)
    boot0 = F.bootstrap_theta(lf0, log.segment, mask, rng, n_boot=n_boot)
    fit_ok = lf0.r2 >= F.R2_LIMIT
    first = _reasons(lf0, boot0.replicates, fit_ok)
    held: set[str] = set()
    if not fit_ok:
        held = {"f", "f1", "lambda"}
    else:
        if first["f1"] or first["kappa"] or first["lambda"]:
            held.add("lambda")
        if first["f"]:
            held.add("f")
    lf, boot, reasons = lf0, boot0, first
    for _ in range(3):
        if not held:
            break
        lf = F.fit_power(p, d, y, mask, hold=F.Hold(frozenset(held), prior))
        boot = F.bootstrap_theta(lf, log.segment, mask, rng, n_boot=n_boot)
        reasons = _reasons(lf, boot.replicates, fit_ok)
        more = {n for n in ("f", "f1") if reasons.get(n)}
        if not more - held:
            break
        held |= more
    messages = []
    reps = boot.replicates
    est = []
    lam0 = float(prior[2] / prior[1]) if prior[1] > 0 else 0.0
    for name, key, k in _SPEC:
        v = float(lf.theta[k])
        if (name == "f" and "f" in held) or (name in ("f1", "kappa") and "f1" in held):
            status = PRIOR
            why = _FAILED if not fit_ok else first.get(name) or reasons.get(name) or "held at the prior"
            lo = hi = math.nan
        else:
            lo, hi = (float(q) for q in np.percentile(reps[:, k], [2.5, 97.5]))
            combined = bool(first.get(name)) or (name in ("f1", "kappa") and "lambda" in held)
            status = COMBINED if combined else IDENTIFIED
            if status == COMBINED and name == "f1" and "lambda" in held:
                why = (f"fitted with λ held at its prior {lam0:.4g} (κ = f1 λ: {first.get('kappa') or first.get('lambda')}"
                       f"), so f1 carries the coal weight and the lateral pressure together; 95 % interval given "
                       f"λ = {lam0:.4g}")
            elif status == COMBINED and name == "kappa":
                why = f"κ = f1 λ with λ held at its prior {lam0:.4g}; 95 % interval given that λ"
            elif status == COMBINED:
                why = f"{first.get(name)} in the full fit; refitted with {', '.join(sorted(held))} held at the prior"
            else:
                why = ""
        est.append(ParameterEstimate(name, key, v, lo, hi, float(prior[k]), status == IDENTIFIED, why,
                                     _rel_half(v, lo, hi), float(lf.vif[k]) if status != PRIOR else math.nan,
                                     status=status))
    lam = float(lf.theta[2] / lf.theta[1]) if lf.theta[1] > 0 else p.lateral_pressure_coefficient
    if "lambda" in held or "f1" in held:
        why = _FAILED if not fit_ok else (first.get("lambda") or "held at the prior")
        est.append(ParameterEstimate("lambda", "resistance.lateral_pressure_coefficient", lam, math.nan, math.nan,
                                     p.lateral_pressure_coefficient, False, why, status=PRIOR))
    else:
        lam_reps = np.where(reps[:, 1] > 0, reps[:, 2] / reps[:, 1], np.nan)
        lo, hi = np.nanpercentile(lam_reps, [2.5, 97.5])
        est.append(ParameterEstimate("lambda", "resistance.lateral_pressure_coefficient", lam, float(lo), float(hi),
                                     p.lateral_pressure_coefficient, True, "", _rel_half(lam, lo, hi),
                                     status=IDENTIFIED))
    if not fit_ok:
        messages.append(f"R² = {lf0.r2:.3f} < {F.R2_LIMIT}: the logged power does not follow this conveyor's "
                        "model (another conveyor, wrong scenario, or no signal); no parameter is identified, the "
                        "calibrated scenario keeps the prior")
    on_bound = [n for n in ("f", "f1", "kappa") if "bound" in first.get(n, "")]
    if fit_ok and on_bound:
        messages.append(f"{', '.join(on_bound)} sit(s) on the bound of the admitted range in the full fit: the log "
                        "may come from another conveyor, or the scenario's geometry, chain or drives do not match it")
    for e in est:
        if e.status == PRIOR and e.key and fit_ok:
            messages.append(f"{e.name} ({e.key}) is unidentifiable from this log: {e.reason}; condition number of "
                            f"the regressors {lf0.condition_number:.3g}; held at the prior {e.prior:.4g} and the "
                            "rest refitted")
        elif e.status == COMBINED and e.key:
            messages.append(f"{e.name} ({e.key}) = {e.value:.4g} is a combined estimate: {e.reason}")
    return lf, boot, est, held, messages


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


def _rel_half(value, lo, hi) -> float:
    return float((hi - lo) / (2 * abs(value))) if value != 0 and math.isfinite(hi - lo) else math.inf


def _unidentified(value, lo, hi, vif, fit_ok, at_bound) -> str:
    if not fit_ok:
        return "power fit failed (R² too low)"
    if not math.isfinite(vif):
        return "its regressor vanishes or is exactly collinear with the others (the log has no such signal)"
    if vif > F.VIF_LIMIT:
        return f"its regressor is nearly collinear with the others (variance inflation {vif:.3g} > {F.VIF_LIMIT:g})"
    if at_bound:
        return "the fit sits on the bound of the admitted range"
    if value <= 0 or (hi - lo) > F.REL_WIDTH_LIMIT * abs(value):
        return f"95 % interval [{lo:.3g}, {hi:.3g}] wider than {F.REL_WIDTH_LIMIT:.0%} of the value"
    return ""


def calibrated_scenario(scenario: Scenario, estimates) -> Scenario:
    """The scenario with the θ of the final fit written to its keys (identified and combined values; the
    held ones are the prior's, so the written set is the one the fit found together)."""
    data = scenario.model_dump()
    for e in estimates:
        if e.key and e.status in (IDENTIFIED, COMBINED):
            sec, key = e.key.split(".")
            data[sec][key] = float(e.value)
    data["name"] = f"{scenario.name} (calibrated)"
    return scenario_from_dict(data)
