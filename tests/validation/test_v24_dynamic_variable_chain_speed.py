"""V24 (dynamic part): piecewise-constant chain speed v_j(t) against the exact characteristic solution.

Source: docs/model.md §12 V24 and §14 ("keep exact transport with a variable step,
Δt^n = C Δx/|v_j(t^n)|"); §3.2–§3.3(b) (the C = 1 step is the exact shift, the characteristic
deposit the exact cell average). The reference solution here is computed independently of the
solver's deposit module: in the Lagrangian coordinate y = x − X(t), X(t) = ∫ξ v_j dt, a drum's
loading zone moves at u − ξ v_j(t), and the coal in cell i at the end is
(1/Δx) Σ_pieces ∫ Q/w |zone(s) ∩ cell_i pre-image| ds, integrated exactly by the trapezoid rule
between the kinks of the (piecewise-linear) overlap.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from scraperflow.adapter import cut_params
from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.path import PathPiece, drive_pieces
from scraperflow.cutting import mean_cutting_rate_kg_per_s
from scraperflow.scenario import case_study

XI = 0.9
DX = 0.25
L = 200.0
W = 1.8
U = -0.1  # shearer toward the tail [m/s]
X0 = 70.0
V_J = [0.5, 0.8, 0.6, 1.0, 0.7]  # m/s
N_STEPS = [40, 61, 33, 50, 17]  # whole steps of each piece


def _params():
    return replace(cut_params(case_study("constant_ratio")), length_m=L, dx_m=DX, zone_width_m=W, drum_spacing_m=0.0,
                   front_share=1.0, coal_velocity_ratio=XI, loss_per_m=0.0, cfl=1.0)


def _pieces():
    t, x, out = 0.0, X0, []
    for v, n in zip(V_J, N_STEPS):
        d = n * DX / (XI * v)
        out.append(PathPiece(t, t + d, x, U, v, -1))
        t, x = t + d, x + U * d
    return out


def _initial(grid):
    return 150.0 * np.exp(-((grid.centres_m - 30.0) / 6.0) ** 2)


def _overlap_integral(c0, vel, s0, s1, a, b):
    """∫_{s0}^{s1} |[c(s) − W/2, c(s) + W/2] ∩ [a, b]| ds with c(s) = c0 + vel (s − s0), exactly."""
    knots = {s0, s1}
    if vel != 0.0:
        for edge in (a - W / 2, a + W / 2, b - W / 2, b + W / 2):
            s = s0 + (edge - c0) / vel
            if s0 < s < s1:
                knots.add(s)
    ks = np.array(sorted(knots))
    c = c0 + vel * (ks - s0)
    f = np.maximum(0.0, np.minimum(c + W / 2, b) - np.maximum(c - W / 2, a))
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(ks)))


def _exact(grid, pieces, c):
    X_end = sum(XI * p.chain_speed_m_per_s * (p.t1_s - p.t0_s) for p in pieces)
    shift_cells = int(round(X_end / DX))
    assert shift_cells == sum(N_STEPS)
    m0 = _initial(grid)
    out = np.zeros(grid.n_cells)
    out[shift_cells:] = m0[:grid.n_cells - shift_cells]
    q = float(mean_cutting_rate_kg_per_s(abs(U), c.web_depth_m, c.mining_height_m, c.density_kg_per_m3,
                                         c.recovery_rate))
    edges = np.arange(grid.n_cells + 1) * DX
    X = 0.0
    for p in pieces:
        d = p.t1_s - p.t0_s
        vel = U - XI * p.chain_speed_m_per_s  # zone speed in the Lagrangian coordinate
        c0 = p.x0_m - X
        lo_y = min(c0, c0 + vel * d) - W / 2
        hi_y = max(c0, c0 + vel * d) + W / 2
        for i in range(grid.n_cells):
            a, b = edges[i] - X_end, edges[i + 1] - X_end
            if b < lo_y or a > hi_y:
                continue
            out[i] += q / W * _overlap_integral(c0, vel, 0.0, d, a, b) / DX
        X += XI * p.chain_speed_m_per_s * d
    return out


def test_v24_piecewise_constant_chain_speed_is_exact_at_c1():
    c = _params()
    grid = Grid.uniform(L, DX)
    pieces = _pieces()
    final, flows = drive_pieces(pieces, c, grid, _initial(grid))
    ref = _exact(grid, pieces, c)
    assert np.max(ref) > 100.0  # the deposit and the carried pulse are both there
    assert np.max(np.abs(final - ref)) <= 1e-9 * np.max(ref)
    # every piece really took whole steps at its own Δt = Δx/(ξ v_j)
    for f, p, n in zip(flows, pieces, N_STEPS):
        assert f.t_s.size == n + 1
        assert f.dt_s == pytest.approx(DX / (XI * p.chain_speed_m_per_s), rel=1e-15)


def test_v24_transport_only_is_the_exact_shift():
    c = _params()
    grid = Grid.uniform(L, DX)
    pieces = [replace(p, velocity_m_per_s=0.0, web_fraction_start=0.0, web_fraction_end=0.0) for p in _pieces()]
    final, _ = drive_pieces(pieces, c, grid, _initial(grid))
    m0 = _initial(grid)
    k = sum(N_STEPS)
    assert np.max(np.abs(final[k:] - m0[:-k])) <= 1e-12 * m0.max()
    assert np.max(np.abs(final[:k])) == 0.0


def test_v24_a_piece_of_fractional_steps_is_not_exact():
    # the check above can fail: shorten one piece by a third of a step (cell-average deposit, C < 1 tail)
    c = _params()
    grid = Grid.uniform(L, DX)
    pieces = _pieces()
    p = pieces[1]
    cut = DX / (XI * p.chain_speed_m_per_s) / 3
    pieces = pieces[:1] + [replace(p, t1_s=p.t1_s - cut)] + [
        replace(q, t0_s=q.t0_s - cut, t1_s=q.t1_s - cut, x0_m=q.x0_m - U * cut) for q in pieces[2:]]
    final, _ = drive_pieces(pieces, c, grid, _initial(grid))
    ref = _exact(grid, _pieces(), c)
    assert np.max(np.abs(final - ref)) > 1e-3 * np.max(ref)
    assert math.isfinite(final.sum())
