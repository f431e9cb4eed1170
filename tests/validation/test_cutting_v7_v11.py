"""Cutting rate (V7) and drum loading capacity (V11), docs/model.md §2 and §12.

Source: Lu et al. (2025) Tables 5/6 (face: H_w 0.8 m, B 3.3 m, c 0.98; ρ 1430 kg/m³ from T1;
rated 2000 t/h from T5) and Table 3 drum geometry (D_y 1400 mm, hub 1000 mm, p = 20°).
"""

import numpy as np
import pytest

from scraperflow.cutting import (drum_loading_capacity_m3_per_s, mean_cutting_rate_kg_per_s, pulsation_frequency_hz,
                                 vane_lead_m)


def _rate_t_per_h(vq_m_per_min):
    return mean_cutting_rate_kg_per_s(np.asarray(vq_m_per_min) / 60.0, 0.8, 3.3, 1430.0, 0.98) * 3.6


def test_v7_mean_cutting_rate():
    v = np.array([2.0, 4.5, 6.0, 7.0])
    np.testing.assert_allclose(_rate_t_per_h(v), 221.98 * v, rtol=1e-4)
    assert 2000.0 / _rate_t_per_h(1.0) == pytest.approx(9.010, rel=1e-4)  # T5 rated capacity reached
    m_pass_t = mean_cutting_rate_kg_per_s(0.1, 0.8, 3.3, 1430.0, 0.98) * (340.0 / 0.1) / 1000.0
    assert m_pass_t == pytest.approx(1257.9, rel=1e-4)  # L H_w B_h ρ c, independent of v_q


def test_cutting_rate_invalid():
    with pytest.raises(ValueError):
        mean_cutting_rate_kg_per_s(-0.1, 0.8, 3.3, 1430.0, 0.98)


def test_v11_drum_capacity():
    n = np.array([30.0, 35.0, 40.0, 50.0]) / 60.0
    v = drum_loading_capacity_m3_per_s(n, vane_diameter_m=1.4, hub_diameter_m=1.0,
                                       vane_helix_angle_rad=np.radians(20.0),
                                       coal_vane_friction_rad=np.arctan(0.46), filled_angle_rad=np.pi)
    np.testing.assert_allclose(v, [0.2057, 0.2400, 0.2743, 0.3429], atol=5e-4)
    assert vane_lead_m(1.4, np.radians(20.0)) == pytest.approx(1.60082, rel=1e-5)
    assert pulsation_frequency_hz(3, 35.0 / 60.0) == pytest.approx(1.75)
    with pytest.raises(ValueError):
        drum_loading_capacity_m3_per_s(0.5, vane_diameter_m=1.0, hub_diameter_m=1.2, vane_helix_angle_rad=0.3,
                                       coal_vane_friction_rad=0.4, filled_angle_rad=np.pi)
