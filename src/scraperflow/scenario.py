"""Scenario files: pydantic v2 models of the TOML input, the embedded case study and profiles.

Every dimensional key carries its unit as a suffix (``chain_speed_m_per_min``,
``chain_mass_kg_per_m``). Values are validated at the file edge: unknown keys, wrong types,
non-finite, negative or out-of-range values raise :class:`~scraperflow.errors.ScenarioError`
naming the dotted field path and its unit. Defaults are the case-study face of
docs/model.md §11 (Lu et al. 2025, Tables 5/6, plus documented engineering estimates).

The models here hold input units (m/min, r/min, mm, deg, kN, kW); conversion to SI happens
in :mod:`scraperflow.params`, never inside the physics modules.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

import difflib
import logging

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from scraperflow.cycle.schedule import ScheduleKind
from scraperflow.cycle.stages import CycleKind, StageKind
from scraperflow.errors import ScenarioError
from scraperflow.params import (
    Algorithm,
    BendModel,
    ClampOrder,
    DriveSplit,
    EnergyModel,
    LateralHeightMode,
    LumpModel,
    ParameterSet,
    Scheme,
    ShearerDirection,
    SpillDispersion,
    TailWheelModel,
    TransportModel,
)

#: Version of the scenario schema. 2: removed ``numerics.quasi_steady_samples`` and
#: ``lump.picks_per_line`` (neither had an effect); modes are closed enumerations.
SCENARIO_SCHEMA_VERSION = 2
#: Schema versions this loader reads (a version-1 file is read as version 2; its removed keys are ignored with a
#: warning, and it is told the transport-model default when it does not name one).
READABLE_SCHEMA_VERSIONS = (1, 2)
#: Keys removed from the schema, with the version that removed them and why. Neither had an
#: effect, so a file that still sets one is read with a warning and the key ignored (a removed
#: key that had an effect would be refused: its file's results would change silently).
REMOVED_KEYS: dict[tuple[str, str], str] = {
    ("numerics", "quasi_steady_samples"): "removed in scenario schema 2: the fast evaluator integrates exactly "
                                          "on event times, so the sample count had no effect; delete the key",
    ("lump", "picks_per_line"): "removed in scenario schema 2: N1 enters only the maximum chip thickness, "
                                "which no lump model uses; delete the key",
}
#: Removed keys that changed results when they were read: refused, never ignored.
REMOVED_KEYS_WITH_EFFECT: frozenset[tuple[str, str]] = frozenset()
#: What a schema-1 file that does not name its transport model is told (0.1 had only the constant ratio).
SCHEMA1_TRANSPORT_WARNING = (
    "scenario schema 1 without coal.transport_model: the default of this version applies, "
    "coal.transport_model = \"flight_spill\" (beta = coal.surcharge_speed_ratio, default 0.749, the DEM "
    "calibration), where 0.1 moved the coal at the constant ratio xi = coal.coal_velocity_ratio; to keep the 0.1 "
    "behaviour set coal.transport_model = \"constant_ratio\"")

log = logging.getLogger("scraperflow.scenario")


#: Transport model of the ``physical`` profile (the scenario default; docs/model.md §10): the
#: DEM-calibrated flight-spill closure (§3.5, docs/dem.md).
PHYSICAL_TRANSPORT_MODEL = TransportModel.FLIGHT_SPILL
#: Provenance of the flight-spill defaults: ``scraperflow dem campaign heldout-r0.05`` (LIGGGHTS,
#: r = 0.05 m, d/h_f = 0.67), fitted on its four training runs only from tracked particles in flight
#: compartments (MODEL.md §3.5; :func:`scraperflow.dem.spill.calibrate_spill`).
SPILL_CALIBRATION = "DEM campaign heldout-r0.05 (r = 0.05 m, training runs T1-T4, compartment fit)"
#: β of the flight-spill closure when ``coal.surcharge_speed_ratio`` is not given (``SPILL_CALIBRATION``).
DEFAULT_SURCHARGE_SPEED_RATIO = 0.749
#: The load the DEM deck's flights hold, ρ_b b_p h_f = 0.55 × 1430 kg/m³ × 1.0 m × 0.15 m [kg/m].
DEM_FLIGHT_HELD_LOAD_KG_PER_M = 118.0
#: M* and δ of the DEM fit (0, on its bound, and 339.6 kg/m) over ``DEM_FLIGHT_HELD_LOAD_KG_PER_M`` [-]: a
#: face whose keys are not given gets M* and δ in proportion to its own ρ_b b_p h_f.
DEFAULT_HELD_LOAD_RATIO = 0.0 / DEM_FLIGHT_HELD_LOAD_KG_PER_M
DEFAULT_TRANSITION_RATIO = 339.6 / DEM_FLIGHT_HELD_LOAD_KG_PER_M
#: The keys that only the flight-spill closure reads (refused with ``transport_model = "constant_ratio"``).
FLIGHT_SPILL_KEYS = ("surcharge_speed_ratio", "flight_held_load_kg_per_m", "spill_transition_kg_per_m")


def _mode(enum_type, default):
    """A mode field: a closed enumeration read from its string value (unknown values fail at load)."""
    return Field(default, strict=False, description=f"one of: {', '.join(m.value for m in enum_type)}")

# --------------------------------------------------------------------------------------------
# units from key suffixes (used in error messages and docs)
# --------------------------------------------------------------------------------------------
_SUFFIX_UNITS: tuple[tuple[str, str], ...] = (
    ("_kg_per_m3", "kg/m³"),
    ("_kg_per_m", "kg/m"),
    ("_kg_per_s", "kg/s"),
    ("_kwh_per_t", "kWh/t"),
    ("_kwh", "kWh"),
    ("_m_per_s2", "m/s²"),
    ("_m_per_min", "m/min"),
    ("_r_per_min", "r/min"),
    ("_t_per_h", "t/h"),
    ("_per_m", "1/m"),
    ("_mm2", "mm²"),
    ("_mm", "mm"),
    ("_deg", "deg"),
    ("_rad", "rad"),
    ("_kn", "kN"),
    ("_kw", "kW"),
    ("_min", "min"),
    ("_v", "V"),
    ("_m", "m"),
    ("_s", "s"),
)


_UNIT_EXCEPTIONS = {"chain_safety_factor_min": "-"}


def unit_of(key: str) -> str:
    """Unit of a scenario key from its suffix, e.g. ``"chain_mass_kg_per_m"`` -> ``"kg/m"``.

    Keys without a unit suffix are dimensionless or categorical: ``"-"``.
    """
    if key in _UNIT_EXCEPTIONS:
        return _UNIT_EXCEPTIONS[key]
    for suffix, unit in _SUFFIX_UNITS:
        if key.endswith(suffix):
            return unit
    return "-"


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


# --------------------------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------------------------
class Face(_Section):
    """Longwall face geometry (Table 6)."""

    length_m: float = Field(340.0, ge=50, le=600, description="face length L (T6)")
    snake_length_m: float = Field(50.0, ge=0, le=100, description="snake-bend section length L_b (T6 L3)")
    web_depth_m: float = Field(0.8, ge=0.5, le=1.2, description="web (cutting depth) H_w = advance step b_w (T6)")
    mining_height_m: float = Field(3.3, ge=1, le=7, description="mining height B_h (T6)")
    recovery_rate: float = Field(0.98, ge=0.8, le=1, description="recovery c (T6)")
    inclination_deg: float = Field(
        6.0, ge=-25, le=25, description="signed inclination a; > 0: loaded strand runs uphill"
    )


class Coal(_Section):
    """Coal properties and transport behaviour on the chain."""

    density_kg_per_m3: float = Field(1430.0, ge=1250, le=1600, description="in-situ density ρ (T1)")
    bulk_density_kg_per_m3: float = Field(950.0, ge=800, le=1100, description="loose density ρ_b (est.)")
    coal_velocity_ratio: float = Field(1.0, ge=0.5, le=1, description="ξ = v_c/v_j (1: ideal; DEM calibration < 1); "
                                       "constant_ratio only")
    loss_coefficient_per_m: float = Field(0.0, ge=0, le=1e-3, description="k_d, loss per metre")
    transport_model: TransportModel = Field(
        PHYSICAL_TRANSPORT_MODEL, strict=False,
        description="constant_ratio (coal at ξ v_j) or flight_spill (surcharge slides back over the flights, §3.5)")
    surcharge_speed_ratio: float | None = Field(
        None, ge=0.5, le=1, description=f"β, surcharge speed / chain speed (flight_spill; default "
                                         f"{DEFAULT_SURCHARGE_SPEED_RATIO:g}, DEM calibration)")
    flight_held_load_kg_per_m: float | None = Field(
        None, ge=0, le=300, description="M*, load the flights carry without spill (flight_spill; default "
                                        f"{DEFAULT_HELD_LOAD_RATIO:g} rho_b b_p h_f, DEM calibration)")
    spill_transition_kg_per_m: float | None = Field(
        None, ge=0, le=600, description="delta, width of the spill onset (flight_spill; default "
                                        f"{DEFAULT_TRANSITION_RATIO:.3f} rho_b b_p h_f, DEM calibration)")
    spill_dispersion: SpillDispersion = Field(
        SpillDispersion.NONE, strict=False,
        description="none (spill between grid cells) or compartment (between flight compartments of the 1 m "
                    "pitch the law was fitted on: one-sided dispersion p_f (1 - beta) v_j / 2; flight_spill, "
                    "finite volumes at CFL 1 only, refused by the fast evaluators; docs/dem.md)")

    @model_validator(mode="before")
    @classmethod
    def _keys_of_the_model(cls, data):
        """Keys the other transport model reads are ignored with a warning; an absent β takes its default.

        So an exported file switches its model by editing ``coal.transport_model`` alone: with
        ``"constant_ratio"`` the flight-spill keys an export wrote (β, and M*, δ if set) are
        ignored, with ``"flight_spill"`` a ξ ≠ 1 is. The loaded scenario no longer holds them, so
        its own export is clean. With flight spill an absent β takes its default, so files and
        exports carry it explicitly.
        """
        if not isinstance(data, dict):
            return data
        def valid(key):  # an invalid value is refused by its range below, never ignored
            v = data.get(key)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                return False
            for m in cls.model_fields[key].metadata:
                for attr, ok in (("ge", v >= getattr(m, "ge", v)), ("le", v <= getattr(m, "le", v)),
                                 ("gt", v > getattr(m, "gt", v - 1)), ("lt", v < getattr(m, "lt", v + 1))):
                    if hasattr(m, attr) and not ok:
                        return False
            return True

        model = str(data.get("transport_model", PHYSICAL_TRANSPORT_MODEL))
        if model == TransportModel.CONSTANT_RATIO.value:
            unused = [k for k in FLIGHT_SPILL_KEYS if data.get(k) is not None and valid(k)]
            if unused:
                log.warning("coal: " + ", ".join(f"coal.{k} = {data[k]!r}" for k in unused)
                            + " ignored: read by the flight-spill closure only, and coal.transport_model = "
                              "\"constant_ratio\" (remove the key, or set coal.transport_model = \"flight_spill\")")
                data = {**data, **{k: None for k in unused}}
        elif model == TransportModel.FLIGHT_SPILL.value:
            xi = data.get("coal_velocity_ratio")
            if valid("coal_velocity_ratio") and xi != 1.0:
                log.warning(f"coal: coal.coal_velocity_ratio = {xi!r} ignored: it is the constant-ratio ξ, and "
                            "coal.transport_model = \"flight_spill\" (its speed ratio is coal.surcharge_speed_ratio; "
                            "set coal.transport_model = \"constant_ratio\" to use ξ)")
                data = {**data, "coal_velocity_ratio": 1.0}
            if data.get("surcharge_speed_ratio") is None:
                data = {**data, "surcharge_speed_ratio": DEFAULT_SURCHARGE_SPEED_RATIO}
        return data


class Shearer(_Section):
    """Shearer and drums (drum data from T3, another shearer; see docs)."""

    direction: ShearerDirection = Field(ShearerDirection.AGAINST, strict=False,
                                        description="cutting against/with the chain, or both (shuttle)")
    drum_spacing_m: float = Field(12.0, ge=0, le=20, description="distance between drum centres L_sh")
    front_drum_share: float = Field(0.5, ge=0, le=1, description="share of the cut loaded by the front drum")
    loading_zone_width_m: float = Field(1.8, ge=0.5, le=2.5, description="width w of each drum's loading zone")
    drum_diameter_mm: float = Field(1800.0, ge=1400, le=2500)
    vane_diameter_mm: float = Field(1400.0, gt=0, le=2500)
    hub_diameter_mm: float = Field(1000.0, gt=0, le=2500)
    vane_helix_angle_deg: float = Field(20.0, ge=10, le=30)
    vane_heads: int = Field(3, ge=2, le=4)
    coal_vane_friction_deg: float = Field(24.70, ge=15, le=35)
    filled_angle_deg: float = Field(180.0, ge=90, le=360)
    pulsation: bool = Field(False, description="vane pulsation of the loading rate (off by default)")
    discharge_window_deg: float = Field(90.0, ge=30, le=120)
    pulsation_phase_deg: float = Field(0.0, ge=-360, le=360)

    @model_validator(mode="after")
    def _hub_inside_vane(self):
        if self.hub_diameter_mm >= self.vane_diameter_mm:
            raise ValueError("hub_diameter_mm|must be smaller than vane_diameter_mm")
        if self.vane_diameter_mm > self.drum_diameter_mm:
            raise ValueError("vane_diameter_mm|must not exceed drum_diameter_mm")
        return self


class Conveyor(_Section):
    """Armoured face conveyor: pans, chain, flights, sprockets (T5 and estimates)."""

    pan_inner_width_m: float = Field(1.0, ge=0.3, le=2.0)
    pan_length_m: float = Field(1.75, ge=0.5, le=3.0)
    pan_height_m: float = Field(0.37, ge=0.25, le=0.6)
    chain_wire_diameter_mm: float = Field(48.0, ge=14, le=70)
    chain_pitch_mm: float = Field(152.0, ge=50, le=250)
    chain_count: int = Field(2, ge=1, le=3)
    chain_mass_kg_per_m: float = Field(160.0, ge=20, le=400, description="q1: chain + flights, one strand")
    chain_breaking_load_kn: float = Field(2890.0, ge=100, le=6000, description="per chain")
    chain_load_share_factor: float = Field(0.85, ge=0.5, le=1)
    sprocket_teeth: int = Field(7, ge=5, le=12)
    wrap_angle_deg: float = Field(180.0, ge=90, le=220)
    inter_pan_angle_deg: float = Field(1.0, ge=0, le=3)
    vertical_bend_angle_rad: float = Field(0.1, ge=0, le=0.3)
    pretension_kn: float = Field(50.0, ge=5, le=400)
    fill_factor: float = Field(0.9, ge=0.5, le=1)
    surcharge_angle_deg: float = Field(20.0, ge=0, le=40)
    trough_capacity_kg_per_m: float | None = Field(
        None, gt=0, le=5000, description="q_max; derived from the trough geometry when absent"
    )
    flight_height_m: float = Field(0.14, ge=0.08, le=0.25, description="h_f, flight height above the pan deck "
                                   "(flight-spill closure: M* + delta/2 = rho_b b_p h_f)")


class Resistance(_Section):
    """Friction coefficients and modelling options of the running resistance (§4)."""

    chain_pan_friction: float = Field(0.35, ge=0.1, le=0.6)
    coal_pan_friction: float = Field(0.46, ge=0.1, le=0.9)
    lateral_pressure_coefficient: float = Field(0.35, ge=0, le=1)
    lateral_height_mode: LateralHeightMode = _mode(LateralHeightMode, LateralHeightMode.BED)
    bend_model: BendModel = _mode(BendModel, BendModel.SIMPLIFIED)
    bend_tension_with_coal: bool = Field(True, description="T_lb includes the coal (physical) or chain only (paper)")
    chain_link_friction: float = Field(0.35, ge=0, le=0.6)
    bearing_friction: float = Field(0.008, ge=0, le=0.05)
    bearing_diameter_m: float = Field(0.25, ge=0.05, le=0.6)
    tail_wheel_model: TailWheelModel = _mode(TailWheelModel, TailWheelModel.EXPLICIT)
    tail_wheel_coefficient: float = Field(1.05, ge=1.0, le=1.2)


class Drives(_Section):
    """Drive motors (T5: SGZ1000/3×1000)."""

    drive_count: int = Field(3, ge=1, le=4)
    head_drive_count: int = Field(2, ge=0, le=4)
    drive_rated_power_kw: float = Field(1000.0, gt=0, le=5000)
    drive_efficiency: float = Field(0.85, ge=0.5, le=1)
    spare_power_coefficient: float = Field(1.2, ge=1.0, le=1.5)
    drive_split: DriveSplit = _mode(DriveSplit, DriveSplit.SHARED)
    spare_power_in_energy: bool = Field(False, description="paper: energy multiplied by the spare-power coefficient")
    # drive train and supply, for logs of VFD frequency and motor current (docs/calibration.md); unset: not known
    motor_pole_pairs: int | None = Field(None, ge=1, le=12, description="p: synchronous speed f/p [r/s]")
    gear_ratio: float | None = Field(None, ge=1, le=500, description="i: motor speed / sprocket speed")
    sprocket_radius_m: float | None = Field(None, gt=0.05, le=1.0, description="r: chain travel per sprocket "
                                            "radian; unset: half the sprocket pitch diameter D")
    motor_voltage_v: float | None = Field(None, gt=0, le=20000, description="U, line-to-line, for P = sqrt(3) U I cos phi")
    motor_power_factor: float | None = Field(None, gt=0, le=1, description="cos phi, for P = sqrt(3) U I cos phi")

    @model_validator(mode="after")
    def _head_le_total(self):
        if self.head_drive_count > self.drive_count:
            raise ValueError("head_drive_count|must not exceed drive_count")
        return self


class Numerics(_Section):
    """Grid and time stepping of the coal-flow solver (§3.2)."""

    grid_dx_m: float = Field(0.25, ge=0.02, le=1.0, description="cell width; vane pulsation needs Δt ≤ 1/(8 f_p)")
    cfl_number: float = Field(1.0, gt=0, le=1.0)
    scheme: Scheme = _mode(Scheme, Scheme.UPWIND)
    clearance: bool = False
    output_interval_s: float = Field(5.0, gt=0, le=600, description="load-map frame interval")


class Speeds(_Section):
    """Operating point (T8 original: 6 m/min, 40 m/min, 35 r/min)."""

    haulage_speed_m_per_min: float = Field(6.0, gt=0, le=30.4, description="v_q (T5 limit 30.4 m/min)")
    chain_speed_m_per_min: float = Field(40.0, gt=0, le=150.0, description="v_j")
    drum_speed_r_per_min: float = Field(35.0, gt=0, le=53.6, description="n (T5 limit 53.6 r/min)")


class Limits(_Section):
    """Physical check limits and which of them act as optimisation constraints (§6)."""

    chain_safety_factor_min: float = Field(3.0, ge=1.0, le=6.0)
    use_capacity_constraint: bool = True
    use_power_constraint: bool = True
    use_tension_constraint: bool = True
    use_drum_constraint: bool = False
    pass_time_goal_min: float | None = Field(None, gt=0, le=10000)
    production_goal_t_per_h: float | None = Field(None, gt=0, le=20000)
    sa_min_mm2: float = Field(2500.0, ge=0, le=1e6)
    sa_max_mm2: float = Field(10000.0, gt=0, le=1e6)

    @model_validator(mode="after")
    def _sa_order(self):
        if self.sa_min_mm2 >= self.sa_max_mm2:
            raise ValueError("sa_min_mm2|must be smaller than sa_max_mm2")
        return self


class Lump(_Section):
    """Lump-coal area model (§5)."""

    model: LumpModel = _mode(LumpModel, LumpModel.TABLE10_LAW)
    sa_target_mm2: float = Field(2500.0, gt=0, le=1e6)
    line_spacing_mm: float = Field(70.0, ge=40, le=100)
    collapse_angle_deg: float = Field(60.0, ge=30, le=80)
    lump_multiplier: float = Field(2.0, ge=1, le=3)


Bounds = Annotated[list[float], Field(min_length=2, max_length=2, description="[low, high]")]


class Optimization(_Section):
    """Decision-variable bounds, energy model and optimiser settings (§6–§8)."""

    haulage_speed_bounds_m_per_min: Bounds = [2.0, 7.0]
    chain_speed_bounds_m_per_min: Bounds = [30.0, 100.0]
    drum_speed_bounds_r_per_min: Bounds = [30.0, 50.0]
    snake_haulage_speed_bounds_m_per_min: Bounds = Field(
        [1.0, 3.0], description="cycle optimisation: v_q of the snake and wedge stages (est.; 3 m/min in cut-outs, "
                                "Trackemas & Peng)")
    cleanup_haulage_speed_bounds_m_per_min: Bounds = Field(
        [4.0, 20.0], description="cycle optimisation: v_q of the unidirectional cleanup run (est.)")
    target_fill_bounds: Bounds = Field(
        [0.5, 1.0], description="cycle optimisation, load-following: target fill ψ_t [-], inside (0, 1]")
    energy_model: EnergyModel = _mode(EnergyModel, EnergyModel.QUASI_STEADY)
    algorithm: Algorithm = _mode(Algorithm, Algorithm.ARSBX)
    parameter_set: ParameterSet = _mode(ParameterSet, ParameterSet.ARSBX_REFERENCE)
    population_size: int = Field(100, ge=4, le=10000)
    generations: int = Field(200, ge=1, le=100000)
    seed: int = Field(0, ge=0, le=2**32 - 1)
    rotation_normalise: bool = False
    clamp_order: ClampOrder = _mode(ClampOrder, ClampOrder.CLAMP_PM_CLAMP)
    original_haulage_speed_m_per_min: float = Field(6.0, gt=0, le=30.4)
    original_chain_speed_m_per_min: float = Field(40.0, gt=0, le=150.0)
    original_drum_speed_r_per_min: float = Field(35.0, gt=0, le=53.6)

    @model_validator(mode="after")
    def _check(self):
        limits = {
            "haulage_speed_bounds_m_per_min": 30.4,
            "chain_speed_bounds_m_per_min": 150.0,
            "drum_speed_bounds_r_per_min": 53.6,
            "snake_haulage_speed_bounds_m_per_min": 30.4,
            "cleanup_haulage_speed_bounds_m_per_min": 30.4,
            "target_fill_bounds": 1.0,
        }
        for key, hi in limits.items():
            lo_v, hi_v = getattr(self, key)
            if not (0 < lo_v < hi_v <= hi):
                raise ValueError(f"{key}|must satisfy 0 < low < high <= {hi}, got {[lo_v, hi_v]}")
        if self.population_size % 2:
            raise ValueError("population_size|must be even")
        return self


class Rsm(_Section):
    """Response-surface design settings (§9)."""

    center_points: int = Field(1, ge=1, le=20)


class CycleStage(_Section):
    """One stage of a ``custom`` cycle (docs/model.md §14). Omitted speeds take the scenario's."""

    kind: StageKind = _mode(StageKind, StageKind.CUT)
    name: str | None = Field(None, max_length=80, description="label in tables (default: kind and positions)")
    from_m: float | None = Field(None, ge=0, le=600, description="shearer position at the start (idle: optional)")
    to_m: float | None = Field(None, ge=0, le=600, description="shearer position at the end (not for idle)")
    haulage_speed_m_per_min: float | None = Field(None, gt=0, le=30.4, description="v_q (T5 limit 30.4 m/min)")
    drum_speed_r_per_min: float | None = Field(None, gt=0, le=53.6, description="n (T5 limit 53.6 r/min)")
    chain_speed_m_per_min: float | None = Field(
        None, gt=0, le=150.0, description="v_j of this stage (per-stage schedule only)")
    web_fraction: float | None = Field(None, ge=0, le=1, description="constant web fraction ω over the stage")
    web_knots: list[Annotated[list[float], Field(min_length=2, max_length=2)]] | None = Field(
        None, min_length=1, description="[[position_m, ω], ...]: ω linear in shearer position between knots")
    duration_s: float | None = Field(None, ge=0, le=86400, description="idle time (idle stages only)")

    @model_validator(mode="after")
    def _consistent(self):
        if self.kind is StageKind.IDLE:
            if self.duration_s is None:
                raise ValueError("duration_s|an idle stage needs its duration")
            for key in ("to_m", "haulage_speed_m_per_min", "web_fraction", "web_knots"):
                if getattr(self, key) is not None:
                    raise ValueError(f"{key}|does not apply to an idle stage (the shearer stands still)")
            return self
        if self.duration_s is not None:
            raise ValueError("duration_s|applies to idle stages only (a moving stage lasts |to - from|/v_q)")
        if self.from_m is None or self.to_m is None:
            raise ValueError(f"{'from_m' if self.from_m is None else 'to_m'}|a moving stage needs from_m and to_m")
        if self.from_m == self.to_m:
            raise ValueError("to_m|must differ from from_m for a moving stage")
        if self.web_fraction is not None and self.web_knots is not None:
            raise ValueError("web_knots|give either web_fraction or web_knots, not both")
        for x, w in self.web_knots or ():
            if not (0.0 <= w <= 1.0 and 0.0 <= x <= 600.0 and math.isfinite(x)):
                raise ValueError(f"web_knots|each knot is [position_m in [0, 600], ω in [0, 1]], got {[x, w]}")
        return self


