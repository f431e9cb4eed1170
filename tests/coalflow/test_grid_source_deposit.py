"""Grid, drum sources and deposit weights."""

import numpy as np
import pytest
from scipy.integrate import quad

from scraperflow.coalflow import DrumSource, Grid, shearer_sources
from scraperflow.coalflow.deposit import deposit_weights, swept_overlap_integral
from scraperflow.coalflow.source import pulsation_amplitude


def test_grid_uniform_adjusts_dx_to_fit_length():
    g = Grid.uniform(340.0, 0.25)
    assert g.n_cells == 1360 and g.dx_m == 0.25
    g = Grid.uniform(10.0, 0.3)
    assert g.n_cells == 33 and g.n_cells * g.dx_m == pytest.approx(10.0)
    np.testing.assert_allclose(g.edges_m[[0, -1]], [0.0, 10.0])
    np.testing.assert_allclose(np.diff(g.centres_m), g.dx_m)


@pytest.mark.parametrize("args", [(0.0, 10), (-1.0, 10), (10.0, 1), (np.inf, 10)])
def test_grid_invalid(args):
    with pytest.raises(ValueError):
        Grid(*args)


def test_drum_parks_at_face_ends():
    d = DrumSource(start_m=-6.0, velocity_m_per_s=0.1, rate_kg_per_s=1.0, width_m=1.8)
    t = np.array([0.0, 30.0, 60.0, 100.0, 4000.0])
    np.testing.assert_allclose(d.position_m(t, 340.0), [0.0, 0.0, 0.0, 4.0, 340.0])
    np.testing.assert_allclose(d.velocity_at_m_per_s(t, 340.0), [0.0, 0.0, 0.0, 0.1, 0.0])


def test_shearer_sources_geometry_and_shares():
    f, r = shearer_sources(length_m=340.0, haulage_speed_m_per_s=0.1, direction=-1, drum_spacing_m=12.0,
                           front_share=0.3, rate_kg_per_s=100.0, width_m=1.8)
    assert (f.start_m, r.start_m) == (334.0, 346.0)  # front leads toward the tail
    assert f.rate_kg_per_s == pytest.approx(30.0) and r.rate_kg_per_s == pytest.approx(70.0)
    assert f.t_end_s == pytest.approx(3400.0)
    with pytest.raises(ValueError):
        shearer_sources(length_m=340.0, haulage_speed_m_per_s=0.1, direction=0, drum_spacing_m=12.0,
                        front_share=0.5, rate_kg_per_s=1.0, width_m=1.8)


def test_pulsation_amplitude_v12():
    """docs/model.md V12: a1 = 0.6002 (N=3), 0 (N=4), 1 (N=2, capped) for θ_w = 90°."""
    w = np.pi / 2
    assert pulsation_amplitude(3, w) == pytest.approx(0.6002, abs=1e-4)
    assert pulsation_amplitude(4, w) == pytest.approx(0.0, abs=1e-12)
    assert pulsation_amplitude(2, w) == 1.0
    with pytest.raises(ValueError):
        pulsation_amplitude(0, w)


def test_pulsating_mass_equals_integral_of_rate_v12():
    d = DrumSource(0.0, 0.0, 10.0, 1.0, pulsation_amplitude=0.6, pulsation_frequency_hz=1.75, pulsation_phase_rad=0.3)
    t = np.linspace(0.0, 7.3, 41)
    m = d.mass_kg(t[:-1], t[1:])
    exact = [quad(lambda s: 10.0 * (1 + 0.6 * np.cos(2 * np.pi * 1.75 * s + 0.3)), a, b)[0] for a, b in zip(t[:-1], t[1:])]
    np.testing.assert_allclose(m, exact, rtol=1e-12, atol=1e-12)
    assert m.sum() == pytest.approx(quad(lambda s: 10.0 * (1 + 0.6 * np.cos(2 * np.pi * 1.75 * s + 0.3)), 0, 7.3,
                                         limit=200)[0], rel=1e-12)


def test_drum_source_invalid():
    with pytest.raises(ValueError):
        DrumSource(0.0, 0.0, -1.0, 1.0)
    with pytest.raises(ValueError):
        DrumSource(0.0, 0.0, 1.0, 0.0)
    with pytest.raises(ValueError):
        DrumSource(0.0, 0.0, 1.0, 1.0, pulsation_amplitude=0.5)


def test_swept_overlap_integral_against_quadrature():
    rng = np.random.default_rng(3)
    for _ in range(50):
        a = rng.uniform(-2, 2)
        b = a + rng.uniform(0.1, 1.0)
        c = rng.uniform(-2, 2)
        e = c + rng.uniform(0.1, 2.0)
        u = rng.uniform(-3, 3)
        dt = rng.uniform(0.05, 1.0)
        f = lambda tau: max(0.0, min(b + u * tau, e) - max(a + u * tau, c))  # noqa: E731
        kinks = [k for k in ((c - a) / u, (e - a) / u, (c - b) / u, (e - b) / u) if 0 < k < dt]
        ref = quad(f, 0, dt, points=kinks or None, limit=200, epsabs=1e-14, epsrel=1e-13)[0]
        assert swept_overlap_integral(a, b, c, e, u, dt) == pytest.approx(ref, abs=1e-11)
    # u = 0: Δt times the fixed overlap
    assert swept_overlap_integral(0.0, 1.0, 0.5, 3.0, 0.0, 2.0) == pytest.approx(1.0)


def test_deposit_weights_sum_to_one_and_centre_on_zone():
    lo = np.array([10.0, 0.0, 339.1])
    hi = np.array([11.8, 0.9, 340.0])
    idx, w = deposit_weights(dx_m=0.25, zone_lo_m=lo, zone_hi_m=hi, shift_m=np.zeros(3),
                             rel_speed_m_per_s=np.array([0.1, 0.0, -0.1]), dt_s=np.full(3, 0.375))
    np.testing.assert_allclose(w.sum(axis=1), 1.0, rtol=1e-14)
    centre = ((idx + 0.5) * 0.25 * w).sum(axis=1)
    assert centre[0] == pytest.approx(10.9, abs=0.03)
    assert np.all(idx >= 0)
