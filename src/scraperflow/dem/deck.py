"""LIGGGHTS input deck for a straight section of the face conveyor (standard library + numpy).

The case is an open trough along x: a pan of inner width ``b_p`` on ``z = 0``, two side walls,
a tail wall at ``x = 0`` and a discharge face at ``x = L`` that counts and deletes the coal that
leaves (``fix massflow/mesh ... delete_atoms yes``). The coal is carried either by a chain of
thin steel flights moving at the chain speed (``"afc"``, default; ``fix move/mesh ... linear``)
or by the pan itself acting as a belt (``"belt"``; ``surface_vel``). The shearer is an
insertion box that is re-placed every ``segment_s`` along the trough at the haulage speed;
each segment tops the inserted mass up to the cumulative target ``Q·t`` (LIGGGHTS truncates a
mass target to whole particles, silently; see docs/dem.md).

Materials follow the paper's Tables 1–2 (Hertz–Mindlin with the constant-directional-torque
rolling friction); the coal shear modulus is reduced to 1e7 Pa by default (the usual device to
allow a practical time step; the real 0.38 GPa is available with ``modulus="real"``).

References
----------
Lu Q. et al. (2025), *Appl. Sci.* 15(13), 7366, Tables 1, 2 (materials, contacts).
LIGGGHTS-PUBLIC 3.8.0 manual: pair gran, fix wall/gran, fix insert/rate/region,
fix massflow/mesh, fix move/mesh, gran rolling_friction cdt.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from scraperflow.errors import InputError

GRAVITY_M_PER_S2 = 9.81
#: Upper bound of Young's modulus LIGGGHTS accepts without ``hard_particles yes`` [Pa].
SOFT_MODULUS_LIMIT_PA = 1e9


def field_unit(name: str) -> str:
    """Unit of a :class:`DemCase` field from its suffix (``duration_s`` -> ``"s"``)."""
    for suffix, unit in (("_kg_per_s", "kg/s"), ("_m_per_s", "m/s"), ("_kg_per_m3", "kg/m³"), ("_pa", "Pa"),
                         ("_m", "m"), ("_s", "s")):
        if name.endswith(suffix):
            return unit
    return "-"


class DemCaseError(InputError):
    """A DEM case that cannot be built (source outside the trough, bad sizes, ...).

    Parameters
    ----------
    field : str
        The :class:`DemCase` field at fault (``"duration_s"``); the CLI names the option that
        sets it instead. May be omitted (one argument: the message only).
    message : str
        What is wrong, without the field name.
    """

    def __init__(self, field: str, message: str | None = None):
        if message is None:
            field, message = "", field
        self.field, self.message = field, message
        super().__init__(f"{field} [{field_unit(field)}]: {message}" if field else message)


# --------------------------------------------------------------------------------------------
# materials (Tables 1-2)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Materials:
    """Hertz–Mindlin material and contact parameters of coal and steel.

    Defaults are the paper's Tables 1–2; the "kinetic friction" column of Table 2 is EDEM's
    rolling friction and is used as the CDT rolling-friction coefficient.

    Parameters
    ----------
    coal_density_kg_per_m3 : float
        Particle density ρ [kg/m³] (T1: 1430).
    coal_shear_modulus_pa : float
        Real shear modulus G [Pa] (T1: 0.38 GPa).
    coal_poisson_ratio : float
        ν [-] (T1: 0.3).
    steel_youngs_modulus_pa, steel_poisson_ratio : float
        Steel E [Pa] (T1: 190 GPa) and ν [-] (T1: 0.36).
    restitution_coal_coal, restitution_coal_steel : float
        Coefficients of restitution [-] (T2: 0.53, 0.65).
    friction_coal_coal, friction_coal_steel : float
        Sliding friction [-] (T2 static: 0.329, 0.46).
    rolling_friction_coal_coal, rolling_friction_coal_steel : float
        Rolling friction [-] (T2 "kinetic": 0.036, 0.032).
    modulus : {"reduced", "real"}
        ``"reduced"`` uses ``reduced_shear_modulus_pa`` for coal and 1e9 Pa for steel;
        ``"real"`` uses the table values and ``hard_particles yes``.
    reduced_shear_modulus_pa : float
        Coal shear modulus of the reduced model [Pa] (default 1e7).
    """

    coal_density_kg_per_m3: float = 1430.0
    coal_shear_modulus_pa: float = 0.38e9
    coal_poisson_ratio: float = 0.3
    steel_youngs_modulus_pa: float = 190e9
    steel_poisson_ratio: float = 0.36
    restitution_coal_coal: float = 0.53
    restitution_coal_steel: float = 0.65
    friction_coal_coal: float = 0.329
    friction_coal_steel: float = 0.46
    rolling_friction_coal_coal: float = 0.036
    rolling_friction_coal_steel: float = 0.032
    modulus: Literal["reduced", "real"] = "reduced"
    reduced_shear_modulus_pa: float = 1e7

    def shear_modulus_pa(self) -> float:
        """Coal shear modulus used in the run [Pa]."""
        return self.reduced_shear_modulus_pa if self.modulus == "reduced" else self.coal_shear_modulus_pa

    def coal_youngs_modulus_pa(self) -> float:
        """Coal Young's modulus E = 2G(1 + ν) used in the run [Pa]."""
        return 2.0 * self.shear_modulus_pa() * (1.0 + self.coal_poisson_ratio)

    def steel_modulus_pa(self) -> float:
        """Steel Young's modulus used in the run [Pa]."""
        if self.modulus == "reduced":
            return min(self.steel_youngs_modulus_pa, SOFT_MODULUS_LIMIT_PA)
        return self.steel_youngs_modulus_pa

    def hard_particles(self) -> bool:
        """Whether a modulus exceeds LIGGGHTS' soft limit (needs ``hard_particles yes``)."""
        return max(self.coal_youngs_modulus_pa(), self.steel_modulus_pa()) > SOFT_MODULUS_LIMIT_PA


