"""Closed-form coal load of one constant-speed piece of a cycle, with the load carried in (§3.4, §14).

A cycle is a sequence of pieces, each with constant shearer velocity u = σ v_q (0 when idle),
chain speed v_j (coal speed v_c = ξ v_j) and a web fraction ω(x_s) linear between knots. The
load M(x) at the start of a piece is a set of non-overlapping *bands* (lo, hi, level at lo,
level at hi), levels linear in x (the snake wedge makes them sloped). Without loss the exact
solution within a piece is simplest in the coal frame y = x − v_c τ (τ the time since the
piece began): the carried load stands still, M_c(y), and each drum, moving at u_e − v_c < 0
in that frame, lays down a fixed profile D_d(y) as it sweeps backwards (its deposit epochs,
as in :mod:`scraperflow.coalflow.events`: loading-zone centroid, parked at a face end). At
time τ the load is

    M(y, τ) = M_c(y) + D_up(y) 1[y ≥ y_up(τ)] + D_down(y) 1[y ≥ y_down(τ)],

with y_d(τ) the drums' centroids in the coal frame ("up" = the drum nearer the tail). So the
three fixed piecewise-linear functions G_0 = M_c, G_1 = G_0 + D_up, G_2 = G_1 + D_down, on the
union of all band ends (a sorted sweep, once per piece), with their cumulative integrals of M
and of h(M)² (the lateral-height cap applied exactly on each linear interval), give every window
integral at any time by a few look-ups. Between the times at which a window edge or a drum
crosses a band end, the integrands are polynomials of degree ≤ 3 in τ (degree 1 with constant
levels): composite Simpson on those events is exact, except for the cap crossing inside a sloped
band (smooth, C¹; its error is far below 10⁻⁴ of the energy).

Only the constant-ratio transport without loss is represented here (a nonlinear flight-spill
closure runs on the coarse grid of :mod:`scraperflow.coalflow.grid_cycle`); loss, pulsation, the
plate lateral height and the unstable scheme are refused by name.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scraperflow.coalflow.events import check_supported
from scraperflow.coalflow.history import (
    LoadHistory,
    simpson_nodes_and_weights,
    trapezoid_weights_s,
)
from scraperflow.errors import UnsupportedSettingError
from scraperflow.mechanics import resistance as rz
from scraperflow.mechanics.tension import LoadIntegrals, lateral_height_m
from scraperflow.params import CutParams, LateralHeightMode, MechParams, TransportModel


def check_cycle_supported(cut: CutParams, p: MechParams) -> None:
    """Refuse, by name, what the fast cycle evaluator cannot honour.

    The constant ratio runs in closed form (this module); ``coal.transport_model =
    "flight_spill"`` is let through: a linear closure is the constant ratio ξ = β, a nonlinear one
    runs on the coarse grid of :mod:`scraperflow.coalflow.grid_cycle` (MODEL §3.5 fallback).

    Raises
    ------
    UnsupportedSettingError
        ``coal.loss_coefficient_per_m > 0``, ``resistance.lateral_height_mode = "plate"``,
        ``shearer.pulsation`` and ``numerics.scheme = "paper_ftfs"`` (as
        :func:`scraperflow.coalflow.events.check_supported` refuses them), for either transport model.
    """
    if cut.transport_model is TransportModel.FLIGHT_SPILL:
        # the events' own check refuses a nonlinear closure (it names events_spill); the cycle has its grid
        # fallback, so only pulsation and the scheme are checked there
        from dataclasses import replace

        check_supported(replace(cut, transport_model=TransportModel.CONSTANT_RATIO, flight_spill=None))
    else:
        check_supported(cut)
    if cut.loss_per_m > 0:
        raise UnsupportedSettingError(
            "coal.loss_coefficient_per_m",
            f"[1/m]: the fast cycle evaluator (closed form, and the coarse grid for flight spill) has no loss along "
            f"the conveyor (got {cut.loss_per_m:g}); set it to 0 or use the dynamic cycle (scraperflow cycle)")
    if p.lateral_height_mode is LateralHeightMode.PLATE:
        raise UnsupportedSettingError(
            "resistance.lateral_height_mode",
            "the fast cycle evaluator integrates h(M)² of the bed height; \"plate\" (h = h_plate where "
            "M > 0) needs the loading-zone spread of the support and is not available on this path: use \"bed\" "
            "or the dynamic cycle")


# --------------------------------------------------------------------------------------------
# bands: piecewise-linear load, one row per candidate
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Bands:
    """Non-overlapping load bands sorted by ``lo``, zero outside them; arrays of shape (n, B).

    Attributes
    ----------
    lo, hi : ndarray
        Band ends [m] (lo ≤ hi; padding bands have lo = hi).
    vl, vr : ndarray
        Load at lo and at hi [kg/m], linear in between.
    """

    lo: np.ndarray
    hi: np.ndarray
    vl: np.ndarray
    vr: np.ndarray

    @classmethod
    def empty(cls, n: int) -> Bands:
        z = np.zeros((n, 1))
        return cls(z, z.copy(), z.copy(), z.copy())

    def mass_kg(self) -> np.ndarray:
        """∫M dx of each row [kg]."""
        return np.sum(0.5 * (self.vl + self.vr) * (self.hi - self.lo), axis=1)


def _clip(a, lo, hi):
    """``np.clip`` without its wrapper's overhead (the same values: min(max(a, lo), hi))."""
    return np.minimum(np.maximum(a, lo), hi)


