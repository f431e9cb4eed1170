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


@dataclass(frozen=True)
class SpeedTest:
    """Does β depend on the chain speed? The pooled law, per-run β and a linear β(v_j), with
    block-bootstrap intervals (:func:`spill_speed_test`).

    Attributes
    ----------
    closure : FlightSpill
        The pooled fit (β, M*, δ) of all runs.
    intervals : dict of str to (float, float)
        95 % percentile intervals of β [-], M* [kg/m], δ [kg/m] and β1 [s/m].
    per_run : dict of str to dict
        Per run: v_j [m/s], samples, β with M* and δ held at the pooled values, its 95 % interval.
    slope_per_m_per_s : float
        β1 of β(v_j) = β0 + β1 (v_j − v_ref), M* and δ shared [s/m].
    intercept : float
        β0 at ``reference_speed_m_per_s`` [-].
    reference_speed_m_per_s : float
        v_ref, the sample-weighted mean chain speed [m/s].
    p_value : float
        Two-sided bootstrap p of β1 = 0 [-].
    n_boot : int
        Bootstrap draws (blocks of ``block_frames`` frame pairs resampled within each run).
    block_frames : int
    run_slope_per_m_per_s, run_slope_95 : float, (float, float)
        Slope of the per-run β against v_j (least squares over the runs) and its 95 % t-interval
        (n_runs − 2 degrees of freedom): the run is the unit of replication of a speed, so this
        interval carries the run-to-run scatter that the sample bootstrap cannot see.
    demanded : bool
        Whether the data demand the dependence: the 95 % intervals of β1 *and* of the run-level
        slope exclude 0, with the same sign, *and* β changes by more than
        :data:`MATERIAL_BETA_CHANGE` over the runs' speed range.
    """

    closure: FlightSpill
    intervals: dict
    per_run: dict
    slope_per_m_per_s: float
    intercept: float
    reference_speed_m_per_s: float
    p_value: float
    n_boot: int
    block_frames: int
    speed_range_m_per_s: tuple[float, float]
    run_slope_per_m_per_s: float
    run_slope_95: tuple[float, float]
    demanded: bool

    def to_dict(self) -> dict:
        """JSON-able mapping."""
        c = self.closure
        return {"kind": "scraperflow-dem-spill-speed-test", "surcharge_speed_ratio": c.surcharge_speed_ratio,
                "flight_held_load_kg_per_m": c.flight_held_load_kg_per_m,
                "spill_transition_kg_per_m": c.spill_transition_kg_per_m,
                "intervals_95": {k: list(v) for k, v in self.intervals.items()}, "per_run": self.per_run,
                "beta_slope_per_m_per_s": self.slope_per_m_per_s, "beta_at_reference": self.intercept,
                "reference_speed_m_per_s": self.reference_speed_m_per_s, "p_value": self.p_value,
                "n_boot": self.n_boot, "block_frames": self.block_frames,
                "speed_range_m_per_s": list(self.speed_range_m_per_s),
                "run_level_slope_per_m_per_s": self.run_slope_per_m_per_s, "run_level_slope_95": list(self.run_slope_95),
                "demanded": self.demanded}


#: Change of β over the training speed range below which a chain-speed dependence is immaterial
#: (about the plateau bound of the protocol: Δξ ≈ (1 − M_e/q) Δβ, 2 % of ξ at the heavy loads) [-].
MATERIAL_BETA_CHANGE = 0.02


def _fit_speed(m, g, v, v_ref, start):
    """Least squares of g = v (1 − β0 − β1 (v − v_ref)) G(M; M*, δ): (β0, β1, M*, δ)."""
    m_top = float(np.max(m))

    def resid(p):
        b0, b1, ms, d = p
        c = FlightSpill(0.5, max(ms, 0.0), max(d, 0.0))
        return v * (1.0 - b0 - b1 * (v - v_ref)) * c.spill(m) - g

    res = least_squares(resid, x0=np.array(start, float), bounds=([1e-6, -2.0, 0.0, 0.0], [1.0, 2.0, m_top, m_top]),
                        x_scale=[0.1, 0.1, 50.0, 50.0])
    return res.x


def _beta_fixed_shape(closure: FlightSpill, s: SpillSamples) -> float:
    """β of one run with M* and δ of ``closure``: (1 − β) = Σ G g/v / Σ G² (linear least squares)."""
    G = np.asarray(closure.spill(s.load_kg_per_m), float)
    den = float(np.sum(G * G))
    return math.nan if den <= 0 else 1.0 - float(np.sum(G * s.back_flux_kg_per_s / s.chain_speed_m_per_s)) / den


