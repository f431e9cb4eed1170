"""Fast evaluator: energy and checks of many speed triples at once (docs/model.md §3.4).

For a uniform chain speed, no loss (k_d = 0) and the mean loading rate, the dynamic model's
load is known in closed form: every drum lays down coal at q = Q_d/(v_c − u) while it moves
at u and at Q_d/v_c while it is parked at a face end, and that coal travels at v_c. At any
time the load is therefore a step function with breakpoints at the images of the epoch
changes (drum starts, drum parks) along the characteristics. The integrals the resistance
needs (∫M, ∫h², their partial sums up to the snake bend, M at the head) follow exactly
from the breakpoints; only the loading-zone width (a ramp of width w, symmetric about each
breakpoint) is neglected, which changes the energy by < 0.01 %. Everything is vectorised
over (triples × time samples), in chunks that fit in cache.

Verified against :func:`scraperflow.model.run_pass` to ≤ 0.1 % (tests/validation, V8).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from scraperflow import checks, cutting
from scraperflow.mechanics import LoadIntegrals, electrical_power_w, loop_resistances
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
        if direction == 1:
            tau_in = np.clip(-x0 / vq, 0.0, None) if x0 < 0 else 0.0 * vq
            tau_out = (L - x0) / vq
        else:
            tau_in = np.clip((x0 - L) / vq, 0.0, None) if x0 > L else 0.0 * vq
            tau_out = x0 / vq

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


def _direction_batch(c: CutParams, p: MechParams, direction: int, v_q, v_j, rate):
    """Energy, no-load energy, peak electrical power and max tension for one direction."""
    L = c.length_m
    k = c.samples
    v_c = c.coal_velocity_ratio * v_j
    t_pass = L / v_q
    frac = np.linspace(0.0, 1.0, k)
    t = t_pass[:, None] * frac[None, :]
    x_s = np.clip((0.0 if direction == 1 else L) + direction * v_q[:, None] * t, 0.0, L)
    lo, hi = rz.bend_section_m(x_s, direction=direction, snake_length_m=p.snake_length_m, length_m=L)
    dx = L / max(2, int(round(L / c.dx_m)))
    loads = _load_integrals(c, p, direction, v_q, v_c, rate, t, lo, dx)
    res = loop_resistances(p, lo, hi, loads)
    p_el = electrical_power_w(res.total_n, v_j[:, None], drive_efficiency=p.drive_efficiency)
    w_trap = np.full(k, 1.0)
    w_trap[[0, -1]] = 0.5
    dt = t_pass / (k - 1)
    energy = p.energy_factor * (p_el @ w_trap) * dt
    # empty conveyor: F_z is affine in the bend ends, F0 = c0 + c_lo x_b0 + c_hi x_b1 (exact)
    c0, c_lo, c_hi = _no_load_coefficients(p)
    f_empty_dt = (c0 * w_trap.sum() + c_lo * (lo @ w_trap) + c_hi * (hi @ w_trap)) * dt
    no_load = p.energy_factor * electrical_power_w(f_empty_dt, v_j, drive_efficiency=p.drive_efficiency)
    return energy, no_load, p_el.max(axis=1), res.s_max_n.max(axis=1)


def _no_load_coefficients(p: MechParams):
    """F_z of the empty conveyor as c0 + c_lo x_b0 + c_hi x_b1 [N, N/m, N/m]."""
    zero = np.zeros(3)
    lo = np.array([0.0, 1.0, 0.0])
    hi = np.array([0.0, 0.0, 1.0])
    f = loop_resistances(p, lo, hi, LoadIntegrals(zero, zero, zero, zero, zero, zero)).total_n
    return f[0], f[1] - f[0], f[2] - f[0]


def evaluate_batch(scenario: Scenario, haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s, *,
                   chunk: int = 256) -> BatchResult:
    """Evaluate many operating points at once with the closed-form CFL = 1 solution.

    Parameters
    ----------
    scenario : Scenario
    haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s : array_like
        v_q [m/s], v_j [m/s], n [r/s]; broadcast to a common shape (n,).
    chunk : int
        Triples per vectorised chunk (cache-sized work arrays).

    Returns
    -------
    BatchResult

    Notes
    -----
    Time samples: K = ``numerics.quasi_steady_samples`` equally spaced on [0, T_pass]; energy by
    the trapezoid rule. Exact for ξ constant, k_d = 0, pulsation off (the vane pulsation changes
    the energy by far less than 0.1 %: its wavelength on the chain is shorter than a flight
    pitch); loading zones treated as points. ``shearer.direction = "both"`` averages the two
    directions' energies and takes the worse of their checks.
    """
    vq, vj, nd = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float))
                                       for a in (haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s)))
    vq, vj, nd = (np.ascontiguousarray(a).ravel() for a in (vq, vj, nd))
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
            e, e0, pk, sm = _direction_batch(c, p, sigma, vq[sel], vj[sel], rate[sel])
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
