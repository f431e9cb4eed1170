"""Deck generation: case checks, time step, seeds, meshes, script contents."""

import math
import re

import numpy as np
import pytest

from scraperflow.dem import case_from_scenario
from scraperflow.dem.deck import (PAPER_MATERIALS, DemCase, DemCaseError, Materials, deck_text, meshes,
                                  primes_above, rayleigh_time_s, sensor_columns, write_case)
from scraperflow.scenario import case_study, scenario_from_dict


def _is_prime(n):
    return n > 1 and all(n % d for d in range(2, int(math.isqrt(n)) + 1))


def test_primes_above():
    p = primes_above(10000, 5)
    assert p == [10007, 10009, 10037, 10039, 10061]
    assert all(_is_prime(x) for x in primes_above(15485863, 20))
    assert primes_above(3, 1) == [10007]  # never below 10000


def test_rayleigh_time_by_hand():
    # r = 0.1 m, rho = 1430, G = 1e7, nu = 0.3: pi*0.1*sqrt(1.43e-4)/(0.1631*0.3+0.8766)
    expected = math.pi * 0.1 * math.sqrt(1430 / 1e7) / (0.1631 * 0.3 + 0.8766)
    assert rayleigh_time_s(0.1, 1430, 1e7, 0.3) == pytest.approx(expected)
    assert expected == pytest.approx(4.0591e-3, rel=1e-4)  # 0.0037568 / 0.92553


def test_materials_tables_1_2():
    m = PAPER_MATERIALS
    assert (m.coal_density_kg_per_m3, m.coal_poisson_ratio) == (1430.0, 0.3)
    assert (m.restitution_coal_coal, m.restitution_coal_steel) == (0.53, 0.65)
    assert (m.friction_coal_coal, m.friction_coal_steel) == (0.329, 0.46)
    assert (m.rolling_friction_coal_coal, m.rolling_friction_coal_steel) == (0.036, 0.032)
    assert m.coal_youngs_modulus_pa() == pytest.approx(2 * 1e7 * 1.3)
    assert not m.hard_particles()
    real = Materials(modulus="real")
    assert real.coal_youngs_modulus_pa() == pytest.approx(0.988e9)  # Table 1: E = 0.99 GPa
    assert real.hard_particles()
    assert "hard_particles yes" in deck_text(DemCase(particle_radius_m=0.14, materials=real, duration_s=10.0))


def test_timestep_divides_every_interval():
    for r in (0.14, 0.07, 0.05):
        c = DemCase(particle_radius_m=r)
        dt = c.timestep_s()
        t_r = rayleigh_time_s(0.8 * r, 1430, 1e7, 0.3)
        assert 0.15 * t_r < dt <= 0.2 * t_r * (1 + 1e-12)  # timestep_factor 0.2, rounded down to divide
        for interval in (c.sensor_interval_s, c.dump_interval_s, c.segment_s, c.duration_s):
            n = interval / dt
            assert abs(n - round(n)) < 1e-6


def test_neighbour_settings():
    """Skin = r_max (the rebuilds are set by the coal falling from the source), checked every step."""
    for r in (0.14, 0.05):
        c = DemCase(particle_radius_m=r, duration_s=10.0)
        lines = deck_text(c).splitlines()
        assert f"neighbor {1.2 * r:.6g} bin" in lines
        assert "neigh_modify every 1 delay 0 check yes" in lines
        assert c.timestep_factor == 0.2


def test_case_checks():
    with pytest.raises(DemCaseError, match="leaves the trough"):
        DemCase(source_start_m=24.5)
    with pytest.raises(DemCaseError, match="leaves the trough"):
        DemCase(haulage_speed_m_per_s=0.5, duration_s=60.0)  # 2 + 30 m > 25 m
    with pytest.raises(DemCaseError, match="mass_fractions"):
        DemCase(mass_fractions=(0.5, 0.5, 0.5))
    with pytest.raises(DemCaseError, match="direction"):
        DemCase(direction=0)
    with pytest.raises(DemCaseError, match="too narrow"):
        DemCase(pan_width_m=0.5, particle_radius_m=0.14)
    with pytest.raises(DemCaseError, match="sensor window"):
        DemCase(sensor_windows_m=((24.5, 25.5),))
    with pytest.raises(DemCaseError, match="multiple"):
        DemCase(duration_s=60.05)
    with pytest.raises(DemCaseError, match="faster than the shearer"):
        DemCase(chain_speed_m_per_s=0.1, haulage_speed_m_per_s=0.1)


