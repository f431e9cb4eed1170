"""The 1-D coal-flow model on the geometry, speeds and feed of a DEM run, and the three
series of the paper's Table 4 (total coal, spatial profile, sensor time series).

Sampling (docs/dem.md, "Sampling"). The samples are chosen once per run from a-priori
quantities and the DEM only — never from the model — so that every ξ is scored on the same
samples:

* total coal on the conveyor: block means of the bed mass over ``total_block_s`` (2 s, two
  flight periods at 1 m/s), the whole run;
* spatial profile: mass per metre in ``profile_bin_m`` bins (the flight pitch, the DEM's own
  resolution) from the dump frames every ``profile_every_s`` (5 s), pooled;
* temporal variation: block means over ``series_block_s`` (2 s) of the coal in each 1-m
  sensor window, pooled over the windows;
* only where coal can be at all (between the upstream edge of the loading zone and the
  furthest point the chain can have carried it): zero-against-zero samples agree trivially;
* with ``transient_window_s`` (default) only near the fronts: sensor blocks within ±T_w of
  the DEM's arrival and profile bins within ±T_w·v_j of the DEM's front, while the front is
  inside the trough. On a plateau a deterministic model is one value against the DEM's
  particle noise: K-S then measures the noise, and Spearman's ranks there are noise-driven
  (D ≈ half the plateau share of the samples, whatever the noise amplitude).

The model deposits coal on the conveyor the moment it is cut, the DEM inserts it above the bed:
with ``landing_delay`` the model is compared at t − τ, τ the mean fall time of the case.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.special import ndtr

from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.solver import FlowResult, simulate_flow
from scraperflow.coalflow.source import DrumSource
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.dem.deck import DemCase
from scraperflow.dem.protocol import first_crossing_s
from scraperflow.dem.readers import DemRun, MassBalance
from scraperflow.dem.results import Plateau, SensorArrival, SpeedRatio
from scraperflow.errors import UnsupportedSettingError
from scraperflow.params import SpillDispersion
from scraperflow.validate import ComparisonStats, compare_samples

SERIES_UNITS = {"total_coal_quantity": "kg", "spatial_distribution": "kg/m", "temporal_variation": "kg"}


@dataclass(frozen=True)
class SamplingPlan:
    """How the model/DEM samples of the three Table-4 series are taken (see module notes).

    Parameters
    ----------
    grid_dx_m : float
        Cell width of the 1-D model [m].
    total_block_s, series_block_s : float
        Block length of the total-coal and sensor series [s].
    profile_start_s, profile_every_s : float
        First profile time and spacing of the profile times [s].
    profile_bin_m : float or None
        Bin width of the spatial profile [m] (None: the flight pitch; 1 m on a belt).
    transient_window_s : float or None
        Half-width T_w of the transient windows [s]: sensor blocks within ±T_w of the DEM's
        arrival at that sensor; profile bins within ±T_w·v_j of the DEM's front, at profile
        times while that front is inside the trough. None: whole run, whole trough.
    landing_delay : bool
        Compare the model at t − τ (τ = fall time from the insertion box) [-].
    arrival_fraction : float
        Arrival (and front) = first time a sensor holds (last bin that holds) this fraction of
        the ideal load Q/(v_j − σ v_q) [-]; independent of the model parameters.
    """

    grid_dx_m: float = 0.25
    total_block_s: float = 2.0
    series_block_s: float = 2.0
    profile_start_s: float = 5.0
    profile_every_s: float = 5.0
    profile_bin_m: float | None = None
    transient_window_s: float | None = 10.0
    landing_delay: bool = True
    arrival_fraction: float = 0.5


DEFAULT_PLAN = SamplingPlan()


# --------------------------------------------------------------------------------------------
# the 1-D model on the DEM case
# --------------------------------------------------------------------------------------------
def model_sources(case: DemCase) -> list[DrumSource]:
    """The DEM source as drum sources: centre x_s0, velocity σ v_q, rate Q, width w.

    A feed stop is one source ending at ``feed_end_s``; a feed step down to Q_a is a source of
    rate Q_a for the whole run plus one of rate Q − Q_a ending at the step. A step up would
    need a source that starts late, which :class:`DrumSource` has not: refused by name.
    """
    kw = dict(start_m=case.source_start_m, velocity_m_per_s=case.direction * case.haulage_speed_m_per_s,
              width_m=case.source_width_m)
    q, qa = case.feed_rate_kg_per_s, case.feed_rate_after_kg_per_s
    if qa <= 0:
        return [DrumSource(rate_kg_per_s=q, t_end_s=case.feed_end_s, **kw)]
    if qa > q:
        raise UnsupportedSettingError(
            "feed_rate_after_kg_per_s", f"[kg/s]: the 1-D model of a DEM case takes a feed step down only "
            f"(Q {q:g} -> {qa:g} kg/s is a step up)")
    return [DrumSource(rate_kg_per_s=qa, **kw), DrumSource(rate_kg_per_s=q - qa, t_end_s=case.feed_end_s, **kw)]


def steady_load_kg_per_m(case: DemCase, xi: "float | FlightSpill") -> float:
    """Steady load downstream of the source [kg/m] (docs/model.md §3.3c, §3.5).

    Q/(ξ v_j − σ v_q) for the constant ratio ξ; for a flight-spill closure the root q of
    f(q) − σ v_q q = Q (:meth:`FlightSpill.steady_load`).
    """
    if isinstance(xi, FlightSpill):
        return float(xi.steady_load(case.feed_rate_kg_per_s, case.chain_speed_m_per_s, case.haulage_speed_m_per_s,
                                    case.direction))
    return case.feed_rate_kg_per_s / (xi * case.chain_speed_m_per_s - case.direction * case.haulage_speed_m_per_s)


#: Bed packing of the DEM deck, ρ_b = 0.55 ρ_coal (the insertion-box height and
#: :data:`scraperflow.scenario.DEM_FLIGHT_HELD_LOAD_KG_PER_M` use it).
DEM_BED_PACKING = 0.55


def case_flight_held_load_kg_per_m(case: DemCase) -> float:
    """The load the case's flights hold, ρ_b b_p h_f = 0.55 ρ_coal b_p h_f [kg/m]."""
    return DEM_BED_PACKING * case.materials.coal_density_kg_per_m3 * case.pan_width_m * case.flight_height_m