#: The paper's Tables 1–2 with the reduced coal shear modulus (default of every DEM case).
PAPER_MATERIALS = Materials()


def rayleigh_time_s(radius_m: float, density_kg_per_m3: float, shear_modulus_pa: float,
                    poisson_ratio: float) -> float:
    """Rayleigh time of a sphere [s].

    Notes
    -----
    T_R = π r √(ρ/G) / (0.1631 ν + 0.8766)  (Li, Xu & Thornton 2005).
    """
    return math.pi * radius_m * math.sqrt(density_kg_per_m3 / shear_modulus_pa) / (
        0.1631 * poisson_ratio + 0.8766
    )


def primes_above(start: int, count: int) -> list[int]:
    """The ``count`` smallest primes greater than ``start`` (LIGGGHTS seeds must be primes > 10000)."""
    out: list[int] = []
    n = max(int(start), 10000) + 1
    while len(out) < count:
        if n % 2 and all(n % d for d in range(3, int(math.isqrt(n)) + 1, 2)):
            out.append(n)
        n += 1
    return out


# --------------------------------------------------------------------------------------------
# the case
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DemCase:
    """A DEM section of the face conveyor: geometry, transport, feed, particles, outputs.

    Parameters
    ----------
    length_m : float
        Trough length L [m] (tail wall at 0, discharge at L).
    pan_width_m, wall_height_m : float
        Pan inner width b_p [m] and side/tail wall height [m].
    conveyor : {"afc", "belt"}
        Flight chain on a fixed pan, or the pan as a belt.
    chain_speed_m_per_s : float
        Chain (or belt) speed v_j [m/s].
    flight_spacing_m, flight_height_m, flight_gap_m : float
        Flight pitch, height and clearance to pan and walls [m] (AFC only).
    haulage_speed_m_per_s : float
        Shearer haulage speed v_q [m/s].
    direction : {+1, -1}
        σ: +1 shearer travels toward the head (with the chain), −1 toward the tail.
    source_start_m : float
        Centre of the loading zone at t = 0 [m].
    source_width_m : float
        Length of the loading zone along x [m].
    feed_rate_kg_per_s : float
        Cutting mass rate Q [kg/s].
    feed_end_s : float
        Time the feed stops or steps [s] (``inf``: Q during the whole run).
    feed_rate_after_kg_per_s : float
        Feed after ``feed_end_s`` [kg/s]: 0 a feed stop, else a feed step to this rate.
    particle_radius_m : float
        Nominal radius r [m]; sizes ``radius_factors · r`` with ``mass_fractions``.
    duration_s : float
        Physical time simulated [s].
    segment_s : float
        Re-placement interval of the source box [s].
    sensor_interval_s, dump_interval_s : float
        Output interval of the sensor file and of the particle dumps [s].
    sensor_windows_m : tuple of (x0, x1)
        Sensor windows along the trough [m].
    source_bottom_m, source_speed_m_per_s : float
        Height of the insertion box bottom above the pan [m]; downward insertion speed [m/s].
    materials : Materials
        Contact model parameters.
    timestep_factor : float
        Time step as a fraction of the Rayleigh time of the smallest sphere [-]. Default 0.2,
        the usual upper limit for Hertz contacts (LIGGGHTS' ``fix check/timestep/gran`` reports
        19.997 % of the Rayleigh time and less than 10 % of the Hertz time on the r = 0.05 m
        reference point); 0.12 until 0.3 (docs/dem.md, "Campaign wall time").
    seed : int
        Base of the prime seeds (the seeds are the primes above it).
    """

    name: str = "dem-section"
    length_m: float = 25.0
    pan_width_m: float = 1.0
    wall_height_m: float | None = None
    conveyor: Literal["afc", "belt"] = "afc"
    chain_speed_m_per_s: float = 1.0
    flight_spacing_m: float = 1.0
    flight_height_m: float = 0.15
    flight_gap_m: float = 0.01
    haulage_speed_m_per_s: float = 0.1
    direction: int = 1
    source_start_m: float = 2.0
    source_width_m: float = 1.8
    feed_rate_kg_per_s: float = 200.0
    feed_end_s: float = math.inf
    feed_rate_after_kg_per_s: float = 0.0
    particle_radius_m: float = 0.07
    radius_factors: tuple[float, ...] = (0.8, 1.0, 1.2)
    mass_fractions: tuple[float, ...] = (0.25, 0.5, 0.25)
    duration_s: float = 60.0
    segment_s: float = 0.5
    sensor_interval_s: float = 0.1
    dump_interval_s: float = 1.0
    sensor_windows_m: tuple[tuple[float, float], ...] = ((9.5, 10.5), (14.5, 15.5), (19.5, 20.5))
    source_bottom_m: float | None = None
    source_speed_m_per_s: float = 1.0
    materials: Materials = field(default_factory=Materials)
    timestep_factor: float = 0.2
    seed: int = 15485863

    def __post_init__(self) -> None:
        if self.source_bottom_m is None:
            object.__setattr__(self, "source_bottom_m", self.default_source_bottom_m())
        if self.wall_height_m is None:
            object.__setattr__(self, "wall_height_m", max(1.0, round(self.source_bottom_m + 0.3, 3)))
        _check_case(self)

    def expected_load_kg_per_m(self, coal_velocity_ratio: float = 0.85) -> float:
        """Steady load behind the source Q/(ξ v_j − σ v_q) for a guessed ξ [kg/m] (sizing only)."""
        v_rel = coal_velocity_ratio * self.chain_speed_m_per_s - self.direction * self.haulage_speed_m_per_s
        if v_rel <= 0:
            raise DemCaseError("chain_speed_m_per_s", "the coal must travel faster than the shearer (ξ v_j > σ v_q)")
        return self.feed_rate_kg_per_s / v_rel

    def default_source_bottom_m(self) -> float:
        """Insertion box bottom: above the expected bed, h = q/(0.55 ρ b_p) + 2 r_max, ≥ 0.5 m [m].

        Coal below this height counts as "on the conveyor" (the bed) in the sensor output.
        """
        q = self.expected_load_kg_per_m()
        h = q / (0.55 * self.materials.coal_density_kg_per_m3 * self.pan_width_m) + 2.0 * max(self.radii_m)
        return round(max(0.5, h), 3)

    # derived quantities -------------------------------------------------------------------
    @property
    def radii_m(self) -> tuple[float, ...]:
        """Radii of the size classes [m]."""
        return tuple(f * self.particle_radius_m for f in self.radius_factors)

    def source_centre_m(self, t_s):
        """Centre of the loading zone x_s(t) = x_s0 + σ v_q t [m]."""
        return self.source_start_m + self.direction * self.haulage_speed_m_per_s * np.asarray(t_s, float)

    def fed_mass_kg(self, t_s: float) -> float:
        """Mass the source has fed by time t, Q min(t, t_e) + Q_after max(t − t_e, 0) [kg]."""
        t = float(t_s)
        return self.feed_rate_kg_per_s * min(t, self.feed_end_s) + self.feed_rate_after_kg_per_s * max(
            t - self.feed_end_s, 0.0)

    def passage_planes_m(self) -> tuple[float, ...]:
        """Positions of the passage-curve planes: the centres of the sensor windows [m]."""
        return tuple(0.5 * (x0 + x1) for x0, x1 in self.sensor_windows_m)

    def source_box_height_m(self) -> float:
        """Insertion box height: 6 largest diameters [m] (DEM.md pitfall 3)."""
        return 6.0 * 2.0 * max(self.radii_m)

    def landing_delay_s(self) -> float:
        """Mean fall time from the middle of the insertion box onto the bed [s].

        The 1-D model deposits coal on the conveyor instantly; the DEM inserts it above.
        Drop height h = box bottom + half the box height − one nominal radius (bed ≈ one layer).
        """
        h = self.source_bottom_m + 0.5 * self.source_box_height_m() - self.particle_radius_m
        v0 = self.source_speed_m_per_s
        return (-v0 + math.sqrt(v0 * v0 + 2.0 * GRAVITY_M_PER_S2 * max(h, 0.0))) / GRAVITY_M_PER_S2

    def timestep_s(self) -> float:
        """Time step: ``timestep_factor`` × Rayleigh time of the smallest sphere, dividing every
        output interval and the segment length exactly [s]."""
        m = self.materials
        t_r = rayleigh_time_s(min(self.radii_m), m.coal_density_kg_per_m3, m.shear_modulus_pa(),
                              m.coal_poisson_ratio)
        base = self.base_interval_s()
        return base / math.ceil(base / (self.timestep_factor * t_r) - 1e-9)

    def base_interval_s(self) -> float:
        """Largest interval dividing sensor, dump and segment intervals (on a 1 ms lattice) [s]."""
        ms = [round(v * 1000) for v in (self.sensor_interval_s, self.dump_interval_s, self.segment_s)]
        return math.gcd(*ms) / 1000.0

    def n_flights(self) -> int:
        """Number of flights in the chain (covers the trough for the whole run)."""
        span = self.length_m + self.chain_speed_m_per_s * self.duration_s + self.flight_spacing_m
        return int(math.ceil(span / self.flight_spacing_m)) + 1

    def box_m(self) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """Simulation box (x, y, z) bounds [m]; symmetric in x about the trough centre so that
        a split along x cuts the trough in two; long enough to hold the moving chain."""
        reach = self.chain_speed_m_per_s * self.duration_s + 3 * self.flight_spacing_m if self.conveyor == "afc" else 2.0
        half = 0.5 * self.length_m + reach
        hw = 0.5 * self.pan_width_m + 0.3
        top = max(self.wall_height_m, self.source_bottom_m + self.source_box_height_m()) + 0.3
        return (0.5 * self.length_m - half, 0.5 * self.length_m + half), (-hw, hw), (-0.3, top)

    def to_dict(self) -> dict:
        """Every input as a JSON-able mapping (for the case manifest)."""
        d = asdict(self)
        d["feed_end_s"] = None if math.isinf(self.feed_end_s) else self.feed_end_s
        return d

    @classmethod
    def from_dict(cls, data: dict) -> "DemCase":
        """Inverse of :meth:`to_dict` (reads a manifest's ``case`` block)."""
        d = dict(data)
        d["materials"] = Materials(**d.get("materials", {}))
        d["feed_end_s"] = math.inf if d.get("feed_end_s") is None else d["feed_end_s"]
        d["radius_factors"] = tuple(d["radius_factors"])
        d["mass_fractions"] = tuple(d["mass_fractions"])
        d["sensor_windows_m"] = tuple(tuple(w) for w in d["sensor_windows_m"])
        return cls(**d)