class Cycle(_Section):
    """Cut cycles and chain-speed schedules (docs/model.md §14)."""

    kind: CycleKind = _mode(CycleKind, CycleKind.BIDIRECTIONAL)
    stages: list[CycleStage] = Field(default_factory=list, description="the stage list of a custom cycle")
    snake_speed_ratio: float = Field(0.3, gt=0, le=1, description="snake and wedge speed / v_q (US practice 0.3)")
    cleanup_speed_m_per_min: float | None = Field(
        None, gt=0, le=30.4, description="unidirectional return run; default 2 v_q capped at 30.4 m/min")
    reversal_time_s: float = Field(60.0, ge=0, le=3600, description="idle time at each reversal (est.)")
    chain_speed_schedule: ScheduleKind = _mode(ScheduleKind, ScheduleKind.CONSTANT)
    cut_chain_speed_m_per_min: float | None = Field(None, gt=0, le=150.0, description="per-stage: cut stages")
    snake_chain_speed_m_per_min: float | None = Field(None, gt=0, le=150.0, description="per-stage: snake stages")
    cleanup_chain_speed_m_per_min: float | None = Field(None, gt=0, le=150.0, description="per-stage: cleanup")
    idle_chain_speed_m_per_min: float | None = Field(None, gt=0, le=150.0, description="per-stage: idle stages")
    target_fill: float = Field(0.9, gt=0, le=1, description="load-following: steady load <= target_fill q_max")
    chain_acceleration_m_per_s2: float = Field(0.05, gt=0, le=5, description="load-following ramp limit (est.)")
    chain_speed_min_m_per_min: float = Field(30.0, gt=0, le=150.0, description="load-following lower limit")
    chain_speed_max_m_per_min: float = Field(100.0, gt=0, le=150.0, description="load-following upper limit")
    ramp_piece_s: float = Field(1.0, gt=0, le=60, description="ramps as piecewise-constant pieces of this length")

    @model_validator(mode="after")
    def _consistent(self):
        if self.chain_speed_min_m_per_min >= self.chain_speed_max_m_per_min:
            raise ValueError("chain_speed_min_m_per_min|must be smaller than chain_speed_max_m_per_min")
        if self.kind is CycleKind.CUSTOM and not self.stages:
            raise ValueError("stages|a custom cycle needs its stage list ([[cycle.stages]] tables)")
        if self.kind is not CycleKind.CUSTOM and self.stages:
            raise ValueError(f"stages|apply to kind = \"custom\" only (kind is \"{self.kind.value}\")")
        if self.chain_speed_schedule is not ScheduleKind.PER_STAGE:
            for key in ("cut_chain_speed_m_per_min", "snake_chain_speed_m_per_min", "cleanup_chain_speed_m_per_min",
                        "idle_chain_speed_m_per_min"):
                if getattr(self, key) is not None:
                    raise ValueError(f"{key}|applies to chain_speed_schedule = \"per-stage\" only")
            for i, st in enumerate(self.stages):
                if st.chain_speed_m_per_min is not None:
                    raise ValueError(f"stages.chain_speed_m_per_min|stage {i + 1}: a stage chain speed applies to "
                                     f"chain_speed_schedule = \"per-stage\" only")
        return self


