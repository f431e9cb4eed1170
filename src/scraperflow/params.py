"""SI parameter sets and modelling modes of the physics (docs/model.md §2–§6).

Frozen dataclasses in SI that the physics functions take, and the modes (``Enum``) that select
between model variants. Nothing here knows the scenario file: :mod:`scraperflow.adapter`
builds these from a :class:`~scraperflow.scenario.Scenario` once, at the edge. No I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # a runtime import would cycle through scraperflow.coalflow
    from scraperflow.coalflow.transport import FlightSpill

G_M_PER_S2 = 9.81  # standard gravity used throughout [m/s²]


# --------------------------------------------------------------------------------------------
# modes: each a closed set, chosen once at the edge (an unknown value fails at load time)
# --------------------------------------------------------------------------------------------
class StageKind(StrEnum):
    """What the shearer does during a stage of a cut cycle (MODEL §14)."""

    CUT = "cut"  # full web (ω = 1 except where already cut)
    SNAKE = "snake"  # sumping into the next web along the snake: the wedge
    CLEANUP = "cleanup"  # no new web, or the wedge's remaining triangle
    IDLE = "idle"  # shearer stopped (reversal, waiting); the conveyor keeps running


class StageRole(StrEnum):
    """Which speeds of a cycle optimisation a stage runs at (the speed types of ``optimize --cycle``)."""

    CUT = "cut"  # cut v_q, cut v_j
    SNAKE = "snake"  # snake v_q and v_j: the snake in and the wedge cleanup behind it
    RUN_THROUGH = "run_through"  # back through the sumped section: cut v_q, cleanup v_j
    CLEANUP = "cleanup"  # a return run without new web: cleanup v_q and v_j
    IDLE = "idle"  # a reversal: cleanup v_j


class CycleName(StrEnum):
    """The built-in cycles."""

    BIDIRECTIONAL = "bidirectional"
    UNIDIRECTIONAL = "unidirectional"


class CycleKind(StrEnum):
    """``cycle.kind`` of the scenario: a built-in cycle or the scenario's own stage list."""

    BIDIRECTIONAL = "bidirectional"
    UNIDIRECTIONAL = "unidirectional"
    CUSTOM = "custom"


class ShearerDirection(StrEnum):
    """Shearer travel relative to the loaded strand (docs/model.md §1)."""

    AGAINST = "against"  # σ = −1, toward the tail
    WITH = "with"  # σ = +1, toward the head
    BOTH = "both"  # one pass of a shuttle cycle: mean of σ = ±1

    @property
    def sigmas(self) -> tuple[int, ...]:
        """The travel signs σ evaluated for this setting."""
        return {ShearerDirection.AGAINST: (-1,), ShearerDirection.WITH: (1,), ShearerDirection.BOTH: (1, -1)}[self]


class LateralHeightMode(StrEnum):
    """Height h of the coal against the side walls (§4.1)."""

    BED = "bed"  # h = min(M/(ρ_b b_p), h_cap)
    PLATE = "plate"  # h = h_plate where M > 0 (paper)


class BendModel(StrEnum):
    """Snake- and vertical-bend resistance (§4.2–§4.4)."""

    SIMPLIFIED = "simplified"
    PAN_BY_PAN = "pan_by_pan"


class TailWheelModel(StrEnum):
    """Tension across the tail (return) wheel (§4.6)."""

    EXPLICIT = "explicit"  # S3 = S2 (1 + c_w)/(1 − c_w)
    COEFFICIENT = "coefficient"  # S3 = K2 S2 (paper (56))


class DriveSplit(StrEnum):
    """Where the traction acts (§4.6)."""

    SHARED = "shared"  # N_h head and N_t tail drives, equal load sharing
    HEAD = "head"  # all traction at the head


class Scheme(StrEnum):
    """Finite-volume scheme of the coal flow (§3.2)."""

    UPWIND = "upwind"
    PAPER_FTFS = "paper_ftfs"  # the paper's (29): unstable, for demonstration only


class EnergyModel(StrEnum):
    """Energy source of the optimiser (§6.2)."""

    QUASI_STEADY = "quasi_steady"  # the closed-form event solution (fast, exact to V8)
    DYNAMIC = "dynamic"  # the finite-volume model, one pass per point (slow)
    RSM_TABLE11 = "rsm_table11"  # the paper's response surface


