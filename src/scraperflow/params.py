"""SI parameter sets derived from a :class:`~scraperflow.scenario.Scenario`.

The scenario holds input units (m/min, mm, deg, kN, kW); this module converts once, at the
edge, into frozen dataclasses in SI that the physics functions take. Nothing here does I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scraperflow.scenario import Scenario

G_M_PER_S2 = 9.81  # standard gravity used throughout [m/s²]


@dataclass(frozen=True)
class MechParams:
    """Conveyor mechanics in SI (docs/model.md §4). Symbols as in the model."""

    length_m: float  # L
    inclination_rad: float  # a (signed)
    snake_length_m: float  # L_b
    advance_step_m: float  # b_w (= web depth)
    chain_mass_kg_per_m: float  # q1
    chain_pan_friction: float  # f
    coal_pan_friction: float  # f1
    lateral_pressure_coefficient: float  # λ
    bulk_density_kg_per_m3: float  # ρ_b
    pan_inner_width_m: float  # b_p
    pan_height_m: float  # h_s = h_cap = h_plate
    lateral_height_mode: str  # "bed" | "plate"
    bend_model: str  # "simplified" | "pan_by_pan"
    bend_tension_with_coal: bool
    pan_length_m: float  # l
    inter_pan_angle_rad: float  # α′
    vertical_bend_angle_rad: float  # β_v
    pretension_n: float  # S_pre
    sprocket_diameter_m: float  # D
    wrap_angle_rad: float  # α_w
    wheel_coefficient: float  # c_w
    tail_wheel_model: str  # "explicit" | "coefficient"
    tail_wheel_coefficient: float  # K2
    drive_count: int  # N_d
    head_drive_count: int  # N_h
    drive_split: str  # "shared" | "head"
    drive_rated_power_w: float
    drive_efficiency: float  # η
    spare_power_coefficient: float  # k
    spare_power_in_energy: bool
    chain_count: int  # n_c
    chain_breaking_load_n: float  # F_b per chain
    chain_load_share_factor: float  # λ_u
    chain_safety_factor_min: float  # SF_min
    trough_capacity_kg_per_m: float  # q_max

    @property
    def unit_weight_n_per_m3(self) -> float:
        """γ = ρ_b g [N/m³]."""
        return self.bulk_density_kg_per_m3 * G_M_PER_S2

    @property
    def energy_factor(self) -> float:
        """k_E: 1 (physical) or the spare-power coefficient k (paper)."""
        return self.spare_power_coefficient if self.spare_power_in_energy else 1.0


@dataclass(frozen=True)
class CutParams:
    """Cutting and coal-flow inputs in SI (docs/model.md §2, §3)."""

    length_m: float
    web_depth_m: float
    mining_height_m: float
    density_kg_per_m3: float
    bulk_density_kg_per_m3: float
    recovery_rate: float
    directions: tuple[int, ...]  # (−1,), (+1,) or (+1, −1) for "both"
    drum_spacing_m: float
    front_share: float
    zone_width_m: float
    coal_velocity_ratio: float  # ξ
    loss_per_m: float  # k_d
    dx_m: float
    cfl: float
    scheme: str
    samples: int  # K of the quasi-steady evaluator
    clearance: bool
    output_interval_s: float
    pulsation: bool
    vane_heads: int
    discharge_window_rad: float
    pulsation_phase_rad: float
    vane_diameter_m: float
    hub_diameter_m: float
    vane_helix_angle_rad: float
    coal_vane_friction_rad: float
    filled_angle_rad: float


def sprocket_pitch_diameter_m(chain_pitch_m: float, wire_diameter_m: float, teeth: int) -> float:
    """Sprocket pitch diameter D [m].

    Notes
    -----
    D = √((p_c / sin(90°/z))² + (d / cos(90°/z))²) (docs/model.md §4.5); z = 7: 0.68485 m for
    a 48 × 152 chain.
    """
    half = math.pi / (2.0 * teeth)
    return math.hypot(chain_pitch_m / math.sin(half), wire_diameter_m / math.cos(half))


def wheel_coefficient(*, link_friction: float, wrap_angle_rad: float, wire_diameter_m: float,
                      wheel_diameter_m: float, bearing_friction: float, bearing_diameter_m: float) -> float:
    """Sprocket/return-wheel resistance coefficient c_w [-].

    Notes
    -----
    c_w = μ_c sin(α_w/2) d/D + μ1 d1/D (paper (59)–(60); docs/model.md §4.5).
    """
    return (link_friction * math.sin(wrap_angle_rad / 2.0) * wire_diameter_m / wheel_diameter_m
            + bearing_friction * bearing_diameter_m / wheel_diameter_m)


def trough_capacity_kg_per_m(*, fill_factor: float, bulk_density_kg_per_m3: float, pan_inner_width_m: float,
                             pan_height_m: float, surcharge_angle_rad: float) -> float:
    """Carrying capacity of the trough q_max [kg/m].

    Notes
    -----
    q_max = ψ_f ρ_b (b_p h_s + b_p² tan θ_s / 4) (docs/model.md §6.4): the pan cross-section
    plus a surcharge triangle; 394.1 kg/m for the case face.
    """
    b = pan_inner_width_m
    return fill_factor * bulk_density_kg_per_m3 * (b * pan_height_m + b * b * math.tan(surcharge_angle_rad) / 4.0)


def mech_params(s: Scenario) -> MechParams:
    """SI mechanics parameters of a scenario."""
    c = s.conveyor
    r = s.resistance
    d = s.drives
    wire = c.chain_wire_diameter_mm / 1000.0
    dia = sprocket_pitch_diameter_m(c.chain_pitch_mm / 1000.0, wire, c.sprocket_teeth)
    wrap = math.radians(c.wrap_angle_deg)
    q_max = c.trough_capacity_kg_per_m or trough_capacity_kg_per_m(
        fill_factor=c.fill_factor, bulk_density_kg_per_m3=s.coal.bulk_density_kg_per_m3,
        pan_inner_width_m=c.pan_inner_width_m, pan_height_m=c.pan_height_m,
        surcharge_angle_rad=math.radians(c.surcharge_angle_deg))
    return MechParams(
        length_m=s.face.length_m,
        inclination_rad=math.radians(s.face.inclination_deg),
        snake_length_m=s.face.snake_length_m,
        advance_step_m=s.face.web_depth_m,
        chain_mass_kg_per_m=c.chain_mass_kg_per_m,
        chain_pan_friction=r.chain_pan_friction,
        coal_pan_friction=r.coal_pan_friction,
        lateral_pressure_coefficient=r.lateral_pressure_coefficient,
        bulk_density_kg_per_m3=s.coal.bulk_density_kg_per_m3,
        pan_inner_width_m=c.pan_inner_width_m,
        pan_height_m=c.pan_height_m,
        lateral_height_mode=r.lateral_height_mode,
        bend_model=r.bend_model,
        bend_tension_with_coal=r.bend_tension_with_coal,
        pan_length_m=c.pan_length_m,
        inter_pan_angle_rad=math.radians(c.inter_pan_angle_deg),
        vertical_bend_angle_rad=c.vertical_bend_angle_rad,
        pretension_n=c.pretension_kn * 1e3,
        sprocket_diameter_m=dia,
        wrap_angle_rad=wrap,
        wheel_coefficient=wheel_coefficient(
            link_friction=r.chain_link_friction, wrap_angle_rad=wrap, wire_diameter_m=wire,
            wheel_diameter_m=dia, bearing_friction=r.bearing_friction, bearing_diameter_m=r.bearing_diameter_m),
        tail_wheel_model=r.tail_wheel_model,
        tail_wheel_coefficient=r.tail_wheel_coefficient,
        drive_count=d.drive_count,
        head_drive_count=d.head_drive_count,
        drive_split=d.drive_split,
        drive_rated_power_w=d.drive_rated_power_kw * 1e3,
        drive_efficiency=d.drive_efficiency,
        spare_power_coefficient=d.spare_power_coefficient,
        spare_power_in_energy=d.spare_power_in_energy,
        chain_count=c.chain_count,
        chain_breaking_load_n=c.chain_breaking_load_kn * 1e3,
        chain_load_share_factor=c.chain_load_share_factor,
        chain_safety_factor_min=s.limits.chain_safety_factor_min,
        trough_capacity_kg_per_m=q_max,
    )


def cut_params(s: Scenario) -> CutParams:
    """SI cutting/coal-flow parameters of a scenario."""
    sh = s.shearer
    directions = {"against": (-1,), "with": (1,), "both": (1, -1)}[sh.direction]
    return CutParams(
        length_m=s.face.length_m,
        web_depth_m=s.face.web_depth_m,
        mining_height_m=s.face.mining_height_m,
        density_kg_per_m3=s.coal.density_kg_per_m3,
        bulk_density_kg_per_m3=s.coal.bulk_density_kg_per_m3,
        recovery_rate=s.face.recovery_rate,
        directions=directions,
        drum_spacing_m=sh.drum_spacing_m,
        front_share=sh.front_drum_share,
        zone_width_m=sh.loading_zone_width_m,
        coal_velocity_ratio=s.coal.coal_velocity_ratio,
        loss_per_m=s.coal.loss_coefficient_per_m,
        dx_m=s.numerics.grid_dx_m,
        cfl=s.numerics.cfl_number,
        scheme=s.numerics.scheme,
        samples=s.numerics.quasi_steady_samples,
        clearance=s.numerics.clearance,
        output_interval_s=s.numerics.output_interval_s,
        pulsation=sh.pulsation,
        vane_heads=sh.vane_heads,
        discharge_window_rad=math.radians(sh.discharge_window_deg),
        pulsation_phase_rad=math.radians(sh.pulsation_phase_deg),
        vane_diameter_m=sh.vane_diameter_mm / 1000.0,
        hub_diameter_m=sh.hub_diameter_mm / 1000.0,
        vane_helix_angle_rad=math.radians(sh.vane_helix_angle_deg),
        coal_vane_friction_rad=math.radians(sh.coal_vane_friction_deg),
        filled_angle_rad=math.radians(sh.filled_angle_deg),
    )