def _check_case(c: DemCase) -> None:
    def bad(name: str, msg: str) -> None:
        raise DemCaseError(name, msg)

    for name in ("length_m", "pan_width_m", "wall_height_m", "chain_speed_m_per_s", "source_width_m",
                 "feed_rate_kg_per_s", "particle_radius_m", "duration_s", "segment_s",
                 "sensor_interval_s", "dump_interval_s", "timestep_factor", "flight_spacing_m"):
        v = getattr(c, name)
        if not (math.isfinite(v) and v > 0):
            bad(name, f"must be a positive finite number, got {v!r}")
    if not (math.isfinite(c.haulage_speed_m_per_s) and c.haulage_speed_m_per_s >= 0):
        bad("haulage_speed_m_per_s", f"must be a finite number >= 0, got {c.haulage_speed_m_per_s!r}")
    if not (math.isfinite(c.feed_rate_after_kg_per_s) and c.feed_rate_after_kg_per_s >= 0):
        bad("feed_rate_after_kg_per_s", f"must be a finite number >= 0, got {c.feed_rate_after_kg_per_s!r}")
    if c.feed_rate_after_kg_per_s > 0 and not math.isfinite(c.feed_end_s):
        bad("feed_rate_after_kg_per_s", "a feed step needs a finite feed_end_s (the time of the step)")
    if c.direction not in (1, -1):
        bad("direction", f"must be +1 or -1, got {c.direction!r}")
    if c.conveyor not in ("afc", "belt"):
        bad("conveyor", f"must be 'afc' or 'belt', got {c.conveyor!r}")
    if len(c.radius_factors) != len(c.mass_fractions) or not c.radius_factors or min(c.radius_factors) <= 0:
        bad("radius_factors", "must be positive, with as many mass_fractions")
    if abs(sum(c.mass_fractions) - 1.0) > 1e-9 or min(c.mass_fractions) <= 0:
        bad("mass_fractions", f"must be positive and sum to 1, got {c.mass_fractions}")
    r_max = max(c.radii_m)
    if c.pan_width_m < 2.2 * r_max + 2 * 1.1 * r_max:
        bad("particle_radius_m", f"the pan (width {c.pan_width_m:g} m) is too narrow for particles of radius "
                                 f"{r_max:.3g} m (the largest size class); the nominal radius must be <= "
                                 f"{c.pan_width_m / 4.4 / max(c.radius_factors):.3g} m")
    if c.conveyor == "afc" and c.flight_gap_m >= min(c.radii_m):
        bad("particle_radius_m", f"the smallest particles (radius {min(c.radii_m):.3g} m) must be larger than the "
                                 f"flight clearance {c.flight_gap_m:g} m")
    for t in (c.sensor_interval_s, c.dump_interval_s, c.segment_s):
        if abs(t * 1000 - round(t * 1000)) > 1e-6:
            bad("sensor_interval_s", f"output intervals and segment_s must be multiples of 1 ms, got {t}")
        if abs(c.duration_s / t - round(c.duration_s / t)) > 1e-6:
            bad("duration_s", f"must be a multiple of each output interval ({t:g} s), got {c.duration_s:g}")
    half = 0.5 * c.source_width_m
    for x in (c.source_centre_m(0.0), c.source_centre_m(c.duration_s)):
        if x - half < 0 or x + half > c.length_m:
            bad("duration_s", f"the loading zone [{x - half:.3g}, {x + half:.3g}] m leaves the trough "
                              f"[0, {c.length_m:g}] m during the {c.duration_s:g} s run (shearer at "
                              f"{c.haulage_speed_m_per_s:.3g} m/s); shorten the run, move the source or "
                              "lengthen the trough")
    for x0, x1 in c.sensor_windows_m:
        if not (0 <= x0 < x1 <= c.length_m):
            bad("sensor_windows_m", f"sensor window ({x0}, {x1}) must lie inside [0, {c.length_m:g}] m with x0 < x1")