def case_flight_spill(case: DemCase, scenario) -> tuple[FlightSpill, dict]:
    """The scenario's flight-spill closure on a DEM case, and where each parameter comes from.

    β is ``coal.surcharge_speed_ratio`` (its default: the DEM calibration's 0.749). M* and δ are
    ``coal.flight_held_load_kg_per_m`` and ``coal.spill_transition_kg_per_m`` when the scenario
    gives them; otherwise the DEM calibration (M* = 0, δ = 2.878 ρ_b b_p h_f) scaled to the flights
    of the case (:func:`case_flight_held_load_kg_per_m`), as the scenario scales it to a face.

    Returns
    -------
    (FlightSpill, dict)
        The closure, and ``{"surcharge_speed_ratio": (value, source), ...}``.
    """
    from scraperflow.scenario import (DEFAULT_HELD_LOAD_RATIO, DEFAULT_SURCHARGE_SPEED_RATIO,
                                      DEFAULT_TRANSITION_RATIO)

    coal = scenario.coal
    held_load = case_flight_held_load_kg_per_m(case)
    beta = (coal.surcharge_speed_ratio, "coal.surcharge_speed_ratio"
            + (", the default: the DEM calibration" if coal.surcharge_speed_ratio == DEFAULT_SURCHARGE_SPEED_RATIO else "")) \
        if coal.surcharge_speed_ratio is not None else (DEFAULT_SURCHARGE_SPEED_RATIO, "the DEM calibration")
    ms = (coal.flight_held_load_kg_per_m, "coal.flight_held_load_kg_per_m") if coal.flight_held_load_kg_per_m \
        is not None else (DEFAULT_HELD_LOAD_RATIO * held_load, f"DEM calibration × this case's ρ_b b_p h_f "
                                                               f"{held_load:.1f} kg/m")
    delta = (coal.spill_transition_kg_per_m, "coal.spill_transition_kg_per_m") if coal.spill_transition_kg_per_m \
        is not None else (DEFAULT_TRANSITION_RATIO * held_load, f"DEM calibration × this case's ρ_b b_p h_f "
                                                                f"{held_load:.1f} kg/m")
    closure = FlightSpill(float(beta[0]), float(ms[0]), float(delta[0]))
    return closure, {"surcharge_speed_ratio": beta, "flight_held_load_kg_per_m": ms, "spill_transition_kg_per_m": delta}


