"""Fast evaluator: energy and checks of many speed triples at once (docs/model.md §3.4).

For a uniform chain speed, no loss (k_d = 0) and the mean loading rate, the dynamic model's
load is known in closed form: every drum lays down coal at q = Q_d/(v_c − u) while it moves
at u and at Q_d/v_c while it is parked at a face end, and that coal travels at v_c. At any
time the load is therefore a step function with breakpoints at the images of the epoch
changes (drum starts, drum parks) along the characteristics. The integrals the resistance
needs (∫M, ∫h², their partial sums up to the snake bend, M at the head) follow exactly
from the breakpoints; only the loading-zone width (a ramp of width w, symmetric about each
breakpoint) is neglected, which changes the energy by < 0.02 %. Between the times where a
breakpoint meets a window edge or another drum's breakpoint, every input of the resistance is
linear in t, and the resistance is affine in those inputs; evaluating at those event times
makes the energy integral and the peaks exact. Everything is vectorised over
(triples × event times), in chunks that fit in cache.

Verified against :func:`scraperflow.model.run_pass` to ≤ 0.1 % (tests/validation, V8).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields

import numpy as np

from scraperflow import checks, cutting
from scraperflow.mechanics import LoadIntegrals, electrical_power_w, loop_resistances
from scraperflow.mechanics.tension import drive_split_extremes
from scraperflow.mechanics import resistance as rz
from scraperflow.model import lateral_height_m
from scraperflow.params import CutParams, MechParams, cut_params, mech_params
from scraperflow.scenario import Scenario
from scraperflow.units import J_PER_KWH, KG_PER_T


@dataclass(frozen=True)
class BatchResult:
    """Results for n speed triples (float64 arrays of shape (n,)), SI units.

    ``peak_load_kg_per_m`` is the steady load behind the shearer q_σ that the capacity
    constraint uses (docs/model.md §6.4); the g_* are the constraint values (≤ 0 feasible).
    Entries are NaN (and g_cap = 10) where cutting with the chain and ξ v_j ≤ v_q.
    """

    haulage_speed_m_per_s: np.ndarray
    chain_speed_m_per_s: np.ndarray
    drum_speed_r_per_s: np.ndarray
    energy_j: np.ndarray
    energy_kwh: np.ndarray
    specific_energy_kwh_per_t: np.ndarray
    no_load_energy_j: np.ndarray
    mean_power_w: np.ndarray
    peak_power_w: np.ndarray
    pass_time_s: np.ndarray
    coal_cut_kg: np.ndarray
    mean_inflow_kg_per_s: np.ndarray
    peak_load_kg_per_m: np.ndarray
    max_chain_tension_n: np.ndarray
    min_safety_factor: np.ndarray
    g_cap: np.ndarray
    g_pow: np.ndarray
    g_ten: np.ndarray
    g_drum: np.ndarray

    @classmethod
    def response_names(cls) -> tuple[str, ...]:
        """Names of the scalar responses (every field but the three speeds)."""
        return tuple(f.name for f in fields(cls) if not f.name.endswith(("_m_per_s", "_r_per_s")))


@dataclass(frozen=True)
class _Segment:
    """One deposition epoch of one drum: static geometry (speed-independent)."""

    drum: int  # 0 front, 1 rear
    kind: str  # "start" (parked), "move", "end" (parked)


def _drum_geometry(c: CutParams, direction: int):
    """Unclipped start X0 and share of each drum, and which epochs can put coal on the face."""
    L = c.length_m
    x_s0 = 0.0 if direction == 1 else L
    drums = []
    for s_d, share in ((1, c.front_share), (-1, 1.0 - c.front_share)):
        x0 = x_s0 + direction * s_d * c.drum_spacing_m / 2.0
        starts_parked = not (0.0 < x0 < L)
        # the drum reaches the far end before T_pass iff its start lies ahead of x_s0 (s_d = +1)
        x_end = x0 + direction * L
        ends_parked = not (0.0 < x_end < L)
        park_start = 0.0 if x0 <= 0.0 else L
        park_end = L if direction == 1 else 0.0
        segs = []
        if share > 0:
            # coal laid at the head end leaves at once: such epochs never load the face
            if ends_parked and park_end < L:
                segs.append("end")
            segs.append("move")
            if starts_parked and park_start < L:
                segs.append("start")
        drums.append((x0, share, segs))
    return drums


def _epoch_times(x0: float, direction: int, length_m: float, v_q):
    """Times τ_in (drum leaves its parking place) and τ_out (drum parks at the far end) [s].

    Notes
    -----
    The unclipped drum position is X(t) = x0 + σ v_q t; τ_in is when X enters (0, L) (0 if it
    starts inside), τ_out when it leaves (beyond T_pass if it never does).
    """
    if direction == 1:
        tau_in = np.maximum(-x0 / v_q, 0.0) if x0 < 0 else 0.0 * v_q
        tau_out = (length_m - x0) / v_q
    else:
        tau_in = np.maximum((x0 - length_m) / v_q, 0.0) if x0 > length_m else 0.0 * v_q
        tau_out = x0 / v_q
    return tau_in, tau_out


def _event_times(c: CutParams, p: MechParams, direction: int, v_q, v_c, dx: float):
    """Every time at which a load integral or a bend end can change slope, sorted, (n, P) [s].

    Notes
    -----
    Between these times every input of the resistance is linear in t (breakpoints move on
    straight characteristics, windows are fixed or move with the shearer), so F_z(t) is
    piecewise linear and the trapezoid rule on these points integrates it exactly; its
    maximum lies on one of them. Candidates (a superset is harmless): the epoch changes of
    both drums, the bend clipping time L_b/v_q, the crossings of every breakpoint line with
    every window edge (0, L, L − Δx, x_b0) and with every breakpoint line of the other drum.
    """
    L = c.length_m
    t_pass = L / v_q
    lines_by_drum = []
    specials = [np.zeros_like(v_q), t_pass, p.snake_length_m / v_q]
    for x0, _share, kinds in _drum_geometry(c, direction):
        tau_in, tau_out = _epoch_times(x0, direction, L, v_q)
        specials += [tau_in, tau_out]
        if not kinds:
            continue
        u = direction * v_q

        def x_d(tau):
            return np.clip(x0 + u * tau, 0.0, L)

        lines_by_drum.append([
            (x0 + 0.0 * v_q, u),  # drum moving
            (x_d(tau_in) - v_c * tau_in, v_c),  # coal laid when the drum started
            (x_d(tau_out) - v_c * tau_out, v_c),  # coal laid when the drum parked
            (np.clip(x0, 0.0, L) + 0.0 * v_q, v_c),  # the first coal
        ])
    zero = np.zeros_like(v_q)
    windows = [(zero, zero), (zero + L, zero), (zero + L - dx, zero)]
    windows.append((zero + L, -v_q) if direction == -1 else (zero - p.snake_length_m, v_q))  # x_b0

    def crossing(l1, l2):
        (a1, s1), (a2, s2) = l1, l2
        ds = s1 - s2
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(ds != 0.0, (a2 - a1) / np.where(ds != 0.0, ds, 1.0), 0.0)

    times = list(specials)
    for lines in lines_by_drum:
        times += [crossing(ln, w) for ln in lines for w in windows]
    if len(lines_by_drum) == 2:
        times += [crossing(a, b) for a in lines_by_drum[0] for b in lines_by_drum[1]]
    t = np.clip(np.column_stack(times), 0.0, t_pass[:, None])
    return np.sort(t, axis=1)


def _ov(a, b, lo, hi):
    """|[a, b] ∩ [lo, hi]| (elementwise)."""
    return np.maximum(0.0, np.minimum(b, hi) - np.maximum(a, lo))


def _load_integrals(c: CutParams, p: MechParams, direction: int, v_q, v_c, rate, t, bend_lo, dx):
    """Exact load integrals of the CFL = 1 solution (point loading zones), shape (n, K)."""
    L = c.length_m
    vq = v_q[:, None]
    vc = v_c[:, None]
    segs = []  # (lo, hi, level (n,1))
    for x0, share, kinds in _drum_geometry(c, direction):
        if not kinds:
            continue
        u = direction * vq
        tau_in, tau_out = _epoch_times(x0, direction, L, vq)

        def image(tau):
            tt = np.minimum(tau, t)
            return np.clip(x0 + u * tt, 0.0, L) + vc * (t - tt)

        q_d = share * rate[:, None]
        b0 = np.clip(x0 + u * t, 0.0, L)
        b1 = image(tau_out)
        b2 = image(tau_in)
        b3 = np.clip(x0, 0.0, L) + vc * t
        bounds = {"end": (b0, b1, q_d / vc), "move": (b1, b2, q_d / (vc - u)), "start": (b2, b3, q_d / vc)}
        for kind in kinds:
            segs.append(bounds[kind])

    def phi(level):
        h = lateral_height_m(p, level)
        return h * h

    windows = {"all": (0.0, L), "below": (0.0, bend_lo), "head": (L - dx, L)}
    lens = {w: [_ov(lo, hi, *windows[w]) for lo, hi, _ in segs] for w in windows}
    mass = {w: sum(lev * ln for (_, _, lev), ln in zip(segs, lens[w])) for w in windows}
    h2 = {w: sum(phi(lev) * ln for (_, _, lev), ln in zip(segs, lens[w])) for w in ("all", "below")}
    # overlaps between the two drums' coal (segments of one drum never overlap each other)
    n_front = len(_drum_geometry(c, direction)[0][2])
    for i in range(n_front):
        for j in range(n_front, len(segs)):
            lo_i, hi_i, lev_i = segs[i]
            lo_j, hi_j, lev_j = segs[j]
            extra = phi(lev_i + lev_j) - phi(lev_i) - phi(lev_j)
            lo_ij, hi_ij = np.maximum(lo_i, lo_j), np.minimum(hi_i, hi_j)
            for w in ("all", "below"):
                h2[w] = h2[w] + extra * _ov(lo_ij, hi_ij, *windows[w])
    m_head = mass["head"] / dx
    if isinstance(m_head, float):
        m_head = np.zeros_like(t)
    def full(a):
        return np.broadcast_to(a, t.shape)

    return LoadIntegrals(
        total_mass_kg=full(mass["all"]),
        lateral_h2_m3=full(h2["all"]),
        mass_below_bend_kg=full(mass["below"]),
        lateral_h2_below_bend_m3=full(h2["below"]),
        head_load_kg_per_m=m_head,
        head_height_m=lateral_height_m(p, m_head),
    )


def _direction_batch(c: CutParams, p: MechParams, direction: int, v_q, v_j, rate, time_grid: str):
    """Energy, no-load energy, peak electrical power and max tension for one direction."""
    L = c.length_m
    v_c = c.coal_velocity_ratio * v_j
    t_pass = L / v_q
    dx = L / max(2, int(round(L / c.dx_m)))
    if time_grid == "events":
        t = _event_times(c, p, direction, v_q, v_c, dx)
    else:  # K equally spaced samples (docs/model.md §3.4)
        t = t_pass[:, None] * np.linspace(0.0, 1.0, c.samples)[None, :]
    x_s = np.clip((0.0 if direction == 1 else L) + direction * v_q[:, None] * t, 0.0, L)
    lo, hi = rz.bend_section_m(x_s, direction=direction, snake_length_m=p.snake_length_m, length_m=L)
    loads = _load_integrals(c, p, direction, v_q, v_c, rate, t, lo, dx)
    total, s1, s2, s3, s4 = _affine_loop(p, lo, hi, loads)
    s_max, _ = drive_split_extremes(p, s1, s2, s3, s4, total)
    p_el = electrical_power_w(total, v_j[:, None], drive_efficiency=p.drive_efficiency)
    dt = np.diff(t, axis=1)
    energy = p.energy_factor * 0.5 * np.sum(dt * (p_el[:, 1:] + p_el[:, :-1]), axis=1)
    # empty conveyor: F_z is affine in the bend ends, F0 = c0 + c_lo x_b0 + c_hi x_b1 (exact)
    c0, c_lo, c_hi = _no_load_coefficients(p)
    f0 = c0 + c_lo * lo + c_hi * hi
    f_empty_dt = 0.5 * np.sum(dt * (f0[:, 1:] + f0[:, :-1]), axis=1)
    no_load = p.energy_factor * electrical_power_w(f_empty_dt, v_j, drive_efficiency=p.drive_efficiency)
    return energy, no_load, p_el.max(axis=1), s_max.max(axis=1)


@functools.lru_cache(maxsize=32)
def _loop_coefficients(p: MechParams) -> np.ndarray:
    """F_z, S1, S2, S3, S4 as affine functions of the bend ends and the load integrals.

    Returns
    -------
    numpy.ndarray, shape (5, 9)
        Rows F_z, S1..S4; columns: constant, then x_b0, x_b1, ∫M, ∫h², ∫_0^{x_b0}M,
        ∫_0^{x_b0}h², M_L, h_L² (units N and N per unit of each variable).

    Notes
    -----
    Every resistance and tension of :func:`~scraperflow.mechanics.loop_resistances` is linear in
    these variables (the tail-wheel factor and the capstan factors are constants), so nine
    evaluations give the exact coefficients; only the drive split's max/min is nonlinear.
    """
    # typical magnitudes of each variable, so the differences are not lost to round-off
    scale = np.array([100.0, 100.0, 1e5, 10.0, 1e4, 1.0, 100.0, 0.1])
    x = np.vstack([np.zeros(8), np.diag(scale)])
    loads = LoadIntegrals(x[:, 2], x[:, 3], x[:, 4], x[:, 5], x[:, 6], np.sqrt(x[:, 7]))
    res = loop_resistances(p, x[:, 0], x[:, 1], loads)
    rows = np.array([res.total_n, res.s1_n, res.s2_n, res.s3_n, res.s4_n])
    return np.hstack([rows[:, :1], (rows[:, 1:] - rows[:, :1]) / scale[None, :]])


def _affine_loop(p: MechParams, lo, hi, loads: LoadIntegrals):
    """F_z, S1, S2, S3, S4 [N] from the affine coefficients (same values as loop_resistances)."""
    coef = _loop_coefficients(p)
    h_l = np.asarray(loads.head_height_m)
    variables = (lo, hi, loads.total_mass_kg, loads.lateral_h2_m3, loads.mass_below_bend_kg,
                 loads.lateral_h2_below_bend_m3, loads.head_load_kg_per_m, h_l * h_l)
    out = []
    for row in coef:
        acc = np.full(np.shape(lo), row[0])
        for c_i, v in zip(row[1:], variables):
            if c_i != 0.0:
                acc += c_i * v
        out.append(acc)
    return out


@functools.lru_cache(maxsize=32)
def _no_load_coefficients(p: MechParams):
    """F_z of the empty conveyor as c0 + c_lo x_b0 + c_hi x_b1 [N, N/m, N/m]."""
    zero = np.zeros(3)
    lo = np.array([0.0, 1.0, 0.0])
    hi = np.array([0.0, 0.0, 1.0])
    f = loop_resistances(p, lo, hi, LoadIntegrals(zero, zero, zero, zero, zero, zero)).total_n
    return f[0], f[1] - f[0], f[2] - f[0]


def evaluate_batch(scenario: Scenario, haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s, *,
                   chunk: int = 256, time_grid: str = "events") -> BatchResult:
    """Evaluate many operating points at once with the closed-form CFL = 1 solution.

    Parameters
    ----------
    scenario : Scenario
    haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s : array_like
        v_q [m/s], v_j [m/s], n [r/s]; broadcast to a common shape (n,).
    chunk : int
        Triples per vectorised chunk (cache-sized work arrays).
    time_grid : {"events", "uniform"}
        ``events`` (default): the load integrals at every time where one of them changes slope,
        so the energy integral and the peaks are exact; ``uniform``: K =
        ``numerics.quasi_steady_samples`` equally spaced samples (docs/model.md §3.4).

    Returns
    -------
    BatchResult

    Notes
    -----
    Energy by the trapezoid rule on the time grid; with ``events`` it is exact, since F_z(t) is
    piecewise linear between the events. Exact for ξ constant, k_d = 0, pulsation off (the vane pulsation changes
    the energy by far less than 0.1 %: its wavelength on the chain is shorter than a flight
    pitch); loading zones treated as points. ``shearer.direction = "both"`` averages the two
    directions' energies and takes the worse of their checks.
    """
    vq, vj, nd = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float))
                                       for a in (haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s)))
    vq, vj, nd = (np.ascontiguousarray(a).ravel() for a in (vq, vj, nd))
    if time_grid not in ("events", "uniform"):
        raise ValueError(f"time_grid must be 'events' or 'uniform', got {time_grid!r}")
    for name, arr in (("haulage_speed_m_per_s", vq), ("chain_speed_m_per_s", vj), ("drum_speed_r_per_s", nd)):
        if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise ValueError(f"{name} must be finite and > 0")
    c = cut_params(scenario)
    p = mech_params(scenario)
    rate = cutting.mean_cutting_rate_kg_per_s(vq, c.web_depth_m, c.mining_height_m, c.density_kg_per_m3,
                                              c.recovery_rate)
    v_c = c.coal_velocity_ratio * vj
    n = vq.size
    energy = np.zeros(n)
    no_load = np.zeros(n)
    peak_el = np.full(n, -np.inf)
    s_max = np.full(n, -np.inf)
    steady = np.full(n, -np.inf)
    bad = np.zeros(n, dtype=bool)
    for sigma in c.directions:
        ok = (v_c - sigma * vq) > 0
        bad |= ~ok
        steady = np.maximum(steady, checks.steady_load_kg_per_m(rate, v_c, vq, sigma))
        idx = np.nonzero(ok)[0]
        for s0 in range(0, idx.size, chunk):
            sel = idx[s0:s0 + chunk]
            e, e0, pk, sm = _direction_batch(c, p, sigma, vq[sel], vj[sel], rate[sel], time_grid)
            energy[sel] += e / len(c.directions)
            no_load[sel] += e0 / len(c.directions)
            peak_el[sel] = np.maximum(peak_el[sel], pk)
            s_max[sel] = np.maximum(s_max[sel], sm)
    t_pass = c.length_m / vq
    coal = rate * t_pass
    drum_cap = c.bulk_density_kg_per_m3 * cutting.drum_loading_capacity_m3_per_s(
        nd, vane_diameter_m=c.vane_diameter_m, hub_diameter_m=c.hub_diameter_m,
        vane_helix_angle_rad=c.vane_helix_angle_rad, coal_vane_friction_rad=c.coal_vane_friction_rad,
        filled_angle_rad=c.filled_angle_rad)
    nan = np.where(bad, np.nan, 1.0)
    energy, no_load, peak_el, s_max = energy * nan, no_load * nan, peak_el * nan, s_max * nan
    return BatchResult(
        haulage_speed_m_per_s=vq,
        chain_speed_m_per_s=vj,
        drum_speed_r_per_s=nd,
        energy_j=energy,
        energy_kwh=energy / J_PER_KWH,
        specific_energy_kwh_per_t=energy / J_PER_KWH / (coal / KG_PER_T),
        no_load_energy_j=no_load,
        mean_power_w=energy / t_pass,
        peak_power_w=p.energy_factor * peak_el,
        pass_time_s=t_pass,
        coal_cut_kg=coal,
        mean_inflow_kg_per_s=rate,
        peak_load_kg_per_m=steady,
        max_chain_tension_n=s_max,
        min_safety_factor=checks.chain_safety_factor(s_max, chain_count=p.chain_count,
                                                     load_share_factor=p.chain_load_share_factor,
                                                     breaking_load_n=p.chain_breaking_load_n),
        g_cap=checks.g_capacity(steady, p.trough_capacity_kg_per_m),
        g_pow=checks.g_power(peak_el, spare_power_coefficient=p.spare_power_coefficient, drive_count=p.drive_count,
                             drive_rated_power_w=p.drive_rated_power_w),
        g_ten=checks.g_tension(s_max, safety_factor_min=p.chain_safety_factor_min, chain_count=p.chain_count,
                               load_share_factor=p.chain_load_share_factor, breaking_load_n=p.chain_breaking_load_n),
        g_drum=checks.g_drum(rate * max(c.front_share, 1.0 - c.front_share), 1.0, drum_cap),
    )
