"""Compiled event loop of the front-tracking load provider (MODEL §3.6); see :mod:`front_tracking`.

One call solves one piece (constant chain and haulage speed) for one candidate. The load is
piecewise constant in x between *walls*:

* fronts (kind 0): a jump of M moving at its Rankine–Hugoniot speed v_j (φ(M_r) − φ(M_l))/(M_r − M_l);
* sources (kind 1): a drum, or one of n_s equal sub-sources over its loading zone, moving on a
  piecewise-linear path; across it v_j φ(M_+) − u M_+ = v_j φ(M_−) − u M_− + Q (mass over a
  moving point), so the state right of a source follows from the state left of it;
* the snake-bend marker (kind 2): the point x_b0, no jump, fronts pass through it; it splits
  the partial integrals ∫_0^{x_b0}.

φ is piecewise linear on breakpoints ``bm`` with values ``bp`` and the slope ``sl`` beyond the
last one (concave: slopes decrease). Events: two walls meet, a front reaches the head, a path
or rate knot of the sources and the marker, the piece end. Between events every integral the
assembly needs is linear in time, so the nodes (one per event, two at a head jump) carry it
exactly. Pure numerics; no I/O.
"""

from __future__ import annotations

import numpy as np
from numba import njit

FRONT, SOURCE, MARKER = 0, 1, 2

#: status codes
OK, FULL_WALLS, FULL_NODES, NO_ROOT = 0, 1, 2, 3

_EPS_X = 1e-9  # [m] positions closer than this are one point (a source re-inserted on its own jump)


@njit(cache=True, inline="always")
def _phi(m, bm, bp, sl):
    k = bm.size - 1
    if m >= bm[k]:
        return bp[k] + sl * (m - bm[k])
    # bm[0] = 0 ≤ m < bm[k]
    j = np.searchsorted(bm, m, side="right") - 1
    return bp[j] + (bp[j + 1] - bp[j]) * (m - bm[j]) / (bm[j + 1] - bm[j])


@njit(cache=True)
def _source_out(m_minus, u_rel, r_rel, bm, bp, sl):
    """M_+ with φ(M_+) − u M_+ = φ(M_−) − u M_− + r (ψ = φ − u M increasing); −1 when no root."""
    target = _phi(m_minus, bm, bp, sl) - u_rel * m_minus + r_rel
    k = bm.size - 1
    for j in range(k):
        psi_hi = bp[j + 1] - u_rel * bm[j + 1]
        if target <= psi_hi:
            slope = (bp[j + 1] - bp[j]) / (bm[j + 1] - bm[j]) - u_rel
            if slope <= 0.0:
                return -1.0
            return bm[j] + (target - (bp[j] - u_rel * bm[j])) / slope
    slope = sl - u_rel
    if slope <= 0.0:
        return -1.0
    return bm[k] + (target - (bp[k] - u_rel * bm[k])) / slope


@njit(cache=True)
def _insert(pos, kind, sid, val, n, i, x, k, s, state_right):
    """Insert a wall at index i (between states val[i] and, new, ``state_right``); returns n + 1."""
    for j in range(n, i, -1):
        pos[j] = pos[j - 1]
        kind[j] = kind[j - 1]
        sid[j] = sid[j - 1]
    for j in range(n + 1, i + 1, -1):
        val[j] = val[j - 1]
    pos[i] = x
    kind[i] = k
    sid[i] = s
    val[i + 1] = state_right
    return n + 1


@njit(cache=True)
def _remove(pos, kind, sid, val, n, i, keep_left):
    """Remove wall i and one of its two regions (the left one unless ``keep_left``); returns n − 1."""
    for j in range(i, n - 1):
        pos[j] = pos[j + 1]
        kind[j] = kind[j + 1]
        sid[j] = sid[j + 1]
    r = i + 1 if keep_left else i  # region index removed
    for j in range(r, n):
        val[j] = val[j + 1]
    return n - 1


