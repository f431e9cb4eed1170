"""Chain-speed schedules of a cut cycle: v_j(t) as piecewise-constant pieces (docs/model.md §14).

A schedule is a list of :class:`ChainSpeedPiece` (t0, t1, v_j) covering the cycle [0, T_cycle]
without gaps. Both the dynamic stage driver (:mod:`scraperflow.cycle.dynamic`) and the
closed-form cycle evaluator consume the same list; within a piece the chain speed is constant,
so the characteristics stay straight and the finite volumes stay exact at C = 1 when a piece
lasts a whole number of steps (V24).

Three schedules (:class:`ScheduleKind`):

* ``constant``: every stage at its own chain speed, which the cycle builder sets to the
  scenario's ``speeds.chain_speed_m_per_min``;
* ``per-stage``: the same, with a chain speed per stage type (the builder reads
  ``cycle.<kind>_chain_speed_m_per_min``); changes are steps at the stage boundaries;
* ``load-following`` (a variable-frequency drive that follows the coal):
  v_j(t) = clip(v_min, v_max, v_need(t)), v_need the smallest speed that keeps the steady load
  behind the shearer at most ψ_t q_max (closed form of §3.3c/§3.5 through
  ``CutParams.closure.steady_load``, inverted by bisection), with the ramp limit
  |dv_j/dt| ≤ a_max. When the shearer cuts nothing (idle, cleanup without web) the speed is held
  until the coal laid last has reached the head, then drops to v_min.

A fourth, ``breakpoints`` (:class:`OptimisedScheduleKind`, the optimiser's schedule, MODEL §14
(c); not a scenario setting): per-stage speeds, and within a stage a change from v_start to v_end
at a breakpoint t_b = f T_stage, ramp-limited (:func:`breakpoint_steps`, vectorised over
candidates; :func:`breakpoint_schedule` for one candidate, from the same function).

Ramps are the smallest a_max-Lipschitz function above the stepwise target (rises start early
enough to reach the new speed when the stage starts, drops start when the need ends),
represented by pieces of ``ramp_piece_s`` at the ramp's midpoint values. Pure functions; no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from enum import StrEnum

import numpy as np

from scraperflow import cutting
from scraperflow.cycle.stages import Stage, StageKind, stage_start_times_s


class ScheduleKind(StrEnum):
    """``cycle.chain_speed_schedule``."""

    CONSTANT = "constant"
    PER_STAGE = "per-stage"
    LOAD_FOLLOWING = "load-following"


class OptimisedScheduleKind(StrEnum):
    """Schedules the cycle optimiser builds from its variables (``optimize --cycle-speeds``)."""

    BREAKPOINTS = "breakpoints"


#: Pieces of one ramp of the breakpoint schedule (equal lengths, at the ramp's midpoint speeds).
BREAKPOINT_RAMP_PIECES = 4


@dataclass(frozen=True)
class ChainSpeedPiece:
    """The chain runs at ``chain_speed_m_per_s`` [m/s] on [t0_s, t1_s) [s] of the cycle."""

    t0_s: float
    t1_s: float
    chain_speed_m_per_s: float


@dataclass(frozen=True)
class ChainSchedule:
    """A chain-speed schedule over one cycle.

    Attributes
    ----------
    kind : ScheduleKind
    pieces : tuple of ChainSpeedPiece
        Consecutive (each t0 = the previous t1), from 0 to the cycle time [s].
    target_speed_m_per_s : tuple of (t0 [s], t1 [s], v [m/s])
        Load-following only: the stepwise target before the ramp limit (empty otherwise).
    """

    kind: ScheduleKind | OptimisedScheduleKind
    pieces: tuple[ChainSpeedPiece, ...]
    target_speed_m_per_s: tuple[tuple[float, float, float], ...] = ()

    @cached_property
    def breakpoints_s(self) -> np.ndarray:
        """t0 of every piece and the end of the last [s] (read-only)."""
        out = np.array([p.t0_s for p in self.pieces] + [self.pieces[-1].t1_s])
        out.setflags(write=False)
        return out

    @cached_property
    def speeds_m_per_s(self) -> np.ndarray:
        """v_j of every piece [m/s] (read-only)."""
        out = np.array([p.chain_speed_m_per_s for p in self.pieces])
        out.setflags(write=False)
        return out

    def speed_at(self, t_s) -> np.ndarray:
        """v_j(t) [m/s] (a piece holds from its t0 up to its t1; the last piece includes t1)."""
        t = np.asarray(t_s, dtype=float)
        k = np.clip(np.searchsorted(self.breakpoints_s, t, side="right") - 1, 0, len(self.pieces) - 1)
        return self.speeds_m_per_s[k]

    def mean_speed_m_per_s(self) -> float:
        """Time-mean chain speed over the cycle [m/s]."""
        b = self.breakpoints_s
        return float(np.sum(np.diff(b) * self.speeds_m_per_s) / (b[-1] - b[0]))

    def steps_within(self, t0_s: float, t1_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The pieces inside [t0, t1] [s] as (durations [s], v_j [m/s]), in order.

        The durations sum to t1 − t0 (the first piece starts at t0, the last ends at t1); pieces
        of zero length are dropped, except one when the interval itself is empty. This is how a
        cycle schedule is cut into the stages' own schedules (fast and batch evaluators alike).
        """
        b, v = self.breakpoints_s, self.speeds_m_per_s
        t0, t1 = float(t0_s), float(t1_s)
        j0 = int(np.clip(np.searchsorted(b, t0, side="right") - 1, 0, v.size - 1))
        j1 = int(np.clip(np.searchsorted(b, t1, side="left") - 1, j0, v.size - 1))
        edges = np.clip(b[j0:j1 + 2], t0, t1) - t0
        edges[0], edges[-1] = 0.0, t1 - t0
        d = np.diff(edges)
        vk = v[j0:j1 + 1]
        keep = d > 0
        if not np.any(keep):  # a stage of zero duration: one empty piece
            keep[0] = True
        return d[keep], vk[keep]


