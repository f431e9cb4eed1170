"""Energy anchors V15 and the plausibility band V16 (docs/model.md §12).

V15: physical profile, §11 defaults, σ = −1, L_sh = 12 m: W/1e9 J = 2.512 at the original
point (6, 40, 35) of Lu et al. (2025) Table 8, 0.555 kWh/t; paper_faithful original 3.017.
V16: specific energy 0.3–1.5 kWh/t; measured AFC values 0.53–1.4 kWh/t for 200–500 m faces
(MIAB/GIAB, see docs/model.md §12 footnote). The band holds at the operating points of Table 8;
it does not hold in the corner of slow haulage and fast chain (2 m/min, 100 m/min: 2.2 kWh/t),
where the no-load power of a fast chain is spread over a slow cut — physics, not a defect of the
model (docs/model.md, "Verification"), so the whole box is checked against a wider band.
"""

import numpy as np
import pytest

from scraperflow.model import evaluate_batch
from scraperflow.model import run_pass
from scraperflow.scenario import apply_profile, case_study


def test_v15_table8_points_physical_profile():
    """V15: B (6.1, 31, 50) 2.168, C (7, 30, 41.6) 1.983, A (4.5, 32, 49.8) 2.605 [1e9 J]."""
    pts = np.array([[6.1, 31, 50], [7, 30, 41.6], [4.5, 32, 49.8], [6, 40, 35]])
    e = evaluate_batch(case_study("constant_ratio"), *(pts / 60.0).T).energy_j / 1e9
    np.testing.assert_allclose(e, [2.168, 1.983, 2.605, 2.512], rtol=0.01)


def test_v15_original_point():
    r = run_pass(case_study("constant_ratio"))
    assert r.energy_j / 1e9 == pytest.approx(2.512, rel=0.01)
    assert r.specific_energy_kwh_per_t == pytest.approx(0.555, rel=0.01)
    pf = run_pass(apply_profile(case_study("constant_ratio"), "paper_faithful"))
    assert pf.energy_j / 1e9 == pytest.approx(3.017, rel=0.01)


T8 = np.array([[6.1, 31, 50], [7, 30, 41.6], [4.5, 32, 49.8], [6, 40, 35]])


def test_v16_plausibility_band_at_the_table8_points():
    b = evaluate_batch(case_study("constant_ratio"), *(T8 / 60.0).T)
    assert np.all((b.specific_energy_kwh_per_t > 0.3) & (b.specific_energy_kwh_per_t < 1.5))


def test_specific_energy_over_the_box():
    rng = np.random.default_rng(16)
    n = 2000
    v = np.c_[rng.uniform(2, 7, n), rng.uniform(30, 100, n), rng.uniform(30, 50, n)]
    e = evaluate_batch(case_study("constant_ratio"), *(v / 60.0).T).specific_energy_kwh_per_t
    assert np.all((e > 0.3) & (e < 2.5))
    inside = (v[:, 1] / v[:, 0]) < 15.0  # chain no more than 15 × faster than the shearer
    assert np.all(e[inside] < 1.5)
    corner = evaluate_batch(case_study("constant_ratio"), 2 / 60, 100 / 60, 40 / 60).specific_energy_kwh_per_t[0]
    assert corner == pytest.approx(2.23, abs=0.02)