@njit(cache=True)
def _riemann(pos, kind, sid, val, n, i, x, left, right, bm, cap):
    """Insert the Riemann solution of (left, right) at x as walls from index i on.

    The region val[i] (left of the insertion point) must hold ``left``; the region after the
    inserted walls gets ``right``. Concave φ: left < right is one shock; left > right a fan of
    contacts through every breakpoint strictly between. Returns (n, status, largest new state).
    """
    if abs(left - right) <= 1e-13 * (abs(left) + abs(right)):
        return n, OK, left  # a round-off jump of the source relation: no front
    if left < right:
        if n + 1 > cap:
            return n, FULL_WALLS, right
        n = _insert(pos, kind, sid, val, n, i, x, FRONT, -1, right)
        return n, OK, right
    # fan: states left > b_hi > … > b_lo > right
    j = i
    for q in range(bm.size - 1, -1, -1):
        b = bm[q]
        if right < b < left:
            if n + 1 > cap:
                return n, FULL_WALLS, left
            n = _insert(pos, kind, sid, val, n, j, x, FRONT, -1, b)
            j += 1
    if n + 1 > cap:
        return n, FULL_WALLS, left
    n = _insert(pos, kind, sid, val, n, j, x, FRONT, -1, right)
    return n, OK, left


@njit(cache=True)
def _emit(pos, kind, sid, val, n, i, old_plus, u_rel, r_rel, r_hi_rel, bm, bp, sl, cap):
    """Source i emits: M_+ from the state left of it, and the Riemann problem (M_+, old M_+) right of it.

    Returns (n, status, the state emitted at the step's largest rate ``r_hi_rel``: the peak of a ramp).
    """
    m_new = _source_out(val[i], u_rel, r_rel, bm, bp, sl)
    if m_new < 0.0:
        return n, NO_ROOT, 0.0
    n, st, pk = _riemann(pos, kind, sid, val, n, i + 1, pos[i], m_new, old_plus, bm, cap)
    if st != OK:
        return n, st, 0.0
    val[i + 1] = m_new
    return n, OK, _source_out(val[i], u_rel, r_hi_rel, bm, bp, sl)


@njit(cache=True)
def _write_node(nn, t, acc, head, node_t, node_m, node_h, node_mb, node_hb, node_head):
    """Node nn: time, the four integrals of ``acc`` and the head load; returns nn + 1."""
    node_t[nn] = t
    node_m[nn] = acc[0]
    node_h[nn] = acc[1]
    node_mb[nn] = acc[2]
    node_hb[nn] = acc[3]
    node_head[nn] = head
    return nn + 1


@njit(cache=True)
def _peak_outside(pos, val, n, L, zlo, zhi, nz, peak):
    """The largest state of a region of positive width not inside a loading zone [kg/m] (g_cap, §6.4).

    Regions are [pos[r−1], pos[r]] (0 and L at the ends); ``zlo``/``zhi`` (nz) are the zones of the
    cutting drums at this instant. The zones and walls move linearly between events, so a region
    that leaves the zones within a span does so at one of its ends: checking every node and every
    event time (before the event) sees each one."""
    left = 0.0
    for r in range(n + 1):
        right = pos[r] if r < n else L
        if val[r] > peak and right - left > _EPS_X:
            inside = False
            for z in range(nz):
                if zlo[z] - _EPS_X <= left and right <= zhi[z] + _EPS_X:
                    inside = True
                    break
            if not inside:
                peak = val[r]
        left = right
    return peak