@dataclass(frozen=True)
class LoadFollowing:
    """Settings of the load-following schedule (SI).

    Attributes
    ----------
    target_fill : float
        ψ_t [-]: the steady load behind the shearer is kept ≤ ψ_t q_max.
    trough_capacity_kg_per_m : float
        q_max [kg/m].
    chain_acceleration_m_per_s2 : float
        a_max [m/s²].
    chain_speed_min_m_per_s, chain_speed_max_m_per_s : float
        v_min ≤ v_max [m/s] (equal: the clip of a degenerate interval, a constant v_max; the cycle
        optimiser's v_min may reach v_max).
    ramp_piece_s : float
        Length of the piecewise-constant pieces that represent a ramp [s].
    """

    target_fill: float
    trough_capacity_kg_per_m: float
    chain_acceleration_m_per_s2: float
    chain_speed_min_m_per_s: float
    chain_speed_max_m_per_s: float
    ramp_piece_s: float = 1.0

    def __post_init__(self):
        if not (0.0 < self.target_fill <= 1.0):
            raise ValueError(f"target_fill [-] must lie in (0, 1], got {self.target_fill}")
        if not (0.0 < self.chain_speed_min_m_per_s <= self.chain_speed_max_m_per_s):
            raise ValueError("chain speeds [m/s] must satisfy 0 < v_min <= v_max")
        for name in ("trough_capacity_kg_per_m", "chain_acceleration_m_per_s2", "ramp_piece_s"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{name} must be finite and > 0, got {v}")

    @property
    def target_load_kg_per_m(self) -> float:
        """ψ_t q_max [kg/m]."""
        return self.target_fill * self.trough_capacity_kg_per_m


# --------------------------------------------------------------------------------------------
# piecewise constant per stage
# --------------------------------------------------------------------------------------------
def stage_schedule(stages: list[Stage], kind: ScheduleKind = ScheduleKind.CONSTANT) -> ChainSchedule:
    """One piece per stage at the stage's own chain speed (``constant`` and ``per-stage``)."""
    kind = ScheduleKind(kind)
    if kind is ScheduleKind.LOAD_FOLLOWING:
        raise ValueError("use load_following_schedule for the load-following schedule")
    t = stage_start_times_s(stages)
    pieces = tuple(ChainSpeedPiece(float(t[k]), float(t[k + 1]), s.chain_speed_m_per_s)
                   for k, s in enumerate(stages) if t[k + 1] > t[k])
    return ChainSchedule(kind, pieces)


# --------------------------------------------------------------------------------------------
# load-following
# --------------------------------------------------------------------------------------------
def required_chain_speed_m_per_s(closure, mean_rate_kg_per_s, haulage_speed_m_per_s, direction: int,
                                 max_load_kg_per_m: float, *, v_low: float, v_high: float) -> np.ndarray:
    """v_need: the smallest v_j in [v_low, v_high] with steady load ≤ ``max_load`` [m/s].

    Parameters
    ----------
    closure : FlightSpill
        The transport closure (``CutParams.closure``; constant ratio as β = ξ, M* = δ = 0).
    mean_rate_kg_per_s, haulage_speed_m_per_s : array_like
        Q̄ ω [kg/s] and v_q [m/s] (broadcast).
    direction : int or array_like
        σ = ±1 (broadcast, like the arguments below: one bisection for many candidates).
    max_load_kg_per_m : float or array_like
        ψ_t q_max [kg/m].
    v_low, v_high : float or array_like
        Search interval [m/s]; v_high is returned where even it does not meet the target.

    Notes
    -----
    The steady load q(v_j) (root of f(q) − σ v_q q = Q̄, §3.5; Q̄/(ξ v_j − σ v_q) for constant
    ratio, §3.3c) falls monotonically with v_j, so the bisection (60 halvings, |Δv| ≤ 1e-15 v_high)
    finds the smallest admissible speed. For constant ratio the root is also explicit,
    v_need = (Q̄/q_t + σ v_q)/ξ, which the tests compare against.
    """
    rate, v_q, sigma, q_t, v_low, v_high = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (mean_rate_kg_per_s, haulage_speed_m_per_s, direction,
                                               max_load_kg_per_m, v_low, v_high)))

    def load(v):
        return closure.steady_load(rate, v, v_q, sigma)

    lo = v_low.copy()
    hi = v_high.copy()
    ok_lo = load(lo) <= q_t
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        good = load(mid) <= q_t
        hi = np.where(good, mid, hi)
        lo = np.where(good, lo, mid)
    return np.where(ok_lo, v_low, hi)