# --------------------------------------------------------------------------------------------
# meshes (ASCII STL)
# --------------------------------------------------------------------------------------------
def _quad(p0, p1, p2, p3) -> list[tuple]:
    """Two triangles of the planar quad p0-p1-p2-p3 (counter-clockwise)."""
    return [(p0, p1, p2), (p0, p2, p3)]


def _rect_x(x0, x1, fixed, a0, a1, kind: str, max_len: float) -> list[tuple]:
    """Rectangle spanning x0..x1 subdivided in x into pieces no longer than ``max_len``."""
    n = max(1, int(math.ceil((x1 - x0) / max_len - 1e-9)))
    xs = np.linspace(x0, x1, n + 1)
    tris = []
    for xa, xb in zip(xs[:-1], xs[1:]):
        if kind == "z":      # horizontal plane z = fixed, y from a0..a1
            tris += _quad((xa, a0, fixed), (xb, a0, fixed), (xb, a1, fixed), (xa, a1, fixed))
        else:                # vertical plane y = fixed, z from a0..a1
            tris += _quad((xa, fixed, a0), (xb, fixed, a0), (xb, fixed, a1), (xa, fixed, a1))
    return tris


def _plane_x(x, y0, y1, z0, z1) -> list[tuple]:
    """Rectangle in the plane x = const."""
    return _quad((x, y0, z0), (x, y1, z0), (x, y1, z1), (x, y0, z1))


