"""The LIGGGHTS input script of a :class:`~scraperflow.dem.deck.DemCase` (the template, split
out of :mod:`scraperflow.dem.deck`, which keeps the case, its checks and the meshes).

Outputs of the script (docs/dem.md):

* ``post/sensors.txt`` (``fix ave/time``): time, coal on the trough, coal on the conveyor
  (:data:`CONVEYOR_DEFINITION`), its momentum Σ m v_x, the coal on the conveyor in each sensor
  window, the cumulative mass through each passage plane (``fix massflow/mesh ... count once``
  without ``delete_atoms``), discharged, inserted, all;
* ``post/dump.<step>.txt`` (``dump custom``): id type x y z vx vy vz radius mass.

Coal on the conveyor has one definition for the sensors, the profiles and the totals: a
particle inside the trough footprint, below the insertion box (``z ≤ source_bottom_m``) and
not falling (``vz ≥ −FALLING_SPEED_M_PER_S``): coal still falling from the source is not on
the conveyor yet. :func:`scraperflow.dem.readers.on_conveyor` applies the same test to dumps.
"""

from __future__ import annotations

from scraperflow.dem.deck import GRAVITY_M_PER_S2, DemCase, primes_above

SENSOR_FILE = "post/sensors.txt"
DUMP_PATTERN = "post/dump.*.txt"
DECK_FILE = "in.conveyor"
DUMP_COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius", "mass")
PROGRESS_MARK = "SFPROGRESS"
#: Downward speed above which a particle counts as still falling, not on the conveyor [m/s].
FALLING_SPEED_M_PER_S = 0.5
#: Neighbour skin as a fraction of the largest radius [-]. The rebuild rate is set by the coal
#: falling from the source (≈ 4 m/s): a skin of r_max halves the rebuilds of 0.5 r_max, and the
#: extra pairs cost less than the builds (docs/dem.md, "Campaign wall time").
NEIGHBOR_SKIN_FACTOR = 1.0
CONVEYOR_DEFINITION = ("inside the trough footprint, below the insertion box (z <= source_bottom_m) and not "
                       f"falling (vz >= -{FALLING_SPEED_M_PER_S:g} m/s)")


def sensor_columns(case: DemCase) -> list[str]:
    """Column names of the sensor file, in order (the reader maps them by the header)."""
    cols = ["v_t", "v_m_trough", "v_m_bed", "v_p_bed"]
    cols += [f"v_m_w{i + 1}" for i in range(len(case.sensor_windows_m))]
    cols += [f"v_n_p{i + 1}" for i in range(len(case.passage_planes_m()))]
    cols += ["v_m_out", "v_m_ins", "v_m_all"]
    return cols


def _segment_plan(case: DemCase) -> list[tuple[float, float, float, float]]:
    """(t0, t1, x_centre, cumulative target mass) of every source segment."""
    n = int(round(case.duration_s / case.segment_s))
    plan = []
    for k in range(n):
        t0, t1 = k * case.segment_s, (k + 1) * case.segment_s
        if t0 >= case.feed_end_s and case.feed_rate_after_kg_per_s <= 0:
            break
        plan.append((t0, t1, float(case.source_centre_m(0.5 * (t0 + t1))), case.fed_mass_kg(t1)))
    return plan


