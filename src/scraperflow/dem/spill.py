"""The flight-spill law fitted from tracked DEM particles (MODEL.md §3.5, "Calibration from DEM").

(1) In every dump frame each particle on the conveyor is put in a flight compartment of the
chain frame, y = x − v_j t (compartment = one flight pitch between two flights); the
compartment load is M_k = (mass in compartment k)/p [kg/m]. Between two frames ≤ 1 s apart the
mass that moved back by at least one compartment (by particle id) is the back-spill across the
rear flight, g_k = Δm_back/Δt [kg/s]. Compartments within one pitch of the loading zone, at the
tail wall or at the head are excluded. (β, M*, δ) are the least-squares fit of
g_k = v_j (1 − β) G(M_k) (:meth:`FlightSpill.back_spill_flux`), pooled over the training runs.
(2) The plateau mass balance cross-checks it: ξ_plateau = (Q̄/q_DEM + σ v_q)/v_j against
ξ(q_DEM) = 1 − (1 − β) G(q_DEM)/q_DEM. (4) β is reported with d/h_f (particle diameter over
flight height) of the runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from scraperflow.coalflow.transport import FlightSpill
from scraperflow.dem.readers import DemRun, on_conveyor
from scraperflow.errors import InputError

#: Frames further apart than this are not paired [s].
MAX_FRAME_GAP_S = 1.0 + 1e-9
#: Weight of the plateau mass balances in the joint fit, relative to all compartment samples together [-].
#: The fit is then lexicographic in effect: the training plateaus are honoured first (the fitted
#: closure moves by < 1e-3 in β and < 0.5 kg/m in δ between 30 and 100), the compartment samples
#: shape what the plateaus leave free.
PLATEAU_WEIGHT = 100.0
#: Samples needed beyond the onset M* + δ for β and δ to be determined separately [-].
MIN_BEYOND_ONSET = 10


class SpillFitError(InputError):
    """No usable compartment samples, or too few to fit the spill law."""


@dataclass(frozen=True)
class SpillSamples:
    """Compartment samples of one or more runs.

    Attributes
    ----------
    load_kg_per_m : ndarray
        M_k at the first frame of each pair [kg/m].
    back_flux_kg_per_s : ndarray
        g_k, mass that moved back at least one compartment per unit time [kg/s].
    forward_flux_kg_per_s : ndarray
        Mass that moved forward one compartment or more per unit time [kg/s] (≈ 0: no coal
        passes a flight forward).
    chain_speed_m_per_s : ndarray
        v_j of the sample's run [m/s].
    """

    load_kg_per_m: np.ndarray
    back_flux_kg_per_s: np.ndarray
    forward_flux_kg_per_s: np.ndarray
    chain_speed_m_per_s: np.ndarray

    @staticmethod
    def concat(parts: list["SpillSamples"]) -> "SpillSamples":
        """Pool the samples of several runs."""
        cat = lambda name: np.concatenate([getattr(p, name) for p in parts]) if parts else np.zeros(0)  # noqa: E731
        return SpillSamples(cat("load_kg_per_m"), cat("back_flux_kg_per_s"), cat("forward_flux_kg_per_s"),
                            cat("chain_speed_m_per_s"))

    def __len__(self) -> int:
        return len(self.load_kg_per_m)


def compartment_index(x_m, t_s: float, chain_speed_m_per_s: float, pitch_m: float, flight_origin_m: float) -> np.ndarray:
    """Flight compartment of each position in the chain frame, floor((x − v_j t − y_0)/p) [-].

    ``flight_origin_m`` y_0 is the position of one flight at t = 0 (compartment k lies between
    the flights at y_0 + k p and y_0 + (k + 1) p of the chain frame).
    """
    return np.floor((np.asarray(x_m, float) - chain_speed_m_per_s * t_s - flight_origin_m) / pitch_m).astype(np.int64)


def spill_samples(times_s, ids, x_m, mass_kg, *, chain_speed_m_per_s: float, pitch_m: float, flight_origin_m: float,
                  usable) -> SpillSamples:
    """Compartment loads and back-spill fluxes from tracked particles (pure arrays).

    Parameters
    ----------
    times_s : sequence of float
        Frame times [s].
    ids, x_m, mass_kg : sequence of arrays
        Per frame: particle ids, positions x [m] and masses [kg] of the coal on the conveyor.
    chain_speed_m_per_s, pitch_m, flight_origin_m : float
        v_j [m/s], flight pitch p [m] and one flight's position at t = 0 [m].
    usable : callable
        ``usable(t0, t1, x_lo, x_hi)`` → bool array: whether compartments spanning
        [x_lo, x_hi] at t0 (and shifted by v_j (t1 − t0) at t1) may be used (loading zone and
        ends excluded by the caller).
    """
    vj, loads, back, fwd = chain_speed_m_per_s, [], [], []
    for n in range(len(times_s) - 1):
        t0, t1 = float(times_s[n]), float(times_s[n + 1])
        dt = t1 - t0
        if not (0 < dt <= MAX_FRAME_GAP_S):
            continue
        c0 = compartment_index(x_m[n], t0, vj, pitch_m, flight_origin_m)
        c1 = compartment_index(x_m[n + 1], t1, vj, pitch_m, flight_origin_m)
        if not len(c0):
            continue
        k = np.unique(c0)
        x_lo = flight_origin_m + vj * t0 + k * pitch_m
        ok = np.asarray(usable(t0, t1, x_lo, x_lo + pitch_m), bool)
        if not ok.any():
            continue
        load = np.array([mass_kg[n][c0 == kk].sum() for kk in k]) / pitch_m
        common, i0, i1 = np.intersect1d(ids[n], ids[n + 1], assume_unique=True, return_indices=True)
        jump = c1[i1] - c0[i0]
        m = mass_kg[n][i0]
        pos = np.searchsorted(k, c0[i0])
        g_back = np.bincount(pos, weights=np.where(jump <= -1, m, 0.0), minlength=len(k)) / dt
        g_fwd = np.bincount(pos, weights=np.where(jump >= 1, m, 0.0), minlength=len(k)) / dt
        loads.append(load[ok])
        back.append(g_back[ok])
        fwd.append(g_fwd[ok])
    cat = lambda a: np.concatenate(a) if a else np.zeros(0)  # noqa: E731
    lo = cat(loads)
    return SpillSamples(lo, cat(back), cat(fwd), np.full(len(lo), vj))


def run_spill_samples(run: DemRun, *, min_load_kg_per_m: float = 1.0) -> SpillSamples:
    """:func:`spill_samples` of a DEM run (coal on the conveyor, :func:`on_conveyor`).

    Excluded compartments: within one pitch of the loading zone at either frame, reaching the
    tail wall (x < p) or the head (x > L − p), and compartments holding less than
    ``min_load_kg_per_m``.
    """
    case = run.case
    if case.conveyor != "afc":
        raise SpillFitError(f"{run.folder}: a belt has no flights; the spill law needs the AFC variant")
    if not run.frames or "id" not in run.frames[0].columns:
        raise SpillFitError(f"{run.folder}: the spill fit needs particle dumps with ids")
    p, vj, half = case.flight_spacing_m, case.chain_speed_m_per_s, 0.5 * case.source_width_m
    tau = case.landing_delay_s()
    # flights of the deck at t = 0: x = L − p/2 − k p  →  origin (mod p)
    y0 = (case.length_m - 0.5 * p) % p
    ids, xs, ms = [], [], []
    for f in run.frames:
        sel = on_conveyor(f, case)
        ids.append(f["id"][sel].astype(np.int64))
        xs.append(f["x"][sel])
        ms.append(f["mass"][sel])

    def usable(t0, t1, lo, hi):
        ok = np.ones(len(lo), bool)
        for t, shift in ((t0, 0.0), (t1, vj * (t1 - t0))):
            a, b = lo + shift, hi + shift
            xs_t = float(case.source_centre_m(max(t - tau, 0.0)))
            ok &= (b < xs_t - half - p) | (a > xs_t + half + p)
            ok &= (a >= p) & (b <= case.length_m - p)
        return ok

    s = spill_samples(run.frame_times_s, ids, xs, ms, chain_speed_m_per_s=vj, pitch_m=p, flight_origin_m=y0,
                      usable=usable)
    keep = s.load_kg_per_m >= min_load_kg_per_m
    return SpillSamples(s.load_kg_per_m[keep], s.back_flux_kg_per_s[keep], s.forward_flux_kg_per_s[keep],
                        s.chain_speed_m_per_s[keep])


@dataclass(frozen=True)
class SpillFit:
    """The fitted flight-spill closure and its evidence.

    Attributes
    ----------
    closure : FlightSpill
        β [-], M* [kg/m], δ [kg/m].
    rms_kg_per_s : float
        RMS residual of g_k [kg/s].
    n_samples : int
        Compartment samples pooled [-].
    load_range_kg_per_m : tuple of float
        Smallest and largest M_k of the samples [kg/m].
    forward_fraction : float
        Mass moved forward ÷ mass moved back over all samples [-].
    training : tuple of str
        Runs fitted.
    diameter_over_flight_height : dict of str to float
        d/h_f of each run (nominal diameter 2r over the flight height) [-].
    plateau_check : dict of str to dict
        Per run: q_DEM [kg/m], ξ_plateau and ξ(q_DEM) of the fit [-].
    samples_beyond_onset : int
        Samples with M_k > M* + δ, on the linear branch of G [-]. With fewer than
        ``MIN_BEYOND_ONSET`` only (1 − β)/δ is determined, not β and δ apart (:attr:`identified`).
    plateau_constrained : bool
        Whether the training plateaus' mass balances were part of the fit (:func:`fit_spill`).
    alternative : (FlightSpill, float), optional
        The other fit (plateau-constrained when this one is not, and vice versa) and its RMS of
        the compartment samples [kg/s], for comparison; None without training plateaus.
    """

    closure: FlightSpill
    rms_kg_per_s: float
    n_samples: int
    load_range_kg_per_m: tuple[float, float]
    forward_fraction: float
    training: tuple[str, ...] = ()
    diameter_over_flight_height: dict[str, float] = field(default_factory=dict)
    plateau_check: dict[str, dict] = field(default_factory=dict)
    samples_beyond_onset: int = 0
    plateau_constrained: bool = False
    alternative: tuple[FlightSpill, float] | None = None

    @property
    def identified(self) -> bool:
        """Whether enough samples lie beyond the spill onset M* + δ to fix β and δ separately."""
        return self.samples_beyond_onset >= MIN_BEYOND_ONSET

    def to_dict(self) -> dict:
        """JSON-able mapping (the closure under the scenario's key names)."""
        c = self.closure
        return {"kind": "scraperflow-dem-spill-fit", "transport_model": "flight_spill",
                "surcharge_speed_ratio": c.surcharge_speed_ratio,
                "flight_held_load_kg_per_m": c.flight_held_load_kg_per_m,
                "spill_transition_kg_per_m": c.spill_transition_kg_per_m,
                "effective_held_load_kg_per_m": c.effective_held_load_kg_per_m,
                "rms_kg_per_s": self.rms_kg_per_s, "n_samples": self.n_samples,
                "load_range_kg_per_m": list(self.load_range_kg_per_m), "forward_fraction": self.forward_fraction,
                "training": list(self.training), "diameter_over_flight_height": dict(self.diameter_over_flight_height),
                "plateau_check": dict(self.plateau_check), "samples_beyond_onset": self.samples_beyond_onset,
                "identified": self.identified, "plateau_constrained": self.plateau_constrained,
                "alternative_fit": None if self.alternative is None else {
                    "plateau_constrained": not self.plateau_constrained,
                    "surcharge_speed_ratio": self.alternative[0].surcharge_speed_ratio,
                    "flight_held_load_kg_per_m": self.alternative[0].flight_held_load_kg_per_m,
                    "spill_transition_kg_per_m": self.alternative[0].spill_transition_kg_per_m,
                    "rms_kg_per_s": self.alternative[1]}}


def fit_spill(samples: SpillSamples, *, start=(0.8, 100.0, 50.0),
              plateaus: PlateauBalance | None = None) -> tuple[FlightSpill, float]:
    """Least squares of g_k = v_j (1 − β) G(M_k; M*, δ) over the pooled samples, optionally jointly
    with the plateau mass balances of the training runs.

    Parameters
    ----------
    samples : SpillSamples
        The compartment samples (step 1 of the calibration).
    start : tuple of float
        Starting (β [-], M* [kg/m], δ [kg/m]).
    plateaus : PlateauBalance, optional
        Training plateaus q_r with their feed Q̄_r, σ_r v_q,r and v_j,r. Each adds the residual
        of its mass balance, r_r = f(q_r) − (Q̄_r + σ_r v_q,r q_r) [kg/s], weighted by
        ``PLATEAU_WEIGHT`` × √(N_samples / N_plateaus): the plateau set weighs 100² times as much
        as all compartment samples together, so the plateaus are matched first.

    Returns
    -------
    (FlightSpill, float)
        The fitted closure and the RMS residual of the compartment samples [kg/s].

    Raises
    ------
    SpillFitError
        Fewer than 6 samples, or no sample with back-spill.

    Notes
    -----
    Without plateaus this is step (1) of MODEL.md §3.5, the calibration the package uses. The
    plateau term makes step (2), the plateau cross-check, part of the fit: an experiment
    (docs/dem.md), since the compartment law alone leaves the plateaus of the training runs
    1.7–2.4 % slower than their mass balance at r = 0.05 m. Only training runs enter either term.
    """
    if len(samples) < 6:
        raise SpillFitError(f"the spill fit needs at least 6 compartment samples, got {len(samples)}")
    if not np.any(samples.back_flux_kg_per_s > 0):
        raise SpillFitError("no compartment lost coal over its rear flight: no spill to fit")
    m, g, v = samples.load_kg_per_m, samples.back_flux_kg_per_s, samples.chain_speed_m_per_s
    m_top = float(np.max(m))
    weight = 0.0 if plateaus is None or len(plateaus) == 0 else \
        PLATEAU_WEIGHT * math.sqrt(len(samples) / len(plateaus))

    def closure(p):
        b, ms, d = p
        return FlightSpill(min(max(b, 1e-6), 1.0), max(ms, 0.0), max(d, 0.0))

    def residuals(p):
        c = closure(p)
        r = c.back_spill_flux(m, v) - g
        if weight > 0:
            r = np.concatenate([r, weight * plateaus.residual_kg_per_s(c)])
        return r

    res = least_squares(residuals, x0=np.array(start, float),
                        bounds=([1e-6, 0.0, 0.0], [1.0, m_top, m_top]), x_scale=[0.1, 50.0, 50.0])
    fit = closure([float(v_) for v_ in res.x])
    return fit, float(np.sqrt(np.mean((fit.back_spill_flux(m, v) - g) ** 2)))


@dataclass(frozen=True)
class PlateauBalance:
    """Plateaus of training runs and what their mass balance needs (step 2 of MODEL.md §3.5).

    Attributes
    ----------
    load_kg_per_m : ndarray
        DEM plateau q_r [kg/m].
    feed_rate_kg_per_s : ndarray
        Q̄_r [kg/s].
    relative_speed_m_per_s : ndarray
        σ_r v_q,r [m/s] (the loading zone's velocity).
    chain_speed_m_per_s : ndarray
        v_j,r [m/s].
    """

    load_kg_per_m: np.ndarray
    feed_rate_kg_per_s: np.ndarray
    relative_speed_m_per_s: np.ndarray
    chain_speed_m_per_s: np.ndarray

    def __len__(self) -> int:
        return len(self.load_kg_per_m)

    def residual_kg_per_s(self, closure: FlightSpill) -> np.ndarray:
        """f(q_r) − (Q̄_r + σ_r v_q,r q_r) [kg/s]: zero when the closure carries the plateau's feed.

        Notes
        -----
        Behind a source of rate Q̄ moving at σ v_q the steady state satisfies
        f(q) − σ v_q q = Q̄ (§3.5), i.e. ξ(q) = (Q̄/q + σ v_q)/v_j = ξ_plateau.
        """
        q = self.load_kg_per_m
        return closure.flux(q, self.chain_speed_m_per_s) - (self.feed_rate_kg_per_s + self.relative_speed_m_per_s * q)


def calibrate_spill(train: list[DemRun], *, plateaus_kg_per_m: dict[str, float] | None = None,
                    plateau_constraint: bool = False) -> SpillFit:
    """Fit the spill law on the training runs (pooled) with the plateau balance (2) and d/h_f (4).

    Parameters
    ----------
    train : list of DemRun
        Training runs only (held-out runs are never fitted).
    plateaus_kg_per_m : dict of str to float, optional
        DEM plateaus of the training runs [kg/m], by case folder; runs without one are left out of
        the plateau term and the cross-check.
    plateau_constraint : bool
        False (default, MODEL.md §3.5): the compartment samples only, the plateaus a cross-check.
        True: the compartment samples jointly with the plateau mass balances (:func:`fit_spill`
        with ``plateaus``). The other fit is reported beside it (:attr:`SpillFit.alternative`).
    """
    if not train:
        raise SpillFitError("the spill fit needs at least one training run")
    parts = [run_spill_samples(r) for r in train]
    s = SpillSamples.concat(parts)
    with_q = [(r, (plateaus_kg_per_m or {}).get(str(r.folder), math.nan)) for r in train]
    with_q = [(r, q) for r, q in with_q if math.isfinite(q) and q > 0]
    bal = PlateauBalance(*(np.array(a, dtype=float) for a in zip(*[
        (q, r.case.feed_rate_kg_per_s, r.case.direction * r.case.haulage_speed_m_per_s, r.case.chain_speed_m_per_s)
        for r, q in with_q]))) if with_q else None
    alone = fit_spill(s)
    joint = None if bal is None else fit_spill(s, plateaus=bal, start=(alone[0].surcharge_speed_ratio,
                                                                        alone[0].flight_held_load_kg_per_m,
                                                                        alone[0].spill_transition_kg_per_m))
    if plateau_constraint and joint is None:
        raise SpillFitError("a plateau-constrained spill fit needs the plateau of at least one training run")
    (closure, rms), other = (joint, alone) if plateau_constraint else (alone, joint)
    back = float(np.sum(s.back_flux_kg_per_s))
    fwd = float(np.sum(s.forward_flux_kg_per_s))
    check = {}
    for r, q in with_q:
        c = r.case
        xi_p = (c.feed_rate_kg_per_s / q + c.direction * c.haulage_speed_m_per_s) / c.chain_speed_m_per_s
        xi_fit = float(closure.coal_speed(q, 1.0))  # ξ(q) = f(q)/(v_j q)
        xi_other = float(other[0].coal_speed(q, 1.0))
        check[str(r.folder)] = {"plateau_kg_per_m": q, "xi_plateau": xi_p, "xi_fit": xi_fit,
                                "difference": xi_fit - xi_p, "xi_alternative_fit": xi_other}
    onset = closure.flight_held_load_kg_per_m + closure.spill_transition_kg_per_m
    return SpillFit(closure, rms, len(s), (float(s.load_kg_per_m.min()), float(s.load_kg_per_m.max())),
                    fwd / back if back > 0 else math.nan, tuple(str(r.folder) for r in train),
                    {str(r.folder): 2.0 * r.case.particle_radius_m / r.case.flight_height_m for r in train}, check,
                    int(np.sum(s.load_kg_per_m > onset * (1 + 1e-9))),
                    plateau_constrained=plateau_constraint, alternative=other)