def stl_text(name: str, triangles: list[tuple]) -> str:
    """ASCII STL of a list of triangles ((x, y, z) × 3) with their unit normals."""
    lines = [f"solid {name}"]
    for a, b, c in triangles:
        a, b, c = (np.asarray(p, float) for p in (a, b, c))
        n = np.cross(b - a, c - a)
        n = n / np.linalg.norm(n)
        lines.append(f"  facet normal {n[0]:.6e} {n[1]:.6e} {n[2]:.6e}")
        lines.append("    outer loop")
        for p in (a, b, c):
            lines.append(f"      vertex {p[0]:.9e} {p[1]:.9e} {p[2]:.9e}")
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append(f"endsolid {name}")
    return "\n".join(lines) + "\n"


def meshes(case: DemCase) -> dict[str, str]:
    """STL texts of the case: ``pan``, ``walls`` (sides + tail), ``flights`` (AFC), ``outlet``."""
    L, hw, h = case.length_m, 0.5 * case.pan_width_m, case.wall_height_m
    seg = 1.0
    out = {
        "pan": stl_text("pan", _rect_x(0.0, L, 0.0, -hw, hw, "z", seg)),
        "walls": stl_text(
            "walls",
            _rect_x(0.0, L, -hw, 0.0, h, "y", seg) + _rect_x(0.0, L, hw, 0.0, h, "y", seg)
            + _plane_x(0.0, -hw, hw, 0.0, h),
        ),
    }
    if case.conveyor == "afc":
        g, hf, s = case.flight_gap_m, case.flight_height_m, case.flight_spacing_m
        tris = []
        for k in range(case.n_flights()):
            x = L - 0.5 * s - k * s
            tris += _plane_x(x, -hw + g, hw - g, g, g + hf)
        out["flights"] = stl_text("flights", tris)
    for i, xp in enumerate(case.passage_planes_m()):  # counted by fix massflow/mesh, never walls
        out[f"plane{i + 1}"] = stl_text(f"plane{i + 1}", _plane_x(xp, -hw + 0.005, hw - 0.005, 0.005, h - 0.005))
    (_, _), (ylo, yhi), (zlo, zhi) = case.box_m()
    out["outlet"] = stl_text("outlet", _plane_x(L, ylo + 0.05, yhi - 0.05, zlo + 0.05, zhi - 0.05))
    return out


def write_case(case: DemCase, folder: str | Path) -> dict[str, Path]:
    """Write the deck and its meshes into ``folder`` (plus an empty ``post/``).

    Returns
    -------
    dict
        ``{"deck": path, "<mesh>": path, ...}``.
    """
    folder = Path(folder)
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    (folder / "post").mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, text in meshes(case).items():
        p = folder / "meshes" / f"{name}.stl"
        p.write_text(text, encoding="ascii")
        paths[name] = p
    from scraperflow.dem.script import DECK_FILE, deck_text

    deck = folder / DECK_FILE
    deck.write_text(deck_text(case), encoding="ascii")
    paths["deck"] = deck
    return paths



#: Names of the script template (:mod:`scraperflow.dem.script`) that stay importable from here.
_SCRIPT_NAMES = frozenset({"CONVEYOR_DEFINITION", "DECK_FILE", "DUMP_COLUMNS", "DUMP_PATTERN", "FALLING_SPEED_M_PER_S",
                           "PROGRESS_MARK", "SENSOR_FILE", "deck_text", "sensor_columns"})


def __getattr__(name: str):
    """The script template's names, imported lazily (the template imports this module)."""
    if name in _SCRIPT_NAMES:
        from scraperflow.dem import script

        return getattr(script, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