def _segments(stages: list[Stage], c, splits_per_ramp: int = 4):
    """Sub-intervals of the cycle with their inflow: (t0, t1, Q̄ω_max, v_q, σ, x_s at t1).

    A moving stage is split at its ω knots, and where ω varies into ``splits_per_ramp`` parts,
    each carrying the largest ω of the part (ω is linear in time between knots).
    """
    t = stage_start_times_s(stages)
    out = []
    for k, s in enumerate(stages):
        if s.duration_s <= 0:
            continue
        if s.kind is StageKind.IDLE or not s.web_knots:
            out.append((t[k], t[k + 1], 0.0, 0.0, 0, s.end_m))
            continue
        rate_full = float(cutting.mean_cutting_rate_kg_per_s(s.haulage_speed_m_per_s, c.web_depth_m,
                                                             c.mining_height_m, c.density_kg_per_m3, c.recovery_rate))
        lo, hi = sorted((s.start_m, s.end_m))
        xs = sorted({s.start_m, s.end_m, *(x for x, _ in s.web_knots if lo < x < hi)},
                    key=lambda x: abs(x - s.start_m))
        for a, b in zip(xs[:-1], xs[1:]):
            wa, wb = (float(v) for v in s.web_fraction(np.array([a, b])))
            n = 1 if wa == wb else splits_per_ramp
            for j in range(n):
                xa, xb = a + (b - a) * j / n, a + (b - a) * (j + 1) / n
                w = max(float(s.web_fraction(xa)), float(s.web_fraction(xb)))
                ta = t[k] + abs(xa - s.start_m) / s.haulage_speed_m_per_s
                tb = t[k] + abs(xb - s.start_m) / s.haulage_speed_m_per_s
                out.append((ta, tb, w * rate_full, s.haulage_speed_m_per_s, s.direction, xb))
    return out