#: Rows at most this wide are searched by counting (one comparison per column), wider ones by a binary search.
_COUNT_MAX_WIDTH = 48


def _rows_searchsorted(a: np.ndarray, v: np.ndarray, side: str = "right") -> np.ndarray:
    """Per-row ``searchsorted`` of v (n, K) (or (G, n, K)) in the sorted rows of a (n, E).

    Narrow rows (the usual few knots) count the entries ≤ v (``side="right"``) or < v
    (``"left"``), exact and faster than a search; wide rows search one flat array by a row offset.
    """
    n, e = a.shape
    if e <= _COUNT_MAX_WIDTH:
        cmp = np.less_equal if side == "right" else np.less
        idx = np.zeros(v.shape, dtype=np.intp)
        for k in range(e):
            idx += cmp(a[:, k:k + 1], v)
        return idx
    lo, hi = float(np.min(a)) - 1.0, float(np.max(a)) + 1.0
    span = hi - lo + 1.0
    off = (np.arange(n) * span)[:, None]
    v = _clip(v, lo, hi)  # ±inf and far values: the same index as the row's ends
    idx = np.searchsorted((a - lo + off).ravel(), (v - lo + off).ravel(), side=side).reshape(v.shape)
    return idx - (np.arange(n) * a.shape[1])[:, None]


def _gather(a: np.ndarray, j: np.ndarray) -> np.ndarray:
    """a[i, j[i, k]] for every row i (a faster ``take_along_axis``)."""
    n, e = a.shape
    return a.ravel().take(j + (np.arange(n) * e)[:, None])