@dataclass(frozen=True)
class ModelField:
    """The model's load M(x, t) on the DEM case, evaluated at DEM times.

    ``at(t)`` interpolates linearly between the stored step frames (exact for the CFL = 1
    shift of a translating profile) at t − delay, and is zero before the delay.
    """

    result: FlowResult
    delay_s: float
    xi: float
    dispersion_m2_per_s: float = 0.0
    case: DemCase | None = None

    @property
    def grid(self) -> Grid:
        return self.result.grid

    def at(self, times_s) -> np.ndarray:
        """M at the given times (n_times, n_cells) [kg/m]."""
        t = np.asarray(times_s, float) - self.delay_s
        ft, fr = self.result.frames_t_s, self.result.frames_kg_per_m
        k = np.clip(np.searchsorted(ft, t, side="right") - 1, 0, len(ft) - 2)
        w = np.clip((t - ft[k]) / (ft[k + 1] - ft[k]), 0.0, 1.0)[:, None]
        m = (1 - w) * fr[k] + w * fr[k + 1]
        m[t <= 0] = 0.0
        if self.dispersion_m2_per_s > 0 and self.case is not None:
            for k in range(0, len(t), 64):  # chunks bound the (rows, cells, cells) kernel memory
                sl = slice(k, k + 64)
                m[sl] = disperse(m[sl], self.grid, self._ages(t[sl]), self.dispersion_m2_per_s)
        return m

    def _ages(self, t) -> np.ndarray:
        """Time since deposition of the coal in each cell (rows: times) [s] (one source moving at u)."""
        c = self.case
        v = self.result.coal_speed_m_per_s
        u = c.direction * c.haulage_speed_m_per_s
        t = np.asarray(t, float)[..., None]
        td = (self.grid.centres_m[None, :] - c.source_start_m - v * t) / (u - v)
        return np.clip(t - td, 0.0, None)


def model_field(case: DemCase, closure: FlightSpill | float, plan: SamplingPlan = DEFAULT_PLAN,
                dispersion_m2_per_s: float = 0.0) -> ModelField:
    """The 1-D model on the DEM case with a transport closure: the one place the model is run.

    Parameters
    ----------
    case : DemCase
        Geometry, speeds and feed of the DEM run.
    closure : FlightSpill or float
        The transport closure (:class:`scraperflow.coalflow.transport.FlightSpill`;
        ``FlightSpill.constant_ratio(ξ)`` for the constant-ratio model), or a bare ξ (the
        constant-ratio model, also for the diagnostic ξ > 1 of ``validate --xi``).
    plan : SamplingPlan
        Grid and landing delay.
    dispersion_m2_per_s : float
        Post-hoc dispersion of the field [m²/s] (diagnostic).

    Raises
    ------
    UnsupportedSettingError
        A post-hoc dispersion with a nonlinear (flight-spill) closure: the dispersion diagnostic
        is defined on the constant-ratio field (one coal speed) only.

    Notes
    -----
    Every step is stored (CFL 1, Δx = ``plan.grid_dx_m``); the field is read at t − τ. A
    nonlinear closure runs the flight-spill finite volumes of MODEL.md §3.5 on the chain speed
    (Δt = Δx/v_j, the shift plus the spill correction); a linear one the exact shift at β v_j.
    """
    grid = Grid.uniform(case.length_m, plan.grid_dx_m)
    if isinstance(closure, FlightSpill) and not closure.is_linear:
        if dispersion_m2_per_s > 0:
            raise UnsupportedSettingError(
                "dispersion_m2_per_s", "[m²/s]: the dispersion diagnostic applies to the constant-ratio "
                "field only, not to the flight-spill closure")
        xi = closure.surcharge_speed_ratio
        if closure.dispersion is SpillDispersion.COMPARTMENT:  # the deck's flights, where they are at t − τ
            p = case.flight_spacing_m
            delay = case.landing_delay_s() if plan.landing_delay else 0.0
            closure = replace(closure, flight_pitch_m=p,
                              flight_origin_m=(case.length_m - 0.5 * p + case.chain_speed_m_per_s * delay) % p)
        res = simulate_flow(grid, case.chain_speed_m_per_s, model_sources(case), case.duration_s,
                            cfl=1.0, frame_interval_s=1e-12, closure=closure)
    else:
        xi = closure.surcharge_speed_ratio if isinstance(closure, FlightSpill) else float(closure)
        res = simulate_flow(grid, xi * case.chain_speed_m_per_s, model_sources(case), case.duration_s,
                            cfl=1.0, frame_interval_s=1e-12)
    delay = case.landing_delay_s() if plan.landing_delay else 0.0
    return ModelField(res, delay, xi, dispersion_m2_per_s, case)


