"""Calibrate the coal velocity ratio ξ (and test a dispersion coefficient) from DEM runs.

ξ = v_c/v_j is fitted by least squares of the three Table-4 series (each normalised by its
natural scale, equal weights) pooled over the training runs; the result is stored as JSON and
applied to a scenario as ``coal.coal_velocity_ratio``. A dispersion coefficient D can be fitted
as well, as a post-hoc Gaussian spreading of the model's load (the solver is not changed). It
is reported as evidence only — the solver has no dispersion term, so the stored ξ is always the
ξ-only fit — with the verdict "earned" if it lowers the held-out misfit by more than
``earn_threshold`` (default 10 %), and with a physical check: the mass a dispersion term puts
ahead of the flights, where the DEM has none (:func:`front_kinematics`).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

from scraperflow.dem.compare import (DEFAULT_PLAN, Comparison, DemSamples, SamplingPlan, compare_run, dem_samples,
                                     model_series, run_model, series_pairs, steady_load_kg_per_m)
from scraperflow.dem.readers import DemRun
from scraperflow.dem.results import DispersionTest, FrontKinematics, MassAheadOfChain, MeasuredSpeedRatio
from scraperflow.errors import InputError
from scraperflow.io import write_json
from scraperflow.scenario import Scenario, scenario_from_dict

XI_BOUNDS = (0.5, 1.0)   # the scenario's range of coal.coal_velocity_ratio
#: ξ is fitted to the whole-run series (the load level dominates them, and the load level is
#: what the resistance and energy models need); Table 4 is then scored on DEFAULT_PLAN.
CALIBRATION_PLAN = SamplingPlan(transient_window_s=None)
D_GRID_M2_PER_S = (0.003, 0.01, 0.03, 0.1, 0.3)
NO_PLATEAU_NOTE = ("no DEM plateau: no sensor window holds a steady load for 5 s (run too short or the sensors too "
                   "far downstream), so the front fractions have no reference; front kinematics not fitted")


class CalibrationError(InputError):
    """No usable training runs, or an unreadable calibration file."""


@dataclass(frozen=True)
class Calibration:
    """A fitted coal velocity ratio and the evidence behind it.

    Attributes
    ----------
    xi : float
        Fitted ξ = v_c/v_j [-] (use as ``coal.coal_velocity_ratio``).
    objective : float
        Normalised misfit of the training runs at ``xi`` [-].
    training : tuple of str
        Case folders fitted.
    per_run_xi : dict of str to float
        ξ fitted to each training run alone, by case folder [-] (shows any dependence on
        speeds and load).
    measured_speed_ratio : dict of str to MeasuredSpeedRatio
        Coal speed / chain speed and plateau ξ measured in each training run, by case folder [-].
    dispersion_test : DispersionTest or None
        The D fit: D, ξ with D, training and held-out misfits with and without D, verdict
        (None when not run).
    plan : SamplingPlan or None
        The sampling plan used (the profile bin resolved).
    """

    xi: float
    objective: float
    training: tuple[str, ...]
    per_run_xi: dict[str, float] = field(default_factory=dict)
    measured_speed_ratio: dict[str, MeasuredSpeedRatio] = field(default_factory=dict)
    dispersion_test: DispersionTest | None = None
    plan: SamplingPlan | None = None

    def to_dict(self) -> dict:
        """JSON-able mapping (``coal_velocity_ratio`` is the key a scenario uses)."""
        return {"kind": "scraperflow-dem-calibration", "coal_velocity_ratio": self.xi, "xi": self.xi,
                "objective": self.objective, "training": list(self.training), "per_run_xi": dict(self.per_run_xi),
                "measured_speed_ratio": {k: v.to_dict() for k, v in self.measured_speed_ratio.items()},
                "dispersion_test": self.dispersion_test.to_dict() if self.dispersion_test is not None else {},
                "plan": asdict(self.plan) if self.plan is not None else {}}

    @classmethod
    def from_dict(cls, d: dict) -> Calibration:
        """Read back :meth:`to_dict` (missing optional blocks stay empty)."""
        test, plan = d.get("dispersion_test") or None, d.get("plan") or None
        return cls(float(d["xi"]), float(d["objective"]), tuple(d.get("training", ())),
                   {k: float(v) for k, v in d.get("per_run_xi", {}).items()},
                   {k: MeasuredSpeedRatio.from_dict(v) for k, v in d.get("measured_speed_ratio", {}).items()},
                   None if test is None else DispersionTest.from_dict(test),
                   None if plan is None else SamplingPlan(**plan))


def _scales(case) -> dict[str, float]:
    q = steady_load_kg_per_m(case, 1.0)
    w = max(x1 - x0 for x0, x1 in case.sensor_windows_m)
    return {"total_coal_quantity": q * case.length_m, "spatial_distribution": q, "temporal_variation": q * w}


def misfit(samples: list[DemSamples], xi: float, dispersion_m2_per_s: float = 0.0) -> float:
    """Mean over runs and the three series of mean(((model − DEM)/scale)²) [-].

    Scales: Q/(v_j − σ v_q) for the profile, that times the window length for the sensors,
    that times the trough length for the total coal.
    """
    if not samples:
        raise CalibrationError("no DEM runs to fit")
    acc = []
    for sm in samples:
        fld = run_model(sm.run.case, xi, sm.plan, dispersion_m2_per_s)
        pairs = series_pairs(sm, model_series(sm, fld))
        sc = _scales(sm.run.case)
        for name, p in pairs.items():
            if len(p.dem):
                acc.append(float(np.mean(((p.model - p.dem) / sc[name]) ** 2)))
    return float(np.mean(acc))


def fit_xi(samples: list[DemSamples], dispersion_m2_per_s: float = 0.0, bounds=XI_BOUNDS) -> tuple[float, float]:
    """ξ minimising :func:`misfit` on ``bounds`` (bounded Brent); returns (ξ, misfit)."""
    res = minimize_scalar(lambda x: misfit(samples, x, dispersion_m2_per_s), bounds=bounds, method="bounded",
                          options={"xatol": 2e-4})
    return float(res.x), float(res.fun)


def _fit_dispersion(samples, bounds):
    best = (math.inf, 0.0, 0.0)
    for d in D_GRID_M2_PER_S:
        xi, f = fit_xi(samples, d, bounds)
        if f < best[0]:
            best = (f, d, xi)
    f, d, xi = best
    k = D_GRID_M2_PER_S.index(d)
    lo = D_GRID_M2_PER_S[k - 1] if k > 0 else d / 3
    hi = D_GRID_M2_PER_S[k + 1] if k + 1 < len(D_GRID_M2_PER_S) else 3 * d
    res = minimize_scalar(lambda ld: fit_xi(samples, math.exp(ld), bounds)[1], bounds=(math.log(lo), math.log(hi)),
                          method="bounded", options={"xatol": 0.2})
    d = math.exp(float(res.x))
    xi, f = fit_xi(samples, d, bounds)
    return d, xi, f


def calibrate(train: list[DemRun], plan: SamplingPlan = CALIBRATION_PLAN, *, holdout: list[DemRun] = (),
              fit_dispersion: bool = False, earn_threshold: float = 0.10, bounds=XI_BOUNDS) -> Calibration:
    """Fit ξ on the training runs (and test a dispersion coefficient D).

    Parameters
    ----------
    train : list of DemRun
        Runs to fit.
    plan : SamplingPlan
        Sampling of the three series.
    holdout : list of DemRun
        Runs used only to judge whether D earns its place.
    fit_dispersion : bool
        Also fit D (post-hoc spreading of the model field; the solver is unchanged).
    earn_threshold : float
        Minimum relative reduction of the held-out misfit (training misfit if there are no
        held-out runs) for D to be kept [-].
    """
    if not train:
        raise CalibrationError("calibration needs at least one DEM run")
    sm = [dem_samples(r, plan) for r in train]
    xi, f = fit_xi(sm, 0.0, bounds)
    per_run = {str(s.run.folder): fit_xi([s], 0.0, bounds)[0] for s in sm} if len(sm) > 1 else {str(sm[0].run.folder): xi}
    speeds = {str(s.run.folder): MeasuredSpeedRatio.from_speed_ratio(compare_run(s, xi).speed_ratio,
                                                                     plateau_xi(s.run)) for s in sm}
    test = None
    if fit_dispersion:
        d, xi_d, f_d = _fit_dispersion(sm, bounds)
        hs = [dem_samples(r, plan) for r in holdout]
        judge = hs or sm
        base, with_d = misfit(judge, xi, 0.0), misfit(judge, xi_d, d)
        gain = 1.0 - with_d / base if base > 0 else 0.0
        earned = gain > earn_threshold
        test = DispersionTest(
            dispersion_m2_per_s=d, xi_with_dispersion=xi_d, train_misfit_xi_only=f, train_misfit_with_dispersion=f_d,
            judged_on="holdout" if hs else "training", misfit_xi_only=base, misfit_with_dispersion=with_d,
            relative_gain=gain, earn_threshold=earn_threshold, earned=earned,
            mass_ahead_of_chain={str(r.folder): mass_ahead_of_chain(r, xi_d, d) for r in train},
            front={str(r.folder): front_kinematics(r) for r in train})
    return Calibration(xi, f, tuple(str(r.folder) for r in train), per_run, speeds, test, sm[0].plan)


def front_kinematics(run: DemRun, *, bin_m: float = 0.5, plan: SamplingPlan = DEFAULT_PLAN) -> FrontKinematics:
    """Positions of the DEM front over time and what they say about the transport law.

    At every dump frame while the front is inside the trough: x_10 and x_90, the downstream-
    most positions where the profile (``bin_m`` bins, 4-bin running mean) still holds 10 % and
    90 % of the DEM plateau. The speeds of x_10 and x_90 (least squares) and the growth of the
    front width x_10 − x_90 distinguish the two candidate mechanisms: a dispersion term
    (width ∝ √t, x_10 decelerating) or a load-dependent coal speed ξ(M) (a rarefaction: width
    ∝ t, x_10 at the speed of the thinnest coal, x_90 slower than the bulk).

    Returns
    -------
    FrontKinematics
        Frame times t [s], x_10 and x_90 [m], the plateau [kg/m], the speeds of x_10 and x_90
        ÷ v_j [-], the width growth rate [m/s] and R² of the width vs t and vs √t [-]; only
        the times and a note when the front is seen in fewer than 4 frames.
    """
    from scraperflow.dem.compare import dem_samples as _ds, model_series as _ms, plateau_kg_per_m

    case = run.case
    sm = _ds(run, plan)
    xi_p = plateau_xi(run, plan)
    if not math.isfinite(xi_p):
        return FrontKinematics(t_s=(), note=NO_PLATEAU_NOTE)
    q = plateau_kg_per_m(sm, _ms(sm, run_model(case, xi_p, plan)), steady_load_kg_per_m(case, xi_p)).dem_kg_per_m
    edges = np.arange(0.0, case.length_m + 1e-9, bin_m)
    xc = 0.5 * (edges[:-1] + edges[1:])
    rows = []
    for t in run.frame_times_s:
        if t <= 1.0:
            continue
        p = np.convolve(run.profiles_kg_per_m([t], edges)[0], np.ones(4) / 4, mode="same")
        i10, i90 = np.nonzero(p >= 0.1 * q)[0], np.nonzero(p >= 0.9 * q)[0]
        if not (i10.size and i90.size) or xc[i10[-1]] >= case.length_m - 2.0:
            continue
        rows.append((t, xc[i10[-1]], xc[i90[-1]]))
    if len(rows) < 4 or not math.isfinite(q):
        return FrontKinematics(t_s=tuple(float(r[0]) for r in rows), note="front seen in fewer than 4 frames")
    t, x10, x90 = (np.array(c) for c in zip(*rows))
    w = x10 - x90

    def r2(x, y):
        a = np.polyfit(x, y, 1)
        res = y - np.polyval(a, x)
        return float(1 - res.var() / y.var()) if y.var() > 0 else math.nan

    return FrontKinematics(
        t_s=tuple(t.tolist()), x10_m=tuple(x10.tolist()), x90_m=tuple(x90.tolist()), plateau_kg_per_m=q,
        speed10_ratio=float(np.polyfit(t, x10, 1)[0]) / case.chain_speed_m_per_s,
        speed90_ratio=float(np.polyfit(t, x90, 1)[0]) / case.chain_speed_m_per_s,
        width_rate_m_per_s=float(np.polyfit(t, w, 1)[0]), r2_linear=r2(t, w), r2_sqrt=r2(np.sqrt(t), w))


def mass_ahead_of_chain(run: DemRun, xi: float, dispersion_m2_per_s: float,
                        plan: SamplingPlan = DEFAULT_PLAN) -> MassAheadOfChain:
    """Coal ahead of the furthest point the chain can have carried it, DEM vs model [kg].

    x_chain(t) = x_s0 + w/2 + v_j (t − τ) + half a flight pitch: no coal pushed by flights can be
    further downstream. Evaluated at the dump frames while x_chain < L − 1 m.

    Returns
    -------
    MassAheadOfChain
        The maxima over those frames, DEM and model [kg], and the number of frames [-].
    """
    case = run.case
    delay = case.landing_delay_s() if plan.landing_delay else 0.0
    fld = run_model(case, xi, plan, dispersion_m2_per_s)
    x = fld.grid.centres_m
    dem, mod = [0.0], [0.0]
    for t, f in zip(run.frame_times_s, run.frames):
        xc = case.source_start_m + 0.5 * case.source_width_m + case.chain_speed_m_per_s * (t - delay) \
            + 0.5 * case.flight_spacing_m
        if t <= delay or xc >= case.length_m - 1.0:
            continue
        sel = (f["x"] > xc) & (f["x"] <= case.length_m) & (np.abs(f["y"]) <= 0.5 * case.pan_width_m)
        dem.append(float(np.sum(f["mass"][sel])))
        mod.append(float(np.sum(fld.at([t])[0][x > xc]) * fld.grid.dx_m))
    return MassAheadOfChain(dem_max_kg=max(dem), model_max_kg=max(mod), frames=len(dem) - 1)


def plateau_xi(run: DemRun, plan: SamplingPlan = DEFAULT_PLAN) -> float:
    """ξ from the DEM plateau by mass conservation, ξ = (Q/q_DEM + σ v_q)/v_j [-].

    Iterated twice (the plateau is read where the model with that ξ is steady).
    """
    from scraperflow.dem.compare import model_series as _ms, plateau_kg_per_m

    case, sm, xi = run.case, dem_samples(run, plan), 0.9
    for _ in range(3):
        q = plateau_kg_per_m(sm, _ms(sm, run_model(case, xi, plan)), steady_load_kg_per_m(case, xi)).dem_kg_per_m
        if not math.isfinite(q):
            return math.nan
        xi = float(np.clip((case.feed_rate_kg_per_s / q + case.direction * case.haulage_speed_m_per_s)
                           / case.chain_speed_m_per_s, *XI_BOUNDS))
    return xi


def write_calibration(path: str | Path, cal: Calibration) -> Path:
    """Store a calibration as JSON (atomic, versioned)."""
    return write_json(path, cal.to_dict())


def read_calibration(path: str | Path) -> Calibration:
    """Read a calibration JSON written by :func:`write_calibration`."""
    p = Path(path)
    try:
        return Calibration.from_dict(json.loads(p.read_text(encoding="utf-8")))
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as err:
        raise CalibrationError(f"{p}: not a readable calibration file ({err})") from None


def apply_calibration(scenario: Scenario, cal: Calibration) -> Scenario:
    """The scenario with the constant-ratio transport at the calibrated ξ (validated).

    The fitted ξ belongs to ``coal.transport_model = "constant_ratio"``, so the result sets that
    model (the flight-spill keys cleared) whatever the scenario's transport was; the flight-spill
    law has its own calibration (:func:`scraperflow.dem.spill.calibrate_spill`).
    """
    data = scenario.model_dump()
    data["coal"].update(transport_model="constant_ratio", coal_velocity_ratio=round(cal.xi, 4),
                        surcharge_speed_ratio=None, flight_held_load_kg_per_m=None, spill_transition_kg_per_m=None)
    return scenario_from_dict(data)


def validate_runs(runs: list[DemRun], cal: Calibration, plan: SamplingPlan = DEFAULT_PLAN,
                  uncalibrated_xi: float = 1.0) -> list[tuple[Comparison, Comparison]]:
    """(uncalibrated, calibrated) comparisons of each run: ξ = ``uncalibrated_xi`` vs the fitted ξ."""
    out = []
    for r in runs:
        s = dem_samples(r, plan)
        out.append((compare_run(s, uncalibrated_xi, label=f"{r.case.name} (xi={uncalibrated_xi:g})"),
                    compare_run(s, cal.xi, label=f"{r.case.name} (xi={cal.xi:.3f})")))
    return out
