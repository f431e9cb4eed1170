"""Scenario files: defaults, round trip, profiles and ≥ 20 bad-input cases through the loader."""

import math
import tomllib

import pytest

from scraperflow.errors import ScenarioError
from scraperflow.scenario import (apply_profile, case_study, load_scenario, scenario_from_dict, unit_of,
                                  with_speeds)
from scraperflow.scenario_toml import scenario_to_toml


def test_case_study_defaults_match_the_model_spec():
    s = case_study()
    assert (s.face.length_m, s.face.web_depth_m, s.face.mining_height_m, s.face.recovery_rate) == (340, 0.8, 3.3, 0.98)
    assert (s.speeds.haulage_speed_m_per_min, s.speeds.chain_speed_m_per_min, s.speeds.drum_speed_r_per_min) == (6, 40, 35)
    assert s.conveyor.chain_mass_kg_per_m == 160 and s.drives.drive_count == 3
    assert load_scenario(None) == s


def test_toml_round_trip(tmp_path):
    text = scenario_to_toml(case_study())
    assert scenario_from_dict(tomllib.loads(text)) == case_study()
    f = tmp_path / "s.toml"
    f.write_text(text.replace("length_m = 340.0", "length_m = 250.0"))
    assert load_scenario(f).face.length_m == 250.0