class TransportModel(StrEnum):
    """How the coal moves on the chain (§3.1, §3.5)."""

    CONSTANT_RATIO = "constant_ratio"  # f(M) = ξ v_j M
    FLIGHT_SPILL = "flight_spill"  # f(M) = v_j [M − (1 − β) G(M)]: the surcharge slides back over the flights


class SpillDispersion(StrEnum):
    """Where the flight spill is applied (§3.5, "Not in the model" decision rule; docs/dem.md).

    ``none``: between the cells of the grid (the continuum closure). ``compartment``: between
    flight compartments of one pitch in the chain frame, one-sided (a dispersion
    D ≈ p_f (1 − β) v_j / 2 behind the flights, nothing ahead of them); finite volumes only.
    """

    NONE = "none"
    COMPARTMENT = "compartment"


class LumpModel(StrEnum):
    """Lump-coal area model (§5)."""

    TABLE10_LAW = "table10_law"
    CUTTING_SECTION = "cutting_section"


class Algorithm(StrEnum):
    """Optimisation algorithm (§7)."""

    ARSBX = "arsbx"  # NSGA-II-ARSBX (PlatEMO reference)
    SBX_ONLY = "sbx_only"  # the same loop with ps ≡ 1 (SBX only)
    NSGA2 = "nsga2"  # pymoo's stock NSGA-II


class ParameterSet(StrEnum):
    """Named ARSBX operator settings (§7.8)."""

    ARSBX_REFERENCE = "arsbx_reference"
    ARSBX_PAPER_TABLE7 = "arsbx_paper_table7"


class ClampOrder(StrEnum):
    """Order of clamping and polynomial mutation (§7.5)."""

    CLAMP_PM_CLAMP = "clamp_pm_clamp"
    REFERENCE = "reference"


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
    lateral_height_mode: LateralHeightMode
    bend_model: BendModel
    bend_tension_with_coal: bool
    pan_length_m: float  # l
    inter_pan_angle_rad: float  # α′
    vertical_bend_angle_rad: float  # β_v
    pretension_n: float  # S_pre
    sprocket_diameter_m: float  # D
    wrap_angle_rad: float  # α_w
    wheel_coefficient: float  # c_w
    tail_wheel_model: TailWheelModel
    tail_wheel_coefficient: float  # K2
    drive_count: int  # N_d
    head_drive_count: int  # N_h
    drive_split: DriveSplit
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
    scheme: Scheme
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
    transport_model: TransportModel = TransportModel.CONSTANT_RATIO
    flight_spill: FlightSpill | None = None  # the closure when transport_model = flight_spill

    def __post_init__(self):
        if self.transport_model is TransportModel.FLIGHT_SPILL and self.flight_spill is None:
            raise ValueError("transport_model = flight_spill needs its closure (flight_spill)")

    @property
    def closure(self) -> FlightSpill:
        """The flux closure of either model (constant ratio as β = ξ, M* = δ = 0)."""
        from scraperflow.coalflow.transport import FlightSpill

        if self.transport_model is TransportModel.FLIGHT_SPILL:
            return self.flight_spill
        return FlightSpill.constant_ratio(self.coal_velocity_ratio)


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


@dataclass(frozen=True)
class LumpParams:
    """Lump-coal area model and its inputs in SI (docs/model.md §5)."""

    model: LumpModel
    vane_heads: int  # N
    line_spacing_m: float  # t_l
    drum_diameter_m: float  # D_c
    vane_helix_angle_rad: float  # p
    collapse_angle_rad: float  # ψ
    lump_multiplier: float  # X


@dataclass(frozen=True)
class DriveTrain:
    """Drive train and supply of the conveyor, as far as the scenario gives them (None: not given).

    Attributes
    ----------
    pole_pairs : int or None
        p [-].
    gear_ratio : float or None
        i, motor speed / sprocket speed [-].
    sprocket_radius_m : float
        r [m] (default D/2).
    voltage_v, power_factor : float or None
        U line-to-line [V], cos φ [-].

    Notes
    -----
    Chain speed of a VFD output frequency f (slip neglected): v_j = f/p · 2π r / i [m/s].
    Electrical input of a motor current I: P = √3 U I cos φ [W].
    """

    pole_pairs: int | None
    gear_ratio: float | None
    sprocket_radius_m: float
    voltage_v: float | None
    power_factor: float | None
