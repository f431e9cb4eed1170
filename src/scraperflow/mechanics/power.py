"""Drive power and energy per pass (docs/model.md §4.8–§4.9)."""

from __future__ import annotations

import numpy as np


def electrical_power_w(total_resistance_n, chain_speed_m_per_s, *, drive_efficiency):
    """Electrical input power of all drives P_el [W].

    Notes
    -----
    P_el = F_z v_j / η (paper (66) without the spare-power coefficient).
    """
    if not 0 < drive_efficiency <= 1:
        raise ValueError("drive_efficiency [-] must lie in (0, 1]")
    return np.asarray(total_resistance_n, dtype=float) * np.asarray(chain_speed_m_per_s, dtype=float) / drive_efficiency


def energy_j(power_w, t_s, axis: int = -1):
    """Energy W = ∫ P dt by the trapezoid rule on the given times [J].

    Notes
    -----
    W = ∫_0^{T_pass} P dt (paper (67)); W_kWh = W/3.6e6.
    """
    return np.trapezoid(np.asarray(power_w, dtype=float), np.asarray(t_s, dtype=float), axis=axis)
