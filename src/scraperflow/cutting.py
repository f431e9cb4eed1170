"""Shearer cutting: mean coal inflow, vane pulsation and drum loading capacity (docs/model.md §2)."""

from __future__ import annotations

import numpy as np

from scraperflow.coalflow.source import pulsation_amplitude  # noqa: F401  (re-exported)

_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)


def mean_cutting_rate_kg_per_s(haulage_speed_m_per_s, web_depth_m, mining_height_m, density_kg_per_m3, recovery_rate):
    """Mean coal inflow from cutting Q̄ [kg/s].

    Parameters
    ----------
    haulage_speed_m_per_s : array_like
        Shearer haulage speed v_q [m/s].
    web_depth_m : float
        Web (cutting depth) H_w [m].
    mining_height_m : float
        Mining height B_h [m].
    density_kg_per_m3 : float
        In-situ coal density ρ [kg/m³].
    recovery_rate : float
        Recovery c [-].

    Notes
    -----
    Q̄ = v_q H_w B_h ρ c (docs/model.md §2.1). Case face: Q̄ [t/h] = 221.98 v_q [m/min];
    the rated 2000 t/h is reached at v_q = 9.010 m/min.
    """
    v = np.asarray(haulage_speed_m_per_s, dtype=float)
    if np.any(v < 0):
        raise ValueError("haulage_speed_m_per_s [m/s] must be >= 0")
    return v * web_depth_m * mining_height_m * density_kg_per_m3 * recovery_rate


def pulsation_frequency_hz(vane_heads: int, drum_speed_r_per_s):
    """Vane pulsation frequency f_p = N n [Hz] (period 60/(N n[r/min]) s).

    Parameters
    ----------
    vane_heads : int
        Number of vane heads N [-].
    drum_speed_r_per_s : array_like
        Drum speed n [r/s].
    """
    return vane_heads * np.asarray(drum_speed_r_per_s, dtype=float)


def vane_lead_m(vane_diameter_m: float, vane_helix_angle_rad: float) -> float:
    """Vane lead ℓ = π D_y tan p [m] (1.60082 m for D_y = 1.4 m, p = 20°)."""
    return float(np.pi * vane_diameter_m * np.tan(vane_helix_angle_rad))


def drum_loading_capacity_m3_per_s(
    drum_speed_r_per_s,
    *,
    vane_diameter_m: float,
    hub_diameter_m: float,
    vane_helix_angle_rad: float,
    coal_vane_friction_rad: float,
    filled_angle_rad: float,
):
    """Volumetric loading capacity of one drum V_i [m³/s].

    Parameters
    ----------
    drum_speed_r_per_s : array_like
        Drum speed n [r/s].
    vane_diameter_m, hub_diameter_m : float
        Vane diameter D_y = 2R_y and hub diameter 2R_g [m].
    vane_helix_angle_rad : float
        Vane helix angle at the tip p [rad].
    coal_vane_friction_rad : float
        Coal–vane friction angle φ_f [rad].
    filled_angle_rad : float
        Filled angle θ_i [rad].

    Notes
    -----
    V_i = θ_i · 2π n · ∫_{R_g}^{R_y} R² sin α_R cos(α_R + φ_f)/cos φ_f dR, tan α_R = ℓ/(2πR),
    ℓ = π D_y tan p (paper (19)–(20); docs/model.md §2.3). Used only as a check
    (ρ_b V_i ≥ Q_d), never as the inflow. θ_i = π: 0.2057, 0.2400, 0.2743, 0.3429 m³/s at
    n = 30, 35, 40, 50 r/min.
    """
    rg, ry = 0.5 * hub_diameter_m, 0.5 * vane_diameter_m
    if not 0 < rg < ry:
        raise ValueError("hub_diameter_m [m] must be > 0 and smaller than vane_diameter_m [m]")
    lead = vane_lead_m(vane_diameter_m, vane_helix_angle_rad)
    rad = 0.5 * (ry - rg) * _GL_X + 0.5 * (ry + rg)
    alpha = np.arctan(lead / (2.0 * np.pi * rad))
    integrand = rad**2 * np.sin(alpha) * np.cos(alpha + coal_vane_friction_rad) / np.cos(coal_vane_friction_rad)
    integral = 0.5 * (ry - rg) * np.dot(_GL_W, integrand)
    n = np.asarray(drum_speed_r_per_s, dtype=float)
    return filled_angle_rad * 2.0 * np.pi * n * integral
