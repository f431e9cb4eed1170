"""Unusable input to the newer commands (issue 20): one line naming the option, field or column,
exit code 2, no traceback, no internal error, nothing written.

Each case was an internal error, a silently accepted option, a missing refusal or a message that
did not name its cause.
"""

from __future__ import annotations


from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from scraperflow.cli import main
from scraperflow.scenario import load_scenario, scenario_from_dict
from scraperflow.scenario_toml import scenario_to_toml

FACE_M = 160.0


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """A short face (160 m) and a synthetic drive log of it."""
    d = tmp_path_factory.mktemp("refusals")
    data = load_scenario(None).model_dump()
    data["face"].update(length_m=FACE_M, snake_length_m=30.0)
    data["numerics"]["grid_dx_m"] = 0.45
    (d / "face.toml").write_text(scenario_to_toml(scenario_from_dict(data)))
    r = CliRunner().invoke(main, ["calibrate", "--synthesize", str(d / "log.csv"), str(d / "face.toml")])
    assert r.exit_code == 0, r.output
    (d / "spec.toml").write_text('name = "r"\n[parameters."face.length_m"]\nlow = 200.0\nhigh = 300.0\nlevels = 2\n')
    return d


def _log(inputs, tmp_path, edit) -> str:
    frame = pd.read_csv(inputs / "log.csv", comment="#")
    edit(frame)
    path = tmp_path / "edited.csv"
    frame.to_csv(path, index=False)
    return str(path)


def _refused(argv, *needles, tmp_path):
    r = CliRunner().invoke(main, argv)
    out = r.output
    assert r.exit_code == 2, out
    assert out.startswith("error: ") and out.count("\n") == 1, out  # one line
    assert "Traceback" not in out and "internal error" not in out
    for n in needles:
        assert n in out, out
    return out


def _one_huge_power(frame):
    frame.loc[5, "power_kw"] = 1e300


def _off_the_face(frame):
    x = frame["shearer_position_m"]
    frame["shearer_position_m"] = x - x.min() + 1249.0  # 1249 m and beyond on a 160 m face


def test_cycle_speeds_without_cycle_is_refused_by_name(tmp_path):
    out = tmp_path / "o"
    _refused(["optimize", "--cycle-speeds", "breakpoints", "--pop", "4", "--gens", "1", "--out", str(out)],
             "--cycle-speeds", "needs --cycle", tmp_path=tmp_path)
    _refused(["optimize", "--cycle-speeds", "per-stage", "--pop", "4", "--gens", "1", "--out", str(out)],
             "--cycle-speeds", tmp_path=tmp_path)  # the default value given explicitly: still not honoured
    assert not out.exists()


def test_calibrate_refuses_an_implausible_power_value(inputs, tmp_path):
    log = _log(inputs, tmp_path, _one_huge_power)
    _refused(["calibrate", log, str(inputs / "face.toml"), "--out", str(tmp_path / "o"), "--no-figures"],
             "power_kw [kW]", "1e+300", "data row 6", tmp_path=tmp_path)
    assert not (tmp_path / "o").exists()


def test_calibrate_refuses_a_log_entirely_off_the_face(inputs, tmp_path):
    log = _log(inputs, tmp_path, _off_the_face)
    _refused(["calibrate", log, str(inputs / "face.toml"), "--out", str(tmp_path / "o"), "--no-figures"],
             "shearer_position_m [m]", "outside the face 0–160 m", "1249.0", tmp_path=tmp_path)
    assert not (tmp_path / "o").exists()


def test_calibrate_still_only_warns_for_a_log_partly_off_the_face(inputs, tmp_path):
    def partly(frame):
        frame["shearer_position_m"] = frame["shearer_position_m"] + 30.0  # 30–190 m on 0–160 m

    log = _log(inputs, tmp_path, partly)
    r = CliRunner().invoke(main, ["calibrate", log, str(inputs / "face.toml"), "--out", str(tmp_path / "o"),
                                  "--no-figures", "--bootstrap", "50"])
    assert r.exit_code == 0 and "outside the face" in r.output, r.output


