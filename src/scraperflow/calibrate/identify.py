"""Write what you fit (MODEL §15): identifiability of θ = (f, f1, κ), the directions held at the
prior, the label of every parameter (identified, combined, prior) and the calibrated scenario that
carries the final fit's θ.
"""

from __future__ import annotations

import math

import numpy as np

from scraperflow.calibrate import fit as F
from scraperflow.calibrate.drive import DrivenLoads
from scraperflow.calibrate.log import MeasuredLog
from scraperflow.calibrate.result import COMBINED, IDENTIFIED, PRIOR, ParameterEstimate
from scraperflow.scenario import Scenario, scenario_from_dict

#: symbol, scenario key and index into θ of the friction-type parameters
_SPEC = (("f", "resistance.chain_pan_friction", 0), ("f1", "resistance.coal_pan_friction", 1), ("kappa", "", 2))
_FAILED = "power fit failed (R² too low)"


def _reasons(lf: F.LinearFit, iv: F.Intervals, fit_ok: bool) -> dict[str, str]:
    """Why each free parameter of a fit is not identified ("" when it is); λ needs f1 and κ."""
    out = {}
    free = lf.hold.free() if lf.hold is not None else (0, 1, 2)
    for name, _key, k in _SPEC:
        if k not in free and not (k == 2 and 1 in free):
            continue
        lo, hi = float(iv.ci_low[k]), float(iv.ci_high[k])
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
    (fit, intervals, estimates, held, messages)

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
    lf0 = F.fit_power(p, d, y, mask, segment=log.segment)
    boot0 = F.theta_intervals(lf0, log.segment, mask, rng, n_draws=n_boot)
    fit_ok = lf0.r2 >= F.R2_LIMIT
    first = _reasons(lf0, boot0, fit_ok)
    if fit_ok and not first["f"] and (first["f1"] or first["kappa"] or first["lambda"]):
        projected = _fit_along_determined(p, d, log, mask, rng, n_boot, lf0, first)
        if projected is not None:
            return projected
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
        lf = F.fit_power(p, d, y, mask, hold=F.Hold(frozenset(held), prior), segment=log.segment)
        boot = F.theta_intervals(lf, log.segment, mask, rng, n_draws=n_boot)
        reasons = _reasons(lf, boot, fit_ok)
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
            lo, hi = float(boot.ci_low[k]), float(boot.ci_high[k])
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


def _fit_along_determined(p, d: DrivenLoads, log: MeasuredLog, mask, rng, n_boot, lf0: F.LinearFit, first: dict):
    """f1 and κ collinear: refit θ only along the directions the log determines (:func:`F.prior_projection`).

    Returns the tuple of :func:`fit_with_holds`, or None when the projected θ leaves the admitted
    ranges, f is no longer determined, or a second direction is undetermined (no coal on the
    conveyor): the caller then holds parameters at the prior instead.
    """
    prior = F.theta_of(p)
    proj = F.prior_projection(prior, lf0.jacobian, mask, log.segment, lf0.ar1)
    lf = F.fit_power(p, d, log.power_w, mask, hold=proj, segment=log.segment)
    iv = F.theta_intervals(lf, log.segment, mask, rng, n_draws=n_boot)
    th = lf.theta
    lam = float(th[2] / th[1]) if th[1] > 0 else math.nan
    inside = bool(np.all(th >= F.THETA_LOWER) and np.all(th <= F.THETA_UPPER)) and 0.0 <= lam <= 1.0
    f_why = _unidentified(float(th[0]), float(iv.ci_low[0]), float(iv.ci_high[0]), float(lf0.vif[0]), True,
                          at_bound=bool(th[0] <= F.THETA_LOWER[0] + 1e-9 or th[0] >= F.THETA_UPPER[0] - 1e-9))
    # the determined directions must be determined: a second undetermined one (no coal on the conveyor: f1 and κ
    # both without signal) goes to the holds instead
    determined = math.isfinite(lf.condition_number) and lf.condition_number ** 2 < F.VIF_LIMIT
    if not inside or f_why or not determined:
        return None
    v = proj.dropped
    # the dropped direction in the scenario keys (Δf, Δf1, Δλ): Δκ = λ₀ Δf1 + f1₀ Δλ
    v = np.array([v[0], v[1], (v[2] - proj.lambda_prior * v[1]) / prior[1] if prior[1] > 0 else math.nan])
    v = v / np.max(np.abs(v))
    why_pair = first.get("kappa") or first.get("f1") or first.get("lambda")
    along = (f"the log determines one combination of f1 and λ, not each ({why_pair} in the full fit); the prior is "
             f"moved only along what the log fixes, the undetermined direction (Δf, Δf1, Δλ) ∝ ({v[0]:+.3g}, "
             f"{v[1]:+.3g}, {v[2]:+.3g}) is held at the prior (nearest point to the prior in prior-scaled "
             "coordinates); 95 % interval given that")
    reps = iv.replicates
    est = []
    for name, key, k in _SPEC:
        lo, hi = float(iv.ci_low[k]), float(iv.ci_high[k])
        status = IDENTIFIED if name == "f" else COMBINED
        est.append(ParameterEstimate(name, key, float(th[k]), lo, hi, float(prior[k]), status == IDENTIFIED,
                                     "" if status == IDENTIFIED else along, _rel_half(float(th[k]), lo, hi),
                                     float(lf0.vif[k]), status=status))
    lam_reps = np.where(reps[:, 1] > 0, reps[:, 2] / reps[:, 1], np.nan)
    lo, hi = (float(q) for q in np.nanpercentile(lam_reps, [2.5, 97.5]))
    est.append(ParameterEstimate("lambda", "resistance.lateral_pressure_coefficient", lam, lo, hi,
                                 p.lateral_pressure_coefficient, False, along, _rel_half(lam, lo, hi),
                                 status=COMBINED))
    messages = [f"f1, κ and λ are combined estimates: {along}"]
    return lf, iv, est, {"direction"}, messages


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