def lipschitz_envelope_pieces(t_breaks_s, target_m_per_s, acceleration_m_per_s2: float, piece_s: float,
                              periodic: bool = True) -> list[ChainSpeedPiece]:
    """Smallest a-Lipschitz v(t) ≥ a stepwise target, as piecewise-constant pieces.

    Parameters
    ----------
    t_breaks_s : array_like, shape (K + 1,)
        Interval ends [s].
    target_m_per_s : array_like, shape (K,)
        Target speed on each interval [m/s].
    acceleration_m_per_s2 : float
        a_max [m/s²].
    piece_s : float
        Largest length of a ramp piece [s].
    periodic : bool
        Treat the target as repeating with the period t_K − t_0 (the cycle repeats), so the ramp
        across the cycle boundary obeys the limit too.

    Notes
    -----
    v(t) = max_s [v*(s) − a |t − s|]. On interval k it is max(v_k, E_{k−1} − a(t − t_k),
    D_{k+1} − a(t_{k+1} − t)), with E the envelope value at the end of an interval (forward
    recursion E_k = max(v_k, E_{k−1} − a Δt_k)) and D the value at its start (backward,
    D_k = max(v_k, D_{k+1} − a Δt_k)). Each linear sub-segment is cut into ⌈len/piece_s⌉ equal
    pieces at the midpoint values; flat sub-segments stay one piece.
    """
    t = np.asarray(t_breaks_s, dtype=float)
    v = np.asarray(target_m_per_s, dtype=float)
    a = float(acceleration_m_per_s2)
    K = v.size
    if periodic:  # three periods; keep the middle one
        T = t[-1] - t[0]
        tt = np.concatenate([t[:-1] - T, t[:-1], t[:-1] + T, [t[-1] + T]])
        vv = np.tile(v, 3)
    else:
        tt, vv = t, v
    n = vv.size
    dt = np.diff(tt)
    e = np.empty(n)
    d = np.empty(n)
    e[0] = vv[0]
    for k in range(1, n):
        e[k] = max(vv[k], e[k - 1] - a * dt[k])
    d[-1] = vv[-1]
    for k in range(n - 2, -1, -1):
        d[k] = max(vv[k], d[k + 1] - a * dt[k])
    rng = range(K, 2 * K) if periodic else range(K)
    pieces: list[ChainSpeedPiece] = []
    for k in rng:
        t0, t1, vk = tt[k], tt[k + 1], vv[k]
        e_prev = e[k - 1] if k > 0 else -np.inf
        d_next = d[k + 1] if k + 1 < n else -np.inf

        def env(x, t0=t0, t1=t1, vk=vk, e_prev=e_prev, d_next=d_next):
            return max(vk, e_prev - a * (x - t0), d_next - a * (t1 - x))

        cand = {t0, t1}
        if e_prev > vk:
            cand.add(t0 + (e_prev - vk) / a)
        if d_next > vk:
            cand.add(t1 - (d_next - vk) / a)
        if np.isfinite(e_prev) and np.isfinite(d_next):
            cand.add(0.5 * (t0 + t1) + (e_prev - d_next) / (2 * a))
        knots = sorted(x for x in cand if t0 <= x <= t1)
        for x0, x1 in zip(knots[:-1], knots[1:]):
            if x1 - x0 <= 1e-12 * max(1.0, abs(x1)):
                continue
            v0, v1 = env(x0), env(x1)
            if abs(v1 - v0) <= 1e-12 * max(abs(v0), 1.0):
                pieces.append(ChainSpeedPiece(float(x0), float(x1), float(env(0.5 * (x0 + x1)))))
                continue
            m = max(1, int(math.ceil((x1 - x0) / piece_s - 1e-9)))
            edges = x0 + (x1 - x0) * np.arange(m + 1) / m
            for y0, y1 in zip(edges[:-1], edges[1:]):
                pieces.append(ChainSpeedPiece(float(y0), float(y1), float(env(0.5 * (y0 + y1)))))
    if periodic:  # the middle period already lies on [t_0, t_K]; make its ends exact
        pieces[0] = ChainSpeedPiece(float(t[0]), pieces[0].t1_s, pieces[0].chain_speed_m_per_s)
        pieces[-1] = ChainSpeedPiece(pieces[-1].t0_s, float(t[-1]), pieces[-1].chain_speed_m_per_s)
    return _merge(pieces)