def test_derived_geometry():
    c = DemCase(particle_radius_m=0.14)
    # bed height from the expected load 200/(0.85 - 0.1) kg/m plus two large diameters
    q = 200 / (0.85 - 0.1)
    assert c.source_bottom_m == pytest.approx(max(0.5, q / (0.55 * 1430) + 2 * 0.168), abs=1e-3)
    assert c.wall_height_m >= c.source_bottom_m
    assert c.source_box_height_m() == pytest.approx(6 * 2 * 0.168)
    (xlo, xhi), _, (zlo, zhi) = c.box_m()
    assert xlo < -c.chain_speed_m_per_s * c.duration_s and xhi > c.length_m + c.chain_speed_m_per_s * c.duration_s
    assert 0.5 * (xlo + xhi) == pytest.approx(0.5 * c.length_m)
    assert zhi > c.source_bottom_m + c.source_box_height_m()
    assert 0.3 < c.landing_delay_s() < 0.7
    back = DemCase.from_dict(c.to_dict())
    assert back == c


def _triangles(stl):
    return re.findall(r"outer loop\s+vertex (.+)\s+vertex (.+)\s+vertex (.+)\s+endloop", stl)


def test_meshes_are_valid_ascii_stl():
    c = DemCase(particle_radius_m=0.14, duration_s=30.0)
    m = meshes(c)
    assert set(m) == {"pan", "walls", "flights", "outlet", "plane1", "plane2", "plane3"}
    for name, text in m.items():
        assert text.startswith(f"solid {name}") and text.rstrip().endswith(f"endsolid {name}")
        assert text.count("facet normal") == text.count("endfacet") == len(_triangles(text))
    pan = np.array([[list(map(float, v.split())) for v in tri] for tri in _triangles(m["pan"])])
    assert np.allclose(pan[..., 2], 0.0)
    assert pan[..., 0].min() == 0.0 and pan[..., 0].max() == pytest.approx(c.length_m)
    area = 0.5 * np.linalg.norm(np.cross(pan[:, 1] - pan[:, 0], pan[:, 2] - pan[:, 0]), axis=1).sum()
    assert area == pytest.approx(c.length_m * c.pan_width_m)
    fl = np.array([[list(map(float, v.split())) for v in tri] for tri in _triangles(m["flights"])])
    assert len(fl) == 2 * c.n_flights()
    xs = np.unique(np.round(fl[..., 0], 9))
    assert np.allclose(np.diff(xs), c.flight_spacing_m)
    assert xs.min() + c.chain_speed_m_per_s * c.duration_s <= 0.0  # chain covers the tail to the end
    assert xs.max() >= c.length_m - c.flight_spacing_m
    belt = meshes(DemCase(particle_radius_m=0.14, conveyor="belt"))
    assert "flights" not in belt
    # passage planes: x = window centre, across the trough inside the walls, up to the wall top
    for i, xp in enumerate(c.passage_planes_m()):
        pl = np.array([[list(map(float, v.split())) for v in tri] for tri in _triangles(m[f"plane{i + 1}"])])
        assert np.allclose(pl[..., 0], xp) and xp == pytest.approx(np.mean(c.sensor_windows_m[i]))
        assert np.abs(pl[..., 1]).max() < 0.5 * c.pan_width_m and pl[..., 2].max() < c.wall_height_m