def deck_text(case: DemCase) -> str:
    """The complete LIGGGHTS input script of ``case`` (meshes in ``meshes/``, outputs in ``post/``)."""
    m = case.materials
    dt = case.timestep_s()
    steps = lambda t: int(round(t / dt))  # noqa: E731
    (xlo, xhi), (ylo, yhi), (zlo, zhi) = case.box_m()
    hw, L = 0.5 * case.pan_width_m, case.length_m
    r_max, r_min = max(case.radii_m), min(case.radii_m)
    plan = _segment_plan(case)
    n_t = len(case.radii_m)
    seeds = primes_above(case.seed, n_t + 1 + len(plan))
    e_c, e_s = m.coal_youngs_modulus_pa(), m.steel_modulus_pa()
    mass_rest = lambda cc, cs: f"{cc:g} {cs:g} {cs:g} {cs:g}"  # noqa: E731
    skin = NEIGHBOR_SKIN_FACTOR * r_max
    zbed = case.source_bottom_m
    L_ = [
        f"# scraperflow DEM case '{case.name}' (generated; edit the scenario, not this file)",
        f"# trough L = {L:g} m, b_p = {case.pan_width_m:g} m, conveyor {case.conveyor}, v_j = {case.chain_speed_m_per_s:g} m/s,",
        f"# v_q = {case.haulage_speed_m_per_s:g} m/s (sigma = {case.direction:+d}), Q = {case.feed_rate_kg_per_s:g} kg/s, "
        f"r = {case.particle_radius_m:g} m, {case.duration_s:g} s, dt = {dt:.6e} s",
        "atom_style granular",
        "atom_modify map array",
        "boundary f f f",
        "newton off",
        "communicate single vel yes",
        "units si",
        "processors * 1 1",
        f"region domain block {xlo:.6g} {xhi:.6g} {ylo:.6g} {yhi:.6g} {zlo:.6g} {zhi:.6g} units box",
        "create_box 2 domain",
        f"neighbor {skin:.6g} bin",
        "neigh_modify every 1 delay 0 check yes",
    ]
    if m.hard_particles():
        L_.append("hard_particles yes")
    L_ += [
        "# materials: type 1 coal, type 2 steel (Lu et al. 2025, Tables 1-2)",
        f"fix m1 all property/global youngsModulus peratomtype {e_c:.6g} {e_s:.6g}",
        f"fix m2 all property/global poissonsRatio peratomtype {m.coal_poisson_ratio:g} {m.steel_poisson_ratio:g}",
        "fix m3 all property/global coefficientRestitution peratomtypepair 2 "
        + mass_rest(m.restitution_coal_coal, m.restitution_coal_steel),
        "fix m4 all property/global coefficientFriction peratomtypepair 2 "
        + mass_rest(m.friction_coal_coal, m.friction_coal_steel),
        "fix m5 all property/global coefficientRollingFriction peratomtypepair 2 "
        + mass_rest(m.rolling_friction_coal_coal, m.rolling_friction_coal_steel),
        "pair_style gran model hertz tangential history rolling_friction cdt",
        "pair_coeff * *",
        f"timestep {dt:.9e}",
        f"fix grav all gravity {GRAVITY_M_PER_S2:g} vector 0.0 0.0 -1.0",
        "# geometry",
    ]
    wall_meshes = ["walls", "pan"]
    if case.conveyor == "belt":
        L_.append(f"fix pan all mesh/surface file meshes/pan.stl type 2 surface_vel {case.chain_speed_m_per_s:.9g} 0.0 0.0")
    else:
        L_.append("fix pan all mesh/surface file meshes/pan.stl type 2")
    L_.append("fix walls all mesh/surface file meshes/walls.stl type 2")
    if case.conveyor == "afc":
        L_.append("fix flights all mesh/surface file meshes/flights.stl type 2")
        wall_meshes.append("flights")
    planes = case.passage_planes_m()
    L_.append("fix outlet all mesh/surface file meshes/outlet.stl type 2")
    for i in range(len(planes)):  # passage planes: counted, not walls (not listed in wall/gran)
        L_.append(f"fix plane{i + 1} all mesh/surface file meshes/plane{i + 1}.stl type 2")
    L_ += [
        f"fix wall all wall/gran model hertz tangential history rolling_friction cdt mesh "
        f"n_meshes {len(wall_meshes)} meshes {' '.join(wall_meshes)}",
    ]
    if case.conveyor == "afc":
        L_.append(f"fix chain all move/mesh mesh flights linear {case.chain_speed_m_per_s:.9g} 0.0 0.0")
    L_ += [
        "fix discharge all massflow/mesh mesh outlet vec_side 1.0 0.0 0.0 count once delete_atoms yes",
        *(f"fix pass{i + 1} all massflow/mesh mesh plane{i + 1} vec_side 1.0 0.0 0.0 count once"
          for i in range(len(planes))),
        "# particles: polydisperse spheres, mass fractions per size class",
    ]
    for i, (r, seed) in enumerate(zip(case.radii_m, seeds[:n_t])):
        L_.append(f"fix pts{i + 1} all particletemplate/sphere {seed} atom_type 1 "
                  f"density constant {m.coal_density_kg_per_m3:g} radius constant {r:.9g}")
    dist = " ".join(f"pts{i + 1} {w:.9g}" for i, w in enumerate(case.mass_fractions))
    L_ += [
        f"fix pdd all particledistribution/discrete {seeds[n_t]} {n_t} {dist}",
        "fix integr all nve/sphere",
        "# outputs",
        f"variable dt equal {dt:.9e}",
        "variable t equal step*${dt}",
        f"region trough block 0.0 {L:.9g} {-hw:.9g} {hw:.9g} {zlo:.6g} {zhi:.6g} units box",
        f"region bed block 0.0 {L:.9g} {-hw:.9g} {hw:.9g} {zlo:.6g} {zbed:.9g} units box",
        "variable m_trough equal mass(all,trough)",
        f"variable conv atom \"mass*(z<={zbed:.9g})*(vz>=-{FALLING_SPEED_M_PER_S:g})\"",
        "compute m_conv all reduce/region bed sum v_conv",
        "variable m_bed equal c_m_conv",
        "variable p_bed equal c_px_bed",
        "variable m_out equal f_discharge[1]",
        "variable m_all equal mass(all)",
        "variable m_cum equal 0.0",
        "variable m_ins equal v_m_cum",
        "variable mvx atom v_conv*vx",
        "compute px_bed all reduce/region bed sum v_mvx",
    ]
    for i, (x0, x1) in enumerate(case.sensor_windows_m):
        L_.append(f"region w{i + 1} block {x0:.9g} {x1:.9g} {-hw:.9g} {hw:.9g} {zlo:.6g} {zbed:.9g} units box")
        L_.append(f"compute m_w{i + 1} all reduce/region w{i + 1} sum v_conv")
        L_.append(f"variable m_w{i + 1} equal c_m_w{i + 1}")
    for i in range(len(planes)):
        L_.append(f"variable n_p{i + 1} equal f_pass{i + 1}[1]")
    cols = " ".join(sensor_columns(case))
    n_sens, n_dump = steps(case.sensor_interval_s), steps(case.dump_interval_s)
    L_ += [
        f"fix sensors all ave/time 1 1 {n_sens} {cols} file {SENSOR_FILE}",
        f"dump dmp all custom {n_dump} {DUMP_PATTERN} {' '.join(DUMP_COLUMNS)}",
        "dump_modify dmp pad 10 sort id",
        f"thermo {n_dump}",
        "thermo_style custom step atoms ke v_t v_m_trough v_m_out",
        "thermo_modify lost ignore norm no",
        "# shearer source: re-placed every segment, cumulative top-up to Q*t (truncation to whole particles)",
    ]
    hb, zb = case.source_box_height_m(), case.source_bottom_m
    yin = hw - 1.1 * r_max
    n_seg_steps = steps(case.segment_s)
    ie = max(1, steps(min(case.segment_s / 5.0, 0.1)))
    k_last = 0
    for k, ((t0, t1, xc, target), seed) in enumerate(zip(plan, seeds[n_t + 1:])):
        x0, x1 = xc - 0.5 * case.source_width_m, xc + 0.5 * case.source_width_m
        L_ += [
            f"region src{k} block {x0:.9g} {x1:.9g} {-yin:.9g} {yin:.9g} {zb:.9g} {zb + hb:.9g} units box",
            f"variable want{k} equal {target:.9g}-${{m_cum}}",
            f"variable rate{k} equal {1.25 / case.segment_s:.9g}*${{want{k}}}",
            f"if \"${{want{k}}} > 0.0\" then &",
            f"  \"fix ins{k} all insert/rate/region seed {seed} distributiontemplate pdd verbose no maxattempt 300 "
            f"mass ${{want{k}}} massrate ${{rate{k}}} insert_every {ie} overlapcheck yes "
            f"all_in yes vel constant 0.0 0.0 {-case.source_speed_m_per_s:.9g} region src{k}\" &",
            f"  \"variable m_ins equal ${{m_cum}}+f_ins{k}[2]\" &",
            "else &",
            f"  \"variable m_ins equal ${{m_cum}}\"",
            f"run {n_seg_steps}",
            "variable m_cum equal ${m_ins}",
            "variable m_ins equal ${m_cum}",
            f"if \"${{want{k}}} > 0.0\" then \"unfix ins{k}\"",
            f"region src{k} delete",
            f"print \"{PROGRESS_MARK} {k + 1} {len(plan)} ${{t}}\"",
        ]
        k_last = k + 1
    rest = steps(case.duration_s) - k_last * n_seg_steps
    if rest > 0:
        L_ += [f"run {rest}", f"print \"{PROGRESS_MARK} {len(plan)} {len(plan)} ${{t}}\""]
    L_.append(f"print \"{PROGRESS_MARK} done inserted ${{m_cum}} kg\"")
    return "\n".join(L_) + "\n"