def test_partial_file_takes_defaults(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[speeds]\nchain_speed_m_per_min = 55\n")
    s = load_scenario(f)
    assert s.speeds.chain_speed_m_per_min == 55.0 and s.face.length_m == 340.0


def test_profiles():
    pf = apply_profile(case_study(), "paper_faithful")
    assert pf.resistance.lateral_height_mode == "plate" and pf.drives.spare_power_in_energy
    assert not pf.limits.use_capacity_constraint and pf.optimization.parameter_set == "arsbx_paper_table7"
    assert apply_profile(case_study(), "physical") == case_study()
    with pytest.raises(ScenarioError, match="profile"):
        apply_profile(case_study(), "fancy")


def test_with_speeds_validates():
    assert with_speeds(case_study(), chain_speed_m_per_min=50.0).speeds.chain_speed_m_per_min == 50.0
    with pytest.raises(ScenarioError, match=r"speeds.haulage_speed_m_per_min \[m/min\]"):
        with_speeds(case_study(), haulage_speed_m_per_min=-1.0)


def test_unit_of_suffixes():
    assert unit_of("chain_mass_kg_per_m") == "kg/m"
    assert unit_of("density_kg_per_m3") == "kg/m³"
    assert unit_of("haulage_speed_m_per_min") == "m/min"
    assert unit_of("chain_safety_factor_min") == "-"
    assert unit_of("pass_time_goal_min") == "min"


BAD = [
    ({"face": {"length_m": -340.0}}, "face.length_m", "[m]"),
    ({"face": {"length_m": 10.0}}, "face.length_m", "[m]"),
    ({"face": {"length_m": "long"}}, "face.length_m", "[m]"),
    ({"face": {"length_m": math.inf}}, "face.length_m", "[m]"),
    ({"face": {"inclination_deg": 40.0}}, "face.inclination_deg", "[deg]"),
    ({"face": {"widht_m": 1.0}}, "face.widht_m", "unknown key"),
    ({"faces": {}}, "faces", "unknown key"),
    ({"coal": {"density_kg_per_m3": math.nan}}, "coal.density_kg_per_m3", "[kg/m³]"),
    ({"coal": {"bulk_density_kg_per_m3": 0.0}}, "coal.bulk_density_kg_per_m3", "[kg/m³]"),
    ({"coal": {"coal_velocity_ratio": 1.5}}, "coal.coal_velocity_ratio", "[dimensionless]"),
    ({"conveyor": {"chain_mass_kg_per_m": -5.0}}, "conveyor.chain_mass_kg_per_m", "[kg/m]"),
    ({"conveyor": {"chain_count": 2.5}}, "conveyor.chain_count", "[dimensionless]"),
    ({"conveyor": {"pretension_kn": True}}, "conveyor.pretension_kn", "[kN]"),
    ({"speeds": {"haulage_speed_m_per_min": 0.0}}, "speeds.haulage_speed_m_per_min", "[m/min]"),
    ({"speeds": {"chain_speed_m_per_min": "40"}}, "speeds.chain_speed_m_per_min", "[m/min]"),
    ({"speeds": {"drum_speed_r_per_min": 80.0}}, "speeds.drum_speed_r_per_min", "[r/min]"),
    ({"shearer": {"direction": "sideways"}}, "shearer.direction", "against"),
    ({"shearer": {"hub_diameter_mm": 1500.0}}, "shearer.hub_diameter_mm", "[mm]"),
    ({"drives": {"head_drive_count": 4}}, "drives.head_drive_count", "drive_count"),
    ({"drives": {"drive_efficiency": 1.2}}, "drives.drive_efficiency", "[dimensionless]"),
    ({"numerics": {"cfl_number": 1.5}}, "numerics.cfl_number", "[dimensionless]"),
    ({"numerics": {"grid_dx_m": 0.9}}, "numerics.grid_dx_m", "[m]"),
    ({"optimization": {"haulage_speed_bounds_m_per_min": [7.0, 2.0]}},
     "optimization.haulage_speed_bounds_m_per_min", "[m/min]"),
    ({"optimization": {"population_size": 101}}, "optimization.population_size", "even"),
    ({"limits": {"sa_min_mm2": 20000.0}}, "limits.sa_min_mm2", "[mm²]"),
    ({"schema_version": 3}, "schema_version", "1 or 2"),
    ({"face": {"lenght_m": 300.0}}, "face.lenght_m", "did you mean 'length_m'"),
    ({"drives": {"drive_split": "tail"}}, "drives.drive_split", "'shared' or 'head'"),
]


@pytest.mark.parametrize("data,field,text", BAD, ids=[b[1] for b in BAD])
def test_bad_input_names_field_and_unit(data, field, text):
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    assert info.value.field == field
    assert field in str(info.value) and text in str(info.value)


def test_bad_files(tmp_path):
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario(tmp_path / "missing.toml")
    f = tmp_path / "broken.toml"
    f.write_text("[face\nlength_m = 3")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(f)


# --------------------------------------------------------------------------------------------
# transport model (docs/model.md §3.5, §10, §11)
# --------------------------------------------------------------------------------------------
def _spill(**coal):
    data = case_study().model_dump()
    data["coal"].update(transport_model="flight_spill", **coal)
    return scenario_from_dict(data)


def test_flight_spill_defaults_and_closure():
    from scraperflow.adapter import cut_params
    from scraperflow.scenario import PHYSICAL_TRANSPORT_MODEL

    assert case_study().coal.transport_model == PHYSICAL_TRANSPORT_MODEL == "flight_spill"
    assert case_study("constant_ratio").coal.transport_model == "constant_ratio"
    assert case_study("constant_ratio").coal.surcharge_speed_ratio is None
    s = _spill()
    assert s.coal.surcharge_speed_ratio == 0.749  # the DEM calibration, filled in so exports carry it
    assert s.conveyor.flight_height_m == 0.14 and s.conveyor.pan_inner_width_m == 1.0
    cl = cut_params(s).flight_spill
    # DEM fit M* = 0, δ = 339.6 kg/m on flights holding 118 kg/m, scaled to ρ_b b_p h_f = 950 × 1.0 × 0.14 = 133 kg/m
    assert cl.flight_held_load_kg_per_m == 0.0
    assert cl.spill_transition_kg_per_m == pytest.approx(339.6 * 133.0 / 118.0, rel=1e-12)
    assert cl.steady_load(369.97, 40 / 60, 6 / 60, -1) == pytest.approx(563.87, abs=0.01)
    taller = cut_params(scenario_from_dict({"conveyor": {"flight_height_m": 0.21}})).flight_spill
    assert taller.spill_transition_kg_per_m == pytest.approx(1.5 * cl.spill_transition_kg_per_m, rel=1e-12)
    given = cut_params(_spill(surcharge_speed_ratio=0.82, flight_held_load_kg_per_m=110.0,
                              spill_transition_kg_per_m=20.0)).flight_spill
    assert (given.surcharge_speed_ratio, given.flight_held_load_kg_per_m, given.spill_transition_kg_per_m) == (
        0.82, 110.0, 20.0)
    data = case_study().model_dump()
    data["coal"].update(transport_model="constant_ratio", surcharge_speed_ratio=None)
    assert cut_params(scenario_from_dict(data)).flight_spill is None


def test_flight_spill_round_trip():
    for s in (_spill(), _spill(surcharge_speed_ratio=0.9, flight_held_load_kg_per_m=80.0,
                               spill_transition_kg_per_m=0.0)):
        back = scenario_from_dict(tomllib.loads(scenario_to_toml(s)))
        assert back == s and back.coal.transport_model == "flight_spill"


def test_paper_faithful_sets_the_constant_ratio_with_xi_one():
    pf = apply_profile(_spill(surcharge_speed_ratio=0.85), "paper_faithful")
    assert pf.coal.transport_model == "constant_ratio" and pf.coal.coal_velocity_ratio == 1.0
    assert pf.coal.surcharge_speed_ratio is None
    data = case_study().model_dump()
    data["coal"].update(transport_model="constant_ratio", coal_velocity_ratio=0.9, surcharge_speed_ratio=None)
    assert apply_profile(scenario_from_dict(data), "paper_faithful").coal.coal_velocity_ratio == 1.0


SPILL_BAD = [
    ({"coal": {"transport_model": "flight_spill", "surcharge_speed_ratio": 1.2}}, "coal.surcharge_speed_ratio",
     "[dimensionless]"),
    ({"coal": {"transport_model": "flight_spill", "flight_held_load_kg_per_m": -1.0}},
     "coal.flight_held_load_kg_per_m", "[kg/m]"),
    ({"coal": {"transport_model": "spilling"}}, "coal.transport_model", "constant_ratio"),
    ({"conveyor": {"flight_height_m": 0.5}}, "conveyor.flight_height_m", "[m]"),
    ({"coal": {"transport_model": "flight_spill", "spill_transition_kg_per_m": 650.0}},
     "coal.spill_transition_kg_per_m", "[kg/m]"),
]


@pytest.mark.parametrize("data,field,text", SPILL_BAD, ids=[f"{b[1]}-{i}" for i, b in enumerate(SPILL_BAD)])
def test_flight_spill_keys_validated_by_name(data, field, text):
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    assert info.value.field == field
    assert field in str(info.value) and text in str(info.value)


# ------------------------------------------------------------------------- schema-1 files, export and switch
def _warnings(caplog):
    return [r.getMessage() for r in caplog.records if r.levelname == "WARNING" and r.name.startswith("scraperflow")]


def test_schema1_file_without_transport_model_is_told_the_default_and_how_to_keep_0_1(caplog):
    with caplog.at_level("WARNING", logger="scraperflow"):
        s = scenario_from_dict({"schema_version": 1, "face": {"length_m": 300.0}})
    assert s.coal.transport_model == "flight_spill"
    (w,) = _warnings(caplog)
    assert 'coal.transport_model = "flight_spill"' in w and "0.749" in w
    assert 'to keep the 0.1 behaviour set coal.transport_model = "constant_ratio"' in w


@pytest.mark.parametrize("data", [
    {"schema_version": 1, "coal": {"transport_model": "constant_ratio"}},  # names it: nothing to say
    {"schema_version": 2},  # this version's files: the default is documented
    {"face": {"length_m": 300.0}},
])
def test_no_transport_warning_when_the_file_names_the_model_or_is_schema_2(data, caplog):
    with caplog.at_level("WARNING", logger="scraperflow"):
        scenario_from_dict(data)
    assert not _warnings(caplog)


@pytest.mark.parametrize("section, key, value", [("numerics", "quasi_steady_samples", 201), ("lump", "picks_per_line", 2)])
def test_removed_keys_without_effect_are_ignored_with_a_warning(section, key, value, caplog):
    data = {"schema_version": 1, "coal": {"transport_model": "constant_ratio"}, section: {key: value}}
    with caplog.at_level("WARNING", logger="scraperflow"):
        s = scenario_from_dict(data)
    (w,) = _warnings(caplog)
    assert w.startswith(f"{section}.{key} ignored: removed in scenario schema 2") and "delete the key" in w
    assert s == scenario_from_dict({"coal": {"transport_model": "constant_ratio"}})
    assert key in data[section]  # the caller's mapping is not changed


def test_a_removed_key_that_had_an_effect_is_still_refused(monkeypatch):
    import scraperflow.scenario as sc

    monkeypatch.setattr(sc, "REMOVED_KEYS_WITH_EFFECT", frozenset({("lump", "picks_per_line")}))
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"lump": {"picks_per_line": 2}})
    assert info.value.field == "lump.picks_per_line"


