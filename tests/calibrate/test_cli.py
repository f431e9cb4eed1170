"""``scraperflow calibrate`` end to end: synthesize, calibrate, outputs, and the calibrated scenario accepted."""

from __future__ import annotations

import json

import pandas as pd
from click.testing import CliRunner

from scraperflow.calibrate.outputs import FILES
from scraperflow.cli import main
from scraperflow.scenario import load_scenario
from scraperflow.scenario_toml import scenario_to_toml

from .conftest import short_face


def test_synthesize_then_calibrate(tmp_path):
    scen = tmp_path / "face.toml"
    scen.write_text(scenario_to_toml(short_face()))
    log = tmp_path / "log.csv"
    run = CliRunner()
    res = run.invoke(main, ["calibrate", "--synthesize", str(log), str(scen), "--seed", "4", "--true-f", "0.3",
                            "--true-f1", "0.5", "--true-lambda", "0.4", "--per-drive"])
    assert res.exit_code == 0, res.output
    assert "true f = 0.3" in res.output
    frame = pd.read_csv(log, comment="#")
    assert {"power_head_kw", "power_tail_kw", "time_s", "shearer_position_m"} <= set(frame.columns)
    out = tmp_path / "out"
    res = run.invoke(main, ["calibrate", str(log), str(scen), "--out", str(out), "--bootstrap", "100"])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == sorted([*FILES, "scraperflow.log"])  # the run log is published too
    doc = json.loads((out / "calibration.json").read_text())
    assert doc["package"] == "scraperflow" and doc["schema_version"] >= 1 and doc["fit_ok"]
    f = next(p for p in doc["parameters"] if p["name"] == "f")
    assert abs(f["value"] / 0.3 - 1) < 0.02 and f["identifiable"]
    table = pd.read_csv(out / "parameters.csv", comment="#")
    assert list(table["parameter"]) == ["f", "f1", "kappa", "lambda"]
    derived = pd.read_csv(out / "derived.csv", comment="#").set_index("quantity")
    assert {"no_load_share", "head_share", "tail_share", "drive_share_head", "drive_share_tail"} <= set(derived.index)
    head = derived.loc["head_share"]
    assert head["fitted"] and head["ci95_low"] <= 2 / 3 <= head["ci95_high"]  # --synthesize splits 2 of 3 drives
    assert 0 < derived.loc["no_load_share", "ci95_low"] < derived.loc["no_load_share", "ci95_high"] < 1
    assert [d["name"] for d in doc["derived"]] == list(derived.index)
    assert "derived from the fit" in res.output and "no load share" in res.output
    calibrated = load_scenario(out / "calibrated_scenario.toml")
    assert calibrated.resistance.chain_pan_friction == f["value"]
    res = run.invoke(main, ["simulate", str(out / "calibrated_scenario.toml"), "--out", str(tmp_path / "sim")])
    assert res.exit_code == 0, res.output


def test_parquet_log_and_held_out_option(tmp_path):
    scen = tmp_path / "face.toml"
    scen.write_text(scenario_to_toml(short_face()))
    log = tmp_path / "log.parquet"
    run = CliRunner()
    assert run.invoke(main, ["calibrate", "--synthesize", str(log), str(scen), "--passes", "2"]).exit_code == 0
    res = run.invoke(main, ["calibrate", str(log), str(scen), "--out", str(tmp_path / "o"), "--no-figures",
                            "--fit-until-s", "2000", "--bootstrap", "60"])
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "o" / "calibration.json").read_text())
    assert doc["rows_fitted"] < doc["rows"]


def test_bad_options_exit_2(tmp_path):
    run = CliRunner()
    res = run.invoke(main, ["calibrate", "--synthesize", str(tmp_path / "a.csv"), "--true-f", "3"])
    assert res.exit_code == 2 and "--true-f [-]" in res.output
    res = run.invoke(main, ["calibrate"])
    assert res.exit_code == 2 and "LOG_FILE" in res.output


def test_flight_spill_log_calibrates_beta_and_writes_it(tmp_path):
    """Default (flight-spill) scenario: --true-beta, β fitted on the delivered flow and written as
    coal.surcharge_speed_ratio; ξ is never written (the scenario refuses ξ ≠ 1 with flight spill)."""
    import tomllib

    scen = tmp_path / "face.toml"
    scen.write_text(scenario_to_toml(short_face()))
    log = tmp_path / "log.csv"
    run = CliRunner()
    res = run.invoke(main, ["calibrate", "--synthesize", str(log), str(scen), "--seed", "5", "--delivered",
                            "--true-beta", "0.8123"])
    assert res.exit_code == 0, res.output
    assert "beta = 0.8123" in res.output
    out = tmp_path / "out"
    res = run.invoke(main, ["calibrate", str(log), str(scen), "--out", str(out), "--bootstrap", "60", "--no-figures"])
    assert res.exit_code == 0, res.output
    assert "transport flight_spill: β (coal.surcharge_speed_ratio) fitted on the delivered flow" in res.output
    doc = json.loads((out / "calibration.json").read_text())
    beta = next(p for p in doc["parameters"] if p["name"] == "beta")
    assert beta["key"] == "coal.surcharge_speed_ratio" and beta["identifiable"]
    assert abs(beta["value"] / 0.8123 - 1) < 0.01
    assert not any(p["name"] == "xi" for p in doc["parameters"])
    assert doc["transport"]["model"] == "flight_spill" and doc["settings"]["fit_transport"]
    assert set(doc["transport"]["held"]) == {"coal.flight_held_load_kg_per_m", "coal.spill_transition_kg_per_m"}
    coal = tomllib.loads((out / "calibrated_scenario.toml").read_text())["coal"]
    assert coal["surcharge_speed_ratio"] == beta["value"] and coal.get("coal_velocity_ratio", 1.0) == 1.0
    cal = load_scenario(out / "calibrated_scenario.toml")
    assert cal.coal.transport_model.value == "flight_spill" and cal.coal.surcharge_speed_ratio == beta["value"]
    table = pd.read_csv(out / "parameters.csv", comment="#")
    assert list(table["parameter"]) == ["f", "f1", "kappa", "lambda", "beta"]
    # the report section names β and the held M*, δ (scraperflow.report.calibration)
    from scraperflow.report.html import build_report

    sec = build_report([out], timestamp=False).sections[0]
    rows = {row[0].text: row for row in next(t for t in sec.tables if t.key.endswith("-parameters")).rows}
    assert rows["β (surcharge speed ratio, flight spill)"][7].text == "coal.surcharge_speed_ratio"
    settings = dict(sec.settings)
    assert settings["transport model"] == "flight_spill" and settings["β fitted on the delivered flow"] == "yes"
    assert "coal.spill_transition_kg_per_m = 382.8 kg/m" in settings["flight spill: held at the scenario's values "
                                                                   "(not fitted)"]


def test_true_ratio_of_the_other_transport_model_exits_2(tmp_path):
    scen = tmp_path / "face.toml"
    scen.write_text(scenario_to_toml(short_face()))
    run = CliRunner()
    res = run.invoke(main, ["calibrate", "--synthesize", str(tmp_path / "a.csv"), str(scen), "--true-xi", "0.9"])
    assert res.exit_code == 2 and "--true-xi [-]" in res.output and "--true-beta" in res.output
    scen.write_text(scenario_to_toml(short_face(transport_model="constant_ratio")))
    res = run.invoke(main, ["calibrate", "--synthesize", str(tmp_path / "a.csv"), str(scen), "--true-beta", "0.9"])
    assert res.exit_code == 2 and "--true-beta [-]" in res.output
