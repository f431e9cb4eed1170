"""Coal-flow verification cases V1–V4 and first-order convergence (docs/model.md §3.3, §12).

Sources: docs/model.md §12 (V1 mass balance, V2 exact shift, V3 steady load behind the
shearer, V4 instability of the paper's scheme (29), Lu et al. 2025); exact solutions of the
linear advection equation by characteristics.
"""

import numpy as np
import pytest
from scipy.special import erf

from scraperflow.coalflow import Grid, shearer_sources, simulate_flow
from scraperflow.coalflow.source import pulsation_amplitude

L = 340.0
VQ = 6.0 / 60.0  # original point, T8
VC = 40.0 / 60.0
Q = 221.98176 * 6.0 / 3.6  # 369.97 kg/s


def _sources(direction, spacing=12.0, pulsation=False, vq=VQ):
    a1 = pulsation_amplitude(3, np.pi / 2) if pulsation else 0.0
    return shearer_sources(length_m=L, haulage_speed_m_per_s=vq, direction=direction, drum_spacing_m=spacing,
                           front_share=0.5, rate_kg_per_s=Q, width_m=1.8, pulsation_amplitude=a1,
                           pulsation_frequency_hz=3 * 35 / 60)


@pytest.mark.parametrize("cfl", [1.0, 0.8, 0.5])
@pytest.mark.parametrize("k_d", [0.0, 1e-3])
@pytest.mark.parametrize("pulsation", [False, True])
def test_v1_mass_balance_over_a_full_pass(cfl, k_d, pulsation):
    grid = Grid.uniform(L, 0.25 if not pulsation else 0.05)
    if pulsation and cfl < 1.0:
        grid = Grid.uniform(L, 0.1)
    res = simulate_flow(grid, VC, _sources(-1, pulsation=pulsation), L / VQ, cfl=cfl, loss_per_m=k_d)
    m_in = res.inflow_kg[-1]
    assert m_in == pytest.approx(Q * L / VQ, rel=1e-12)  # every kilogram cut is loaded
    resid = res.mass_balance_residual_kg
    assert np.max(np.abs(resid)) <= 1e-12 * m_in
    if k_d > 0:
        assert res.lost_kg[-1] > 0.01 * m_in
    assert res.delivered_kg[-1] > 0.5 * m_in


def test_v2_exact_shift_at_cfl_one():
    grid = Grid.uniform(340.0, 1.0)
    x = grid.centres_m
    m0 = 100.0 * np.exp(-(((x - 50.0) / 5.0) ** 2))
    res = simulate_flow(grid, 1.0, [], 100.0, m0_kg_per_m=m0)
    expected = np.zeros_like(m0)
    expected[100:] = m0[:-100]
    np.testing.assert_allclose(res.final_kg_per_m, expected, rtol=0, atol=1e-12)


def _cell_average_gaussian(grid, centre, width=5.0, amp=100.0):
    e = grid.edges_m
    s = amp * width * np.sqrt(np.pi) / 2.0 * erf((e - centre) / width)
    return np.diff(s) / grid.dx_m


@pytest.mark.parametrize("cfl", [0.5, 0.8])
def test_first_order_convergence_of_l1_error(cfl):
    """Upwind at C < 1 against the exact characteristic solution M0(x − v t): order ≈ 1."""
    # pulse width 20 m, so the numerical diffusion length sqrt(v dx (1-C) t) stays well below it
    errors = []
    for dx in (1.0, 0.5, 0.25, 0.125):
        grid = Grid.uniform(300.0, dx)
        m0 = _cell_average_gaussian(grid, 80.0, width=20.0)
        res = simulate_flow(grid, 1.0, [], 40.0, cfl=cfl, m0_kg_per_m=m0)
        exact = _cell_average_gaussian(grid, 120.0, width=20.0)
        errors.append(np.sum(np.abs(res.final_kg_per_m - exact)) * dx)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 0.93) & (orders < 1.05)), orders
    assert errors[-1] < errors[0] / 6