def test_deck_contents():
    c = DemCase(particle_radius_m=0.14, duration_s=5.0)
    text = deck_text(c)
    assert "pair_style gran model hertz tangential history rolling_friction cdt" in text
    assert "fix wall all wall/gran model hertz tangential history rolling_friction cdt mesh n_meshes 3 meshes walls pan flights" in text
    assert text.count("wall/gran") == 1  # only one mesh wall fix allowed
    assert "move/mesh mesh flights linear 1 0.0 0.0" in text
    assert "massflow/mesh mesh outlet vec_side 1.0 0.0 0.0 count once delete_atoms yes" in text
    assert "thermo_modify lost ignore" in text and "boundary f f f" in text
    # every seed is a prime > 10000
    seeds = [int(s) for s in re.findall(r"(?:sphere|discrete|seed) (\d+)", text)]
    assert len(seeds) == 3 + 1 + 10 and all(_is_prime(s) and s > 10000 for s in seeds)
    assert len(set(seeds)) == len(seeds)
    # one source box per 0.5 s segment, centred on the moving source
    boxes = re.findall(r"region src(\d+) block ([\d.eE+-]+) ([\d.eE+-]+)", text)
    assert len(boxes) == 10
    for k, x0, x1 in boxes:
        t_mid = (int(k) + 0.5) * c.segment_s
        assert 0.5 * (float(x0) + float(x1)) == pytest.approx(c.source_centre_m(t_mid))
    # cumulative top-up targets Q*t
    targets = [float(t) for t in re.findall(r"variable want\d+ equal ([\d.eE+-]+)-", text)]
    assert targets == pytest.approx([200.0 * 0.5 * (k + 1) for k in range(10)])
    # passage planes: counted (massflow/mesh without delete_atoms), never walls
    for i in (1, 2, 3):
        assert f"fix pass{i} all massflow/mesh mesh plane{i} vec_side 1.0 0.0 0.0 count once\n" in text
        assert f"variable n_p{i} equal f_pass{i}[1]" in text
    assert "plane" not in text.split("wall/gran")[1].splitlines()[0]
    # one definition of coal on the conveyor for the bed, its momentum and every window
    assert f'variable conv atom "mass*(z<={c.source_bottom_m:.9g})*(vz>=-0.5)"' in text
    assert "compute m_conv all reduce/region bed sum v_conv" in text and "variable mvx atom v_conv*vx" in text
    assert all(f"compute m_w{i} all reduce/region w{i} sum v_conv" in text for i in (1, 2, 3))
    cols = sensor_columns(c)
    assert cols[-6:] == ["v_n_p1", "v_n_p2", "v_n_p3", "v_m_out", "v_m_ins", "v_m_all"]
    assert f"ave/time 1 1 {round(c.sensor_interval_s / c.timestep_s())} " + " ".join(cols) in text
    belt = deck_text(DemCase(particle_radius_m=0.14, conveyor="belt", duration_s=5.0))
    assert "surface_vel 1 0.0 0.0" in belt and "move/mesh" not in belt


def test_feed_end_stops_the_source():
    c = DemCase(particle_radius_m=0.14, duration_s=5.0, feed_end_s=2.0)
    text = deck_text(c)
    assert len(re.findall(r"region src\d+ block", text)) == 4
    assert re.search(r"run \d+\n", text.split("region src3 delete")[1])  # the rest is run without a source


def test_feed_step_tops_up_to_the_piecewise_target():
    c = DemCase(particle_radius_m=0.14, duration_s=5.0, feed_end_s=2.0, feed_rate_after_kg_per_s=80.0)
    text = deck_text(c)
    targets = [float(t) for t in re.findall(r"variable want\d+ equal ([\d.eE+-]+)-", text)]
    assert targets == pytest.approx([200.0 * min(t, 2.0) + 80.0 * max(t - 2.0, 0.0)
                                     for t in 0.5 * np.arange(1, 11)])
    assert c.fed_mass_kg(5.0) == pytest.approx(640.0)
    with pytest.raises(DemCaseError, match="feed_rate_after_kg_per_s"):
        DemCase(particle_radius_m=0.14, duration_s=5.0, feed_rate_after_kg_per_s=80.0)
    with pytest.raises(DemCaseError, match="feed_rate_after_kg_per_s"):
        DemCase(particle_radius_m=0.14, duration_s=5.0, feed_end_s=2.0, feed_rate_after_kg_per_s=-1.0)


def test_write_case(tmp_path):
    paths = write_case(DemCase(particle_radius_m=0.14, duration_s=5.0), tmp_path / "c")
    assert (tmp_path / "c" / "in.conveyor").read_text().startswith("# scraperflow DEM case")
    for name in ("pan", "walls", "flights", "outlet", "plane1", "plane2", "plane3"):
        assert paths[name].is_file()
    assert (tmp_path / "c" / "post").is_dir()


def test_case_from_scenario():
    s = case_study()
    c = case_from_scenario(s, particle_radius_m=0.14)
    assert c.chain_speed_m_per_s == pytest.approx(40 / 60)
    assert c.haulage_speed_m_per_s == pytest.approx(0.1)
    assert c.direction == -1  # case study: against the chain
    assert c.feed_rate_kg_per_s == pytest.approx(369.97, rel=1e-4)  # MODEL §3.3c original point
    assert c.pan_width_m == s.conveyor.pan_inner_width_m
    assert c.source_width_m == s.shearer.loading_zone_width_m
    assert c.source_centre_m(c.duration_s) - 0.5 * c.source_width_m == pytest.approx(1.0)
    data = s.model_dump()
    data["shearer"]["direction"] = "with"
    w = case_from_scenario(scenario_from_dict(data), feed_rate_kg_per_s=150.0)
    assert w.direction == 1 and w.feed_rate_kg_per_s == 150.0
    data["shearer"]["direction"] = "both"
    with pytest.raises(DemCaseError, match="both"):
        case_from_scenario(scenario_from_dict(data))