@njit(cache=True)
def _integrals(pos, kind, val, spd, n, L, area_m2, cap_m, ext_m, out):
    """∫M dx, ∫h² dx, ∫_0^{x_b0} M dx, ∫_0^{x_b0} h² dx [kg, m³] of the piecewise-constant load into
    out[0:4], and their time derivatives (the regions' widths change at their walls' speeds) into out[4:8].

    h = min(M/(ρ_b b_p), h_cap) (mode "bed"); ``area_m2`` = 0 is the paper's "plate" mode, h = h_cap·1[M > 0].
    In "plate" mode only the support of the load counts, and the drums load over a zone: every loaded
    interval [a, b] extends ``ext_m`` (w/(2 n_s), the zone beyond its outermost sub-source) on both sides,
    clipped at 0 and L, as the coal of a zone source does (for the constant ratio the zone's solution is
    the point source's convolved with the zone: its support is the point source's widened by w/2)."""
    for q in range(8):
        out[q] = 0.0
    left = 0.0
    v_left = 0.0
    below = True
    for r in range(n + 1):
        right = pos[r] if r < n else L
        v_right = spd[r] if r < n else 0.0
        w = right - left
        dw = v_right - v_left
        mm = val[r]
        if area_m2 > 0.0:
            hh = min(mm / area_m2, cap_m)
        else:
            hh = cap_m if mm > 0.0 else 0.0
        h2 = hh * hh
        out[0] += w * mm
        out[1] += w * h2
        out[4] += dw * mm
        out[5] += dw * h2
        if below:
            out[2] += w * mm
            out[3] += w * h2
            out[6] += dw * mm
            out[7] += dw * h2
        if r < n and kind[r] == MARKER:
            below = False
        left = right
        v_left = v_right
    if area_m2 > 0.0 or ext_m <= 0.0:
        return
    # plate: widen every maximal loaded interval [a, b] by the zone beyond the outermost sub-source
    c2 = cap_m * cap_m
    xb = L
    for r in range(n):
        if kind[r] == MARKER:
            xb = pos[r]
            break
    r = 0
    while r <= n:
        if val[r] > 0.0:
            a = pos[r - 1] if r > 0 else 0.0
            va = spd[r - 1] if r > 0 else 0.0
            q = r
            while q + 1 <= n and val[q + 1] > 0.0:
                q += 1
            b = pos[q] if q < n else L
            vb = spd[q] if q < n else 0.0
            lo = min(ext_m, a)
            hi = min(ext_m, L - b)
            dlo = va if a < ext_m else 0.0
            dhi = -vb if L - b < ext_m else 0.0
            out[1] += c2 * (lo + hi)
            out[5] += c2 * (dlo + dhi)
            # the parts below the bend start x_b0 (rates: as the total where a part lies below it, else none)
            lo_b = max(0.0, min(a, xb) - (a - lo))
            hi_b = max(0.0, min(b + hi, xb) - b)
            out[3] += c2 * (lo_b + hi_b)
            out[7] += c2 * ((dlo if a <= xb else 0.0) + (dhi if b + hi <= xb else 0.0))
            r = q + 1
        else:
            r += 1