def _merge(pieces: list[ChainSpeedPiece]) -> list[ChainSpeedPiece]:
    """Join neighbours of equal speed."""
    out: list[ChainSpeedPiece] = []
    for p in pieces:
        if out and abs(out[-1].chain_speed_m_per_s - p.chain_speed_m_per_s) <= 1e-14 * p.chain_speed_m_per_s:
            out[-1] = ChainSpeedPiece(out[-1].t0_s, p.t1_s, out[-1].chain_speed_m_per_s)
        else:
            out.append(p)
    return out


def load_following_schedule(stages: list[Stage], c, settings: LoadFollowing) -> ChainSchedule:
    """The load-following schedule of a cycle.

    Parameters
    ----------
    stages : list of Stage
    c : CutParams
        Cutting geometry (Q̄ = v_q H_w B_h ρ c), face length, drum spacing, zone width and the
        transport closure (``c.closure``).
    settings : LoadFollowing

    Returns
    -------
    ChainSchedule
        With ``target_speed_m_per_s`` the stepwise target before the ramp limit.

    Notes
    -----
    Target v*(t) = max(v_own(t), v_hold(t)): v_own = clip(v_min, v_max, v_need(Q̄ω, v_q, σ)) while the
    shearer loads coal (ω the largest web fraction of the sub-interval), v_min when it loads
    nothing; v_hold = the speed of every earlier loading interval whose coal is still on the
    conveyor, i.e. until t_clear = t_stop + (L − x_last)/(β v_own), with x_last the rear edge of
    the rear loading zone at t_stop and β v_own the slowest coal speed of the closure (ξ v_j for
    constant ratio). The cycle repeats, so the hold windows wrap around it. Then the ramp limit
    (:func:`lipschitz_envelope_pieces`).

    Why hold before dropping: with no inflow the load on the conveyor does not thicken when the
    chain slows (pure transport), so slowing at once would be safe for the trough, but the coal
    left lying is still there when cutting resumes and the new coal lands on top of it; carrying
    it off costs the same coal work at any speed (force × distance), and only the no-load power
    (∝ v_j) gains from running slow, which the drop to v_min takes once the chain is empty. A
    controller that watches the drive torque (or a head belt scale) sees exactly this: the load
    term vanishes when the last coal has left, and then it slows to v_min.
    """
    segs = _segments(stages, c)
    return _schedule_from_needs(segs, _segment_needs([segs], c, [settings])[0], c, settings)


def load_following_schedules(stage_lists: list[list[Stage]], c, settings: list[LoadFollowing]
                             ) -> list[ChainSchedule]:
    """The load-following schedules of n candidates (each its own stages and settings).

    Equal to ``[load_following_schedule(st, c, s) for st, s in zip(stage_lists, settings)]``; the
    bisection for v_need runs once for the loading sub-intervals of all candidates
    (:func:`required_chain_speed_m_per_s` broadcasts), the hold windows and the ramp envelope per
    candidate.
    """
    if len(stage_lists) != len(settings):
        raise ValueError("load_following_schedules: one LoadFollowing per candidate")
    segs = [_segments(st, c) for st in stage_lists]
    needs = _segment_needs(segs, c, settings)
    return [_schedule_from_needs(g, nd, c, s) for g, nd, s in zip(segs, needs, settings)]


