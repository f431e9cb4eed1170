"""Every setting is honoured or refused by name (issue: one pass model behind every command).

* optimize and simulate agree to ≤ 0.1 % on the energy of every reported point, whatever the
  loss and clearance settings;
* vane pulsation and the paper's scheme, which the closed form cannot represent, are refused
  by the commands that use it (exit 2, the message names the field);
* steep seams: a gravity-driven return strand never reports a tension below the pretension,
  and the downhill range the model cannot resolve is refused by name.
"""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from scraperflow.cli import main
from scraperflow.errors import ScenarioError
from scraperflow.model import OperatingPoint, run_pass
from scraperflow.optimize.run import optimize_speeds
from scraperflow.scenario import case_study, scenario_from_dict


def _scenario(**sections):
    d = case_study("constant_ratio").model_dump()
    for sec, vals in sections.items():
        d[sec].update(vals)
    return scenario_from_dict(d)


@pytest.mark.parametrize("transport", ["constant_ratio", "flight_spill"])
@pytest.mark.parametrize("clearance", [True, False])
def test_optimize_reports_energies_that_simulate_reproduces(transport, clearance):
    d = case_study(transport).model_dump()
    d["numerics"]["clearance"] = clearance
    s = scenario_from_dict(d)
    res = optimize_speeds(s, population_size=20, generations=10, seed=1)
    for name, pt in (("A", res.points.a), ("B", res.points.b), ("C", res.points.c)):
        ref = run_pass(s, OperatingPoint.from_input_units(
            pt.haulage_speed_m_per_min, pt.chain_speed_m_per_min, pt.drum_speed_r_per_min))
        assert pt.energy_j == pytest.approx(ref.energy_j, rel=1e-3), name


def test_optimize_refuses_loss_by_name():
    """Front tracking is exact only without loss: the fast optimiser refuses it, naming the key (exit 2 in the CLI)."""
    from scraperflow.errors import UnsupportedSettingError

    s = _scenario(coal={"loss_coefficient_per_m": 5e-4})
    with pytest.raises(UnsupportedSettingError, match="coal.loss_coefficient_per_m"):
        optimize_speeds(s, population_size=8, generations=2, seed=1)