@njit(cache=True)
def piece(bm, bp, sl,
          length_m, half_spacing_m, zone_width_m, shares, n_sub, direction, bend_offset_m, area_m2, cap_m,
          per_m, web_x, web_w, d_omega_max, max_node_dx_m,
          x_start, v_q, v_j, duration, moving,
          in_pos, in_val, n_in,
          out_pos, out_val, node_t, node_m, node_h, node_mb, node_hb, node_head,
          wall_cap):
    """Front tracking of one piece for one candidate; see the module docstring.

    Returns (walls out, nodes, cut [kg], delivered [kg], peak [kg/m], status); the peak is the largest
    load outside the loading zones of the cutting drums (the one g_cap load, docs/model.md §6.4). Nodes are
    relative to the piece start, at every event and at least every ``max_node_dx_m`` of shearer
    travel (the integrals are linear between events, but the resistance depends on the shearer and
    bend positions as well). ``shares`` are the drums' shares of the cut (front, rear; one
    drum: length 1); ``bend_offset_m`` puts x_b0 = clip(x_s + offset, 0, L).
    """
    L = length_m
    sig = direction
    node_cap = node_t.size
    pos = np.empty(wall_cap)
    kind = np.empty(wall_cap, np.int64)
    sid = np.empty(wall_cap, np.int64)
    val = np.empty(wall_cap + 1)
    spd = np.empty(wall_cap)
    n = 0
    val[0] = 0.0
    peak = 0.0
    for q in range(n_in):
        pos[n] = in_pos[q]
        kind[n] = FRONT
        sid[n] = -1
        n += 1
    for q in range(n_in + 1):
        val[q] = in_val[q]

    # ---- knots of the shearer path: drums at 0, w/2, L − w/2, L; x_s at 0, L; marker kinks; web knots
    n_dr = shares.size
    n_src = n_dr * n_sub if moving else 0
    u = sig * v_q
    kn = np.empty(64 + 8 * n_dr + 4 * web_x.size + int(2.0 / d_omega_max + 2) * web_x.size)
    nk = 0
    kn[nk] = 0.0
    nk += 1
    kn[nk] = duration
    nk += 1
    if v_q > 0.0:
        pts = np.empty(6 + 4 * n_dr)
        npt = 0
        for xx in (0.0, L, -bend_offset_m, L - bend_offset_m):
            pts[npt] = xx
            npt += 1
        for d in range(n_dr):
            off = (sig * half_spacing_m if d == 0 else -sig * half_spacing_m) if n_dr == 2 else 0.0
            for xx in (0.0, 0.5 * zone_width_m, L - 0.5 * zone_width_m, L):
                pts[npt] = xx - off
                npt += 1
        for q in range(npt):
            tau = (pts[q] - x_start) / u
            if 0.0 < tau < duration:
                kn[nk] = tau
                nk += 1
        if moving:
            for q in range(web_x.size):
                tau = (web_x[q] - x_start) / u
                if 0.0 < tau < duration:
                    kn[nk] = tau
                    nk += 1
                if q + 1 < web_x.size:
                    dw = abs(web_w[q + 1] - web_w[q])
                    ns = int(np.ceil(dw / d_omega_max - 1e-12))
                    for r in range(1, ns):
                        xx = web_x[q] + (web_x[q + 1] - web_x[q]) * r / ns
                        tau = (xx - x_start) / u
                        if 0.0 < tau < duration:
                            kn[nk] = tau
                            nk += 1
    knots = np.sort(kn[:nk])
    # distinct
    nkd = 1
    for q in range(1, nk):
        if knots[q] > knots[nkd - 1] + 1e-12:
            knots[nkd] = knots[q]
            nkd += 1
    knots = knots[:nkd]  # knots[0] = 0, knots[-1] = duration

    def _xs(tau):
        x = x_start + u * tau
        return min(max(x, 0.0), L)

    # sources: index s = d * n_sub + k; position and speed, rate per source on the current interval
    s_pos = np.zeros(max(n_src, 1))
    s_spd = np.zeros(max(n_src, 1))
    s_rate = np.zeros(max(n_src, 1))
    s_rate_hi = np.zeros(max(n_src, 1))  # the largest exact rate on the step (the peak of a web ramp)
    half_w = 0.5 * zone_width_m

    def _zone(d, tau):
        """Drum d's loading zone [x_d − w/2, x_d + w/2] ∩ [0, L], x_d clipped (parked) at the face ends [m]."""
        off = (sig * half_spacing_m if d == 0 else -sig * half_spacing_m) if n_dr == 2 else 0.0
        xd = min(max(x_start + off + u * tau, 0.0), L)
        return max(xd - half_w, 0.0), min(xd + half_w, L)

    def _src_x(s, tau):
        d = s // n_sub
        lo, hi = _zone(d, tau)
        return lo + (hi - lo) * (s - d * n_sub + 0.5) / n_sub

    zlo = np.zeros(max(n_dr, 1))
    zhi = np.zeros(max(n_dr, 1))

    def _zones(tau):
        """The loading zones of the drums cutting on the current step into zlo/zhi; their count."""
        nz = 0
        for d in range(n_dr if n_src > 0 else 0):
            if s_rate[d * n_sub] > 0.0:
                zlo[nz], zhi[nz] = _zone(d, tau)
                nz += 1
        return nz

    def _emits_out(s, tau):
        """Whether source s's emitted state leaves the zones (the downstream sub-source of a cutting drum
        whose zone ends before the head): the peak of a web ramp counts for g_cap only then."""
        if s % n_sub != n_sub - 1 or s_rate[s] <= 0.0:
            return False
        return _zone(s // n_sub, tau)[1] < L - _EPS_X

    def _omega(x):
        if web_x.size == 0:
            return 0.0
        return np.interp(x, web_x, web_w)

    def _bend(tau):
        return min(max(_xs(tau) + bend_offset_m, 0.0), L)

    # the marker
    mk_x = _bend(0.0)
    j = 0
    while j < n and pos[j] < mk_x:
        j += 1
    n = _insert(pos, kind, sid, val, n, j, mk_x, MARKER, -1, val[j])
    # the sources, each on its own jump of the previous piece when there is one
    for s in range(n_src):
        x = _src_x(s, 0.0)
        j = 0
        while j < n and pos[j] < x - _EPS_X:
            j += 1
        if n + 2 > wall_cap:
            return 0, 0, 0.0, 0.0, peak, FULL_WALLS
        if j < n and kind[j] == FRONT and abs(pos[j] - x) <= _EPS_X:
            kind[j] = SOURCE  # the old jump becomes the source: left M_−, right the old M_+
            sid[j] = s
            pos[j] = x
        else:
            n = _insert(pos, kind, sid, val, n, j, x, SOURCE, s, val[j])

    # fronts of the initial load that are not entropy fronts of φ_K (a drop across breakpoints) become fans
    i = 0
    while i < n:
        if kind[i] == FRONT and val[i] > val[i + 1]:
            nb = 0
            for q in range(bm.size):
                if val[i + 1] < bm[q] < val[i]:
                    nb += 1
            if nb > 0:
                left_s, right_s, x = val[i], val[i + 1], pos[i]
                n = _remove(pos, kind, sid, val, n, i, True)
                n, st, pk = _riemann(pos, kind, sid, val, n, i, x, left_s, right_s, bm, wall_cap)
                if st != OK:
                    return 0, 0, 0.0, 0.0, peak, st
                i += nb
        i += 1
    mk_spd = 0.0
    cut = 0.0
    delivered = 0.0
    nn = 0
    t = 0.0
    kq = 0  # next knot to process
    status = OK
    acc = np.zeros(8)  # the integrals and their rates
    node_only = False
    exited = False  # the last event was a front leaving at the head (and no knot since)
    dt_node = 0.0
    next_abs = 0.0
    next_ev = 0
    next_which = -1

    while True:
        # ---- knot: new source speeds and rates, source updates left to right
        if kq < knots.size and knots[kq] <= t + 1e-12:
            node_only = False
            tau_a = knots[kq]
            tau_b = knots[kq + 1] if kq + 1 < knots.size else tau_a
            dtk = tau_b - tau_a
            if kq + 1 < knots.size and dtk > 0.0:
                om = _omega(_xs(0.5 * (tau_a + tau_b))) if moving else 0.0
                om_hi = max(_omega(_xs(tau_a)), _omega(_xs(tau_b))) if moving else 0.0
                for s in range(n_src):
                    d = s // n_sub
                    s_rate[s] = per_m * v_q * shares[d] * om / n_sub  # Q_d = w_d (Q̄/v_q) v_q ω / n_s [kg/s]
                    s_rate_hi[s] = per_m * v_q * shares[d] * om_hi / n_sub
                    xa = _src_x(s, tau_a)
                    xb = _src_x(s, tau_b)
                    s_spd[s] = (xb - xa) / dtk
                mka = _bend(tau_a)
                mkb = _bend(tau_b)
                mk_spd = (mkb - mka) / dtk
            else:
                for s in range(n_src):
                    s_rate[s] = 0.0
                    s_rate_hi[s] = 0.0
                    s_spd[s] = 0.0
                mk_spd = 0.0
                mka = _bend(tau_a)
            i = 0
            while i < n:
                if kind[i] == MARKER:
                    pos[i] = mka
                elif kind[i] == SOURCE:
                    pos[i] = _src_x(sid[i], tau_a)
                i += 1
            # source updates, left to right (a fan emitted by one source may reach the next at once)
            i = 0
            while i < n:
                if kind[i] == SOURCE:
                    s = sid[i]
                    n, st, m_hi = _emit(pos, kind, sid, val, n, i, val[i + 1], s_spd[s] / v_j, s_rate[s] / v_j,
                                        s_rate_hi[s] / v_j, bm, bp, sl, wall_cap)
                    if st != OK:
                        return 0, nn, cut, delivered, peak, st
                    if m_hi > peak and _emits_out(s, tau_a):
                        peak = m_hi
                i += 1
            kq += 1
            exited = False
        if not node_only:
            # ---- speeds of every wall (inserts and removals shift the walls); φ once per region
            # (not after a front left at the head: the other walls and their states are as they were)
            ph_l = _phi(val[0], bm, bp, sl)
            for i in range(0 if exited else n):
                ph_r = _phi(val[i + 1], bm, bp, sl)
                if kind[i] == FRONT:
                    dm = val[i + 1] - val[i]
                    spd[i] = v_j * ((ph_r - ph_l) / dm if dm != 0.0 else 1.0)
                elif kind[i] == SOURCE:
                    spd[i] = s_spd[sid[i]]
                else:
                    spd[i] = mk_spd
                ph_l = ph_r
            if not (exited and area_m2 > 0.0):
                _integrals(pos, kind, val, spd, n, L, area_m2, cap_m, 0.5 * zone_width_m / n_sub, acc)
        else:
            # nothing but time has changed since the last node: the integrals move at their rates
            for q in range(4):
                acc[q] += acc[q + 4] * dt_node
        # ---- record a node (and the load outside the loading zones: the g_cap peak)
        peak = _peak_outside(pos, val, n, L, zlo, zhi, _zones(t), peak)
        if nn >= node_cap:
            return 0, nn, cut, delivered, peak, FULL_NODES
        nn = _write_node(nn, t, acc, val[n], node_t, node_m, node_h, node_mb, node_hb, node_head)
        exited = False
        if t >= duration:
            break
        # ---- next event
        if node_only:
            best = max(next_abs - t, 0.0)
            ev = next_ev
            which = next_which
        else:
            best = duration - t
            ev = 0  # 0 end, 1 knot, 2 meet, 3 exit
            which = -1
            if kq < knots.size:
                dk = knots[kq] - t
                if dk <= best:
                    best = dk
                    ev = 1
            for i in range(n - 1):
                if kind[i] == SOURCE and kind[i + 1] != MARKER:
                    continue  # a source never catches a front, nor another source (they move in parallel)
                close = spd[i] - spd[i + 1]
                if close > 0.0:
                    dt = (pos[i + 1] - pos[i]) / close
                    if dt < 0.0:
                        dt = 0.0
                    if dt < best:
                        best = dt
                        ev = 2
                        which = i
            if n > 0 and kind[n - 1] == FRONT and spd[n - 1] > 0.0:
                dt = (L - pos[n - 1]) / spd[n - 1]
                if dt < 0.0:
                    dt = 0.0
                if dt < best:
                    best = dt
                    ev = 3
                    which = n - 1
            next_abs = t + best
            next_ev = ev
            next_which = which
        node_only = False
        if v_q > 0.0 and best * v_q > max_node_dx_m:
            best = max_node_dx_m / v_q
            ev = 4  # a node only: the structural event stays next
            node_only = True
            dt_node = best
        # ---- advance
        if best > 0.0:
            for i in range(n):
                pos[i] += spd[i] * best
            delivered += v_j * _phi(val[n], bm, bp, sl) * best
            for s in range(n_src):
                cut += s_rate[s] * best
            t += best
            if ev != 4:  # the regions at the end of the span, before the event changes them
                peak = _peak_outside(pos, val, n, L, zlo, zhi, _zones(t), peak)
        if ev == 0:
            t = duration
            continue
        if ev == 1:
            t = max(t, knots[kq])
            continue
        if ev == 4:
            continue
        if ev == 2:
            i = which
            a, b = kind[i], kind[i + 1]
            x = pos[i + 1]
            pos[i] = x
            if a == FRONT and b == FRONT:
                left_s, right_s = val[i], val[i + 2]
                n = _remove(pos, kind, sid, val, n, i + 1, False)  # wall i+1 and the middle region
                n = _remove(pos, kind, sid, val, n, i, True)  # wall i, keep its left region (val[i])
                n, st, pk = _riemann(pos, kind, sid, val, n, i, x, left_s, right_s, bm, wall_cap)
                if st != OK:
                    return 0, nn, cut, delivered, peak, st
            elif a == FRONT and b == SOURCE:
                # the front passes into the source: new M_− = val[i], a new M_+ and its Riemann problem downstream
                s = sid[i + 1]
                old_plus = val[i + 2]
                n = _remove(pos, kind, sid, val, n, i, True)  # the front and the region between it and the source
                # the source is now wall i (at x); its right region holds the old M_+
                n, st, m_hi = _emit(pos, kind, sid, val, n, i, old_plus, s_spd[s] / v_j, s_rate[s] / v_j,
                                    s_rate_hi[s] / v_j, bm, bp, sl, wall_cap)
                if st != OK:
                    return 0, nn, cut, delivered, peak, st
                if m_hi > peak and _emits_out(s, t):
                    peak = m_hi
            else:
                # a front and the marker (or the marker and a source) swap; the marker carries no jump
                if a == MARKER:
                    # [Mk, W]: states (A, A, B) -> [W, Mk]: (A, B, B)
                    kind[i], kind[i + 1] = kind[i + 1], MARKER
                    sid[i], sid[i + 1] = sid[i + 1], -1
                    val[i + 1] = val[i + 2]
                else:
                    # [W, Mk]: states (A, B, B) -> [Mk, W]: (A, A, B)
                    kind[i + 1], kind[i] = kind[i], MARKER
                    sid[i + 1], sid[i] = sid[i], -1
                    val[i + 1] = val[i]
                spd_a = spd[i]
                spd[i] = spd[i + 1]
                spd[i + 1] = spd_a
            continue
        if ev == 3:
            # record the node before the head state changes, then drop the front
            if nn >= node_cap:
                return 0, nn, cut, delivered, peak, FULL_NODES
            if area_m2 > 0.0:  # "bed": the integrals moved at their rates since the last node
                for q in range(4):
                    acc[q] += acc[q + 4] * best
            else:
                _integrals(pos, kind, val, spd, n, L, area_m2, cap_m, 0.5 * zone_width_m / n_sub, acc)
            nn = _write_node(nn, t, acc, val[n], node_t, node_m, node_h, node_mb, node_hb, node_head)
            if area_m2 > 0.0:  # rates: the region behind the front now ends at the head (the marker lies upstream)
                h_head = min(val[n] / area_m2, cap_m)
                h_behind = min(val[n - 1] / area_m2, cap_m)
                acc[4] += spd[n - 1] * (val[n] - val[n - 1])
                acc[5] += spd[n - 1] * (h_head * h_head - h_behind * h_behind)
            n = _remove(pos, kind, sid, val, n, n - 1, True)
            exited = True
            continue

    # ---- end state: fronts and sources (as jumps); the marker and zero jumps dropped
    m = 0
    out_val[0] = val[0]
    for i in range(n):
        if kind[i] == MARKER:
            continue
        if val[i + 1] == out_val[m]:
            continue
        out_pos[m] = pos[i]
        out_val[m + 1] = val[i + 1]
        m += 1
    return m, nn, cut, delivered, peak, status


@njit(cache=True, nogil=True)
def batch(bm, bp, sl,
          length_m, half_spacing_m, zone_width_m, shares, n_sub, direction, bend_offset_m, area_m2, cap_m,
          per_m, web_x, web_w, d_omega_max, max_node_dx_m,
          x_start, v_q, v_j, duration, moving,
          in_pos, in_val, n_in,
          out_pos, out_val, n_out, node_t, node_m, node_h, node_mb, node_hb, node_head, n_nodes,
          cut, delivered, peak, status, wall_cap, row_start, row_end):
    """:func:`piece` for rows ``row_start`` … ``row_end − 1`` (candidates); releases the GIL, so threads
    can run disjoint row ranges at once."""
    for r in range(row_start, row_end):
        res = piece(bm, bp, sl, length_m, half_spacing_m, zone_width_m, shares, n_sub, direction, bend_offset_m,
                    area_m2, cap_m, per_m, web_x, web_w, d_omega_max, max_node_dx_m, x_start[r], v_q[r], v_j[r],
                    duration[r], moving, in_pos[r], in_val[r], n_in[r], out_pos[r], out_val[r], node_t[r], node_m[r],
                    node_h[r], node_mb[r], node_hb[r], node_head[r], wall_cap)
        n_out[r] = res[0]
        n_nodes[r] = res[1]
        cut[r] = res[2]
        delivered[r] = res[3]
        peak[r] = res[4]
        status[r] = res[5]
