"""The one adapter from the scenario file to the physics: Scenario → SI parameter sets.

The scenario holds input units (m/min, mm, deg, kN, kW) and is the only thing the file edge
knows; the physics modules take the frozen SI dataclasses of :mod:`scraperflow.params`. This
module converts once, and refuses parameter combinations the physics cannot represent (each
refusal names the scenario field and its unit).
"""

from __future__ import annotations

import math


from scraperflow.coalflow.transport import FlightSpill
from scraperflow.errors import ScenarioError
from scraperflow.params import (
    CutParams,
    LumpParams,
    MechParams,
    sprocket_pitch_diameter_m,
    TransportModel,
    trough_capacity_kg_per_m,
    wheel_coefficient,
)
from scraperflow.scenario import DEFAULT_SURCHARGE_SPEED_RATIO, Scenario, flight_spill_loads_kg_per_m


def flight_spill_closure(s: Scenario) -> FlightSpill | None:
    """The flight-spill closure of a scenario (§3.5), or None with ``coal.transport_model = "constant_ratio"``.

    Notes
    -----
    β = ``coal.surcharge_speed_ratio`` (default 0.80); M*, δ = the given keys or the flight
    geometry, M* + δ/2 = ρ_b b_p h_f and δ = ρ_b b_p² tan θ_s/2
    (:func:`~scraperflow.scenario.flight_spill_loads_kg_per_m`).
    """
    if s.coal.transport_model is not TransportModel.FLIGHT_SPILL:
        return None
    beta = s.coal.surcharge_speed_ratio
    held, delta = flight_spill_loads_kg_per_m(s)
    return FlightSpill(DEFAULT_SURCHARGE_SPEED_RATIO if beta is None else beta, held, delta,
                       dispersion=s.coal.spill_dispersion)


def check_inclination(s: Scenario) -> None:
    """Refuse a downhill loaded strand steeper than the chain–pan or the coal–pan friction angle.

    Raises
    ------
    ScenarioError
        Naming ``face.inclination_deg`` [deg].

    Notes
    -----
    The loaded-strand resistance per metre is q1 g (f cos a + sin a) + g M (f1 cos a + sin a)
    + f1 λ γ h². For a < −arctan min(f, f1) one of the first two terms is negative (gravity
    drives the chain or the coal downhill), so the resistance changes sign along the face where
    the load changes, and the loaded-strand tension has its minimum somewhere inside the face,
    at a place that depends on the load profile; the pass model resolves tensions only at the
    strand ends (§4.6) and cannot place it. An uphill loaded strand (a > arctan f) is modelled:
    the return strand is then pulled by gravity, its minimum is at the tail, and the pretension
    is raised to keep it ≥ S_pre.
    """
    r = s.resistance
    f_min = min(r.chain_pan_friction, r.coal_pan_friction)
    which = "chain_pan_friction" if r.chain_pan_friction <= r.coal_pan_friction else "coal_pan_friction"
    limit_deg = math.degrees(math.atan(f_min))
    if s.face.inclination_deg < -limit_deg:
        raise ScenarioError(
            "face.inclination_deg",
            f"[deg]: {s.face.inclination_deg:g} runs the loaded strand downhill more steeply than the friction "
            f"angle arctan(resistance.{which}) = {limit_deg:.2f} deg; gravity then drives the loaded strand where "
            f"it is loaded and its tension minimum lies inside the face, which the pass model does not resolve "
            f"(use >= {-limit_deg:.2f} deg)")


def mech_params(s: Scenario) -> MechParams:
    """SI mechanics parameters of a scenario (refuses what :func:`check_inclination` refuses)."""
    check_inclination(s)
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
    return CutParams(
        length_m=s.face.length_m,
        web_depth_m=s.face.web_depth_m,
        mining_height_m=s.face.mining_height_m,
        density_kg_per_m3=s.coal.density_kg_per_m3,
        bulk_density_kg_per_m3=s.coal.bulk_density_kg_per_m3,
        recovery_rate=s.face.recovery_rate,
        directions=sh.direction.sigmas,
        drum_spacing_m=sh.drum_spacing_m,
        front_share=sh.front_drum_share,
        zone_width_m=sh.loading_zone_width_m,
        coal_velocity_ratio=s.coal.coal_velocity_ratio,
        loss_per_m=s.coal.loss_coefficient_per_m,
        dx_m=s.numerics.grid_dx_m,
        cfl=s.numerics.cfl_number,
        scheme=s.numerics.scheme,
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
        transport_model=s.coal.transport_model,
        flight_spill=flight_spill_closure(s),
    )


def lump_params(s: Scenario) -> LumpParams:
    """SI lump-coal model parameters of a scenario."""
    return LumpParams(
        model=s.lump.model,
        vane_heads=s.shearer.vane_heads,
        line_spacing_m=s.lump.line_spacing_mm / 1000.0,
        drum_diameter_m=s.shearer.drum_diameter_mm / 1000.0,
        vane_helix_angle_rad=math.radians(s.shearer.vane_helix_angle_deg),
        collapse_angle_rad=math.radians(s.lump.collapse_angle_deg),
        lump_multiplier=s.lump.lump_multiplier,
    )


def drive_train(s: Scenario) -> "DriveTrain":
    """The drive train and supply of ``s`` (``drives.motor_pole_pairs`` … ``drives.motor_power_factor``)."""
    from scraperflow.params import DriveTrain

    d = s.drives
    radius = d.sprocket_radius_m if d.sprocket_radius_m is not None else mech_params(s).sprocket_diameter_m / 2.0
    return DriveTrain(d.motor_pole_pairs, d.gear_ratio, radius, d.motor_voltage_v, d.motor_power_factor)
