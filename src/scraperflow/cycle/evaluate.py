"""The cycle evaluator: stages × speeds → path pieces → a load provider → one aggregate (MODEL §3.6, §14).

One evaluator for every cycle command. The stages of a cycle (:mod:`scraperflow.cycle.stages`),
each split into pieces of constant chain speed, are solved one after the other by a
:class:`~scraperflow.coalflow.path.LoadProvider`, the load at the end of one piece being the
initial load of the next:

* :class:`~scraperflow.coalflow.front_tracking.FrontTracking` (default): every transport closure
  for many candidates at once (``optimize --cycle``, every schedule);
* :class:`~scraperflow.coalflow.dynamic.FiniteVolumes`: the reference that honours every setting
  (``scraperflow cycle``, :func:`scraperflow.cycle.dynamic.run_cycle`).

Every piece goes through the one pass assembly with its own v_j (the provider's ``assembled``);
the totals add up per stage and per cycle (energy, no-load energy, coal, kWh/t, production t/h,
peaks) and every check of §6.4 is built per stage here and nowhere else. Idle stages keep the
shearer still and load nothing while the chain runs; they take σ of the last moving stage (of
the first one before any motion), so the snake bend stays behind the shearer.

Periodic state: a running face never starts empty. By default a warm-up cycle (coal flow only)
runs from an empty conveyor and the measured cycle starts from the load it leaves; while the
measured cycle's end load differs from its start load by more than ``periodic_tol`` (max |ΔM|
over the face relative to the largest start load) it is repeated from its own end load, up to
``max_warmups`` cycles. The cycle is balanced: coal cut = delivered + lost + change of the stored load.

The trough check g_cap is the peak load over the stage outside the loading zones of the cutting
drums (carried coal included; the one definition of every command, docs/model.md §6.4), from the
provider's ``PieceOutcome.peak_load_kg_per_m``; the stage's steady load q (at its largest ω and
slowest v_j) is reported beside it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from scraperflow import checks
from scraperflow.coalflow.front_tracking import FrontTracking, Tracking
from scraperflow.coalflow.history import slowest_coal_speed_m_per_s
from scraperflow.coalflow.path import LoadProvider, Piece, PieceOutcome
from scraperflow.cycle.stages import Stage, StageKind, stage_start_times_s
from scraperflow.params import CutParams, MechParams
from scraperflow.passmodel import Constraints, DirectionTotals, run_checks
from scraperflow.units import J_PER_KWH, KG_PER_T


@dataclass(frozen=True)
class StageSpeeds:
    """Speeds of one stage for n candidates (arrays of shape (n,), SI).

    Attributes
    ----------
    haulage_speed_m_per_s : ndarray
        v_q [m/s] (ignored for idle stages).
    drum_speed_r_per_s : ndarray
        n [r/s].
    chain_speed_m_per_s : ndarray
        v_j [m/s] of the whole stage, unless ``chain_pieces`` is given.
    chain_pieces : tuple of (t0 [s], t1 [s], v_j [m/s]), optional
        A chain-speed schedule within the stage, times from the stage start, covering
        [0, duration]; one candidate only (n = 1).
    chain_steps : (durations [s], v_j [m/s]) of shape (n, P) each, optional
        A chain-speed schedule within the stage for n candidates at once: P consecutive pieces
        from the stage start, durations summing to the stage duration (zero-length pieces
        allowed), e.g. :func:`scraperflow.cycle.schedule.breakpoint_steps`. Overrides
        ``chain_speed_m_per_s``.
    """

    haulage_speed_m_per_s: np.ndarray
    drum_speed_r_per_s: np.ndarray
    chain_speed_m_per_s: np.ndarray
    chain_pieces: tuple[tuple[float, float, float], ...] | None = None
    chain_steps: tuple[np.ndarray, np.ndarray] | None = None

    def min_chain_speed(self, n: int) -> np.ndarray:
        """The slowest chain speed of the stage per candidate [m/s]."""
        return self._chain_speed_extreme(n, np.min)

    def max_chain_speed(self, n: int) -> np.ndarray:
        """The fastest chain speed of the stage per candidate [m/s]."""
        return self._chain_speed_extreme(n, np.max)

    def _chain_speed_extreme(self, n: int, reduce) -> np.ndarray:
        if self.chain_steps is not None:
            return reduce(self.chain_steps[1], axis=1)
        if self.chain_pieces is not None:
            return np.full(n, reduce([v for _, _, v in self.chain_pieces]))
        return np.broadcast_to(np.asarray(self.chain_speed_m_per_s, dtype=float), (n,))


@dataclass(frozen=True)
class StageTotals:
    """Per-candidate results of one stage (arrays of shape (n,)), SI units.

    Attributes
    ----------
    name : str
    kind : StageKind
    t0_s, duration_s : ndarray
        Start in the cycle and duration [s].
    coal_cut_kg, delivered_kg, lost_kg : ndarray
        Loaded by the drums, delivered at the head, lost (k_d) during the stage [kg].
    stored_start_kg, stored_end_kg : ndarray
        ∫M dx at the start and end of the stage [kg].
    energy_j, no_load_energy_j : ndarray
        W = ∫P dt over the stage, and the same with an empty conveyor [J].
    peak_electrical_power_w, max_chain_tension_n, max_pretension_shift_n : ndarray
        [W], [N], [N].
    peak_load_kg_per_m : ndarray
        The largest load outside the loading zones in the stage, carried coal included [kg/m] (g_cap, §6.4).
    steady_load_kg_per_m : ndarray
        Steady load behind the shearer at the stage's largest ω and slowest v_j [kg/m] (reported).
    chain_speed_min_m_per_s, chain_speed_max_m_per_s : ndarray
    max_drum_rate_kg_per_s, drum_capacity_kg_per_s : ndarray
        The larger drum's rate at the stage's largest ω, and ρ_b V_i(n) [kg/s].
    constraints : Constraints
        g_cap, g_pow, g_ten, g_drum of §6.4 for the stage [-].
    """

    name: str
    kind: StageKind
    t0_s: np.ndarray
    duration_s: np.ndarray
    coal_cut_kg: np.ndarray
    delivered_kg: np.ndarray
    lost_kg: np.ndarray
    stored_start_kg: np.ndarray
    stored_end_kg: np.ndarray
    energy_j: np.ndarray
    no_load_energy_j: np.ndarray
    peak_electrical_power_w: np.ndarray
    max_chain_tension_n: np.ndarray
    max_pretension_shift_n: np.ndarray
    peak_load_kg_per_m: np.ndarray
    steady_load_kg_per_m: np.ndarray
    chain_speed_min_m_per_s: np.ndarray
    chain_speed_max_m_per_s: np.ndarray
    max_drum_rate_kg_per_s: np.ndarray
    drum_capacity_kg_per_s: np.ndarray
    constraints: Constraints


@dataclass(frozen=True)
class CycleSummary:
    """Per-candidate results of a cycle (arrays of shape (n,)), SI units.

    ``constraints`` are the worst stage of each check (g ≤ 0 feasible); ``stages`` hold every
    stage's own values. Rows where some stage cuts with the chain at v_slow ≤ v_q (ξ v_j, β v_j)
    are NaN, with g_cap = 10. ``warmup_cycles`` counts the cycles run before the measured one and
    ``periodic_residual_rel`` is its max |M_end − M_start| / max M_start (NaN without warm-up).
    """

    stages: tuple[StageTotals, ...]
    cycle_time_s: np.ndarray
    coal_cut_kg: np.ndarray
    delivered_kg: np.ndarray
    lost_kg: np.ndarray
    stored_start_kg: np.ndarray
    stored_end_kg: np.ndarray
    energy_j: np.ndarray
    energy_kwh: np.ndarray
    no_load_energy_j: np.ndarray
    specific_energy_kwh_per_t: np.ndarray
    production_t_per_h: np.ndarray
    mean_power_w: np.ndarray
    peak_electrical_power_w: np.ndarray
    peak_power_w: np.ndarray
    max_chain_tension_n: np.ndarray
    min_safety_factor: np.ndarray
    peak_load_kg_per_m: np.ndarray
    warmup_cycles: np.ndarray
    periodic_residual_rel: np.ndarray
    trough_capacity_kg_per_m: float
    constraints: Constraints
    feasible_speeds: np.ndarray = field(repr=False)

    def response(self, name: str) -> np.ndarray:
        """A response array by name (a field, or a constraint ``g_*``)."""
        if name in Constraints.names():
            return np.asarray(getattr(self.constraints, name))
        return np.asarray(getattr(self, name))


def _last_direction(stages: list[Stage]) -> list[int]:
    """σ of every stage; idle stages keep the direction of the previous move (the next one at the start)."""
    dirs = [s.direction for s in stages]
    first = next((d for d in dirs if d != 0), -1)
    out, cur = [], first
    for d in dirs:
        cur = d if d != 0 else cur
        out.append(cur)
    return out


def stage_pieces(stage: Stage, sp: StageSpeeds, sigma: int, t_stage_s: np.ndarray, n: int) -> list[Piece]:
    """The pieces of constant chain speed of a stage for n candidates (the one cutter of pieces).

    ω(x_s) comes with the stage's web knots; a provider that needs ω linear in time cuts further
    at the knots (:func:`~scraperflow.coalflow.path.row_path_pieces`).
    """
    idle = stage.kind is StageKind.IDLE
    v_q = np.zeros(n) if idle else np.broadcast_to(np.asarray(sp.haulage_speed_m_per_s, dtype=float), (n,))
    dur = np.full(n, stage.duration_s) if idle else abs(stage.end_m - stage.start_m) / v_q
    knots = () if idle else stage.web_knots
    nd = np.broadcast_to(np.asarray(sp.drum_speed_r_per_s, dtype=float), (n,))

    def piece(t0, d, vj):
        return Piece.of(sigma, stage.start_m + stage.direction * v_q * t0, v_q, vj, d, t_stage_s + t0, knots, nd)

    if sp.chain_steps is not None:
        d_k, v_k = (np.asarray(a, dtype=float).reshape(n, -1) for a in sp.chain_steps)
        if np.any(d_k < 0) or not np.allclose(np.sum(d_k, axis=1), dur, rtol=1e-9, atol=1e-9):
            raise ValueError(f"stage {stage.name!r}: the chain-speed steps must cover the stage duration")
        t0, out = np.zeros(n), []
        for k in range(d_k.shape[1]):
            out.append(piece(t0, d_k[:, k], v_k[:, k]))
            t0 = t0 + d_k[:, k]
        return out
    if sp.chain_pieces is None:
        return [piece(np.zeros(n), dur, np.broadcast_to(np.asarray(sp.chain_speed_m_per_s, dtype=float), (n,)))]
    if n != 1:
        raise ValueError("a chain-speed schedule within a stage is evaluated for one candidate at a time")
    ends = [b for _, b, _ in sp.chain_pieces]
    if abs(sp.chain_pieces[0][0]) > 1e-9 or abs(ends[-1] - float(dur[0])) > 1e-6 * max(float(dur[0]), 1.0):
        raise ValueError(f"stage {stage.name!r}: the chain-speed pieces must cover [0, {float(dur[0]):g}] s")
    return [piece(np.full(1, t0), np.full(1, t1 - t0), np.full(1, vj)) for t0, t1, vj in sp.chain_pieces if t1 > t0]


def _validated(stages, speeds, c, n) -> tuple[list[StageSpeeds], np.ndarray]:
    """Broadcast and check the speeds; rows that cut with the chain at v_slow ≤ v_q run at a safe chain speed
    (then blanked): the load behind the shearer would grow without bound."""
    dirs = _last_direction(stages)
    ratio = float(slowest_coal_speed_m_per_s(c, 1.0))  # ξ (constant ratio), β (flight spill)
    sp_list, bad = [], np.zeros(n, dtype=bool)
    for st, sp, sig in zip(stages, speeds, dirs):
        vq = np.broadcast_to(np.asarray(sp.haulage_speed_m_per_s, dtype=float), (n,))
        vj = np.broadcast_to(np.asarray(sp.chain_speed_m_per_s, dtype=float), (n,))
        nd = np.broadcast_to(np.asarray(sp.drum_speed_r_per_s, dtype=float), (n,))
        for name, arr in (("chain_speed_m_per_s", vj), ("drum_speed_r_per_s", nd)) + (
                (("haulage_speed_m_per_s", vq),) if st.kind is not StageKind.IDLE else ()):
            if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                raise ValueError(f"stage {st.name!r}: {name} must be finite and > 0")
        steps_v = None if sp.chain_steps is None else sp.chain_steps[1]
        if steps_v is not None and (not np.all(np.isfinite(steps_v)) or np.any(steps_v <= 0)):
            raise ValueError(f"stage {st.name!r}: chain_steps speeds [m/s] must be finite and > 0")
        if sp.chain_pieces is not None and any(not (np.isfinite(v) and v > 0) for _, _, v in sp.chain_pieces):
            raise ValueError(f"stage {st.name!r}: chain-speed schedule speeds [m/s] must be finite and > 0")
        if st.kind is not StageKind.IDLE:
            bad |= ratio * sp.min_chain_speed(n) - sig * vq <= 0
        sp_list.append(StageSpeeds(vq, nd, vj, sp.chain_pieces, sp.chain_steps))
    if np.any(bad):
        safe = []
        for sp in sp_list:
            floor = 2.0 * sp.haulage_speed_m_per_s / ratio + 1.0
            vj = np.where(bad, np.maximum(sp.chain_speed_m_per_s, floor), sp.chain_speed_m_per_s)
            steps = sp.chain_steps
            if steps is not None:
                steps = (steps[0], np.where(bad[:, None], np.maximum(steps[1], floor[:, None]), steps[1]))
            safe.append(StageSpeeds(sp.haulage_speed_m_per_s, sp.drum_speed_r_per_s, vj, sp.chain_pieces, steps))
        sp_list = safe
    return sp_list, bad


def evaluate_stages(c: CutParams, p: MechParams, stages: list[Stage], speeds: list[StageSpeeds], *,
                    provider: LoadProvider | None = None, warmup: bool = True, initial=None,
                    periodic_tol: float = 1e-9, max_warmups: int = 5, tracking: Tracking = Tracking(),
                    assemble: bool = True,
                    on_run: Callable[[object], Callable[[int, Piece, PieceOutcome], None] | None] | None = None
                    ) -> CycleSummary:
    """Evaluate a cycle for n candidates.

    Parameters
    ----------
    c, p : CutParams, MechParams
    stages : list of Stage
        The geometry of the cycle (positions, kinds, web knots, idle durations); the speeds of
        the Stage objects are not used.
    speeds : list of StageSpeeds
        One per stage, arrays of shape (n,).
    provider : LoadProvider, optional
        Default front tracking (``FrontTracking(c, p, tracking)``).
    warmup : bool
        True (default): measure the cycle in its periodic state (see the module notes).
        False: measure it from ``initial`` (default empty).
    initial : provider state, optional
        Start load when ``warmup`` is False.
    periodic_tol : float
        Largest max |M_end − M_start| / max M_start accepted as periodic [-].
    max_warmups : int
        Warm-up cycles at most before the measured one.
    tracking : Tracking
        Settings of the default provider.
    assemble : bool
        False: the coal flow only (no energy, power or tension: those come out NaN).
    on_run : callable, optional
        ``on_run(start_state)`` before each measured run; returns a callable ``(stage_index, piece,
        outcome)`` that sees every piece of that run (the series of ``scraperflow cycle``), or None.

    Returns
    -------
    CycleSummary

    Raises
    ------
    UnsupportedSettingError
        What the provider cannot honour, by name (front tracking: loss, pulsation, the paper scheme).
    """
    if len(stages) != len(speeds) or not stages:
        raise ValueError("one StageSpeeds per stage is needed, and at least one stage")
    prov = provider if provider is not None else FrontTracking(c, p, tracking)
    n = np.asarray(speeds[0].chain_speed_m_per_s).size
    sp_list, bad = _validated(stages, speeds, c, n)
    dirs = _last_direction(stages)

    def residual(a, b):
        m0, m1 = prov.profile(a), prov.profile(b)
        return np.max(np.abs(m1 - m0), axis=1) / np.maximum(np.max(m0, axis=1), 1e-300)

    travel = np.zeros(n)  # chain travel since the first cycle started [m]: the flight-compartment phase

    totals_only = getattr(prov, "piece_totals", None)  # front tracking: totals fused with its nodes

    def run(state, assemble: bool, measured: bool):
        nonlocal travel
        see = on_run(state) if (measured and on_run is not None) else None
        fused = totals_only if (assemble and see is None) else None
        t_now, accs = np.zeros(n), []
        for k, (st, sp, sig) in enumerate(zip(stages, sp_list, dirs)):
            acc = dict(t0=t_now.copy(), cut=np.zeros(n), delivered=np.zeros(n), lost=np.zeros(n), load=np.zeros(n),
                       duration=np.zeros(n), start=prov.mass_kg(state))
            parts, lengths = [], []
            for pc in stage_pieces(st, sp, sig, t_now, n):
                pc = replace(pc, chain_travel_m=travel.copy())
                travel = travel + pc.chain_speed_m_per_s * pc.duration_s
                both = fused(state, pc) if fused is not None else None
                out, tot = both if both is not None else (prov.piece(state, pc, assemble=assemble), None)
                state = out.end_state
                real = np.where(pc.duration_s > 0, 0.0, -np.inf)  # a zero-length step adds nothing to the peaks
                acc["cut"] += out.cut_kg
                acc["delivered"] += out.delivered_kg
                acc["lost"] += out.lost_kg
                acc["load"] = np.maximum(acc["load"], out.peak_load_kg_per_m + real)
                acc["duration"] += pc.duration_s
                if assemble:
                    parts.append(out.assembled.totals if tot is None else tot)
                    lengths.append(pc.duration_s)
                if see is not None:
                    see(k, pc, out)
            if parts:  # the one accumulator of a path's totals, as the pass chains its pieces
                tt = DirectionTotals.chain(parts, lengths)
                acc.update(energy=tt.energy_j, no_load=tt.no_load_energy_j, peak=tt.peak_electrical_power_w,
                           s_max=tt.max_chain_tension_n, shift=tt.max_pretension_shift_n)
            else:
                acc.update(energy=np.zeros(n), no_load=np.zeros(n),
                           **{k_: np.full(n, -np.inf) for k_ in ("peak", "s_max", "shift")})
            acc["end"] = prov.mass_kg(state)
            t_now = t_now + acc["duration"]
            accs.append(acc)
        return state, accs

    start = initial if (initial is not None and not warmup) else prov.empty(n)
    warm = np.zeros(n, dtype=int)
    resid = np.full(n, np.nan)
    end, accs = run(start, assemble=assemble, measured=True)
    if warmup:
        # that run from empty is the warm-up; when it ends as it started (the conveyor runs empty within the
        # cycle) the cycle from its end load repeats it exactly, so it is also the measured cycle
        warm += 1
        resid = residual(start, end)
        while not np.all(resid <= periodic_tol):
            start = end
            end, accs = run(start, assemble=assemble, measured=True)
            again = residual(start, end)
            if np.all(again <= periodic_tol) or int(warm.max()) >= max_warmups:
                resid = again
                break
            warm = np.where(again <= periodic_tol, warm, warm + 1)
            resid = again
    if not assemble:
        for a in accs:
            for name in ("energy", "no_load", "peak", "s_max", "shift"):
                a[name] = np.full(n, np.nan)
    stage_totals = [_stage_totals(st, sp, sig, a, c, p) for st, sp, sig, a in zip(stages, sp_list, dirs, accs)]
    return _cycle_totals(stage_totals, c, p, bad, warm, resid)


def _stage_totals(st: Stage, sp: StageSpeeds, sig: int, a: dict, c: CutParams, p: MechParams) -> StageTotals:
    """Totals and checks of one stage (§6.4): the one aggregate of a stage."""
    n = a["energy"].size
    idle = st.kind is StageKind.IDLE
    per_m = c.web_depth_m * c.mining_height_m * c.density_kg_per_m3 * c.recovery_rate  # Q̄/v_q [kg/m]
    omega_max = max((w for _, w in (() if idle else st.web_knots)), default=0.0)
    rate = np.broadcast_to(per_m * (np.zeros(n) if idle else sp.haulage_speed_m_per_s) * omega_max, (n,))
    # the one aggregate of the checks (passmodel.run_checks): g_cap on the peak load outside the loading zones,
    # the steady load behind the shearer beside it (Q̄/(ξ v_j − σ v_q), or the flight-spill root; §3.3c, §3.5)
    chk = run_checks(c, p, (sig,), rate, sp.min_chain_speed(n), 0.0 if idle else sp.haulage_speed_m_per_s,
                     sp.drum_speed_r_per_s, a["load"], a["peak"], a["s_max"])
    steady, drum_rate, drum_cap, cons = chk.steady_load_kg_per_m, chk.drum_rate_kg_per_s, chk.drum_capacity_kg_per_s, \
        chk.constraints
    return StageTotals(name=st.name, kind=st.kind, t0_s=a["t0"], duration_s=a["duration"], coal_cut_kg=a["cut"],
                       delivered_kg=a["delivered"], lost_kg=a["lost"], stored_start_kg=a["start"],
                       stored_end_kg=a["end"], energy_j=a["energy"], no_load_energy_j=a["no_load"],
                       peak_electrical_power_w=a["peak"], max_chain_tension_n=a["s_max"],
                       max_pretension_shift_n=a["shift"], peak_load_kg_per_m=a["load"],
                       steady_load_kg_per_m=steady,
                       chain_speed_min_m_per_s=np.asarray(sp.min_chain_speed(n), dtype=float),
                       chain_speed_max_m_per_s=np.asarray(sp.max_chain_speed(n), dtype=float),
                       max_drum_rate_kg_per_s=drum_rate,
                       drum_capacity_kg_per_s=drum_cap, constraints=cons)


def _cycle_totals(stages: list[StageTotals], c: CutParams, p: MechParams, bad: np.ndarray, warm: np.ndarray,
                  resid: np.ndarray) -> CycleSummary:
    """Sum the stages; the checks take the worst stage; infeasible rows blanked (g_cap = 10)."""
    def total(name):
        return np.sum([getattr(s, name) for s in stages], axis=0)

    def worst(name):
        return np.max([getattr(s, name) for s in stages], axis=0)

    energy, coal, t_cyc = total("energy_j"), total("coal_cut_kg"), total("duration_s")
    peak_el, s_max = worst("peak_electrical_power_w"), worst("max_chain_tension_n")
    with np.errstate(divide="ignore", invalid="ignore"):
        kwh_t = energy / J_PER_KWH / (coal / KG_PER_T)
    cons = {g: np.max([np.asarray(getattr(s.constraints, g)) for s in stages], axis=0) for g in Constraints.names()}
    cons["g_cap"] = np.where(bad, 10.0, cons["g_cap"])
    tension = dict(chain_count=p.chain_count, load_share_factor=p.chain_load_share_factor,
                   breaking_load_n=p.chain_breaking_load_n)

    def blank(a):
        return np.where(bad, np.nan, a)

    return CycleSummary(
        stages=tuple(stages), cycle_time_s=t_cyc, coal_cut_kg=coal, delivered_kg=blank(total("delivered_kg")),
        lost_kg=blank(total("lost_kg")), stored_start_kg=blank(stages[0].stored_start_kg),
        stored_end_kg=blank(stages[-1].stored_end_kg), energy_j=blank(energy),
        energy_kwh=blank(energy / J_PER_KWH), no_load_energy_j=blank(total("no_load_energy_j")),
        specific_energy_kwh_per_t=blank(kwh_t), production_t_per_h=coal / KG_PER_T / (t_cyc / 3600.0),
        mean_power_w=blank(energy / t_cyc), peak_electrical_power_w=blank(peak_el),
        peak_power_w=blank(p.energy_factor * peak_el), max_chain_tension_n=blank(s_max),
        min_safety_factor=blank(checks.chain_safety_factor(s_max, **tension)),
        peak_load_kg_per_m=blank(worst("peak_load_kg_per_m")), warmup_cycles=warm, periodic_residual_rel=resid,
        trough_capacity_kg_per_m=p.trough_capacity_kg_per_m, constraints=Constraints(**cons), feasible_speeds=~bad)


def schedule_speeds(stages: list[Stage], schedule) -> list[StageSpeeds]:
    """One candidate's StageSpeeds: the stages' own v_q and n, the chain speed from ``schedule`` (cut per stage)."""
    t_st = stage_start_times_s(stages)
    T = float(t_st[-1])
    sb = schedule.breakpoints_s
    if abs(sb[0]) > 1e-6 or abs(sb[-1] - T) > 1e-6 * max(T, 1.0):
        raise ValueError(f"schedule spans [{sb[0]:g}, {sb[-1]:g}] s, the cycle [0, {T:g}] s")
    speeds = []
    for k, st in enumerate(stages):
        a, b = float(t_st[k]), float(t_st[k + 1])
        d, v = schedule.steps_within(a, b)
        edges = np.concatenate(([0.0], np.cumsum(d)))
        edges[-1] = b - a
        pieces = [(float(e0), float(e1), float(vk)) for e0, e1, vk in zip(edges[:-1], edges[1:], v)]
        vq = np.array([st.haulage_speed_m_per_s if st.kind is not StageKind.IDLE else 1.0])
        speeds.append(StageSpeeds(vq, np.array([st.drum_speed_r_per_s]), np.array([pieces[0][2]]),
                                  tuple(pieces) if len(pieces) > 1 else None))
    return speeds


def evaluate_schedule(c: CutParams, p: MechParams, stages: list[Stage], schedule, *, warmup: bool = True,
                      provider: LoadProvider | None = None) -> CycleSummary:
    """One candidate: stages with their own speeds and a chain-speed schedule over the cycle.

    Parameters
    ----------
    stages : list of Stage
        Stages with their speeds (v_q, n; the chain speed comes from ``schedule``).
    schedule : scraperflow.cycle.schedule.ChainSchedule
        Pieces (t0, t1, v_j) covering [0, T_cycle].
    provider : LoadProvider, optional
        Default front tracking.

    Returns
    -------
    CycleSummary
        One row.
    """
    return evaluate_stages(c, p, stages, schedule_speeds(stages, schedule), warmup=warmup, provider=provider)
