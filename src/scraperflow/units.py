"""Unit conversions, used only at the input/output edges (SI inside every model)."""

from __future__ import annotations

import numpy as np

SECONDS_PER_MINUTE = 60.0
J_PER_KWH = 3.6e6
KG_PER_T = 1000.0


def m_per_min_to_m_per_s(v):
    """Speed [m/min] -> [m/s]."""
    return np.asarray(v, dtype=float) / SECONDS_PER_MINUTE if np.ndim(v) else float(v) / SECONDS_PER_MINUTE


def m_per_s_to_m_per_min(v):
    """Speed [m/s] -> [m/min]."""
    return np.asarray(v, dtype=float) * SECONDS_PER_MINUTE if np.ndim(v) else float(v) * SECONDS_PER_MINUTE


def r_per_min_to_r_per_s(n):
    """Rotational speed [r/min] -> [r/s]."""
    return m_per_min_to_m_per_s(n)


def r_per_s_to_r_per_min(n):
    """Rotational speed [r/s] -> [r/min]."""
    return m_per_s_to_m_per_min(n)


def kg_per_s_to_t_per_h(q):
    """Mass flow [kg/s] -> [t/h]."""
    return q * 3.6


def t_per_h_to_kg_per_s(q):
    """Mass flow [t/h] -> [kg/s]."""
    return q / 3.6


def j_to_kwh(e):
    """Energy [J] -> [kWh]."""
    return e / J_PER_KWH


def deg_to_rad(a):
    """Angle [deg] -> [rad]."""
    return np.deg2rad(a)