def spill_speed_test(parts: list[SpillSamples], names: list[str], frames_per_run: list[int], *, n_boot: int = 400,
                     block_frames: int = 5, seed: int = 20261224) -> SpeedTest:
    """Test whether β depends on the chain speed, from the compartment samples of the training runs.

    Parameters
    ----------
    parts : list of SpillSamples
        One per run (:func:`run_spill_samples`), in frame order.
    names : list of str
        Run names.
    frames_per_run : list of int
        Frame pairs of each run (sets the block length in samples).
    n_boot : int
        Bootstrap draws.
    block_frames : int
        Block length in frame pairs: samples of neighbouring frames are correlated (the same
        compartments, 1 s apart), so blocks of consecutive samples are resampled within each run.
    seed : int

    Notes
    -----
    The pooled law (β, M*, δ) and the extended law β(v_j) = β0 + β1 (v_j − v_ref) with shared
    M*, δ are fitted by least squares of g_k; every draw refits both on a block-bootstrap sample
    (stratified by run, so the design of speeds is kept). β1 = 0 is rejected when its 95 %
    percentile interval excludes 0; p is twice the smaller tail share.
    """
    if len(parts) < 2 or len({float(p.chain_speed_m_per_s[0]) for p in parts if len(p)}) < 2:
        raise SpillFitError("a chain-speed test needs training runs at two chain speeds or more")
    pooled = SpillSamples.concat(parts)
    m, g, v = pooled.load_kg_per_m, pooled.back_flux_kg_per_s, pooled.chain_speed_m_per_s
    v_ref = float(np.mean(v))
    closure, _ = fit_spill(pooled)
    start = (closure.surcharge_speed_ratio, 0.0, closure.flight_held_load_kg_per_m, closure.spill_transition_kg_per_m)
    b0, b1, _, _ = _fit_speed(m, g, v, v_ref, start)
    rng = np.random.default_rng(seed)
    blocks = []
    for p, nf in zip(parts, frames_per_run):
        n = len(p)
        size = max(1, int(round(block_frames * n / max(nf, 1))))
        blocks.append((n, size))
    draws = {"beta": [], "held_load": [], "transition": [], "slope": []}
    run_draws: list[list[float]] = [[] for _ in parts]
    for _ in range(n_boot):
        idx_parts = []
        for (n, size) in blocks:
            n_blocks = int(math.ceil(n / size))
            starts = rng.integers(0, max(n - size, 0) + 1, n_blocks)
            idx_parts.append(np.concatenate([np.arange(s0, min(s0 + size, n)) for s0 in starts])[:n])
        sub = [SpillSamples(p.load_kg_per_m[i], p.back_flux_kg_per_s[i], p.forward_flux_kg_per_s[i],
                            p.chain_speed_m_per_s[i]) for p, i in zip(parts, idx_parts)]
        cat = SpillSamples.concat(sub)
        c, _ = fit_spill(cat, start=(closure.surcharge_speed_ratio, closure.flight_held_load_kg_per_m,
                                     closure.spill_transition_kg_per_m))
        draws["beta"].append(c.surcharge_speed_ratio)
        draws["held_load"].append(c.flight_held_load_kg_per_m)
        draws["transition"].append(c.spill_transition_kg_per_m)
        x = _fit_speed(cat.load_kg_per_m, cat.back_flux_kg_per_s, cat.chain_speed_m_per_s, v_ref, (b0, b1, *start[2:]))
        draws["slope"].append(float(x[1]))
        for k, s in enumerate(sub):
            run_draws[k].append(_beta_fixed_shape(closure, s))
    ci = {k: (float(np.nanpercentile(a, 2.5)), float(np.nanpercentile(a, 97.5))) for k, a in draws.items()}
    slope = np.array(draws["slope"])
    p_val = float(min(1.0, 2.0 * min(np.mean(slope <= 0.0), np.mean(slope >= 0.0))))
    per_run = {}
    for name, p, rd in zip(names, parts, run_draws):
        per_run[name] = {"chain_speed_m_per_s": float(p.chain_speed_m_per_s[0]) if len(p) else math.nan,
                         "n_samples": len(p), "beta": _beta_fixed_shape(closure, p),
                         "beta_95": [float(np.nanpercentile(rd, 2.5)), float(np.nanpercentile(rd, 97.5))],
                         "load_range_kg_per_m": [float(p.load_kg_per_m.min()), float(p.load_kg_per_m.max())]
                         if len(p) else [math.nan, math.nan]}
    vr = (float(np.min(v)), float(np.max(v)))
    rv = np.array([r["chain_speed_m_per_s"] for r in per_run.values()])
    rb = np.array([r["beta"] for r in per_run.values()])
    run_slope, run_ci = math.nan, (math.nan, math.nan)
    if len(rv) >= 3 and np.ptp(rv) > 0:
        from scipy.stats import t as student_t

        slope_r, icpt = np.polyfit(rv, rb, 1)
        resid = rb - (slope_r * rv + icpt)
        se = math.sqrt(float(np.sum(resid ** 2)) / (len(rv) - 2) / float(np.sum((rv - rv.mean()) ** 2)))
        half = float(student_t.ppf(0.975, len(rv) - 2)) * se
        run_slope, run_ci = float(slope_r), (float(slope_r - half), float(slope_r + half))
    sample_sign = 1 if ci["slope"][0] > 0.0 else -1 if ci["slope"][1] < 0.0 else 0
    run_sign = 1 if run_ci[0] > 0.0 else -1 if run_ci[1] < 0.0 else 0
    demanded = bool(sample_sign != 0 and sample_sign == run_sign and abs(b1) * (vr[1] - vr[0]) > MATERIAL_BETA_CHANGE)
    return SpeedTest(closure, ci, per_run, float(b1), float(b0), v_ref, p_val, n_boot, block_frames, vr, run_slope,
                     run_ci, demanded)