def _write(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.parametrize("section,key,value", [("shearer", "pulsation", "true"),
                                               ("numerics", "scheme", '"paper_ftfs"')])
@pytest.mark.parametrize("command", [["optimize", "--pop", "8", "--gens", "2"], ["rsm"]])
def test_closed_form_commands_refuse_what_they_cannot_honour(tmp_path, section, key, value, command):
    f = _write(tmp_path, f"schema_version = 2\n[{section}]\n{key} = {value}\n")
    out = tmp_path / "out"
    res = CliRunner().invoke(main, [command[0], str(f), *command[1:], "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert f"{section}.{key}" in res.output
    assert not out.exists()


def test_simulate_honours_pulsation(tmp_path):
    f = _write(tmp_path, "schema_version = 2\n[shearer]\npulsation = true\n[numerics]\ngrid_dx_m = 0.04\n")
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["simulate", str(f), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert json.loads((out / "summary.json").read_text())["result"]["energy_j"] > 0


# ------------------------------------------------------------------------------ steep seams
@pytest.mark.parametrize("split", ["head", "shared"])
def test_steep_uphill_seam_keeps_every_tension_at_or_above_the_pretension(split):
    """At 25° (> arctan 0.35 = 19.29°) gravity pulls the return strand: S2 = S1 + w_e L < S1."""
    s = _scenario(face={"inclination_deg": 25.0}, drives={"drive_split": split})
    r = run_pass(s)
    res = r.passes[0].resistances
    s_pre = s.conveyor.pretension_kn * 1e3
    assert np.all(res.s_min_n >= s_pre * (1 - 1e-12))
    assert np.all(res.s_min_n <= s_pre * (1 + 1e-12))  # the shift is exactly what is needed
    w_e = s.conveyor.chain_mass_kg_per_m * 9.81 * (0.35 * math.cos(math.radians(25)) - math.sin(math.radians(25)))
    assert w_e < 0
    if split == "head":
        # by hand: without the shift the tail would carry S_pre + w_e L + F7 + F9 < 0 (−4.3 kN in the issue)
        assert -4.4e3 < np.min(res.s2_n) < -4.2e3
        lowest = min(np.min(res.s2_n), np.min(res.s3_n))  # the tail wheel carries the slack round: S3 < S2 < 0
        assert r.required_pretension_n == pytest.approx(s_pre + (s_pre - lowest), rel=1e-9)
    codes = [w.code for w in r.warnings]
    assert "slack_return_strand" in codes
    ends = res.loop_tensions()
    assert min(float(np.min(v)) for v in ends.values()) >= s_pre * (1 - 1e-12)  # what simulate writes
    s_r, s_l = _profiles(s, r)
    assert min(s_r.min(), s_l.min()) >= s_pre * (1 - 1e-9)


def _profiles(s, r):
    from scraperflow.adapter import mech_params
    from scraperflow.mechanics.tension import strand_tension_profiles

    ps = r.passes[0]
    k = int(np.argmax(ps.power_w))
    frame = int(np.argmin(np.abs(ps.flow.frames_t_s - ps.t_s[k])))
    k = int(np.argmin(np.abs(ps.t_s - ps.flow.frames_t_s[frame])))
    return strand_tension_profiles(mech_params(s), ps.flow.grid.centres_m, ps.flow.frames_kg_per_m[frame],
                                   ps.bend_lo_m[k], ps.bend_hi_m[k], ps.resistances, k)


def test_moderate_seam_needs_no_extra_pretension_with_head_drives():
    r = run_pass(_scenario(drives={"drive_split": "head"}))
    assert r.required_pretension_n == pytest.approx(case_study("constant_ratio").conveyor.pretension_kn * 1e3)
    assert "slack_return_strand" not in [w.code for w in r.warnings]


def test_steep_downhill_loaded_strand_is_refused_by_name():
    with pytest.raises(ScenarioError, match=r"face.inclination_deg.*\[deg\]"):
        run_pass(_scenario(face={"inclination_deg": -20.0}))
    run_pass(_scenario(face={"inclination_deg": -19.0}))  # inside arctan f: accepted


def test_cli_refuses_the_steep_downhill_range_with_exit_2(tmp_path):
    f = _write(tmp_path, "schema_version = 2\n[face]\ninclination_deg = -22.0\n")
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["simulate", str(f), "--out", str(out)])
    assert res.exit_code == 2 and "face.inclination_deg" in res.output and not out.exists()


@pytest.mark.parametrize("split", ["head", "shared"])
def test_no_strand_end_falls_below_the_pretension_across_steep_inclinations(split):
    """Sweep 18–25°: near arctan f the tail end S2 dips below S_pre while the tail wheel lifts S3
    above it, so the shift must look at S2 itself (and at every other strand end)."""
    from scraperflow.adapter import mech_params
    from scraperflow.mechanics import LoadIntegrals, loop_resistances

    s_pre = case_study("constant_ratio").conveyor.pretension_kn * 1e3
    lowest = []
    for a in np.round(np.arange(180, 251) / 10.0, 1):
        p = mech_params(_scenario(face={"inclination_deg": float(a)}, drives={"drive_split": split}))
        lo = np.linspace(0.0, 290.0, 30)
        hi = lo + 50.0
        zero = np.zeros_like(lo)
        loads = LoadIntegrals(zero + 1e5, zero + 30.0, lo * 300.0, lo * 0.1, zero + 480.0, zero + 0.37)
        res = loop_resistances(p, lo, hi, loads)
        lowest.append(min(float(np.min(v)) for v in res.loop_tensions().values()))
    assert min(lowest) >= s_pre * (1 - 1e-12)
    assert min(lowest) <= s_pre * (1 + 1e-12)  # and the shift is no larger than needed somewhere
