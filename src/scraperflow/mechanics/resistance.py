"""Running-resistance components of the conveyor (docs/model.md §4.1–§4.5).

Pure functions of float64 arrays (they broadcast), SI units. Signs: resistances > 0 oppose
the chain motion; the inclination a is signed (> 0: the loaded strand runs uphill), so the
loaded strand carries +sin a and the return strand −sin a — never "±".
"""

from __future__ import annotations

import numpy as np

from scraperflow.params import G_M_PER_S2 as G


def bed_height_m(load_kg_per_m, *, bulk_density_kg_per_m3, pan_inner_width_m, cap_height_m):
    """Height of the coal bed against the side walls h [m] (mode "bed").

    Parameters
    ----------
    load_kg_per_m : array_like
        Linear coal load M [kg/m].
    bulk_density_kg_per_m3 : float
        Loose density ρ_b [kg/m³].
    pan_inner_width_m : float
        b_p [m].
    cap_height_m : float
        Wall height h_cap [m].

    Notes
    -----
    h = min(M/(ρ_b b_p), h_cap) (docs/model.md §4.1).
    """
    m = np.asarray(load_kg_per_m, dtype=float)
    return np.minimum(m / (bulk_density_kg_per_m3 * pan_inner_width_m), cap_height_m)


def plate_height_m(load_kg_per_m, *, plate_height_m):
    """Lateral-pressure height in the paper's "plate" mode: h_plate where M > 0, else 0 [m]."""
    return np.where(np.asarray(load_kg_per_m, dtype=float) > 0, plate_height_m, 0.0)


def return_strand_resistance_n_per_m(*, chain_mass_kg_per_m, chain_pan_friction, inclination_rad):
    """Resistance per metre of the empty return strand w_e [N/m].

    Notes
    -----
    w_e = q1 g (f cos a − sin a) (paper (40)); the return strand runs downhill for a > 0.
    """
    return chain_mass_kg_per_m * G * (chain_pan_friction * np.cos(inclination_rad) - np.sin(inclination_rad))


def chain_loaded_strand_resistance_n_per_m(*, chain_mass_kg_per_m, chain_pan_friction, inclination_rad):
    """Chain-only part of the loaded-strand resistance per metre q1 g (f cos a + sin a) [N/m]."""
    return chain_mass_kg_per_m * G * (chain_pan_friction * np.cos(inclination_rad) + np.sin(inclination_rad))


def loaded_strand_resistance_n_per_m(load_kg_per_m, height_m, *, chain_mass_kg_per_m, chain_pan_friction,
                                     coal_pan_friction, inclination_rad, lateral_pressure_coefficient,
                                     unit_weight_n_per_m3):
    """Resistance per metre of the loaded strand w_l(x) [N/m].

    Parameters
    ----------
    load_kg_per_m : array_like
        Coal load M [kg/m].
    height_m : array_like
        Lateral-pressure height h [m] (:func:`bed_height_m` or :func:`plate_height_m`).
    chain_mass_kg_per_m : float
        q1 [kg/m].
    chain_pan_friction, coal_pan_friction : float
        f and f1 [-].
    inclination_rad : float
        a [rad], signed.
    lateral_pressure_coefficient : float
        λ [-].
    unit_weight_n_per_m3 : float
        γ = ρ_b g [N/m³].

    Notes
    -----
    w_l = q1 g (f cos a + sin a) + g M (f1 cos a + sin a) + f1 λ γ h² (paper (37)–(39), (41));
    the wall term is the Rankine active force on both walls, 2·½λγh² per metre.
    """
    m = np.asarray(load_kg_per_m, dtype=float)
    h = np.asarray(height_m, dtype=float)
    chain = chain_loaded_strand_resistance_n_per_m(
        chain_mass_kg_per_m=chain_mass_kg_per_m, chain_pan_friction=chain_pan_friction, inclination_rad=inclination_rad)
    return (chain + G * m * (coal_pan_friction * np.cos(inclination_rad) + np.sin(inclination_rad))
            + coal_pan_friction * lateral_pressure_coefficient * unit_weight_n_per_m3 * h * h)


def coal_resistance_n(total_mass_kg, lateral_h2_m3, *, coal_pan_friction, inclination_rad,
                      lateral_pressure_coefficient, unit_weight_n_per_m3):
    """Coal part of the loaded-strand resistance T3 [N] from load integrals.

    Parameters
    ----------
    total_mass_kg : array_like
        ∫ M dx [kg].
    lateral_h2_m3 : array_like
        ∫ h² dx [m³].

    Notes
    -----
    T3 = g (f1 cos a + sin a) ∫M dx + f1 λ γ ∫h² dx (docs/model.md §4.1).
    """
    return (G * (coal_pan_friction * np.cos(inclination_rad) + np.sin(inclination_rad)) * np.asarray(total_mass_kg)
            + coal_pan_friction * lateral_pressure_coefficient * unit_weight_n_per_m3 * np.asarray(lateral_h2_m3))