def _segment_needs(seg_lists, c, settings: list[LoadFollowing]) -> list[np.ndarray]:
    """v_need per sub-interval of :func:`_segments` [m/s] (v_min where the shearer loads nothing),
    one bisection over all candidates."""
    rows = [(k, i, g[2], g[3], g[4]) for k, segs in enumerate(seg_lists) for i, g in enumerate(segs) if g[2] > 0]
    needs = [np.full(len(segs), s.chain_speed_min_m_per_s) for segs, s in zip(seg_lists, settings)]
    if not rows:
        return needs
    k, i, rate, v_q, sigma = (np.array(a) for a in zip(*rows))
    lo = np.array([settings[j].chain_speed_min_m_per_s for j in k])
    hi = np.array([settings[j].chain_speed_max_m_per_s for j in k])
    q_t = np.array([settings[j].target_load_kg_per_m for j in k])
    v = required_chain_speed_m_per_s(c.closure, rate, v_q, sigma, q_t, v_low=lo, v_high=hi)
    for kk, ii, vv in zip(k, i, v):
        needs[kk][ii] = float(vv)
    return needs


def _schedule_from_needs(segs, need: np.ndarray, c, s: LoadFollowing) -> ChainSchedule:
    """The hold windows, stepwise target and ramp envelope of :func:`load_following_schedule`
    from the sub-intervals and their v_need."""
    L = c.length_m
    beta = c.closure.surcharge_speed_ratio
    t_start, t_end = segs[0][0], segs[-1][1]
    T = t_end - t_start
    windows = []  # (from, to, speed): the coal of a loading interval is still on the conveyor
    for i, (t0, t1, rate, v_q, sigma, x_end) in enumerate(segs):
        if rate <= 0:
            continue
        x_last = max(0.0, min(L, x_end - c.drum_spacing_m / 2 - c.zone_width_m / 2))
        t_clear = t1 + (L - x_last) / (beta * need[i])
        for k in (-1, 0, 1):  # the cycle repeats
            windows.append((t1 + k * T, t_clear + k * T, need[i]))
    cuts = sorted({t_start, t_end, *(g[0] for g in segs),
                   *(w[1] for w in windows if t_start < w[1] < t_end)})
    seg_ends = np.array([g[1] for g in segs])
    c = np.array(cuts)
    keep = np.diff(c) > 1e-9
    lo, hi = c[:-1][keep], c[1:][keep]
    mid = 0.5 * (lo + hi)
    own = need[np.minimum(np.searchsorted(seg_ends, mid), len(segs) - 1)]
    if windows:  # the speed of every earlier loading interval whose coal is still on the conveyor
        w = np.array(windows)
        inside = (w[None, :, 0] <= mid[:, None]) & (mid[:, None] < w[None, :, 1])
        own = np.maximum(own, np.max(np.where(inside, w[None, :, 2], -np.inf), axis=1))
    t_b = list(zip(lo.tolist(), hi.tolist()))
    v_b = own.tolist()
    breaks = [t_b[0][0]] + [b for _, b in t_b]
    pieces = lipschitz_envelope_pieces(breaks, v_b, s.chain_acceleration_m_per_s2, s.ramp_piece_s)
    return ChainSchedule(ScheduleKind.LOAD_FOLLOWING, tuple(pieces),
                         tuple((float(a), float(b), float(v)) for (a, b), v in zip(t_b, v_b)))