class Scenario(_Section):
    """A complete scraperflow scenario. Defaults: the 340 m case-study face of docs/model.md."""

    schema_version: Literal[1, 2] = SCENARIO_SCHEMA_VERSION
    name: str = "case-study-340m"
    description: str = "Lu et al. (2025) case-study face (Tables 5/6) with docs/model.md §11 defaults"
    face: Face = Face()
    coal: Coal = Coal()
    shearer: Shearer = Shearer()
    conveyor: Conveyor = Conveyor()
    resistance: Resistance = Resistance()
    drives: Drives = Drives()
    numerics: Numerics = Numerics()
    speeds: Speeds = Speeds()
    limits: Limits = Limits()
    lump: Lump = Lump()
    optimization: Optimization = Optimization()
    rsm: Rsm = Rsm()
    cycle: Cycle = Cycle()

    @field_validator("schema_version", mode="after")
    @classmethod
    def _current_schema(cls, v: int) -> int:
        return SCENARIO_SCHEMA_VERSION  # older readable versions are migrated (removed keys are refused first)

    @model_validator(mode="after")
    def _cross_checks(self):
        if self.numerics.grid_dx_m > self.shearer.loading_zone_width_m / 4 + 1e-12:
            raise ValueError(
                "numerics.grid_dx_m|must be <= shearer.loading_zone_width_m/4 "
                f"= {self.shearer.loading_zone_width_m / 4:g} m (got {self.numerics.grid_dx_m:g} m)"
            )
        if self.shearer.drum_spacing_m >= self.face.length_m:
            raise ValueError("shearer.drum_spacing_m|must be smaller than face.length_m")
        if self.face.snake_length_m > self.face.length_m:
            raise ValueError("face.snake_length_m|must not exceed face.length_m")
        if self.coal.spill_dispersion is SpillDispersion.COMPARTMENT:
            if self.coal.transport_model is not TransportModel.FLIGHT_SPILL:
                raise ValueError("coal.spill_dispersion|\"compartment\" applies the flight spill between "
                                 "compartments; it needs coal.transport_model = \"flight_spill\"")
            n_p = 1.0 / self.numerics.grid_dx_m
            if abs(n_p - round(n_p)) > 1e-9 or self.numerics.cfl_number != 1.0:
                raise ValueError("coal.spill_dispersion|\"compartment\" needs numerics.cfl_number = 1 and a "
                                 "numerics.grid_dx_m [m] that divides the 1 m flight pitch")
        return self