def _rows_interp(xp: np.ndarray, fp: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Per-row linear interpolation, clamped at the ends (xp rows non-decreasing)."""
    n, m = xp.shape
    flat = _clip(_rows_searchsorted(xp, x) - 1, 0, m - 2) + (np.arange(n) * m)[:, None]
    xr, fr = xp.ravel(), fp.ravel()  # one copy each of a reversed view
    x0, x1 = xr.take(flat), xr.take(flat + 1)
    f0, f1 = fr.take(flat), fr.take(flat + 1)
    d = x1 - x0
    w = _clip(np.divide(x - x0, d, out=np.zeros_like(x), where=d > 0), 0.0, 1.0)
    return f0 + w * (f1 - f0)


def _h2_linear(m0, m1, length, area_m2: float, cap_m: float):
    """∫ min(M/(ρ_b b_p), h_cap)² ds over an interval where M goes linearly from m0 to m1 [m³].

    Notes
    -----
    With heights a = M/(ρ_b b_p): ℓ (a0² + a0 a1 + a1²)/3 when both ends are at most h_cap,
    ℓ h_cap² when both are at least h_cap; where the interval crosses the cap, with
    F(a) = ∫_0^a min(t, h_cap)² dt = min(a, h_cap)³/3 + h_cap² max(a − h_cap, 0), the exact
    ℓ (F(a1) − F(a0))/(a1 − a0).
    """
    inv = 1.0 / area_m2
    a0, a1 = np.asarray(m0) * inv, np.asarray(m1) * inv
    c2 = cap_m * cap_m
    top = np.maximum(a0, a1)
    out = np.where(top <= cap_m, (a0 * a0 + a0 * a1 + a1 * a1) * (1.0 / 3.0), c2)
    cross = (np.minimum(a0, a1) < cap_m) & (top > cap_m)
    if np.any(cross):
        b0, b1 = a0[cross], a1[cross]

        def f(a):
            am = np.minimum(a, cap_m)
            return am * am * am / 3.0 + c2 * np.maximum(a - cap_m, 0.0)

        out[cross] = (f(b1) - f(b0)) / (b1 - b0)  # b1 ≠ b0 where the interval crosses the cap
    return length * out


def _on_partition(b: Bands, u: np.ndarray, mid: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Values of bands at the left and right end of every interval of the partition u (n, E)
    (``mid``: the interval midpoints, when already at hand)."""
    if mid is None:
        mid = 0.5 * (u[:, 1:] + u[:, :-1])
    n, nb = b.lo.shape
    i = _rows_searchsorted(b.lo, mid) - 1
    flat = _clip(i, 0, nb - 1) + (np.arange(n) * nb)[:, None]
    lo, hi = b.lo.ravel().take(flat), b.hi.ravel().take(flat)
    vl, vr = b.vl.ravel().take(flat), b.vr.ravel().take(flat)
    inside = (i >= 0) & (mid >= lo) & (mid < hi)
    d = hi - lo
    slope = np.divide(vr - vl, d, out=np.zeros_like(d), where=d > 0)
    left = np.where(inside, vl + slope * (u[:, :-1] - lo), 0.0)
    right = np.where(inside, vl + slope * (u[:, 1:] - lo), 0.0)
    return left, right


class _Profiles:
    """The fixed loads G_0, G_1, G_2 (G_0 alone without new coal) on one partition u, with cumulative ∫M, ∫h² [kg, m³].

    Each field is stacked along the columns (profile k occupies columns k·E … k·E + E − 1), so
    that one search and one gather per field serve every query of every profile.
    """

    def __init__(self, u, pairs, area_m2: float, cap_m: float):
        self.u = u
        self.len = u[:, 1:] - u[:, :-1]
        self.area, self.cap = area_m2, cap_m
        n, e = u.shape
        self.e = e
        k_prof = len(pairs)
        self.left, self.right, self.cm, self.ch = (np.zeros((n, k_prof * e)) for _ in range(4))
        for k, (lf, rt) in enumerate(pairs):
            a = k * e
            self.left[:, a:a + e - 1] = lf
            self.right[:, a:a + e - 1] = rt
            np.cumsum(0.5 * (lf + rt) * self.len, axis=1, out=self.cm[:, a + 1:a + e])
            np.cumsum(_h2_linear(lf, rt, self.len, area_m2, cap_m), axis=1, out=self.ch[:, a + 1:a + e])
        self.stack_row = (np.arange(n) * (k_prof * e))[:, None]
        self.max_load = np.max(np.maximum(pairs[-1][0], pairs[-1][1]), axis=1)
        self.flat = bool(np.all(self.left == self.right))  # constant levels: no interpolation needed
        if not self.flat:
            ln3 = np.tile(np.hstack([self.len, np.zeros((n, 1))]), k_prof)
            self.slope = np.divide(self.right - self.left, ln3, out=np.zeros_like(ln3), where=ln3 > 0)

    def locate(self, y):
        """Interval index j (clipped to the partition) and the offset d ≥ 0 into it, for points y (n, K) or (G, n, K)."""
        if not hasattr(self, "_row"):
            n = self.u.shape[0]
            self._row = (np.arange(n) * self.e)[:, None]
            self._row_len = (np.arange(n) * (self.e - 1))[:, None]
        j = _clip(_rows_searchsorted(self.u, y) - 1, 0, self.e - 2)
        u0 = self.u.ravel().take(j + self._row)
        ln = self.len.ravel().take(j + self._row_len)
        return j, _clip(y - u0, 0.0, ln), ln

    def values(self, k: int, j, d, ln):
        """Load of profile k at the located points [kg/m] (the interval's left and right ends, and the point)."""
        jk = j + k * self.e
        a, b = _gather(self.left, jk), _gather(self.right, jk)
        return a, b, a + np.divide((b - a) * d, ln, out=np.zeros_like(d), where=ln > 0)

    def cumulative(self, k, y):
        """(∫_{−∞}^y M dy, ∫_{−∞}^y h² dy) of profile k (int, or an int array like y) at the points y (n, K)."""
        j, d, _ = self.locate(y)
        return self.cumulative_located(k, j, d)

    def cumulative_flat(self, idx, d, h_groups: int):
        """(∫M, ∫h²) up to located points given by their flat index into the stacked fields
        (interval j of profile k of row i: i·k_prof·E + k·E + j) and offset d, arrays (G, n, K);
        ∫h² of the first ``h_groups`` groups only."""
        a = self.left.ravel().take(idx)
        m0 = self.cm.ravel().take(idx)
        h0 = self.ch.ravel().take(idx[:h_groups])
        if self.flat:
            h = np.minimum(a[:h_groups] * (1.0 / self.area), self.cap)
            return m0 + a * d, h0 + h * h * d[:h_groups]
        v = a + self.slope.ravel().take(idx) * d
        return (m0 + 0.5 * (a + v) * d,
                h0 + _h2_linear(a[:h_groups], v[:h_groups], d[:h_groups], self.area, self.cap))

    def cumulative_located(self, k, j, d, h_columns: int | None = None):
        """:meth:`cumulative` at points already located (j, d of :meth:`locate`); ∫h² of the first
        ``h_columns`` columns only (default all)."""
        jk = (j + np.asarray(k) * self.e + (np.arange(j.shape[0]) * self.left.shape[1])[:, None]).ravel()
        a = self.left.ravel().take(jk).reshape(j.shape)
        m0 = self.cm.ravel().take(jk).reshape(j.shape)
        hc = j.shape[1] if h_columns is None else h_columns
        h0 = self.ch.ravel().take(jk).reshape(j.shape)[:, :hc]
        if self.flat:
            h = np.minimum(a[:, :hc] * (1.0 / self.area), self.cap)
            return m0 + a * d, h0 + h * h * d[:, :hc]
        v = a + self.slope.ravel().take(jk).reshape(j.shape) * d
        return m0 + 0.5 * (a + v) * d, h0 + _h2_linear(a[:, :hc], v[:, :hc], d[:, :hc], self.area, self.cap)


# --------------------------------------------------------------------------------------------
# one piece
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PieceResult:
    """Closed-form solution of one piece for n candidates.

    Attributes
    ----------
    history : LoadHistory or None
        Load integrals at the event nodes (None when only the state was asked for).
    end_state : Bands
        The load at the end of the piece, in x [kg/m].
    cut_kg, delivered_kg : ndarray, shape (n,)
        Coal loaded by the drums and coal that left at the head during the piece [kg].
    peak_load_kg_per_m : ndarray, shape (n,)
        max over x and τ of M(x, τ) during the piece [kg/m].
    """

    history: LoadHistory | None
    end_state: Bands
    cut_kg: np.ndarray
    delivered_kg: np.ndarray
    peak_load_kg_per_m: np.ndarray


def _centroid(cut: CutParams, x_d):
    half = 0.5 * cut.zone_width_m
    return 0.5 * (np.maximum(x_d - half, 0.0) + np.minimum(x_d + half, cut.length_m))


def _drum_knots(cut: CutParams, direction: int, x_start, distance, offset_m: float, web_knots):
    """Epoch breakpoints of one drum: distance travelled s (n, m), centroid c and ω at each [m, m, -]."""
    L, half = cut.length_m, 0.5 * cut.zone_width_m
    x0 = x_start + offset_m  # unclipped drum position at s = 0
    cols = [np.zeros_like(x_start), distance]
    cols += [_clip((x - x0) * direction, 0.0, distance) for x in (0.0, half, L - half, L)]
    cols += [_clip((xk - x_start) * direction, 0.0, distance) for xk, _ in web_knots]
    s = np.sort(np.column_stack(cols), axis=1)
    c = _centroid(cut, _clip(x0[:, None] + direction * s, 0.0, L))
    if web_knots:
        k = sorted(web_knots)
        omega = np.interp(x_start[:, None] + direction * s, [a for a, _ in k], [b for _, b in k])
    else:
        omega = np.zeros_like(s)
    return s, c, omega


def piece_solution(cut: CutParams, p: MechParams, state: Bands, *, direction: int, x_start_m, haulage_speed_m_per_s,
                   coal_speed_m_per_s, duration_s, rate_per_speed_kg_per_m, web_knots=(), t0_s=0.0,
                   dx_m: float = 0.25, with_history: bool = True, simpson: bool | None = None) -> PieceResult:
    """Closed-form load of one piece with constant speeds, starting from ``state``.

    Parameters
    ----------
    cut, p : CutParams, MechParams
    state : Bands
        Load at the start of the piece, rows = candidates [kg/m].
    direction : int
        σ = ±1: drum order and snake bend (the last direction of travel when idle).
    x_start_m, haulage_speed_m_per_s, coal_speed_m_per_s, duration_s : ndarray, shape (n,)
        Shearer position at the start [m], v_q ≥ 0 (0: idle) [m/s], v_c = ξ v_j > σ v_q [m/s],
        duration [s].
    rate_per_speed_kg_per_m : float
        Q̄/v_q = H_w B_h ρ c [kg/m]: the cut per metre of full web.
    web_knots : tuple of (x [m], ω [-])
        ω(x_s) (empty: no new coal).
    t0_s : ndarray or float
        Start time of the piece in the cycle [s] (for the history's time nodes).
    dx_m : float
        Head-cell width [m].
    with_history : bool
        False: only the end state and the masses (the warm-up cycle).
    simpson : bool, optional
        Composite Simpson on the events (exact for sloped levels); default: when any level is sloped.

    Returns
    -------
    PieceResult
    """
    L = cut.length_m
    n = state.lo.shape[0]
    x_start = np.broadcast_to(np.asarray(x_start_m, dtype=float), (n,)).astype(float)
    v_q = np.broadcast_to(np.asarray(haulage_speed_m_per_s, dtype=float), (n,)).astype(float)
    v_c = np.broadcast_to(np.asarray(coal_speed_m_per_s, dtype=float), (n,)).astype(float)
    T = np.broadcast_to(np.asarray(duration_s, dtype=float), (n,)).astype(float)
    moving = bool(np.all(v_q > 0)) and bool(web_knots) and any(w > 0 for _, w in web_knots)
    idle = not bool(np.all(v_q > 0))
    if idle and np.any(v_q > 0):
        raise ValueError("a piece is idle (v_q = 0) for all candidates or for none")
    area, cap = p.bulk_density_kg_per_m3 * p.pan_inner_width_m, p.pan_height_m
    vc2 = v_c[:, None]

    # drums: y of the centroid at the epoch breakpoints; deposit bands D_d in the coal frame
    quiet = not moving  # no new coal: one profile, the carried load (the drums lay nothing down)
    drums = []  # (tau_k, y_k, deposit Bands)
    cut_kg = np.zeros(n)
    half = cut.drum_spacing_m / 2.0
    for s_d, share in () if quiet else ((+1, cut.front_share), (-1, 1.0 - cut.front_share)):
        dist = v_q * T
        s, c, om = _drum_knots(cut, direction, x_start, dist, direction * s_d * half,
                               web_knots if moving else ())
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.where(v_q[:, None] > 0, s / np.where(v_q[:, None] > 0, v_q[:, None], 1.0), 0.0)
        if idle:
            tau = np.column_stack([np.zeros(n), T])
            c = np.repeat(c[:, :1], 2, axis=1)
            s = np.zeros_like(tau)
            om = np.zeros_like(tau)
        y = c - vc2 * tau
        ds = np.diff(s, axis=1)
        u_e = np.divide(np.diff(c, axis=1) * v_q[:, None], ds, out=np.zeros_like(ds), where=ds > 0)
        q = share * rate_per_speed_kg_per_m * v_q[:, None] / (vc2 - u_e)  # level per unit ω [kg/m]
        cut_kg += share * rate_per_speed_kg_per_m * np.sum(0.5 * (om[:, 1:] + om[:, :-1]) * ds, axis=1)
        # epoch k occupies y in [y_{k+1}, y_k] (y decreases with s): reverse to sort by lo
        dep = Bands(lo=y[:, :0:-1], hi=y[:, -2::-1], vl=(q * om[:, 1:])[:, ::-1], vr=(q * om[:, :-1])[:, ::-1])
        drums.append((tau, y, dep))
    if quiet:
        u = _distinct_knots(np.hstack([state.lo, state.hi]))
        g0 = _on_partition(state, u)
        prof = _Profiles(u, (g0,), area, cap)
    else:
        up, down = (drums[0], drums[1]) if direction == -1 else (drums[1], drums[0])  # up = nearer the tail
        u = _distinct_knots(np.hstack([state.lo, state.hi, up[2].lo, up[2].hi, down[2].lo, down[2].hi]))
        mid = 0.5 * (u[:, 1:] + u[:, :-1])
        g0 = _on_partition(state, u, mid)
        d_up, d_down = _on_partition(up[2], u, mid), _on_partition(down[2], u, mid)
        g1 = (g0[0] + d_up[0], g0[1] + d_up[1])
        g2 = (g1[0] + d_down[0], g1[1] + d_down[1])
        prof = _Profiles(u, (g0, g1, g2), area, cap)
    peak = np.maximum(prof.max_load, 0.0)

    def regions(tau_nodes):
        if quiet:
            inf = np.full_like(tau_nodes, np.inf)
            return inf, inf
        return _rows_interp(up[0], up[1], tau_nodes), _rows_interp(down[0], down[1], tau_nodes)

    def loads_at(y_full, y_bend, y_head, r_up, r_down):
        """∫M, ∫h² up to y_full and up to y_bend, and ∫M over [y_head, y_full].

        The composite load is G_0 below r_up, G_1 on [r_up, r_down), G_2 above, so its integral
        up to y is base_k + C_k(y) for the region k of y, with base_0 = 0,
        base_1 = C_0(r_up) − C_1(r_up), base_2 = base_1 + C_1(r_down) − C_2(r_down).
        """
        kk = y_full.shape[1]
        ys = (y_full, y_bend, y_head)
        if quiet:
            m, h = prof.cumulative(0, np.hstack(ys))
            m_all, m_bel, m_hd = (m[:, i * kk:(i + 1) * kk] for i in range(3))
            return m_all, h[:, :kk], m_bel, h[:, kk:2 * kk], m_all - m_hd
        # locate the five point sets at once, group-major (5, n, K); r_up and r_down are each read on two
        # profiles, the three query sets on the profile of their region
        pts = np.stack([r_up, r_down, *ys])
        j5, d5, _ = prof.locate(pts)
        jj = j5 + prof.stack_row  # flat index into the stacked fields, profile 0
        e = prof.e
        ge_up, ge_down = pts[2:] >= r_up, pts[2:] >= r_down  # r_down ≥ r_up: above r_down is above r_up
        idx = np.empty((7,) + j5.shape[1:], dtype=np.intp)
        idx[0], idx[1] = jj[0], jj[0] + e
        idx[2], idx[3] = jj[1] + e, jj[1] + 2 * e
        np.add(np.add(ge_up, ge_down, dtype=np.intp) * e, jj[2:], out=idx[4:])
        m, h = prof.cumulative_flat(idx, d5[[0, 0, 1, 1, 2, 3, 4]], h_groups=6)  # no ∫h² at the head edge
        bm1 = m[0] - m[1]
        bm2 = bm1 + m[2] - m[3]
        bh1 = h[0] - h[1]
        bh2 = bh1 + h[2] - h[3]

        def base(b1, b2, g):
            return np.where(ge_down[g], b2, np.where(ge_up[g], b1, 0.0))

        m_all = base(bm1, bm2, 0) + m[4]
        h_all = base(bh1, bh2, 0) + h[4]
        m_bel = base(bm1, bm2, 1) + m[5]
        h_bel = base(bh1, bh2, 1) + h[5]
        m_head = m_all - (base(bm1, bm2, 2) + m[6])
        return m_all, h_all, m_bel, h_bel, m_head

    # end state: the final profile in y, split at the drums' last positions, shifted to x
    if quiet:  # the carried load only: its intervals as they are
        uu, vals = u, [g0[0], g0[1]]
    else:
        r_up_T, r_down_T = (_clip(r, np.min(u) - 1.0, np.max(u) + 1.0) for r in regions(T[:, None]))
        uu = np.sort(np.hstack([u, r_up_T, r_down_T]), axis=1)
        mid = 0.5 * (uu[:, 1:] + uu[:, :-1])
        j, _, ln_u = prof.locate(mid)
        u0 = _gather(u, j)
        inside = (mid >= u0) & (mid <= u0 + ln_u)
        # the profile of each interval: G_2 above the down drum, else G_1 above the up drum, else G_0
        k_reg = np.where(mid >= r_down_T, 2, np.where(mid >= r_up_T, 1, 0))
        vals = [np.where(inside, prof.values(k_reg, j, _clip(end - u0, 0.0, ln_u), ln_u)[2], 0.0)
                for end in (uu[:, :-1], uu[:, 1:])]
    shift = (v_c * T)[:, None]
    lo_x, hi_x = uu[:, :-1] + shift, uu[:, 1:] + shift
    beyond_len = np.maximum(hi_x, L) - np.maximum(lo_x, L)
    ln = hi_x - lo_x
    slope = np.divide(vals[1] - vals[0], ln, out=np.zeros_like(ln), where=ln > 0)
    v_at_L = vals[0] + slope * (_clip(L, lo_x, hi_x) - lo_x)
    # mass beyond x = L: the coal delivered during the piece
    v_from = np.where(lo_x >= L, vals[0], v_at_L)
    delivered = np.sum(0.5 * (v_from + vals[1]) * beyond_len * (hi_x > L), axis=1)
    new_hi = np.minimum(hi_x, L)
    new_vr = np.where(hi_x > L, v_at_L, vals[1])
    keep = (new_hi > lo_x) & ((vals[0] != 0) | (new_vr != 0))
    end_state = _compact(lo_x, new_hi, vals[0], new_vr, keep, L)

    if not with_history:
        return PieceResult(None, end_state, cut_kg, delivered, peak)

    # event nodes: epoch changes, and every band end crossed by the head, the head cell's edge, the bend edge
    # or a drum
    sig_vq = direction * v_q
    xb0_start = x_start if direction == -1 else x_start - p.snake_length_m
    with np.errstate(divide="ignore", invalid="ignore"):
        ev = [np.zeros((n, 1)), T[:, None]] + ([] if quiet else [up[0], down[0]]) + [
              (L - u) / vc2, (L - dx_m - u) / vc2, (xb0_start[:, None] - u) / (vc2 - sig_vq[:, None])]
        if not idle:
            # both ends of the bend section clip at a face end
            ev += [np.where(sig_vq[:, None] != 0, (x - x_start[:, None] - off) / sig_vq[:, None], 0.0)
                   for x in (0.0, L) for off in ((0.0, p.snake_length_m) if direction == -1 else (-p.snake_length_m, 0.0))]
            carried = np.hstack([state.lo, state.hi])
            below = () if quiet else (carried, np.hstack([carried, up[2].lo, up[2].hi]))
            for (tau_k, y_k, _), knots in zip(() if quiet else (up, down), below):
                # the drum front crossing an end of the bands it sits between (the carried load for the
                # up drum, and the up drum's coal too for the down drum): invert the monotone y_d(τ)
                ev.append(_rows_interp(y_k[:, ::-1], tau_k[:, ::-1], knots))
                # the drum crossing the bend edge, epoch by epoch (in x: c_d(τ) = x_b0(τ))
                c_k = y_k + vc2 * tau_k
                dtk = np.diff(tau_k, axis=1)
                ue = np.divide(np.diff(c_k, axis=1), dtk, out=np.zeros_like(dtk), where=dtk > 0)
                den = sig_vq[:, None] - ue
                tc = np.divide(c_k[:, :-1] - ue * tau_k[:, :-1] - xb0_start[:, None], den, out=np.zeros_like(den),
                               where=den != 0)
                ev.append(np.where((tc >= tau_k[:, :-1]) & (tc <= tau_k[:, 1:]), tc, 0.0))
    ev = np.hstack(ev)
    ev[~np.isfinite(ev)] = 0.0
    tau_nodes = _compact_times(ev, T)
    if simpson is None:
        slopes = [np.any(state.vl != state.vr)] + [np.any(d[2].vl != d[2].vr) for d in drums]
        simpson = bool(any(slopes))
    if simpson:
        tau_nodes, w = simpson_nodes_and_weights(tau_nodes)
    else:
        w = trapezoid_weights_s(tau_nodes)
    r_up, r_down = regions(tau_nodes) if not quiet else (None, None)
    x_s = _clip(x_start[:, None] + sig_vq[:, None] * tau_nodes, 0.0, L)
    b_lo, b_hi = rz.bend_section_m(x_s, direction=direction, snake_length_m=p.snake_length_m, length_m=L)
    frame = vc2 * tau_nodes
    if quiet:
        r_up = r_down = np.full_like(tau_nodes, np.max(u) + 1.0)
    m_all, h_all, m_below, h_below, m_head = loads_at(L - frame, b_lo - frame, L - dx_m - frame, r_up,
                                                      np.maximum(r_up, r_down))
    head = m_head / dx_m
    loads = LoadIntegrals(m_all, h_all, m_below, h_below, head, lateral_height_m(p, head))
    t0 = np.broadcast_to(np.asarray(t0_s, dtype=float), (n,))[:, None]
    hist = LoadHistory(direction=direction, t_s=t0 + tau_nodes, weights_s=w, shearer_position_m=x_s, bend_lo_m=b_lo,
                       bend_hi_m=b_hi, loads=loads, end_time_s=t0[:, 0] + T)
    return PieceResult(hist, end_state, cut_kg, delivered, peak)


def _distinct_knots(x: np.ndarray) -> np.ndarray:
    """Sorted distinct values per row (to 10⁻¹² relative), padded with the row maximum to a common width."""
    x = np.sort(x, axis=1)
    dup = np.zeros_like(x, dtype=bool)
    dup[:, 1:] = np.diff(x, axis=1) <= 1e-12 * (1.0 + np.abs(x[:, 1:]))
    width = max(int(np.max(np.sum(~dup, axis=1))), 2)
    # the duplicates set to the row maximum sort behind the distinct values, which keep their order
    return np.sort(np.where(dup, x[:, -1:], x), axis=1)[:, :width]


def _compact_times(t: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Sorted distinct nodes in [0, T] per row, padded with T to a common width."""
    t = np.sort(_clip(t, 0.0, T[:, None]), axis=1)
    dup = np.zeros_like(t, dtype=bool)
    dup[:, 1:] = np.diff(t, axis=1) <= 1e-12 * np.maximum(T[:, None], 1.0)
    width = max(int(np.max(np.sum(~dup, axis=1))), 2)
    # the duplicates set to T (≥ every node) sort behind the distinct nodes, which keep their order
    return np.sort(np.where(dup, T[:, None], t), axis=1)[:, :width]


def _compact(lo, hi, vl, vr, keep, length_m: float) -> Bands:
    """Kept bands moved to the front of each row, merged where a band continues its neighbour's line."""
    n = lo.shape[0]
    # merge: a kept band that starts where the previous kept one ends, on the same line
    order = np.argsort(~keep, axis=1, kind="stable")
    lo, hi, vl, vr, keep = (_gather(a, order) for a in (lo, hi, vl, vr, keep))
    width = max(int(np.max(np.sum(keep, axis=1))), 1)
    lo, hi, vl, vr, keep = (a[:, :width] for a in (lo, hi, vl, vr, keep))
    ln = hi - lo
    slope = np.divide(vr - vl, ln, out=np.zeros_like(ln), where=ln > 0)
    scale = np.maximum(np.abs(vl) + np.abs(vr), 1.0)
    cont = np.zeros_like(keep)
    cont[:, 1:] = (keep[:, 1:] & keep[:, :-1] & (np.abs(lo[:, 1:] - hi[:, :-1]) <= 1e-9)
                   & (np.abs(vl[:, 1:] - vr[:, :-1]) <= 1e-12 * scale[:, 1:])
                   & (np.abs(slope[:, 1:] - slope[:, :-1]) * np.maximum(ln[:, 1:] + ln[:, :-1], 1.0)
                      <= 1e-12 * scale[:, 1:]))
    if np.any(cont):
        start = keep & ~cont
        gid = np.cumsum(start, axis=1) - 1  # group of every band within its row
        groups = max(int(np.max(np.sum(start, axis=1))), 1)
        out_lo = np.full((n, groups), length_m)
        out_hi = np.full((n, groups), length_m)
        out_vl = np.zeros((n, groups))
        out_vr = np.zeros((n, groups))
        first = np.nonzero(start)
        out_lo[first[0], gid[first]] = lo[first]
        out_vl[first[0], gid[first]] = vl[first]
        last = keep.copy()  # the last band of each group sets hi and vr
        last[:, :-1] &= ~cont[:, 1:]
        last = np.nonzero(last)
        out_hi[last[0], gid[last]] = hi[last]
        out_vr[last[0], gid[last]] = vr[last]
        return Bands(out_lo, out_hi, out_vl, out_vr)
    return Bands(np.where(keep, lo, length_m), np.where(keep, hi, length_m), np.where(keep, vl, 0.0),
                 np.where(keep, vr, 0.0))
