"""What a calibration returns: parameter estimates and their labels, the self-check, energy per pass,
and the :class:`CalibrationResult` (MODEL §15, docs/calibration.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from scraperflow.errors import ScraperflowError
from scraperflow.scenario import Scenario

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
#: fitted along the combination of collinear parameters the log fixes, the undetermined direction (or a partner)
#: held at the prior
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
    hac_lags : int
        Bartlett bandwidth of the prewhitened Newey–West covariance of θ [samples].
    n_boot : int
        Draws of θ from its covariance (λ and the derived shares) and drive-split bootstrap replicates.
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
        What the final fit held at the prior: parameters (``lambda``, ``f1``, ``f``) or ``direction``, the
        combination of f1 and λ the log does not determine (:class:`~scraperflow.calibrate.fit.PriorProjection`).
    projection : PriorProjection or None
        With ``direction`` held: the determined directions and the held one.
    residual_ar1 : float
        AR(1) ρ the fit and its intervals were prewhitened with (Prais–Winsten) [-].
    theta_covariance : ndarray, shape (3, 3), or None
        Covariance of θ = (f, f1, κ) of the final fit (prewhitened HAC; zero along held directions) [-].
    """

    parameters: tuple
    r2: float
    residual_lag1: float
    hac_lags: int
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
    projection: object = None
    theta_covariance: np.ndarray | None = None
    residual_ar1: float = 0.0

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