def flight_spill_loads_kg_per_m(s: "Scenario") -> tuple[float, float]:
    """(M*, δ) of the flight-spill closure [kg/m]: the given keys, or the DEM calibration scaled to the face.

    Notes
    -----
    The DEM calibration (:data:`SPILL_CALIBRATION`, docs/dem.md) gives M* = 0 (on its bound) and
    δ = 339.6 kg/m on a deck whose flights hold ρ_b b_p h_f = 118.0 kg/m. Both are loads of one
    flight compartment, so a face takes them in proportion to its own flight-held load:

        M* = 0,        δ = 2.878 ρ_b b_p h_f,

    i.e. δ = 382.8 kg/m on the case study (ρ_b 950 kg/m³, b_p 1.0 m, h_f 0.14 m: 133 kg/m).
    Either key, when given, replaces its derived value (a calibration of the face itself).
    """
    held_load = s.coal.bulk_density_kg_per_m3 * s.conveyor.pan_inner_width_m * s.conveyor.flight_height_m
    delta = s.coal.spill_transition_kg_per_m
    if delta is None:
        delta = DEFAULT_TRANSITION_RATIO * held_load
    held = s.coal.flight_held_load_kg_per_m
    if held is None:
        held = DEFAULT_HELD_LOAD_RATIO * held_load
    return float(held), float(delta)


