"""``scraperflow dem run|read`` and ``scraperflow validate`` on the committed sample case."""

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from scraperflow.cli import main

DATA = Path(__file__).resolve().parents[1] / "data" / "dem"


@pytest.fixture()
def case_dir(tmp_path):
    dest = tmp_path / "sample_case"
    shutil.copytree(DATA / "sample_case", dest)
    return dest


def test_commands_are_registered():
    r = CliRunner().invoke(main, ["--help"])
    assert r.exit_code == 0 and "dem" in r.output and "validate" in r.output
    r = CliRunner().invoke(main, ["dem", "--help"])
    assert "run" in r.output and "read" in r.output


def test_dem_read(case_dir, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(main, ["dem", "read", str(case_dir)])
    assert r.exit_code == 0, r.output
    assert "mass balance error" in r.output and "218.8 kg" in r.output
    out = tmp_path / "scraperflow-out" / "dem-read" / "sample_case"  # the default output folder
    series = pd.read_csv(out / "series.csv", comment="#")
    assert list(series.columns[:3]) == ["t_s", "bed_kg", "on_trough_kg"] and len(series) == 9
    prof = pd.read_csv(out / "profiles.csv", comment="#")
    assert prof.shape == (3, 7)
    assert (out / "scraperflow.log").is_file() and not (case_dir / "analysis").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mass_balance"]["inserted_kg"] == pytest.approx(218.802)


def test_validate_with_xi(case_dir, tmp_path):
    out = tmp_path / "val"
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--xi", "0.9", "--whole-run", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "K-S p" in r.output and "total_coal_quantity" in r.output
    tab = pd.read_csv(out / "table4.csv", comment="#")
    assert set(tab["quantity"]) == {"total_coal_quantity", "spatial_distribution", "temporal_variation"}
    ratio = tab[tab["transport_model"] == "constant_ratio"]
    assert len(ratio) == 3 and (ratio["xi"] == 0.9).all()
    assert (out / "sample_case_model_table4.png").is_file()
    doc = json.loads((out / "validation.json").read_text())
    assert doc["xi"] == 0.9 and doc["package"] == "scraperflow"


def test_validate_calibrate(case_dir, tmp_path):
    out = tmp_path / "cal"
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--calibrate", "--whole-run", "--no-figures",
                                  "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "calibrated coal velocity ratio xi" in r.output
    cal = json.loads((out / "calibration.json").read_text())
    assert 0.5 <= cal["coal_velocity_ratio"] <= 1.0
    tab = pd.read_csv(out / "table4.csv", comment="#")
    ratio = tab[tab["transport_model"] == "constant_ratio"]
    assert sorted(set(ratio["xi"].round(6))) == sorted({1.0, round(cal["coal_velocity_ratio"], 6)})
    assert (tab["transport_model"] == "flight_spill").sum() == 3  # and the flight spill beside them
    r2 = CliRunner().invoke(main, ["validate", str(case_dir), "--calibration", str(out / "calibration.json"),
                                   "--no-figures", "--out", str(tmp_path / "again")])
    assert r2.exit_code == 0, r2.output


def test_cli_errors(tmp_path, monkeypatch, case_dir):
    (tmp_path / "nothing").mkdir()
    r = CliRunner().invoke(main, ["validate", str(tmp_path / "nothing"), "--out", str(tmp_path / "v")])
    assert r.exit_code == 2 and "CASE_DIR" in r.output and "no manifest.json" in r.output  # bad input
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--holdout", str(case_dir)])
    assert r.exit_code == 2 and "--holdout needs --calibrate" in r.output
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--xi", "0.9", "--calibrate"])
    assert r.exit_code == 2
    r = CliRunner().invoke(main, ["dem", "run", "--duration", "0", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "--duration [s]" in r.output and "duration_s" not in r.output
    monkeypatch.setenv("PATH", str(tmp_path))
    r = CliRunner().invoke(main, ["dem", "run", "--duration", "10", "--out", str(tmp_path / "y")])
    assert r.exit_code == 1 and "apt-get install" in r.output


def test_validate_prints_the_protocol_table(case_dir, tmp_path):
    out = tmp_path / "prot"
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--xi", "0.9", "--whole-run", "--no-figures",
                                  "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "validation protocol" in r.output and "no noise floor" in r.output
    for stat in ("plateau", "front_speed10", "coal_ahead", "arrival90", "ncurve_vertical", "w1", "int_h2"):
        assert stat in r.output
    assert "p boot" in r.output and "R in groups" in r.output  # Table 4 as a comparison: D, bootstrap p, R per group
    doc = json.loads((out / "validation.json").read_text())
    rows = doc["protocol"][0]["models"]["xi=0.900"]
    assert [row["statistic"] for row in rows][:2] == ["plateau", "front_speed10"]
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--noise-floor", str(case_dir), "--out",
                                  str(tmp_path / "nf")])
    assert r.exit_code == 2 and "--noise-floor" in r.output and "at least 2" in r.output


def test_dispersion_test_without_a_dem_plateau_says_why(case_dir, tmp_path):
    # the 4 s sample case never reaches a plateau: before, the front fit ran the model with xi = NaN
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--calibrate", "--dispersion-test", "--whole-run",
                                  "--no-figures", "--out", str(tmp_path / "d")])
    assert r.exit_code == 0, r.output
    assert "front kinematics" in r.output and "no DEM plateau" in r.output
    cal = json.loads((tmp_path / "d" / "calibration.json").read_text())
    assert "no DEM plateau" in next(iter(cal["dispersion_test"]["front"].values()))["note"]


