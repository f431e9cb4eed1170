"""Fast cycle evaluator: a whole cut cycle for many candidates at once by front tracking (MODEL §3.6, §14).

The stages of a cycle (:mod:`scraperflow.cycle.stages`), each split into pieces of constant chain
speed, are solved one after the other by front tracking
(:func:`scraperflow.coalflow.front_tracking.front_piece`, every transport closure: the constant
ratio exactly, flight spill on its breakpoint interpolant), the load of one piece being the
initial load of the next. Every piece's :class:`~scraperflow.coalflow.history.LoadHistory` goes
through the one pass assembly (:func:`scraperflow.passmodel.assemble_direction`) with the
piece's v_j; the totals add up per stage and per cycle (energy, no-load energy, coal, kWh/t,
production t/h, peaks) and every check of §6.4 is built per stage.

Periodic state: by default the measured cycle starts from the load that the previous identical
cycle left on the conveyor: a warm-up cycle from empty is run first and its end load is the
start load of the measured cycle. The cycle is therefore balanced: the coal cut equals the coal
delivered plus the change of the stored load (zero when periodic).

Piecewise-constant chain speeds are exact (fronts stay straight in chain travel); a ramp is a
sequence of short constant pieces. Refused by name (:func:`~scraperflow.coalflow.front_tracking.check_supported`):
loss (``coal.loss_coefficient_per_m``), the plate lateral height, pulsation, the paper scheme.

The trough check g_cap is the peak load over the stage, max over x and t of M (the same
definition as the dynamic cycle and the single pass, :func:`scraperflow.checks.g_capacity`);
the stage's steady load q is reported beside it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from scraperflow import checks
from scraperflow.coalflow.front_tracking import FrontLoad, Tracking, check_supported, front_piece
from scraperflow.coalflow.history import steady_load_behind_shearer_kg_per_m
from scraperflow.cycle.stages import Stage, StageKind
from scraperflow.params import CutParams, MechParams, TransportModel
from scraperflow.passmodel import (
    Constraints,
    assemble_direction,
    drum_capacity_kg_per_s,
)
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
        if self.chain_steps is not None:
            return np.min(self.chain_steps[1], axis=1)
        if self.chain_pieces is not None:
            return np.full(n, min(v for _, _, v in self.chain_pieces))
        return np.broadcast_to(np.asarray(self.chain_speed_m_per_s, dtype=float), (n,))


@dataclass(frozen=True)
class StageTotals:
    """Per-candidate results of one stage (arrays of shape (n,)), SI units."""

    name: str
    kind: StageKind
    duration_s: np.ndarray
    coal_cut_kg: np.ndarray
    delivered_kg: np.ndarray
    energy_j: np.ndarray
    no_load_energy_j: np.ndarray
    peak_electrical_power_w: np.ndarray
    max_chain_tension_n: np.ndarray
    max_pretension_shift_n: np.ndarray
    peak_load_kg_per_m: np.ndarray
    steady_load_kg_per_m: np.ndarray
    constraints: Constraints


@dataclass(frozen=True)
class CycleSummary:
    """Per-candidate results of a cycle (arrays of shape (n,)), SI units.

    ``constraints`` are the worst stage of each check (g ≤ 0 feasible); ``stages`` hold every
    stage's own values. Rows where some stage cuts with the chain at ξ v_j ≤ v_q are NaN, with
    g_cap = 10.
    """

    stages: tuple[StageTotals, ...]
    cycle_time_s: np.ndarray
    coal_cut_kg: np.ndarray
    delivered_kg: np.ndarray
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


def _pieces(stage: Stage, sp: StageSpeeds, n: int):
    """(t0, duration, x_start, v_j) of the chain-speed pieces of a stage, arrays (n,)."""
    if stage.kind is StageKind.IDLE:
        dur = np.full(n, stage.duration_s)
    else:
        dur = abs(stage.end_m - stage.start_m) / sp.haulage_speed_m_per_s
    if sp.chain_steps is not None:
        d_k, v_k = (np.asarray(a, dtype=float).reshape(n, -1) for a in sp.chain_steps)
        if np.any(d_k < 0) or not np.allclose(np.sum(d_k, axis=1), dur, rtol=1e-9, atol=1e-9):
            raise ValueError(f"stage {stage.name!r}: the chain-speed steps must cover the stage duration")
        t0 = np.zeros(n)
        v_q = np.zeros(n) if stage.kind is StageKind.IDLE else sp.haulage_speed_m_per_s
        out = []
        for k in range(d_k.shape[1]):
            out.append((t0, d_k[:, k], stage.start_m + stage.direction * v_q * t0, v_k[:, k]))
            t0 = t0 + d_k[:, k]
        return out
    if sp.chain_pieces is None:
        return [(np.zeros(n), dur, np.full(n, stage.start_m), sp.chain_speed_m_per_s)]
    if n != 1:
        raise ValueError("a chain-speed schedule within a stage is evaluated for one candidate at a time")
    ends = [b for _, b, _ in sp.chain_pieces]
    if abs(sp.chain_pieces[0][0]) > 1e-9 or abs(ends[-1] - float(dur[0])) > 1e-6 * max(float(dur[0]), 1.0):
        raise ValueError(f"stage {stage.name!r}: the chain-speed pieces must cover [0, {float(dur[0]):g}] s")
    out = []
    v_q = 0.0 if stage.kind is StageKind.IDLE else float(sp.haulage_speed_m_per_s[0])
    for t0, t1, vj in sp.chain_pieces:
        if t1 > t0:
            out.append((np.full(1, t0), np.full(1, t1 - t0), np.full(1, stage.start_m + stage.direction * v_q * t0),
                        np.full(1, vj)))
    return out


def evaluate_stages(c: CutParams, p: MechParams, stages: list[Stage], speeds: list[StageSpeeds], *,
                    warmup: bool = True, initial: FrontLoad | None = None,
                    tracking: Tracking = Tracking()) -> CycleSummary:
    """Evaluate a cycle for n candidates by front tracking.

    Parameters
    ----------
    c, p : CutParams, MechParams
    stages : list of Stage
        The geometry of the cycle (positions, kinds, web knots, idle durations); the speeds of
        the Stage objects are not used.
    speeds : list of StageSpeeds
        One per stage, arrays of shape (n,).
    warmup : bool
        True (default): start from the load the previous identical cycle left: the cycle is
        run from empty (the warm-up) and again from the load it left, until the stored mass
        repeats to 10⁻⁹ (a cycle that ends empty is periodic at once; one repetition suffices
        whenever the conveyor runs empty, or flushes its start load, within the cycle).
        False: start from ``initial`` (default empty).
    initial : FrontLoad, optional
        Start load when ``warmup`` is False (default empty).
    tracking : Tracking
        Breakpoints of φ_K, sub-sources per drum, the ω step of front tracking.

    Returns
    -------
    CycleSummary

    Raises
    ------
    UnsupportedSettingError
        For the settings :func:`~scraperflow.coalflow.front_tracking.check_supported` refuses.

    Notes
    -----
    One provider for every closure: :func:`~scraperflow.coalflow.front_tracking.front_piece`.
    Cutting with the chain is infeasible where the slowest coal speed (ξ v_j, resp. β v_j) does
    not exceed v_q.
    """
    check_supported(c, p)
    if initial is not None and not isinstance(initial, FrontLoad):
        raise TypeError("initial must be a FrontLoad")
    if len(stages) != len(speeds) or not stages:
        raise ValueError("one StageSpeeds per stage is needed, and at least one stage")
    n = np.asarray(speeds[0].chain_speed_m_per_s).size
    per_m = c.web_depth_m * c.mining_height_m * c.density_kg_per_m3 * c.recovery_rate  # Q̄/v_q [kg/m]
    dirs = _last_direction(stages)
    # the slowest coal speed ratio: ξ (constant ratio), β (flight spill)
    xi = (c.flight_spill.surcharge_speed_ratio if c.transport_model is TransportModel.FLIGHT_SPILL
          else c.coal_velocity_ratio)
    sp_list = []
    bad = np.zeros(n, dtype=bool)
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
        vj_min = sp.min_chain_speed(n)
        if st.kind is not StageKind.IDLE:
            bad |= xi * vj_min - sig * vq <= 0
        sp_list.append(StageSpeeds(vq, nd, vj, sp.chain_pieces, sp.chain_steps))
    if np.any(bad):  # evaluate the infeasible rows at a safe chain speed, then blank them
        safe = []
        for sp in sp_list:
            floor = 2.0 * sp.haulage_speed_m_per_s / xi + 1.0
            vj = np.where(bad, np.maximum(sp.chain_speed_m_per_s, floor), sp.chain_speed_m_per_s)
            steps = sp.chain_steps
            if steps is not None:
                steps = (steps[0], np.where(bad[:, None], np.maximum(steps[1], floor[:, None]), steps[1]))
            safe.append(StageSpeeds(sp.haulage_speed_m_per_s, sp.drum_speed_r_per_s, vj, sp.chain_pieces, steps))
        sp_list = safe

    def run(state: FrontLoad, assemble: bool):
        t_now = np.zeros(n)
        out = []
        for st, sp, sig in zip(stages, sp_list, dirs):
            idle = st.kind is StageKind.IDLE
            acc = dict(energy=np.zeros(n), no_load=np.zeros(n), peak=np.full(n, -np.inf), s_max=np.full(n, -np.inf),
                       shift=np.full(n, -np.inf), cut=np.zeros(n), delivered=np.zeros(n), load=np.zeros(n),
                       duration=np.zeros(n))
            for t0, dur, x0, vj in _pieces(st, sp, n):
                res = front_piece(
                    c, p, state, direction=sig, x_start_m=x0,
                    haulage_speed_m_per_s=0.0 if idle else sp.haulage_speed_m_per_s, chain_speed_m_per_s=vj,
                    duration_s=dur, rate_per_speed_kg_per_m=per_m, web_knots=() if idle else st.web_knots,
                    t0_s=t_now + t0, with_history=assemble, tracking=tracking)
                state = res.end_state
                # a zero-length step of a per-candidate schedule does not happen: it adds nothing to the peaks
                # (as the one-candidate schedule, which drops it)
                real = (lambda a: a) if sp.chain_steps is None else (lambda a, d=dur: np.where(d > 0, a, -np.inf))
                acc["cut"] += res.cut_kg
                acc["delivered"] += res.delivered_kg
                acc["load"] = np.maximum(acc["load"], real(res.peak_load_kg_per_m))
                acc["duration"] += dur
                if assemble:
                    tot = assemble_direction(res.history, p, vj).totals
                    acc["energy"] += tot.energy_j
                    acc["no_load"] += tot.no_load_energy_j
                    acc["peak"] = np.maximum(acc["peak"], real(tot.peak_electrical_power_w))
                    acc["s_max"] = np.maximum(acc["s_max"], real(tot.max_chain_tension_n))
                    acc["shift"] = np.maximum(acc["shift"], real(tot.max_pretension_shift_n))
            t_now = t_now + acc["duration"]
            out.append(acc)
        return state, out

    start = initial if initial is not None else FrontLoad.empty(n, c.length_m)
    end, accs = run(start, assemble=True)
    if warmup:
        # periodic state: repeat the cycle from the load it leaves until the stored mass repeats (the first
        # run is the warm-up from empty; a cycle that ends empty is periodic at once)
        for _ in range(3):
            m0, m1 = start.mass_kg(), end.mass_kg()
            if np.all(np.abs(m1 - m0) <= 1e-9 * np.maximum(m0, 1.0)):
                break
            start = end
            end, accs = run(start, assemble=True)
    stage_totals = [_stage_totals(st, sp, sig, a, c, p, per_m) for st, sp, sig, a in zip(stages, sp_list, dirs, accs)]
    return _cycle_totals(stage_totals, start, end, c, p, bad)


def _stage_totals(st: Stage, sp: StageSpeeds, sig: int, a: dict, c: CutParams, p: MechParams,
                  per_m: float) -> StageTotals:
    """Totals and checks of one stage (§6.4)."""
    n = a["energy"].size
    idle = st.kind is StageKind.IDLE
    knots = st.web_knots if not idle else ()
    omega_max = max((w for _, w in knots), default=0.0)
    rate = per_m * (np.zeros(n) if idle else sp.haulage_speed_m_per_s) * omega_max
    # Q̄/(ξ v_j − σ v_q) with the constant ratio, the root of f(q) − σ v_q q = Q̄ with flight spill (§3.3c, §3.5)
    steady = steady_load_behind_shearer_kg_per_m(c, rate, sp.min_chain_speed(n),
                                                 0.0 if idle else sp.haulage_speed_m_per_s, sig)
    tension = dict(chain_count=p.chain_count, load_share_factor=p.chain_load_share_factor,
                   breaking_load_n=p.chain_breaking_load_n)
    drum_rate = rate * max(c.front_share, 1.0 - c.front_share)
    cons = Constraints(
        g_cap=checks.g_capacity(a["load"], p.trough_capacity_kg_per_m),
        g_pow=checks.g_power(a["peak"], spare_power_coefficient=p.spare_power_coefficient, drive_count=p.drive_count,
                             drive_rated_power_w=p.drive_rated_power_w),
        g_ten=checks.g_tension(a["s_max"], safety_factor_min=p.chain_safety_factor_min, **tension),
        g_drum=checks.g_drum(drum_rate, 1.0, drum_capacity_kg_per_s(c, sp.drum_speed_r_per_s)),
    )
    return StageTotals(name=st.name, kind=st.kind, duration_s=a["duration"], coal_cut_kg=a["cut"],
                       delivered_kg=a["delivered"], energy_j=a["energy"], no_load_energy_j=a["no_load"],
                       peak_electrical_power_w=a["peak"], max_chain_tension_n=a["s_max"],
                       max_pretension_shift_n=a["shift"], peak_load_kg_per_m=a["load"],
                       steady_load_kg_per_m=steady, constraints=cons)


def _cycle_totals(stages: list[StageTotals], start: FrontLoad, end: FrontLoad, c: CutParams, p: MechParams,
                  bad: np.ndarray) -> CycleSummary:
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
        stored_start_kg=blank(start.mass_kg()), stored_end_kg=blank(end.mass_kg()), energy_j=blank(energy),
        energy_kwh=blank(energy / J_PER_KWH), no_load_energy_j=blank(total("no_load_energy_j")),
        specific_energy_kwh_per_t=blank(kwh_t), production_t_per_h=coal / KG_PER_T / (t_cyc / 3600.0),
        mean_power_w=blank(energy / t_cyc), peak_electrical_power_w=blank(peak_el),
        peak_power_w=blank(p.energy_factor * peak_el), max_chain_tension_n=blank(s_max),
        min_safety_factor=blank(checks.chain_safety_factor(s_max, **tension)),
        peak_load_kg_per_m=blank(worst("peak_load_kg_per_m")), trough_capacity_kg_per_m=p.trough_capacity_kg_per_m,
        constraints=Constraints(**cons), feasible_speeds=~bad)


def evaluate_schedule(c: CutParams, p: MechParams, stages: list[Stage], schedule, *, warmup: bool = True
                      ) -> CycleSummary:
    """One candidate: stages with their own speeds and a chain-speed schedule over the cycle.

    Parameters
    ----------
    stages : list of Stage
        Stages with their speeds (v_q, n; the chain speed comes from ``schedule``).
    schedule : scraperflow.cycle.schedule.ChainSchedule
        Pieces (t0, t1, v_j) covering [0, T_cycle], as the dynamic cycle takes them.

    Returns
    -------
    CycleSummary
        One row.
    """
    from scraperflow.cycle.stages import stage_start_times_s

    t_st = stage_start_times_s(stages)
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
    return evaluate_stages(c, p, stages, speeds, warmup=warmup)