def snake_bend_angle_rad(*, advance_step_m, inter_pan_angle_rad, pan_length_m):
    """Arc angle of one arc of the snake (S-) bend α_b [rad].

    Notes
    -----
    α_b = 2 arcsin √(b_w sin(α′/2)/(2 l)) (paper (54), square root restored from the geometry:
    two arcs of radius R = l/(2 sin(α′/2)) with offset b_w = 4R sin²(α_b/2)). The deflection
    per strand is 2α_b. Defaults: α_b = 0.089352 rad.
    """
    arg = advance_step_m * np.sin(inter_pan_angle_rad / 2.0) / (2.0 * pan_length_m)
    if np.any(np.asarray(arg) > 1):
        raise ValueError("advance_step_m [m] too large for the pan length and inter-pan angle")
    return 2.0 * np.arcsin(np.sqrt(arg))


def bend_section_m(shearer_position_m, *, direction: int, snake_length_m, length_m):
    """Snake-bend section [x_b0, x_b1] behind the shearer, clipped to the face [m].

    Notes
    -----
    σ = −1: [x_s, x_s + L_b]; σ = +1: [x_s − L_b, x_s] (docs/model.md §4.2).
    """
    xs = np.asarray(shearer_position_m, dtype=float)
    if direction == -1:
        lo, hi = xs, xs + snake_length_m
    elif direction == 1:
        lo, hi = xs - snake_length_m, xs
    else:
        raise ValueError("direction must be +1 or -1")
    return np.clip(lo, 0.0, length_m), np.clip(hi, 0.0, length_m)


def capstan_excess(friction, angle_rad):
    """Euler–Eytelwein excess factor e^{fθ} − 1 [-]."""
    return np.expm1(friction * np.asarray(angle_rad, dtype=float))


def snake_bend_resistance_n(entry_tension_n, *, chain_pan_friction, bend_angle_rad):
    """Extra resistance of one strand through the S-bend F7 / F8 [N].

    Notes
    -----
    F = T_b (e^{2 f α_b} − 1), T_b the strand tension entering the bend (paper (52), (55), with
    the total S-bend deflection 2α_b as in (62)).
    """
    return np.asarray(entry_tension_n, dtype=float) * capstan_excess(chain_pan_friction, 2.0 * bend_angle_rad)


def vertical_bend_resistance_n(entry_tension_n, *, chain_pan_friction, vertical_bend_angle_rad):
    """Extra resistance of one strand over the vertical bends F9 / F10 [N].

    Notes
    -----
    F = S (e^{f β_v} − 1), β_v the summed absolute vertical deflection (paper (57), (58), (63)).
    """
    return np.asarray(entry_tension_n, dtype=float) * capstan_excess(chain_pan_friction, vertical_bend_angle_rad)


def horizontal_bend_pan_by_pan_n(entry_tension_n, per_pan_resistance_n, *, chain_pan_friction,
                                 inter_pan_angle_rad, n_pans):
    """Pan-by-pan horizontal bend resistance F5 [N] (optional cross-check, paper (46)).

    Notes
    -----
    F5 = S_e (e^{(n+1)fα′} − 1) + T_C [e^{fα′}(e^{nfα′} − 1)/(e^{fα′} − 1) − n], n pans, T_C the
    straight resistance of one pan (the −n removes what the straight sections already count).
    """
    e1 = np.exp(chain_pan_friction * inter_pan_angle_rad)
    s_e = np.asarray(entry_tension_n, dtype=float)
    geom = e1 * np.expm1(n_pans * chain_pan_friction * inter_pan_angle_rad) / (e1 - 1.0) - n_pans
    return s_e * np.expm1((n_pans + 1) * chain_pan_friction * inter_pan_angle_rad) + per_pan_resistance_n * geom


def vertical_bend_pan_by_pan_n(entry_tension_n, per_pan_resistance_n, *, chain_pan_friction,
                               mean_joint_angle_rad, n_pans):
    """Pan-by-pan vertical bend resistance ΔS6 [N] (optional cross-check, paper (50)–(51) corrected).

    Notes
    -----
    ΔS6 = S_e (e^{nfᾱ} − 1) + T_C [(e^{nfᾱ} − 1)/(e^{fᾱ} − 1) − n], consistent with the per-joint
    recursion S_out = S_in e^{fᾱ} + T_C (paper (48); its (49)–(51) are off by one).
    """
    x = chain_pan_friction * mean_joint_angle_rad
    s_e = np.asarray(entry_tension_n, dtype=float)
    return s_e * np.expm1(n_pans * x) + per_pan_resistance_n * (np.expm1(n_pans * x) / np.expm1(x) - n_pans)


def discharge_wheel_coal_resistance_n(head_load_kg_per_m, head_height_m, *, sprocket_diameter_m, wrap_angle_rad,
                                      coal_pan_friction, lateral_pressure_coefficient, unit_weight_n_per_m3):
    """Resistance of the coal carried round the discharge sprocket T_g [N].

    Notes
    -----
    T_g = R1 α_w [G0 (sin(α_w/2) + f1 α_w/2) + f1 λ γ h_L²], G0 = g M_L, R1 = D/2
    (paper (59); docs/model.md §4.5).
    """
    m = np.asarray(head_load_kg_per_m, dtype=float)
    h = np.asarray(head_height_m, dtype=float)
    r1 = 0.5 * sprocket_diameter_m
    return r1 * wrap_angle_rad * (G * m * (np.sin(wrap_angle_rad / 2.0) + coal_pan_friction * wrap_angle_rad / 2.0)
                                  + coal_pan_friction * lateral_pressure_coefficient * unit_weight_n_per_m3 * h * h)