# --------------------------------------------------------------------------------------------
# optimised breakpoints
# --------------------------------------------------------------------------------------------
def breakpoint_steps(duration_s, v_start_m_per_s, v_end_m_per_s, fraction, acceleration_m_per_s2: float,
                     ramp_pieces: int = BREAKPOINT_RAMP_PIECES) -> tuple[np.ndarray, np.ndarray]:
    """Chain-speed steps of a stage with one ramp-limited breakpoint, for n candidates.

    Parameters
    ----------
    duration_s : array_like, shape (n,)
        Stage duration T [s].
    v_start_m_per_s, v_end_m_per_s : array_like, shape (n,)
        Chain speed before and after the breakpoint [m/s].
    fraction : array_like, shape (n,)
        f ∈ [0, 1]: the ramp starts at t_b = f T [s].
    acceleration_m_per_s2 : float
        a_max [m/s²].
    ramp_pieces : int
        R: pieces of the ramp.

    Returns
    -------
    (durations [s], speeds [m/s]) : ndarray, shape (n, R + 2) each
        In order: v_start for t_b; R ramp pieces of length d/R at the ramp's midpoint speeds;
        v_end for the rest. Durations sum to T (zero-length pieces where f = 0 or the ramp fills
        the rest of the stage).

    Notes
    -----
    The ramp runs at a_max from t_b: v(t) = v_start + sgn(Δv) a_max (t − t_b), for
    d = min(|Δv|/a_max, T − t_b); where the stage ends first the ramp stops short of v_end (the
    next stage starts at its own speed, a step, as in the per-stage schedule). Piece k of the
    ramp runs at v(t_b + (k + ½) d/R): the ramp's mean speed, so the chain travel is exact.
    """
    T, v0, v1, f = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float)) for a in
                                        (duration_s, v_start_m_per_s, v_end_m_per_s, fraction)))
    if not np.all((f >= 0) & (f <= 1)):
        raise ValueError("breakpoint fraction [-] must lie in [0, 1]")
    a = float(acceleration_m_per_s2)
    if not (a > 0 and math.isfinite(a)):
        raise ValueError(f"chain_acceleration_m_per_s2 must be finite and > 0, got {a}")
    tb = f * T
    dv = v1 - v0
    d = np.minimum(np.abs(dv) / a, T - tb)
    k = (np.arange(ramp_pieces) + 0.5) / ramp_pieces
    ramp_v = v0[:, None] + np.sign(dv)[:, None] * a * d[:, None] * k[None, :]
    durations = np.column_stack([tb, np.repeat((d / ramp_pieces)[:, None], ramp_pieces, axis=1), T - tb - d])
    speeds = np.column_stack([v0, ramp_v, v0 + np.sign(dv) * a * d])
    return durations, speeds


def breakpoint_schedule(stages: list[Stage], breakpoints: dict, acceleration_m_per_s2: float,
                        ramp_pieces: int = BREAKPOINT_RAMP_PIECES) -> ChainSchedule:
    """The breakpoint schedule of one candidate over a cycle.

    Parameters
    ----------
    stages : list of Stage
        With their speeds; a stage without a breakpoint runs at its own chain speed.
    breakpoints : dict of int to (v_start [m/s], v_end [m/s], fraction [-])
        Stage index → its breakpoint (:func:`breakpoint_steps`).
    acceleration_m_per_s2 : float
        a_max [m/s²].

    Returns
    -------
    ChainSchedule
        Kind ``breakpoints``; zero-length pieces dropped.
    """
    t = stage_start_times_s(stages)
    pieces = []
    for k, st in enumerate(stages):
        if t[k + 1] <= t[k]:
            continue
        if k not in breakpoints:
            pieces.append(ChainSpeedPiece(float(t[k]), float(t[k + 1]), st.chain_speed_m_per_s))
            continue
        v0, v1, f = breakpoints[k]
        dur, vel = breakpoint_steps([t[k + 1] - t[k]], [v0], [v1], [f], acceleration_m_per_s2, ramp_pieces)
        edges = t[k] + np.concatenate([[0.0], np.cumsum(dur[0])])
        edges[-1] = t[k + 1]
        for a, b, v in zip(edges[:-1], edges[1:], vel[0]):
            if b > a:
                pieces.append(ChainSpeedPiece(float(a), float(b), float(v)))
    return ChainSchedule(OptimisedScheduleKind.BREAKPOINTS, tuple(pieces))