@pytest.mark.parametrize("direction,expected", [(-1, 482.57), (1, 652.89)])
@pytest.mark.parametrize("spacing", [0.0, 12.0])
def test_v3_steady_load_behind_shearer_exact_at_cfl_one(direction, expected, spacing):
    grid = Grid.uniform(L, 0.25)
    t = 0.5 * L / VQ
    res = simulate_flow(grid, VC, _sources(direction, spacing), t)
    q = Q / (VC - direction * VQ)
    assert q == pytest.approx(expected, abs=0.01)
    x = grid.centres_m
    xs = (0.0 if direction == 1 else L) + direction * VQ * t
    lead = xs + direction * spacing / 2
    trail = xs - direction * spacing / 2
    m = 1.8 + 0.5  # one loading-zone width plus two cells: the ramp and the last (shortened) step
    if direction == -1:  # downstream of both drums: from the rear drum to the head
        region = (x > trail + m) & (x < L - m)
        between = (x > lead + m) & (x < trail - m)
    else:  # coal runs ahead of the shearer; filled up to the front that left the start
        front = spacing / 2 + VC * t
        region = (x > lead + m) & (x < min(L, front) - m)
        between = (x > trail + m) & (x < lead - m)
    np.testing.assert_allclose(res.final_kg_per_m[region], q, rtol=1e-9)
    if spacing > 0:
        np.testing.assert_allclose(res.final_kg_per_m[between], 0.5 * q, rtol=1e-9)  # w_up q_σ
    upstream = (x < min(lead, trail) - 1.0) if direction == -1 else (x < trail - 1.0)
    assert np.all(res.final_kg_per_m[upstream] == 0.0)


@pytest.mark.parametrize("cfl", [0.5, 0.8])
@pytest.mark.parametrize("direction", [-1, 1])
def test_v3_steady_load_within_one_percent_beyond_diffusion_length(cfl, direction):
    dx = 0.25
    grid = Grid.uniform(L, dx)
    t = 0.5 * L / VQ
    res = simulate_flow(grid, VC, _sources(direction, 12.0), t, cfl=cfl)
    q = Q / (VC - direction * VQ)
    delta = 3.0 * np.sqrt(VC * dx * (1 - cfl) * t)
    x = grid.centres_m
    xs = (0.0 if direction == 1 else L) + direction * VQ * t
    if direction == -1:
        region = (x > xs + 6.0 + delta) & (x < L - delta)
    else:
        region = (x > xs + 6.0 + delta) & (x < min(L, 6.0 + VC * t) - delta)
    assert region.sum() > 100
    np.testing.assert_allclose(res.final_kg_per_m[region], q, rtol=0.005)  # issue: 0.5 %; MODEL V3: 1 %


def test_v4_paper_scheme_is_unstable_where_upwind_is_bounded():
    grid = Grid.uniform(340.0, 1.0)
    x = grid.centres_m
    m0 = 100.0 * np.exp(-(((x - 50.0) / 5.0) ** 2))
    ftfs = simulate_flow(grid, 1.0, [], 100.0, cfl=0.5, m0_kg_per_m=m0, scheme="paper_ftfs")
    upwind = simulate_flow(grid, 1.0, [], 100.0, cfl=0.5, m0_kg_per_m=m0)
    assert np.max(np.abs(ftfs.final_kg_per_m)) > 1e40
    peaks = [np.max(np.abs(f)) for f in (ftfs.final_kg_per_m,)]
    assert peaks[0] == pytest.approx(1.1e45, rel=0.2)
    assert upwind.peak_load_kg_per_m <= 100.0 + 1e-9
    assert np.max(upwind.final_kg_per_m) == pytest.approx(44.6, abs=0.05)
    assert upwind.mass_on_conveyor_kg[-1] == pytest.approx(886.227, rel=1e-6)
    assert np.all(upwind.final_kg_per_m >= 0)
    # growth without bound: the FTFS maximum keeps increasing step after step
    short = simulate_flow(grid, 1.0, [], 50.0, cfl=0.5, m0_kg_per_m=m0, scheme="paper_ftfs")
    assert np.max(np.abs(ftfs.final_kg_per_m)) > 1e15 * np.max(np.abs(short.final_kg_per_m))