def test_validate_scores_both_transport_models_with_their_parameters(case_dir, tmp_path):
    """The physical default (flight spill) and the constant ratio side by side, the scenario's own first."""
    out = tmp_path / "both"
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--whole-run", "--no-figures", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert r.output.index("[case, flight_spill, flight_spill beta=0.749]") < r.output.index("[case, model, xi=1.000]")
    assert "flight spill vs constant ratio" in r.output
    # parameters and where they come from: the DEM calibration scaled to the flights of this deck
    assert "surcharge_speed_ratio = 0.749" in r.output and "spill_transition_kg_per_m = 339.5" in r.output
    assert "ρ_b b_p h_f 118.0 kg/m" in r.output and "coal_velocity_ratio xi = 1" in r.output
    tab = pd.read_csv(out / "table4.csv", comment="#")
    spill = tab[tab["transport_model"] == "flight_spill"]
    assert len(spill) == 3 and (spill["surcharge_speed_ratio"] == 0.749).all()
    assert spill["spill_transition_kg_per_m"].iloc[0] == pytest.approx(339.6 / 118.0 * 0.55 * 1430 * 0.15)
    doc = json.loads((out / "validation.json").read_text())
    assert doc["scenario_transport_model"] == "flight_spill"
    assert doc["transport_models"]["flight_spill"]["surcharge_speed_ratio"]["value"] == 0.749
    assert set(doc["protocol"][0]["models"]) == {"flight_spill beta=0.749", "xi=1.000"}
    # the spill closure is really run: not the constant ratio at xi = beta, nor at xi = 1
    from dataclasses import replace

    from scraperflow.dem.compare import DEFAULT_PLAN, compare_run
    from scraperflow.dem.readers import read_case

    at_beta = compare_run(read_case(case_dir), 0.749, replace(DEFAULT_PLAN, transient_window_s=None))
    by = {m: g.set_index("quantity")["mad"] for m, g in tab.groupby("transport_model")}
    spill_mad = by["flight_spill"]["temporal_variation"]
    assert spill_mad != pytest.approx(by["constant_ratio"]["temporal_variation"])
    assert spill_mad != pytest.approx(at_beta.stats["temporal_variation"].mad)


def test_validate_takes_the_transport_model_and_parameters_of_a_scenario(case_dir, tmp_path):
    sc = tmp_path / "s.toml"
    sc.write_text('schema_version = 1\n[coal]\ntransport_model = "constant_ratio"\ncoal_velocity_ratio = 0.8\n')
    out = tmp_path / "cr"
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--scenario", str(sc), "--whole-run", "--no-figures",
                                  "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert r.output.index("[case, model, xi=0.800]") < r.output.index("[case, flight_spill")  # its own model first
    assert f"coal.coal_velocity_ratio of {sc}" in r.output
    sp = tmp_path / "spill.toml"
    sp.write_text('schema_version = 1\n[coal]\ntransport_model = "flight_spill"\nsurcharge_speed_ratio = 0.6\n'
                  'spill_transition_kg_per_m = 50.0\n')
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--scenario", str(sp), "--whole-run", "--no-figures",
                                  "--out", str(tmp_path / "sp")])
    assert r.exit_code == 0, r.output
    assert "surcharge_speed_ratio = 0.6 (coal.surcharge_speed_ratio)" in r.output
    assert "spill_transition_kg_per_m = 50 (coal.spill_transition_kg_per_m)" in r.output
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--scenario", str(tmp_path / "none.toml"),
                                  "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "--scenario" in r.output


def test_validate_reads_a_0_1_case_folder_or_names_what_is_missing(case_dir, tmp_path):
    """The committed sample case was written by 0.1.0; a folder without its manifest, or a manifest without the
    case inputs, is refused naming exactly what is missing."""
    assert json.loads((case_dir / "manifest.json").read_text())["package_version"] == "0.1.0"
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--whole-run", "--no-figures", "--out", str(tmp_path / "v")])
    assert r.exit_code == 0, r.output
    (case_dir / "manifest.json").rename(tmp_path / "manifest.json")
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--out", str(tmp_path / "v2")])
    assert r.exit_code == 2 and "no manifest.json (it holds post/sensors.txt, 3 particle dump(s))" in r.output
    assert "'timestep_s'" in r.output and "'case' block" in r.output and len(r.output.strip().splitlines()) == 1
    doc = json.loads((tmp_path / "manifest.json").read_text())
    del doc["timestep_s"]
    doc["case"]["conveyor_model"] = "from a later version"
    (case_dir / "manifest.json").write_text(json.dumps(doc))
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--out", str(tmp_path / "v3")])
    assert r.exit_code == 2 and "the manifest has no 'timestep_s'" in r.output
    doc["timestep_s"] = 1e-4
    (case_dir / "manifest.json").write_text(json.dumps(doc))
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--out", str(tmp_path / "v4")])
    assert r.exit_code == 2 and "case block has keys this version does not know: conveyor_model" in r.output