def run_model(case: DemCase, xi: float, plan: SamplingPlan = DEFAULT_PLAN,
              dispersion_m2_per_s: float = 0.0) -> ModelField:
    """The constant-ratio model v_c = ξ v_j on the DEM case (:func:`model_field` with ξ)."""
    return model_field(case, float(xi), plan, dispersion_m2_per_s)


def disperse(m: np.ndarray, grid: Grid, ages_s: np.ndarray, d_m2_per_s: float) -> np.ndarray:
    """Spread each cell's coal by a Gaussian of variance 2 D age (diagnostic, post-hoc).

    ``m`` and ``ages_s`` are one load row (n_cells,) or rows (n, n_cells) [kg/m], [s].
    Mass-conserving scatter: coal beyond the head counts as delivered, coal that would cross
    the tail wall is reflected. Not part of the solver: used to test whether a dispersion
    term in the PDE would earn its place (docs/dem.md).
    """
    m2, a2 = np.atleast_2d(m), np.atleast_2d(ages_s)
    sig = np.sqrt(2.0 * d_m2_per_s * a2)[:, None, :] + 1e-9          # (n, 1, source j)
    xj = grid.centres_m[None, None, :]
    e = grid.edges_m[None, :, None]
    cdf = ndtr((e - xj) / sig) + ndtr((e + xj) / sig)                  # with the image at −x_j
    w = np.diff(cdf, axis=1)                                           # (n, target i, source j)
    out = np.einsum("nij,nj->ni", w, m2)
    return out[0] if np.ndim(m) == 1 else out


def overlap_matrix(edges_m: np.ndarray, intervals) -> np.ndarray:
    """Overlap lengths of each interval (rows) with each cell (columns) [m]."""
    lo, hi = edges_m[:-1][None, :], edges_m[1:][None, :]
    a = np.array([iv[0] for iv in intervals], float)[:, None]
    b = np.array([iv[1] for iv in intervals], float)[:, None]
    return np.clip(np.minimum(hi, b) - np.maximum(lo, a), 0.0, None)