def test_export_then_switch_to_the_constant_ratio_by_editing_one_key(tmp_path, caplog):
    """`scenario export` writes beta for flight spill; editing only coal.transport_model must load."""
    text = scenario_to_toml(case_study())
    assert "surcharge_speed_ratio = 0.749" in text
    edited = text.replace('transport_model = "flight_spill"', 'transport_model = "constant_ratio"')
    assert edited != text
    (tmp_path / "s.toml").write_text(edited)
    with caplog.at_level("WARNING", logger="scraperflow"):
        s = load_scenario(tmp_path / "s.toml")
    assert s.coal.transport_model == "constant_ratio" and s.coal.surcharge_speed_ratio is None
    (w,) = _warnings(caplog)
    assert "coal.surcharge_speed_ratio = 0.749 ignored" in w and "flight-spill closure only" in w
    # the loaded scenario no longer holds it: its own export is clean and reads back without a word
    caplog.clear()
    with caplog.at_level("WARNING", logger="scraperflow"):
        assert scenario_from_dict(tomllib.loads(scenario_to_toml(s))) == s
    assert not _warnings(caplog)
    assert s == case_study("constant_ratio")


def test_export_then_switch_to_flight_spill_by_editing_one_key(tmp_path, caplog):
    data = case_study("constant_ratio").model_dump(mode="json")
    data["coal"]["coal_velocity_ratio"] = 0.85
    text = scenario_to_toml(scenario_from_dict(data))
    edited = text.replace('transport_model = "constant_ratio"', 'transport_model = "flight_spill"')
    (tmp_path / "s.toml").write_text(edited)
    with caplog.at_level("WARNING", logger="scraperflow"):
        s = load_scenario(tmp_path / "s.toml")
    assert s.coal.transport_model == "flight_spill" and s.coal.coal_velocity_ratio == 1.0
    assert s.coal.surcharge_speed_ratio == 0.749
    (w,) = _warnings(caplog)
    assert "coal.coal_velocity_ratio = 0.85 ignored" in w


@pytest.mark.parametrize("coal, key", [
    ({"transport_model": "constant_ratio", "flight_held_load_kg_per_m": 100.0}, "flight_held_load_kg_per_m"),
    ({"transport_model": "constant_ratio", "spill_transition_kg_per_m": 50.0}, "spill_transition_kg_per_m"),
])
def test_other_models_keys_are_ignored_by_name(coal, key, caplog):
    with caplog.at_level("WARNING", logger="scraperflow"):
        s = scenario_from_dict({"coal": coal})
    assert getattr(s.coal, key) is None
    assert any(f"coal.{key}" in w and "ignored" in w for w in _warnings(caplog))
