"""The transport parameter a calibration fits on the delivered flow: ξ of the constant ratio, β of
flight spill (M* and δ held), by nonlinear least squares (MODEL §15).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from scraperflow.calibrate import fit as F
from scraperflow.calibrate.drive import drive_path
from scraperflow.calibrate.log import MeasuredLog
from scraperflow.params import CutParams, TransportModel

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