@pytest.mark.parametrize("target", ["/proc/syn.csv", "/sys/syn.parquet"])
def test_calibrate_synthesize_into_a_virtual_filesystem(inputs, tmp_path, target):
    _refused(["calibrate", "--synthesize", target, str(inputs / "face.toml")], "--synthesize", target,
             "virtual filesystem", tmp_path=tmp_path)


def test_calibrate_synthesize_onto_a_folder(inputs, tmp_path):
    _refused(["calibrate", "--synthesize", str(tmp_path), str(inputs / "face.toml")], "--synthesize",
             "is a directory", tmp_path=tmp_path)


@pytest.mark.parametrize("address", ["not a url", "tcp://host", "tcp://:8786", "bogus://h:1", ""])
def test_sweep_refuses_a_malformed_scheduler_address(inputs, tmp_path, address):
    _refused(["sweep", str(inputs / "spec.toml"), "--scheduler", address, "--out", str(tmp_path / "o")],
             "--scheduler", "not a Dask scheduler address", tmp_path=tmp_path)
    assert not (tmp_path / "o").exists()


def test_report_refuses_a_folder_with_nothing_it_recognises(tmp_path):
    folder = tmp_path / "notes"
    (folder / "sub").mkdir(parents=True)
    (folder / "readme.txt").write_text("hello")
    (folder / "other.json").write_text('{"kind": "something else"}')
    out = tmp_path / "r.html"
    _refused(["report", str(folder), "--out", str(out)], f"RUN_DIR {folder}", "nothing to report",
             tmp_path=tmp_path)
    assert not out.exists()


def test_report_keeps_an_unrecognised_folder_beside_a_recognised_one(tmp_path):
    data = Path(__file__).resolve().parents[1] / "data" / "dem" / "sample_case"
    r = CliRunner().invoke(main, ["validate", str(data), "--whole-run", "--no-figures", "--out",
                                  str(tmp_path / "v")])
    assert r.exit_code == 0, r.output
    (tmp_path / "notes").mkdir()
    r = CliRunner().invoke(main, ["report", str(tmp_path / "v"), str(tmp_path / "notes"), "--out",
                                  str(tmp_path / "r.html")])
    assert r.exit_code == 0 and "not recognised" in r.output, r.output


def test_production_goal_out_of_reach_is_named(tmp_path):
    out = tmp_path / "o"
    text = _refused(["optimize", "--production-min", "15000", "--pop", "4", "--gens", "1", "--out", str(out)],
                    "--production-min", "limits.production_goal_t_per_h [t/h]", "15000 t/h", "production goal",
                    "optimization.haulage_speed_bounds_m_per_min", tmp_path=tmp_path)
    assert "relax the active constraints" not in text
    assert not out.exists()


def test_pass_time_goal_out_of_reach_is_named(tmp_path):
    scen = tmp_path / "s.toml"
    scen.write_text("[limits]\npass_time_goal_min = 5.0\n")
    _refused(["optimize", str(scen), "--pop", "4", "--gens", "1", "--out", str(tmp_path / "o")],
             "limits.pass_time_goal_min [min]", "out of reach", tmp_path=tmp_path)


def test_a_reachable_goal_that_no_candidate_meets_names_the_broken_constraints(tmp_path):
    """Reachable within the bounds (1554 t/h at 7 m/min) but not with the other constraints in 2 generations."""
    r = CliRunner().invoke(main, ["optimize", "--production-min", "1500", "--pop", "8", "--gens", "2",
                                  "--out", str(tmp_path / "o")])
    assert r.exit_code == 1, r.output
    assert r.output.startswith("error: no feasible solution") and r.output.count("\n") == 1
    assert "h5_production, the production goal (limits.production_goal_t_per_h = 1500 t/h)" in r.output


def test_the_original_shapes_of_these_inputs_still_run(inputs, tmp_path):
    """Guard against over-refusal: the untouched log calibrates and the sweep runs serially."""
    r = CliRunner().invoke(main, ["calibrate", str(inputs / "log.csv"), str(inputs / "face.toml"), "--out",
                                  str(tmp_path / "c"), "--no-figures", "--bootstrap", "50"])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(main, ["sweep", str(inputs / "spec.toml"), "--serial", "--no-figures",
                                  "--out", str(tmp_path / "s")])
    assert r.exit_code == 0, r.output