def block_means(t_s: np.ndarray, y: np.ndarray, block_s: float, t_end_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Means of ``y`` (rows = times) over consecutive blocks (kΔ, (k+1)Δ]; returns centres, means."""
    n = int(math.floor(t_end_s / block_s + 1e-9))
    k = np.ceil(np.asarray(t_s) / block_s - 1e-9).astype(int) - 1
    ok = (k >= 0) & (k < n)
    cnt = np.bincount(k[ok], minlength=n)
    y2 = np.asarray(y, float).reshape(len(t_s), -1)
    sums = np.stack([np.bincount(k[ok], weights=y2[ok, j], minlength=n) for j in range(y2.shape[1])], axis=1)
    with np.errstate(invalid="ignore"):
        means = sums / cnt[:, None]
    centres = (np.arange(n) + 0.5) * block_s
    keep = cnt > 0
    return centres[keep], means[keep].reshape(-1, *np.shape(y)[1:])


# --------------------------------------------------------------------------------------------
# DEM samples (chosen once per run, independent of the model parameters)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DemSamples:
    """The DEM side of the three Table-4 series of one run and where they were taken.

    Selection uses only a-priori quantities (geometry, speeds, feed, the ideal load
    Q/(v_j − σ v_q)) and the DEM data, so that every model parameter is scored on the same
    samples. ``*_mask`` arrays mark the samples that enter the statistics.
    """

    run: DemRun
    plan: SamplingPlan
    level_kg_per_m: float
    total_t_s: np.ndarray
    total_kg: np.ndarray
    total_mask: np.ndarray
    profile_times_s: np.ndarray
    profile_edges_m: np.ndarray
    profiles_kg_per_m: np.ndarray
    profile_mask: np.ndarray
    block_t_s: np.ndarray
    window_kg: np.ndarray
    window_mask: np.ndarray
    arrival_s: list
    smooth_window_kg: np.ndarray
    smooth_samples: int


def _front_m(row: np.ndarray, x: np.ndarray, level: float) -> float:
    """Downstream-most position where ``row`` still reaches ``level`` [m] (NaN if nowhere)."""
    hit = np.nonzero(row >= level)[0]
    return float(x[hit[-1]]) if hit.size else math.nan


def _moving_average(y: np.ndarray, n: int) -> np.ndarray:
    """Centred moving mean over ``n`` samples (fewer at the ends, no zero padding)."""
    y = np.asarray(y, float)
    if n <= 1:
        return y
    k = np.ones(n)
    norm = np.convolve(np.ones(y.shape[0]), k, mode="same")
    if y.ndim == 2:
        return np.column_stack([np.convolve(col, k, mode="same") / norm for col in y.T])
    return np.convolve(y, k, mode="same") / norm


def _reach(case: DemCase, t, delay: float, margin: float):
    """Upstream edge and furthest possible front of the coal at times t (ξ ≤ 1) [m]."""
    t = np.asarray(t, float)
    xs = case.source_centre_m(np.clip(t - delay, 0.0, None))
    lo = np.minimum(case.source_start_m, xs) - 0.5 * case.source_width_m - margin
    hi = case.source_start_m + 0.5 * case.source_width_m + case.chain_speed_m_per_s * np.clip(t - delay, 0, None) + margin
    return lo, np.where(t > delay, hi, -np.inf)


def dem_samples(run: DemRun, plan: SamplingPlan = DEFAULT_PLAN) -> DemSamples:
    """Take the DEM samples of the three series (see the module notes for the choices)."""
    case, s = run.case, run.sensors
    if plan.profile_bin_m is None:
        plan = replace(plan, profile_bin_m=case.flight_spacing_m if case.conveyor == "afc" else 1.0)
    delay = case.landing_delay_s() if plan.landing_delay else 0.0
    level = plan.arrival_fraction * steady_load_kg_per_m(case, 1.0)
    t = s.t_s
    wl = np.array([x1 - x0 for x0, x1 in case.sensor_windows_m])

    # total coal: blocks over the whole run once coal can be on the bed
    tc, tot = block_means(t, s.bed_kg, plan.total_block_s, case.duration_s)
    tmask = tc > delay

    # sensors: arrival from the DEM smoothed over one flight period; blocks near it
    period = case.flight_spacing_m / case.chain_speed_m_per_s if case.conveyor == "afc" else 1.0
    n_smooth = max(1, int(round(period / case.sensor_interval_s)))
    smooth = _moving_average(s.window_kg, n_smooth)
    arrival = [first_crossing_s(t, smooth[:, j], level * wl[j]) for j in range(len(wl))]
    tb, win = block_means(t, s.window_kg, plan.series_block_s, case.duration_s)
    x_first = np.array([x0 for x0, _ in case.sensor_windows_m])
    t_reach = delay + np.clip(x_first - case.source_start_m - 0.5 * case.source_width_m, 0, None) / case.chain_speed_m_per_s
    wmask = tb[:, None] >= t_reach[None, :] - plan.series_block_s
    if plan.transient_window_s is not None:
        ta = np.array([a if math.isfinite(a) else -np.inf for a in arrival])
        wmask &= np.abs(tb[:, None] - ta[None, :]) <= plan.transient_window_s

    # spatial: profiles at the dump times, bins the coal can reach (near the DEM front)
    b = plan.profile_bin_m
    edges = np.arange(0.0, case.length_m + 1e-9, b)
    if edges[-1] < case.length_m - 1e-9:
        edges = np.r_[edges, case.length_m]
    xc = 0.5 * (edges[:-1] + edges[1:])
    frame_t = run.frame_times_s
    times, rows, masks = [], [], []
    for tt in np.arange(plan.profile_start_s, case.duration_s + 1e-9, plan.profile_every_s):
        if not len(frame_t) or np.min(np.abs(frame_t - tt)) > 1e-6:
            continue
        row = run.profiles_kg_per_m([tt], edges)[0]
        lo, hi = _reach(case, tt, delay, b)
        mask = (xc >= lo) & (xc <= hi)
        if plan.transient_window_s is not None:
            xf = _front_m(_moving_average(row, 3), xc, level)
            if not math.isfinite(xf) or xf >= xc[-1] - 1e-9:
                continue                                          # front not (or no longer) inside
            mask &= np.abs(xc - xf) <= plan.transient_window_s * case.chain_speed_m_per_s
        times.append(tt)
        rows.append(row)
        masks.append(mask)
    n_b = len(xc)
    return DemSamples(run, plan, level, tc, tot, tmask, np.array(times), edges,
                      np.array(rows).reshape(len(times), n_b), np.array(masks, bool).reshape(len(times), n_b),
                      tb, win, wmask, arrival, smooth, n_smooth)


# --------------------------------------------------------------------------------------------
# comparison
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SeriesPair:
    """Paired samples of one Table-4 quantity: model and DEM at the same coordinates."""

    name: str
    unit: str
    coord: np.ndarray      # time [s] or position [m]
    group: np.ndarray      # window number (temporal) or profile time [s] (spatial); 0 otherwise
    model: np.ndarray
    dem: np.ndarray


@dataclass(frozen=True)
class ModelSeries:
    """The model evaluated where the DEM was sampled (full arrays, masks as in DemSamples)."""

    t_s: np.ndarray
    total_kg: np.ndarray            # at the sensor times
    window_kg: np.ndarray           # (n_t, n_w) at the sensor times
    total_blocks: np.ndarray
    window_blocks: np.ndarray
    profiles_kg_per_m: np.ndarray   # bin means
    profiles_fine: np.ndarray       # on the model grid
    arrival_s: list


def model_series(samples: DemSamples, fld: ModelField) -> ModelSeries:
    """Evaluate the model field at the DEM sample coordinates."""
    case, s, plan = samples.run.case, samples.run.sensors, samples.plan
    grid, t = fld.grid, s.t_s
    m_t = fld.at(t)
    win = overlap_matrix(grid.edges_m, case.sensor_windows_m)
    model_w = m_t @ win.T
    total = m_t.sum(axis=1) * grid.dx_m
    _, tot_b = block_means(t, total, plan.total_block_s, case.duration_s)
    _, win_b = block_means(t, model_w, plan.series_block_s, case.duration_s)
    e = samples.profile_edges_m
    binm = overlap_matrix(grid.edges_m, list(zip(e[:-1], e[1:]))) / np.diff(e)[:, None]
    fine = fld.at(samples.profile_times_s) if len(samples.profile_times_s) else np.zeros((0, grid.n_cells))
    wl = [x1 - x0 for x0, x1 in case.sensor_windows_m]
    smooth = _moving_average(model_w, samples.smooth_samples)   # smoothed like the DEM series
    arr = [first_crossing_s(t, smooth[:, j], samples.level_kg_per_m * wl[j]) for j in range(len(wl))]
    return ModelSeries(t, total, model_w, tot_b, win_b.reshape(samples.window_kg.shape), fine @ binm.T, fine, arr)


def series_pairs(samples: DemSamples, ms: ModelSeries) -> dict[str, SeriesPair]:
    """The paired samples of the three Table-4 quantities."""
    sp = samples
    xc = 0.5 * (sp.profile_edges_m[:-1] + sp.profile_edges_m[1:])
    shape_p, shape_w = sp.profiles_kg_per_m.shape, sp.window_kg.shape
    return {
        "total_coal_quantity": SeriesPair("total_coal_quantity", "kg", sp.total_t_s[sp.total_mask],
                                          np.zeros(int(sp.total_mask.sum())), ms.total_blocks[sp.total_mask],
                                          sp.total_kg[sp.total_mask]),
        "spatial_distribution": SeriesPair(
            "spatial_distribution", "kg/m", np.broadcast_to(xc, shape_p)[sp.profile_mask],
            np.broadcast_to(sp.profile_times_s[:, None], shape_p)[sp.profile_mask],
            ms.profiles_kg_per_m[sp.profile_mask], sp.profiles_kg_per_m[sp.profile_mask]),
        "temporal_variation": SeriesPair(
            "temporal_variation", "kg", np.broadcast_to(sp.block_t_s[:, None], shape_w)[sp.window_mask],
            np.broadcast_to(np.arange(1, shape_w[1] + 1)[None, :], shape_w)[sp.window_mask],
            ms.window_blocks[sp.window_mask], sp.window_kg[sp.window_mask]),
    }


@dataclass(frozen=True)
class Comparison:
    """The model/DEM comparison of one run (inputs to Table 4 and the figures).

    Attributes
    ----------
    label : str
        Name of the comparison.
    xi : float
        Coal velocity ratio ξ of the constant-ratio model, or β of the flight-spill closure [-].
    dispersion_m2_per_s : float
        Post-hoc dispersion D of the model field [m²/s].
    pairs : dict of str to SeriesPair
        Paired samples by Table-4 quantity.
    stats : dict of str to ComparisonStats
        Table-4 statistics by quantity.
    arrival : tuple of SensorArrival
        Arrival of the front at each sensor window, DEM vs model.
    plateau : Plateau
        DEM plateau against the model's steady load.
    mass_balance : MassBalance
        Mass balance of the DEM run.
    speed_ratio : SpeedRatio
        Measured coal speed ÷ chain speed.
    plan : SamplingPlan
        Sampling used.
    transport : dict
        The transport model and its parameters (``transport_model`` and β, M*, δ or ξ).
    """

    label: str
    xi: float
    dispersion_m2_per_s: float
    pairs: dict[str, SeriesPair]
    stats: dict[str, ComparisonStats]
    arrival: tuple[SensorArrival, ...]
    plateau: Plateau
    mass_balance: MassBalance
    speed_ratio: SpeedRatio
    plan: SamplingPlan
    samples: DemSamples = field(repr=False)
    model: ModelSeries = field(repr=False)
    transport: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """JSON-able summary (statistics, arrival, plateau, mass balance, speeds, sampling, transport model)."""
        return {"label": self.label, "xi": self.xi, "dispersion_m2_per_s": self.dispersion_m2_per_s,
                "stats": {k: v.to_dict() for k, v in self.stats.items()},
                "arrival": [a.to_dict() for a in self.arrival], "plateau": self.plateau.to_dict(),
                "mass_balance": self.mass_balance, "speed_ratio": self.speed_ratio.to_dict(),
                "sampling": self.plan, "case_folder": str(self.samples.run.folder), "transport": self.transport}


def plateau_kg_per_m(samples: DemSamples, ms: ModelSeries, q_model: float) -> Plateau:
    """DEM load in the sensor windows once the model holds 99 % of its steady load there
    for 5 s, averaged over the windows [kg/m]; with the model's steady load.

    Parameters
    ----------
    samples : DemSamples
        The DEM side.
    ms : ModelSeries
        The model at the DEM sample coordinates.
    q_model : float
        The model's steady load Q/(ξ v_j − σ v_q) [kg/m].

    Returns
    -------
    Plateau
    """
    case, s = samples.run.case, samples.run.sensors
    vals = []
    for j, (x0, x1) in enumerate(case.sensor_windows_m):
        t_ss = first_crossing_s(s.t_s, ms.window_kg[:, j], 0.99 * q_model * (x1 - x0))
        late = (s.t_s >= t_ss + 5.0) if math.isfinite(t_ss) else np.zeros_like(s.t_s, bool)
        if late.sum() >= 10:
            vals.append(float(np.mean(s.window_kg[late, j])) / (x1 - x0))
    q_dem = float(np.mean(vals)) if vals else math.nan
    return Plateau(dem_kg_per_m=q_dem, model_kg_per_m=q_model,
                   relative_error=(q_dem - q_model) / q_model if math.isfinite(q_dem) else math.nan,
                   windows_used=len(vals))


def _finite_mean(x) -> float:
    """Mean of the finite values (NaN, without a warning, if there are none)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else math.nan


#: Bootstrap blocks span this many flight periods (time series) or pitches (profiles) [-].
BOOTSTRAP_BLOCK_FLIGHTS = 5
BOOTSTRAP_SEED = 20250607


def bootstrap_block(name: str, case: DemCase, plan: SamplingPlan) -> int:
    """Block length [samples] of the bootstrap K-S p: ``BOOTSTRAP_BLOCK_FLIGHTS`` flight periods
    (total coal, sensors) or pitches (profile), at least one sample."""
    pitch = case.flight_spacing_m if case.conveyor == "afc" else 1.0
    if name == "spatial_distribution":
        return max(1, math.ceil(BOOTSTRAP_BLOCK_FLIGHTS * pitch / (plan.profile_bin_m or pitch) - 1e-9))
    spacing = plan.total_block_s if name == "total_coal_quantity" else plan.series_block_s
    return max(1, math.ceil(BOOTSTRAP_BLOCK_FLIGHTS * pitch / case.chain_speed_m_per_s / spacing - 1e-9))


def _stats(p: SeriesPair, case: DemCase | None = None, plan: SamplingPlan | None = None) -> ComparisonStats:
    """Table-4 statistics of a pair (Spearman within groups, block-bootstrap K-S p with a case);
    NaN statistics when fewer than 2 samples were taken."""
    if len(p.dem) < 2:
        nan = math.nan
        return ComparisonStats(len(p.dem), nan, nan, nan, nan, nan, nan, nan)
    if case is None:
        return compare_samples(p.model, p.dem)
    order = np.lexsort((p.coord, p.group))
    return compare_samples(p.model[order], p.dem[order], groups=np.asarray(p.group)[order],
                           block=bootstrap_block(p.name, case, plan), rng=np.random.default_rng(BOOTSTRAP_SEED))


def compare_run(run: DemRun | DemSamples, xi: "float | FlightSpill", plan: SamplingPlan = DEFAULT_PLAN, *,
                dispersion_m2_per_s: float = 0.0, label: str | None = None) -> Comparison:
    """Compare a DEM run with the 1-D model of a transport closure: the three Table-4 series.

    Parameters
    ----------
    run : DemRun or DemSamples
        A finished case (:func:`scraperflow.dem.readers.read_case`) or its samples.
    xi : float or FlightSpill
        Coal velocity ratio ξ = v_c/v_j of the constant-ratio model [-], or a flight-spill
        closure (the model then runs the flight-spill finite volumes, :func:`model_field`).
    plan : SamplingPlan
        Sampling of the series (ignored when ``run`` is already a DemSamples).
    dispersion_m2_per_s : float
        Post-hoc dispersion D of the model field [m²/s] (diagnostic; 0 = the model as is).
    label : str, optional
        Name of the comparison (default: the case name).
    """
    samples = run if isinstance(run, DemSamples) else dem_samples(run, plan)
    run, plan = samples.run, samples.plan
    case = run.case
    fld = model_field(case, xi if isinstance(xi, FlightSpill) else float(xi), plan, dispersion_m2_per_s)
    ms = model_series(samples, fld)
    pairs = series_pairs(samples, ms)
    stats: dict[str, ComparisonStats] = {k: _stats(p, case, plan) for k, p in pairs.items()}
    arrival = tuple(SensorArrival(window=j + 1, x0_m=x0, x1_m=x1, level_kg_per_m=samples.level_kg_per_m,
                                  model_s=ms.arrival_s[j], dem_s=samples.arrival_s[j],
                                  difference_s=samples.arrival_s[j] - ms.arrival_s[j],
                                  sample_interval_s=plan.series_block_s)
                    for j, (x0, x1) in enumerate(case.sensor_windows_m))
    plateau = plateau_kg_per_m(samples, ms, steady_load_kg_per_m(case, xi))
    s = run.sensors
    late = s.t_s >= 0.5 * case.duration_s
    v_sens = s.mean_speed_m_per_s()[late] if s.momentum_kg_m_per_s is not None else np.array([np.nan])
    v_dump = run.downstream_speed_m_per_s(0.5 * case.duration_s)
    speed = SpeedRatio(bed_mean=_finite_mean(v_sens) / case.chain_speed_m_per_s,
                       downstream_mean=_finite_mean(v_dump) / case.chain_speed_m_per_s)
    transport = ({"transport_model": "flight_spill", "surcharge_speed_ratio": xi.surcharge_speed_ratio,
                  "flight_held_load_kg_per_m": xi.flight_held_load_kg_per_m,
                  "spill_transition_kg_per_m": xi.spill_transition_kg_per_m} if isinstance(xi, FlightSpill)
                 else {"transport_model": "constant_ratio", "coal_velocity_ratio": float(xi)})
    ratio = xi.surcharge_speed_ratio if isinstance(xi, FlightSpill) else float(xi)
    return Comparison(label or case.name, float(ratio), float(dispersion_m2_per_s), pairs, stats, arrival, plateau,
                      run.mass_balance(), speed, plan, samples, ms, transport)
