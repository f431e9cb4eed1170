"""``scraperflow simulate`` and ``scenario``: outputs, and bad input → exit 2, message, no output."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from scraperflow import SCHEMA_VERSION, __version__
from scraperflow.cli import main


def test_simulate_case_study_writes_all_outputs(tmp_path):
    out = tmp_path / "sim"
    r = CliRunner().invoke(main, ["simulate", "--out", str(out), "--position", "100", "--profile-time", "600"])
    assert r.exit_code == 0, r.output
    for name in ("summary.json", "timeseries.csv", "load_map.npz", "load_map.png", "load_at_positions.png", "power.png"):
        assert (out / name).stat().st_size > 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["package_version"] == __version__ and doc["schema_version"] == SCHEMA_VERSION
    res = doc["result"]
    assert res["energy_j"] == pytest.approx(2.722e9, rel=0.01)  # V15′ (flight spill, the physical default)
    assert res["specific_energy_kwh_per_t"] == pytest.approx(0.601, rel=0.01)
    assert doc["scenario"]["face"]["length_m"] == 340.0
    assert "trough_capacity" in res["warnings"]
    ts = pd.read_csv(out / "timeseries.csv", comment="#")
    assert {"t_s", "shearer_position_m", "coal_on_conveyor_kg", "coal_delivered_kg", "resistance_total_n",
            "power_per_drive_w"} <= set(ts.columns)
    with np.load(out / "load_map.npz") as z:
        assert z["load_kg_per_m_against"].shape == (z["t_s_against"].size, z["x_m"].size)
    assert "energy per pass" in r.output and "kWh/t" in r.output


def test_simulate_speed_overrides_and_file(tmp_path):
    f = tmp_path / "s.toml"
    r = CliRunner().invoke(main, ["scenario", "export", str(f)])
    assert r.exit_code == 0 and f.exists()
    out = tmp_path / "o"
    r = CliRunner().invoke(main, ["simulate", str(f), "--haulage-speed", "4", "--chain-speed", "30", "--out", str(out)])
    assert r.exit_code == 0, r.output
    res = json.loads((out / "summary.json").read_text())["result"]
    assert res["haulage_speed_m_per_min"] == 4.0 and res["chain_speed_m_per_min"] == 30.0


def _bad_file(tmp_path, text):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    return str(f)


BAD_CLI = [
    (["--haulage-speed", "-2"], "speeds.haulage_speed_m_per_min [m/min]"),
    (["--haulage-speed", "0"], "speeds.haulage_speed_m_per_min [m/min]"),
    (["--chain-speed", "500"], "speeds.chain_speed_m_per_min [m/min]"),
    (["--drum-speed", "90"], "speeds.drum_speed_r_per_min [r/min]"),
    (["--drum-speed", "nan"], "speeds.drum_speed_r_per_min [r/min]"),
    (["--chain-speed", "inf"], "speeds.chain_speed_m_per_min [m/min]"),
    (["--position", "400"], "--position [m]"),
    (["--profile-time", "-5"], "--profile-time [s]"),
    ("[face]\nlength_m = -1\n", "face.length_m [m]"),
    ("[face]\nlength_m = 'x'\n", "face.length_m [m]"),
    ("[conveyor]\nchain_mass_kg_per_m = 0\n", "conveyor.chain_mass_kg_per_m [kg/m]"),
    ("[coal]\nbulk_density_kg_per_m3 = 5000\n", "coal.bulk_density_kg_per_m3 [kg/m³]"),
    ("[speeds]\nchain_speed_m_per_min = nan\n", "speeds.chain_speed_m_per_min [m/min]"),
    ("[drives]\ndrive_rated_power_kw = -1000\n", "drives.drive_rated_power_kw [kW]"),
    ("[numerics]\ngrid_dx_m = 2.0\n", "numerics.grid_dx_m [m]"),
    ("[face]\ncolor = 'red'\n", "face.color"),
    ("[face\n", "not valid TOML"),
    ("[shearer]\ndirection = 'up'\n", "shearer.direction"),
    ("[shearer]\ndrum_spacing_m = -3\n", "shearer.drum_spacing_m [m]"),
    ("[face]\ninclination_deg = 60\n", "face.inclination_deg [deg]"),
    ("[speeds]\nhaulage_speed_m_per_min = 30.0\n[shearer]\ndirection = 'with'\n[coal]\ntransport_model = 'constant_ratio'\ncoal_velocity_ratio = 0.5\n"
     "[optimization]\noriginal_chain_speed_m_per_min = 40\n", "haulage speed"),
    ("[shearer]\npulsation = true\n", "grid_dx_m"),
]


@pytest.mark.parametrize("args,message", BAD_CLI, ids=[str(i) for i in range(len(BAD_CLI))])
def test_bad_input_exits_2_names_field_and_leaves_no_output(tmp_path, args, message):
    out = tmp_path / "out"
    argv = ["simulate"]
    if isinstance(args, str):
        argv.append(_bad_file(tmp_path, args))
    else:
        argv += args
    r = CliRunner().invoke(main, argv + ["--out", str(out)])
    assert r.exit_code == 2, r.output
    assert message in r.output
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] in ([], ["bad.toml"])


def test_missing_scenario_file_exits_2(tmp_path):
    r = CliRunner().invoke(main, ["simulate", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "file not found" in r.output


def test_console_script_runs_as_a_subprocess(tmp_path):
    r = subprocess.run([sys.executable, "-m", "scraperflow", "scenario", "show"], capture_output=True, text=True)
    assert r.returncode == 0 and "[face]" in r.stdout
    r = subprocess.run([sys.executable, "-m", "scraperflow", "simulate", "--haulage-speed", "-1", "--out",
                        str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2 and "[m/min]" in r.stderr and not (tmp_path / "o").exists()