# --------------------------------------------------------------------------------------------
# loading, profiles, export
# --------------------------------------------------------------------------------------------
def case_study(transport_model: TransportModel | str | None = None) -> Scenario:
    """The embedded case-study scenario (340 m face, docs/model.md §11 defaults).

    Parameters
    ----------
    transport_model : {"flight_spill", "constant_ratio"}, optional
        The coal transport (default :data:`PHYSICAL_TRANSPORT_MODEL`, the DEM-calibrated flight
        spill); "constant_ratio" gives the face with ξ = 1 (the V15 anchors, and the comparison of
        docs/optimization.md).
    """
    if transport_model is None:
        return Scenario()
    return Scenario(coal={"transport_model": TransportModel(str(transport_model))})


def _did_you_mean(loc: list[str]) -> str:
    """'; did you mean …?' for an unknown key, from the keys of its section."""
    model: type[BaseModel] = Scenario
    for part in loc[:-1]:
        field = model.model_fields.get(part)
        ann = getattr(field, "annotation", None)
        if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            return ""
        model = ann
    close = difflib.get_close_matches(loc[-1], list(model.model_fields), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _removed_keys(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` without the removed keys that had no effect (each warned); a removed key that had one is refused."""
    for (section, key), why in REMOVED_KEYS.items():
        sec = data.get(section)
        if isinstance(sec, dict) and key in sec:
            if (section, key) in REMOVED_KEYS_WITH_EFFECT:
                raise ScenarioError(f"{section}.{key}", why, text=f"{section}.{key}: {why}")
            log.warning(f"{section}.{key} ignored: {why}")
            data = {**data, section: {k: v for k, v in sec.items() if k != key}}
    return data


def _schema1_transport(data: dict[str, Any]) -> None:
    """Warn a schema-1 file that does not name its transport model which default now applies."""
    coal = data.get("coal")
    if data.get("schema_version") == 1 and not (isinstance(coal, dict) and "transport_model" in coal):
        log.warning(SCHEMA1_TRANSPORT_WARNING)


def _format_validation_error(err: ValidationError) -> ScenarioError:
    lines = []
    first = None
    for e in err.errors():
        loc = [str(p) for p in e["loc"] if not isinstance(p, int)]
        path = ".".join(loc) if loc else "scenario"
        key = loc[-1] if loc else ""
        unit = unit_of(key) if key else "-"
        msg = e["msg"].removeprefix("Value error, ")
        if "|" in msg and e["type"] == "value_error":
            sub, msg = msg.split("|", 1)
            loc = loc + sub.split(".")
            path = ".".join(loc)
            key = loc[-1]
            unit = unit_of(key)
        if e["type"] == "extra_forbidden":
            msg = "unknown key (not part of the scenario schema)" + _did_you_mean(loc)
        got = e.get("input")
        got_txt = (
            "" if e["type"] in ("extra_forbidden", "missing", "value_error") or isinstance(got, dict)
            else f" (got {got!r})"
        )
        if e["type"] == "extra_forbidden":
            unit_txt = ""
        else:
            unit_txt = f" [{unit}]" if unit != "-" else " [dimensionless]"
        lines.append(f"{path}{unit_txt}: {msg}{got_txt}")
        first = first or path
    text = lines[0] if len(lines) == 1 else "invalid scenario:\n  " + "\n  ".join(lines)
    return ScenarioError(first or "scenario", lines[0], text=text)


def scenario_from_dict(data: dict[str, Any]) -> Scenario:
    """Validate a nested mapping (as read from TOML) into a :class:`Scenario`.

    Raises
    ------
    ScenarioError
        Naming the dotted field path and its unit for every invalid value.
    """
    if isinstance(data, dict):
        data = _removed_keys(data)
        _schema1_transport(data)
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise _format_validation_error(err) from None


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Read and validate a TOML scenario file; ``None`` returns the embedded case study."""
    if path is None:
        return case_study()
    p = Path(path)
    if not p.is_file():
        raise ScenarioError("scenario", f"file not found: {p}")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ScenarioError("scenario", f"{p} is not valid TOML: {err}") from None
    return scenario_from_dict(data)


def with_speeds(scenario: Scenario, **speeds: float | None) -> Scenario:
    """Copy of ``scenario`` with some of the operating speeds replaced (input units), validated."""
    update = {k: v for k, v in speeds.items() if v is not None}
    data = scenario.model_dump()
    data["speeds"].update(update)
    return scenario_from_dict(data)


PROFILES = ("physical", "paper_faithful")


def apply_profile(scenario: Scenario, profile: str) -> Scenario:
    """Return the scenario with the modelling choices of a named profile (docs/model.md §10).

    ``physical`` leaves the scenario as it is (its defaults are the physical profile, transport
    model :data:`PHYSICAL_TRANSPORT_MODEL`); ``paper_faithful`` switches to the paper's choices:
    constant-ratio transport with ξ = 1 (the flight-spill keys cleared), lateral height "plate",
    chain-only loaded-bend tension, tail-wheel coefficient, spare power applied to energy, head
    drives only, no physical constraints, Table-7 optimiser settings, Table-10 lump law.
    """
    if profile == "physical":
        return scenario
    if profile != "paper_faithful":
        raise ScenarioError("profile", f"unknown profile {profile!r}; choose one of {', '.join(PROFILES)}")
    data = scenario.model_dump()
    data["coal"].update(transport_model="constant_ratio", coal_velocity_ratio=1.0,
                        **{key: None for key in FLIGHT_SPILL_KEYS})
    data["resistance"].update(
        lateral_height_mode="plate", bend_tension_with_coal=False, tail_wheel_model="coefficient"
    )
    data["drives"].update(spare_power_in_energy=True, drive_split="head")
    data["limits"].update(
        use_capacity_constraint=False,
        use_power_constraint=False,
        use_tension_constraint=False,
        use_drum_constraint=False,
    )
    data["optimization"].update(parameter_set="arsbx_paper_table7")
    data["lump"].update(model="table10_law")
    data["name"] = f"{scenario.name} (paper_faithful)"
    return scenario_from_dict(data)
