"""Logs as mines keep them: long tables with a tag map, ISO 8601 times with zones, motor currents, VFD
frequency, shield numbers; every unusable input one line naming the tag or column and its unit, exit 2."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from scraperflow.adapter import drive_train
from scraperflow.calibrate.historian import TagError, load_tag_map, parse_timestamps
from scraperflow.calibrate.log import read_log
from scraperflow.calibrate.synth import SynthSettings, long_format, synthesize
from scraperflow.cli import main
from scraperflow.scenario import scenario_from_dict
from scraperflow.scenario_toml import scenario_to_toml

from .conftest import short_face

DRIVES = {"motor_pole_pairs": 2, "gear_ratio": 39.0, "motor_power_factor": 0.86, "motor_voltage_v": 3300.0}


def _face(**drives):
    data = short_face().model_dump()
    data["drives"].update(drives)
    return scenario_from_dict(data)


@pytest.fixture(scope="module")
def export(tmp_path_factory):
    """A 2-pass log of the 160 m face as a historian export, the wide original and the truth."""
    tmp = tmp_path_factory.mktemp("hist")
    s = _face(**DRIVES)
    frame, truth = synthesize(s, SynthSettings(passes=2, per_drive=True, pieces_per_pass=(3, 4),
                                               haulage_m_per_min=(3.0, 10.0)),
                              np.random.default_rng(4), theta_true=[0.3, 0.5, 0.2])
    long, tags = long_format(frame, s, np.random.default_rng(5))
    long.to_csv(tmp / "long.csv", index=False)
    (tmp / "tags.toml").write_text(tags)
    (tmp / "face.toml").write_text(scenario_to_toml(s))
    return tmp, s, frame, truth


def test_long_format_reads_back_the_wide_log(export):
    tmp, s, frame, _ = export
    log = read_log(tmp / "long.csv", tag_map=tmp / "tags.toml", drive_train=drive_train(s))
    # times from the first current sample; the first row has no position yet (that tag starts 0.3 s later): dropped
    ok = frame["power_head_kw"].notna().to_numpy().copy()
    ok[0] = False
    assert log.time_s.size == ok.sum() and log.dropped_rows == 1
    want_t = frame["time_s"].to_numpy()[ok] - frame["time_s"].iloc[0]
    assert log.time_s == pytest.approx(want_t, abs=2e-3)  # ms stamps
    # shield number to 0.01 × 1.75 m; position sampled 0.3 s later and interpolated back
    x_true = frame["shearer_position_m"].to_numpy()[ok]
    assert np.max(np.abs(log.shearer_position_m - x_true)) < 0.05
    vj = frame["chain_speed_m_per_min"].to_numpy()[ok] / 60
    assert np.median(np.abs(log.chain_speed_m_per_s / vj - 1)) < 1e-4  # f/p · 2π r / i
    p_true = (frame["power_head_kw"] + frame["power_tail_kw"]).to_numpy()[ok] * 1e3
    assert log.power_w == pytest.approx(p_true, rel=2e-3)  # √3 U I cos φ, currents to 0.01 A
    assert set(log.drive_power_w) == {"head1", "head2", "tail"}
    assert "AFC.VFD.FOUT" in log.conversions["chain_speed"] and "√3" in log.conversions["power"]


def test_shift_export_calibrates_end_to_end(export, tmp_path):
    tmp, s, _, truth = export
    res = CliRunner().invoke(main, ["calibrate", str(tmp / "long.csv"), str(tmp / "face.toml"), "--tag-map",
                                    str(tmp / "tags.toml"), "--out", str(tmp_path / "o"), "--no-figures",
                                    "--bootstrap", "100"])
    assert res.exit_code == 0, res.output
    import json

    doc = json.loads((tmp_path / "o" / "calibration.json").read_text())
    par = {p["name"]: p for p in doc["parameters"]}
    assert par["f"]["status"] == "identified" and abs(par["f"]["value"] / truth["f"] - 1) < 0.02
    assert par["f1"]["status"] in ("identified", "combined") and abs(par["f1"]["value"] / truth["f1"] - 1) < 0.03
    assert doc["self_check"]["passed"]
    kinds = [p["kind"] for p in doc["passes"]]
    assert kinds == ["MG→TG", "TG→MG"] and all(p["pattern"] == "BIDI" for p in doc["passes"])
    assert all(p["coal_t"] > 100 and 0.2 < p["measured_kwh_per_t"] < 2 for p in doc["passes"])
    assert doc["settings"]["conversions"]["shearer_position"].startswith("SHR.POS.SHIELD")


def test_timestamps_need_a_time_zone():
    t = parse_timestamps(pd.Series(["2026-03-02T06:00:00+10:00", "2026-03-01T20:00:01Z"]), "x")
    assert t[1] - t[0] == 1.0
    with pytest.raises(TagError, match=r"log column timestamp \[ISO 8601\]: '2026-03-02T06:00:01' in data row 2 has "
                                       "no time zone"):
        parse_timestamps(pd.Series(["2026-03-02T06:00:00+10:00", "2026-03-02T06:00:01"]), "log column timestamp")


def _exit2(tmp, args):
    res = CliRunner().invoke(main, ["calibrate", *map(str, args), "--out", str(tmp / "bad-out"), "--no-figures"])
    assert res.exit_code == 2, res.output
    assert not (tmp / "bad-out").exists()
    lines = [ln for ln in res.output.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, res.output
    return lines[0]


@pytest.mark.parametrize("edit,expect", [
    (lambda f: f.assign(timestamp=f["timestamp"].str.replace("+10:00", "", regex=False)),
     "log column timestamp [ISO 8601]"),
    (lambda f: f.assign(value=f["value"].astype(object).where(f.index != 40, "overload")),
     "non-numeric value 'overload'"),
    (lambda f: f[f["tag"] != "AFC.VFD.FOUT"], "log tag AFC.VFD.FOUT (chain_speed) [Hz]: no rows with this tag"),
    (lambda f: f.rename(columns={"value": "val"}), "log column value: missing"),
])
def test_unusable_export_exits_2_naming_tag_and_unit(export, tmp_path, edit, expect):
    tmp, *_ = export
    edit(pd.read_csv(tmp / "long.csv", comment="#")).to_csv(tmp_path / "bad.csv", index=False)
    line = _exit2(tmp_path, [tmp_path / "bad.csv", tmp / "face.toml", "--tag-map", tmp / "tags.toml"])
    assert expect in line, line


@pytest.mark.parametrize("drives,expect", [
    ({k: v for k, v in DRIVES.items() if k != "gear_ratio"},
     "log tag AFC.VFD.FOUT (chain_speed) [Hz]: a VFD output frequency needs the scenario's drives.gear_ratio"),
])
def test_frequency_without_the_drive_train_exits_2(export, tmp_path, drives, expect):
    tmp, *_ = export
    (tmp_path / "face.toml").write_text(scenario_to_toml(_face(**drives)))
    line = _exit2(tmp_path, [tmp / "long.csv", tmp_path / "face.toml", "--tag-map", tmp / "tags.toml"])
    assert expect in line, line


@pytest.mark.parametrize("replace,expect", [
    (('unit = "shield"', 'unit = "furlong"'), "log tag SHR.POS.SHIELD (shearer_position) [furlong]: unit must be one "
                                              "of m, shield"),
    (("shield_width_m = 1.75", ""), "log tag SHR.POS.SHIELD (shearer_position) [shield]: a shield number needs "
                                    "[shearer] shield_width_m [m] > 0"),
    (('"AFC.BUS.U" = { quantity = "voltage", unit = "V" }', ""), None),
])
def test_bad_tag_maps(export, tmp_path, replace, expect):
    tmp, s, *_ = export
    text = (tmp / "tags.toml").read_text().replace(*replace)
    (tmp_path / "tags.toml").write_text(text)
    if expect is None:  # no voltage tag: the scenario's drives.motor_voltage_v is used
        log = read_log(tmp / "long.csv", tag_map=tmp_path / "tags.toml", drive_train=drive_train(s))
        assert "3300 V" in log.conversions["power"]
        no_u = drive_train(_face(**{k: v for k, v in DRIVES.items() if k != "motor_voltage_v"}))
        with pytest.raises(TagError, match=r"log tag AFC.MG1.I \(current_head1\) \[A\]: a motor current needs a "
                                           r"voltage \[V\] tag or the scenario's drives.motor_voltage_v"):
            read_log(tmp / "long.csv", tag_map=tmp_path / "tags.toml", drive_train=no_u)
        return
    line = _exit2(tmp_path, [tmp / "long.csv", tmp / "face.toml", "--tag-map", tmp_path / "tags.toml"])
    assert expect in line, line


def test_wide_log_with_iso_times_currents_and_vfd_frequency(tmp_path):
    """Column names alone: timestamp (ISO 8601), current_<drive>_a, power_factor, vfd_frequency_hz; U from the
    scenario."""
    s = _face(**DRIVES)
    tr = drive_train(s)
    n = 60
    t = pd.Timestamp("2026-06-01T22:00:00-04:00") + pd.to_timedelta(np.arange(n) * 1.5, unit="s")
    f_hz = np.full(n, 30.0)
    frame = pd.DataFrame({"timestamp": [x.isoformat() for x in t], "shearer_position_m": np.linspace(150, 140, n),
                          "vfd_frequency_hz": f_hz, "current_head_a": 100 + np.arange(n) % 7,
                          "current_tail_a": 50.0 + np.arange(n) % 5, "power_factor": 0.8})
    frame.to_csv(tmp_path / "w.csv", index=False)
    log = read_log(tmp_path / "w.csv", drive_train=tr)
    assert log.time_s[-1] == pytest.approx(1.5 * (n - 1))
    assert log.chain_speed_m_per_s[0] == pytest.approx(30.0 / 2 * 2 * math.pi * tr.sprocket_radius_m / 39.0)
    assert log.drive_power_w["head"][0] == pytest.approx(math.sqrt(3) * 3300 * 100 * 0.8)
    assert tr.sprocket_radius_m == pytest.approx(0.68485 / 2, rel=1e-4)  # D/2 of the 7-tooth sprocket
    frame.drop(columns="power_factor").to_csv(tmp_path / "w2.csv", index=False)
    log2 = read_log(tmp_path / "w2.csv", drive_train=tr)  # cos φ from drives.motor_power_factor
    assert log2.drive_power_w["head"][0] == pytest.approx(math.sqrt(3) * 3300 * 100 * 0.86)


def test_tag_map_refuses_unknown_quantities(tmp_path):
    (tmp_path / "t.toml").write_text('[tags]\n"X" = { quantity = "torque", unit = "Nm" }\n')
    with pytest.raises(TagError, match="unknown quantity 'torque'"):
        load_tag_map(tmp_path / "t.toml")


def test_shipped_shift_example_calibrates_end_to_end(tmp_path):
    """examples/logs/shift_long.csv (written by --synthesize --long-format, seed 7: f 0.32, f1 0.52, λ 0.45 on the
    200 m face of examples/logs/shift_face.toml), read through its tag map."""
    import json
    from pathlib import Path

    ex = Path(__file__).resolve().parents[2] / "examples" / "logs"
    assert (ex / "shift_long.csv").stat().st_size < 2e6
    res = CliRunner().invoke(main, ["calibrate", str(ex / "shift_long.csv"), str(ex / "shift_face.toml"),
                                    "--tag-map", str(ex / "shift_long.tags.toml"), "--out", str(tmp_path / "o"),
                                    "--no-figures", "--bootstrap", "200"])
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "o" / "calibration.json").read_text())
    par = {p["name"]: p for p in doc["parameters"]}
    for k, v in {"f": 0.32, "f1": 0.52, "kappa": 0.234, "lambda": 0.45}.items():
        assert par[k]["status"] == "identified" and par[k]["ci_low"] <= v <= par[k]["ci_high"], par[k]
    assert abs(par["f"]["value"] / 0.32 - 1) < 0.02 and abs(par["f1"]["value"] / 0.52 - 1) < 0.02
    assert [p["kind"] for p in doc["passes"]] == ["MG→TG", "TG→MG", "MG→TG", "TG→MG"]
    assert all(p["pattern"] == "BIDI" and abs(p["scenario_kwh"] / p["measured_kwh"] - 1) < 0.01
               for p in doc["passes"])
    assert doc["self_check"]["passed"]


def test_integer_shield_numbers_are_smoothed_not_a_staircase(export, tmp_path):
    """Whole shield numbers (1.75 m steps) as many shearers log them: the path is rebuilt from the change times,
    so it neither stops at every shield nor creeps through a stop, and the calibration is as good as with metres."""
    from scraperflow.calibrate.historian import smooth_staircase
    from scraperflow.calibrate.run import calibrate, log_pieces

    tmp, s, frame, truth = export
    long = pd.read_csv(tmp / "long.csv", comment="#")
    pos = long["tag"] == "SHR.POS.SHIELD"
    long.loc[pos, "value"] = np.round(long.loc[pos, "value"])
    long.to_csv(tmp_path / "int.csv", index=False)
    log = read_log(tmp_path / "int.csv", tag_map=tmp / "tags.toml", drive_train=drive_train(s))
    assert "smoothed" in log.conversions["shearer_position"]
    ok = frame["power_head_kw"].notna().to_numpy().copy()
    ok[0] = False
    x_true = frame["shearer_position_m"].to_numpy()[ok]
    assert np.max(np.abs(log.shearer_position_m - x_true)) < 0.75 * 1.75  # within a shield, mostly far better
    assert np.median(np.abs(log.shearer_position_m - x_true)) < 0.25
    assert len(log_pieces(log, 0.8)) < 200  # not a stop and a start at each of ~180 shields per pass
    r = calibrate(log, s, rng=np.random.default_rng(0), n_boot=100)
    assert abs(r.parameter("f").value / truth["f"] - 1) < 0.02
    assert abs(r.parameter("f1").value / truth["f1"] - 1) < 0.03
    # a stop: the shearer sits at the shield centre, it does not creep across the standstill
    n = np.concatenate([np.repeat([10, 11, 12], 10), np.full(100, 13), np.repeat([14, 15, 16, 17], 10),
                        np.full(40, 18)]).astype(float)
    t = np.arange(float(n.size))
    at_t, at_x = smooth_staircase(t, n)
    x = np.interp(t, at_t, at_x)
    assert np.all(np.abs(x[40:125] - 13.0) < 1e-9)  # standing at shield 13 from 5 s after reaching it
    assert np.all(np.abs(x - n) <= 0.5 + 1e-9)


def test_long_format_parquet_with_zoned_datetimes(export, tmp_path):
    """Parquet exports carry real timestamps: zoned ones are read, naive ones refused like naive text."""
    tmp, s, *_ = export
    long = pd.read_csv(tmp / "long.csv", comment="#")
    ref = read_log(tmp / "long.csv", tag_map=tmp / "tags.toml", drive_train=drive_train(s))
    zoned = long.assign(timestamp=pd.to_datetime(long["timestamp"], format="ISO8601"))
    zoned.to_parquet(tmp_path / "z.parquet", index=False)
    log = read_log(tmp_path / "z.parquet", tag_map=tmp / "tags.toml", drive_train=drive_train(s))
    assert log.time_s == pytest.approx(ref.time_s, abs=1e-6) and log.power_w == pytest.approx(ref.power_w)
    zoned.assign(timestamp=zoned["timestamp"].dt.tz_localize(None)).to_parquet(tmp_path / "n.parquet", index=False)
    with pytest.raises(TagError, match=r"log column timestamp \[ISO 8601\]: .* has no time zone"):
        read_log(tmp_path / "n.parquet", tag_map=tmp / "tags.toml", drive_train=drive_train(s))


def test_negative_current_or_power_names_the_tag(export, tmp_path):
    tmp, s, *_ = export
    long = pd.read_csv(tmp / "long.csv", comment="#")
    bad = long.copy()
    bad.loc[bad.index[bad["tag"] == "AFC.TG1.I"][5], "value"] = -3.0
    bad.to_csv(tmp_path / "neg.csv", index=False)
    with pytest.raises(TagError, match=r"log tag AFC.TG1.I \(current_tail\) \[A\]: negative motor current"):
        read_log(tmp_path / "neg.csv", tag_map=tmp / "tags.toml", drive_train=drive_train(s))
    wide = pd.DataFrame({"t": np.arange(30.0), "x": np.linspace(100, 90, 30), "p": np.r_[-1.0, np.full(29, 300.0)]})
    wide.to_csv(tmp_path / "w.csv", index=False)
    (tmp_path / "w.toml").write_text('layout = "wide"\ntimestamp_column = "t"\ntime_unit = "s"\n[tags]\n'
                                     '"x" = { quantity = "shearer_position", unit = "m" }\n'
                                     '"p" = { quantity = "power", unit = "MW" }\n')
    with pytest.raises(TagError, match=r"log tag p \(power\) \[MW\]: negative electrical input power"):
        read_log(tmp_path / "w.csv", tag_map=tmp_path / "w.toml")
