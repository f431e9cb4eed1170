"""V15 re-measured with flight spill (docs/model.md §3.5, §12): the new energy anchors.

The physical default since 0.2: ``coal.transport_model = "flight_spill"`` with the DEM calibration
(β = 0.749, M* = 0, δ = 339.6 kg/m on flights holding 118 kg/m, scaled to the case study's
ρ_b b_p h_f = 133 kg/m: δ = 382.8 kg/m; docs/dem.md), σ = −1, L_sh = 12 m, dynamic run_pass.
Points of Lu et al. (2025) Table 8: original (6, 40, 35), B (6.1, 31, 50), C (7, 30, 41.6),
A (4.5, 32, 49.8). Measured on scraperflow 0.2.0.dev0; the constant-ratio anchors of V15
(2.512, 2.168, 1.983, 2.605) stay in test_energy_anchors_v15_v16.py. The shift (+7.9 to +10.9 %) is
the heavier load behind the shearer: the surcharge above the flight tops moves at β v_j, so the
steady load at the original point rises from 482.57 to 563.87 kg/m (q = (Q̄ − (1 − β) v_j M_e)/(β v_j
+ v_q)); the no-load energy is the same, and the lateral-pressure term hardly changes (+0.5 %)
because h is capped at the pan height. (With the earlier geometric defaults, β = 0.80 and
M_e = 133 kg/m, the load was 556.16 kg/m and W 2.703e9 J.)
"""

import numpy as np
import pytest

from scraperflow.model import OperatingPoint, run_pass
from scraperflow.scenario import case_study

POINTS = {"original": (6.0, 40.0, 35.0), "B": (6.1, 31.0, 50.0), "C": (7.0, 30.0, 41.6), "A": (4.5, 32.0, 49.8)}
# W [1e9 J], specific energy [kWh/t], steady load [kg/m] (constant-ratio ξ = 1 values in the comments)
ANCHORS = {"original": (2.7221, 0.6011, 563.87),  # 2.5127, 0.5549, 482.57
           "B": (2.3859, 0.5269, 718.95),  # 2.1679, 0.4787, 608.31
           "C": (2.1993, 0.4857, 829.89),  # 1.9835, 0.4380, 699.94
           "A": (2.8110, 0.6207, 530.82)}  # 2.6059, 0.5755, 456.13


def _flight_spill_case_study():
    sc = case_study()
    assert sc.coal.transport_model == "flight_spill"  # the physical default
    return sc


def _constant_ratio_case_study():
    return case_study("constant_ratio")


@pytest.mark.parametrize("name", list(POINTS))
def test_v15_anchors_with_flight_spill(name):
    r = run_pass(_flight_spill_case_study(), OperatingPoint.from_input_units(*POINTS[name]))
    w, kwh_t, q = ANCHORS[name]
    assert r.energy_j / 1e9 == pytest.approx(w, rel=0.01)
    assert r.specific_energy_kwh_per_t == pytest.approx(kwh_t, rel=0.01)
    assert r.steady_load_kg_per_m == pytest.approx(q, rel=1e-4)
    assert 0.3 < r.specific_energy_kwh_per_t < 1.5  # V16 band
    assert r.mass_balance_residual_rel <= 1e-12


def test_v15_shift_is_the_load_not_the_empty_chain():
    sc = _flight_spill_case_study()
    spill, const = run_pass(sc), run_pass(_constant_ratio_case_study())
    assert spill.no_load_energy_j == pytest.approx(const.no_load_energy_j, rel=1e-12)
    loaded = (spill.energy_j - spill.no_load_energy_j) / (const.energy_j - const.no_load_energy_j)
    assert loaded == pytest.approx(1.154, abs=0.005)  # +15.4 % coal-related energy for +16.8 % load
    assert spill.steady_load_kg_per_m / const.steady_load_kg_per_m == pytest.approx(563.87 / 482.57, rel=1e-4)
    a, b = spill.passes[0].loads, const.passes[0].loads
    assert np.mean(a.total_mass_kg) / np.mean(b.total_mass_kg) == pytest.approx(1.165, abs=0.005)  # coal on the face
    assert np.mean(a.lateral_h2_m3) / np.mean(b.lateral_h2_m3) == pytest.approx(1.0, abs=0.01)  # h capped at h_s
