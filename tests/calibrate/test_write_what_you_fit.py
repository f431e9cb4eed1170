"""Write what you fit (MODEL §15, issue 19): one-pass logs with collinear f1 and κ.

At one operating point (and on a trough filled to the lateral-height cap) f1 ∫M dx and κ ∫h² dx
are collinear: the log fixes their combination, not each. The calibration moves the prior only
along the directions the log determines (nearest point to the prior in prior-scaled coordinates,
:func:`~scraperflow.calibrate.fit.prior_projection`; f1, κ and λ labelled *combined*), so the
calibrated scenario reproduces the log's energy, and on held-out passes of the same face it is
never further from the truth than the prior, except by what the log cannot tell: the undetermined
direction and the calibrated prediction's own noise. The self-check runs the written scenario
along the log's path; writing the prior f1 beside a fitted f fails it.
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from scraperflow.adapter import cut_params, mech_params
from scraperflow.calibrate import fit as F
from scraperflow.calibrate import run as R
from scraperflow.calibrate import shares as S
from scraperflow.calibrate.drive import drive_path
from scraperflow.calibrate.log import read_log
from scraperflow.calibrate.run import calibrate, log_pieces, path_power_w
from scraperflow.calibrate.synth import SynthSettings, synthesize, synthetic_path
from scraperflow.scenario import load_scenario, scenario_from_dict


def _face(length_m, speeds, resistance=None):
    data = load_scenario(None).model_dump()
    data["face"]["length_m"] = length_m
    data["face"]["snake_length_m"] = 30.0
    data["numerics"]["grid_dx_m"] = 0.45
    data["speeds"].update(zip(("haulage_speed_m_per_min", "chain_speed_m_per_min", "drum_speed_r_per_min"), speeds))
    data["resistance"].update(resistance or {})
    return scenario_from_dict(data)


def _theta(s):
    r = s.resistance
    return [r.chain_pan_friction, r.coal_pan_friction, r.coal_pan_friction * r.lateral_pressure_coefficient]


def _one_pass(vq, vj, **kw):
    return SynthSettings(passes=1, pieces_per_pass=(1, 1), haulage_m_per_min=(vq, vq), chain_m_per_min=(vj, vj), **kw)


def _pass_energy_kwh(scenario, vq, vj):
    pieces = synthetic_path(scenario, _one_pass(vq, vj), np.random.default_rng(0))
    t = np.linspace(pieces[0].t0_s, pieces[-1].t1_s, 3001)
    return float(np.trapezoid(path_power_w(scenario, pieces, t), t)) / 3.6e6


def _log(tmp_path, truth, seed=19, noise_kw=12.0):
    sp = truth.speeds
    st = _one_pass(sp.haulage_speed_m_per_min, sp.chain_speed_m_per_min, dt_s=1.0, noise_kw=noise_kw, gaps=0)
    frame, _ = synthesize(truth, st, np.random.default_rng(seed), theta_true=_theta(truth))
    frame.to_csv(tmp_path / "one.csv", index=False)
    return read_log(tmp_path / "one.csv")


#: (truth, prior, held-out operating points (haulage, chain) [m/min]): another face at another operating point
#: (frictions not the defaults, λ not the prior's), and the overloaded case study (trough at the lateral-height cap)
FACES = {
    "250 m face, 4.5/60": (_face(250.0, (4.5, 60.0, 30.0), {"chain_pan_friction": 0.40, "coal_pan_friction": 0.38}),
                           _face(250.0, (4.5, 60.0, 30.0)), [(3.0, 40.0), (7.0, 50.0), (8.0, 70.0)]),
    "250 m face, λ not the prior's": (_face(250.0, (4.5, 60.0, 30.0), {
        "chain_pan_friction": 0.40, "coal_pan_friction": 0.38, "lateral_pressure_coefficient": 0.5}),
        _face(250.0, (4.5, 60.0, 30.0)), [(3.0, 40.0), (7.0, 50.0), (5.0, 30.0)]),
    "overloaded case study": (_face(340.0, (6.0, 40.0, 35.0), {"coal_pan_friction": 0.55}),
                              _face(340.0, (6.0, 40.0, 35.0)), [(4.0, 40.0), (8.0, 50.0), (5.0, 30.0)]),
}


def _held_out_errors(truth, prior, r, vq, vj):
    """Relative energy errors against the truth of one held-out pass at (vq, vj) [m/min] [-]: of the prior, of the
    calibrated scenario as written, of the reachable θ (the truth with its undetermined component put back at the
    prior's: what a noise-free log of the same pass calibrates to), and the 95 % half-width of the calibrated
    scenario's prediction from the fit's covariance of θ."""
    c, p = cut_params(truth), mech_params(truth)
    pieces = synthetic_path(truth, _one_pass(vq, vj), np.random.default_rng(0))
    t = np.linspace(pieces[0].t0_s, pieces[-1].t1_s, 3001)
    d = drive_path(pieces, c, p, t)  # the load history does not depend on θ: one run for every θ
    w = S.energy_weights(t, np.zeros(t.size, int), np.ones(t.size, bool))

    def energy(theta):
        return float(w @ F.predicted_power_w(p, theta, d))

    th_cal = F.theta_of(mech_params(r.scenario))
    e_true = energy(_theta(truth))
    g = w @ F.regressors(p, th_cal, d)
    half = F.Z95 * float(np.sqrt(g @ r.theta_covariance @ g)) / e_true
    reach = r.projection.nearest(_theta(truth))
    return (energy(_theta(prior)) / e_true - 1, energy(th_cal) / e_true - 1, energy(reach) / e_true - 1, half)


@pytest.mark.parametrize("name", list(FACES))
def test_one_pass_collinear_log_writes_the_combination_it_fits(tmp_path, name):
    truth, prior, held_out = FACES[name]
    log = _log(tmp_path, truth)
    r = calibrate(log, prior, rng=np.random.default_rng(0), n_boot=100)
    st = {e.name: e.status for e in r.parameters}
    assert st == {"f": "identified", "f1": "combined", "kappa": "combined", "lambda": "combined"}, r.parameters
    assert r.held == ("direction",) and r.projection is not None
    res = r.scenario.resistance
    # the written scenario is the fit: f, f1 and λ fitted together (κ = f1 λ), f1 not the prior's
    assert res.coal_pan_friction == pytest.approx(r.parameter("f1").value, rel=1e-12)
    assert res.coal_pan_friction != pytest.approx(prior.resistance.coal_pan_friction, rel=1e-3)
    assert res.lateral_pressure_coefficient == pytest.approx(r.parameter("lambda").value, rel=1e-12)
    assert res.coal_pan_friction * res.lateral_pressure_coefficient == pytest.approx(r.parameter("kappa").value,
                                                                                      rel=1e-9)
    assert res.chain_pan_friction == pytest.approx(r.parameter("f").value, rel=1e-12)
    # the prior moved only along what the log fixes: the undetermined direction is the prior's
    th = F.theta_of(mech_params(r.scenario))
    assert r.projection.nearest(th) == pytest.approx(th, abs=1e-9)
    assert r.self_check.passed and abs(r.self_check.relative_difference) <= 0.005
    # the calibrated scenario reproduces the log's energy within 1 %
    assert abs(r.self_check.scenario_kwh / r.self_check.measured_kwh - 1) < 0.01
    for p in r.passes:
        assert abs(p.scenario_kwh / p.measured_kwh - 1) < 0.01
    # held-out passes of the same face: never further from the truth than the prior, unless the calibrated scenario
    # is within its own 95 % prediction interval of the reachable point (what any calibration from this log can
    # reach: the prior beats it only where the truth's undetermined component or the log's noise decides)
    for vq, vj in held_out:
        e_prior, e_cal, e_reach, half = _held_out_errors(truth, prior, r, vq, vj)
        assert abs(e_cal) <= abs(e_prior) or abs(e_cal - e_reach) <= half, (vq, vj, e_prior, e_cal, e_reach, half)
        assert abs(e_cal) < 0.01, (vq, vj)


def test_prior_f1_beside_a_fitted_f_fails_the_self_check_and_exits_1(tmp_path, monkeypatch):
    """The old behaviour (only the identified f written, f1 and λ left at the prior) is what the self-check is for."""
    truth, prior, _ = FACES["overloaded case study"]
    log = _log(tmp_path, truth)

    def identified_only(scenario, estimates):
        data = scenario.model_dump()
        for e in estimates:
            if e.key and e.status == "identified":
                sec, key = e.key.split(".")
                data[sec][key] = float(e.value)
        return scenario_from_dict(data)

    monkeypatch.setattr(R, "calibrated_scenario", identified_only)
    r = calibrate(log, prior, rng=np.random.default_rng(0), n_boot=100)
    assert not r.self_check.passed and abs(r.self_check.relative_difference) > 0.05
    from scraperflow.cli import main
    from scraperflow.scenario_toml import scenario_to_toml

    (tmp_path / "prior.toml").write_text(scenario_to_toml(prior))

    res = CliRunner().invoke(main, ["calibrate", str(tmp_path / "one.csv"), str(tmp_path / "prior.toml"), "--out",
                                    str(tmp_path / "out"), "--no-figures", "--bootstrap", "100"])
    assert res.exit_code == 1, res.output
    assert "self-check FAILED" in res.output and "calibrated_scenario.toml was not written" in res.output
    assert not (tmp_path / "out" / "calibrated_scenario.toml").exists()
    assert (tmp_path / "out" / "energy_per_pass.csv").exists()


def test_every_output_labels_every_parameter(tmp_path):
    import json

    import pandas as pd

    from scraperflow.cli import main
    from scraperflow.scenario_toml import scenario_to_toml

    truth, prior, _ = FACES["250 m face, 4.5/60"]
    _log(tmp_path, truth)
    (tmp_path / "prior.toml").write_text(scenario_to_toml(prior))
    res = CliRunner().invoke(main, ["calibrate", str(tmp_path / "one.csv"), str(tmp_path / "prior.toml"), "--out",
                                    str(tmp_path / "out"), "--no-figures", "--bootstrap", "100"])
    assert res.exit_code == 0, res.output
    out = tmp_path / "out"
    doc = json.loads((out / "calibration.json").read_text())
    assert {p["name"]: p["status"] for p in doc["parameters"]} == {
        "f": "identified", "f1": "combined", "kappa": "combined", "lambda": "combined"}
    assert doc["self_check"]["passed"] and doc["held_at_prior"] == ["direction"]
    csv = pd.read_csv(out / "parameters.csv", comment="#")
    assert list(csv["status"]) == ["identified", "combined", "combined", "combined"]
    passes = pd.read_csv(out / "energy_per_pass.csv", comment="#")
    assert len(passes) == 1 and abs(passes["scenario_kwh"][0] / passes["measured_kwh"][0] - 1) < 0.01
    toml = (out / "calibrated_scenario.toml").read_text()
    assert "coal_pan_friction = " in toml and "# combined" in toml
    assert "lateral_pressure_coefficient = 0.35  # prior" not in toml and "# combined" in toml.split(
        "lateral_pressure_coefficient = ")[-1].splitlines()[0]
    assert "# resistance.chain_pan_friction = " in toml and "self-check passed" in toml
    loaded = load_scenario(out / "calibrated_scenario.toml")
    assert loaded.resistance.coal_pan_friction == pytest.approx(doc["parameters"][1]["value"], rel=1e-12)
    assert "combined" in res.output and "self-check passed" in res.output


def test_the_fit_energy_is_the_log_energy_weights(tmp_path):
    """Energies over fitted rows use the trapezoid weights within segments (the self-check's integral)."""
    truth, prior, _ = FACES["250 m face, 4.5/60"]
    log = _log(tmp_path, truth, noise_kw=0.0)
    r = calibrate(log, prior, rng=np.random.default_rng(0), n_boot=50)
    w = S.energy_weights(log.time_s, log.segment, r.fitted)
    pieces = log_pieces(log, 1.0, tolerance_m=r.path_tolerance_m)
    e_truth = float(w @ path_power_w(truth, pieces, log.time_s)) / 3.6e6
    assert r.self_check.measured_kwh == pytest.approx(e_truth, rel=1e-4)  # noise-free: the log is the truth
    assert r.self_check.scenario_kwh == pytest.approx(e_truth, rel=1e-3)


def test_held_out_rows_are_checked_against_the_prior(tmp_path):
    """--fit-until-s: the self-check also runs the prior along the log's path and compares the held-out energy."""
    truth, prior, _ = FACES["overloaded case study"]
    sp = truth.speeds
    st = SynthSettings(passes=2, pieces_per_pass=(1, 1), haulage_m_per_min=(sp.haulage_speed_m_per_min,) * 2,
                       chain_m_per_min=(sp.chain_speed_m_per_min,) * 2, dt_s=1.0, noise_kw=12.0, gaps=0)
    frame, _ = synthesize(truth, st, np.random.default_rng(3), theta_true=_theta(truth))
    frame.to_csv(tmp_path / "two.csv", index=False)
    log = read_log(tmp_path / "two.csv")
    half = float(log.time_s[-1]) / 2
    r = calibrate(log, prior, rng=np.random.default_rng(0), n_boot=100, fit_until_s=half)
    chk = r.self_check
    assert chk.passed and chk.held_out_not_worse is True
    assert abs(chk.held_out_scenario_kwh / chk.held_out_measured_kwh - 1) < 0.01
    assert abs(chk.held_out_prior_kwh / chk.held_out_measured_kwh - 1) > 0.05
    assert "held-out rows" in chk.describe()


def test_a_failed_fit_with_a_fitted_ratio_writes_and_checks_the_prior(tmp_path):
    """R² < 0.5 with a delivered flow: β fitted on the belt scale, but nothing is written, so the loads the
    self-check compares are those at the prior's β (else the check would fail on a scenario nobody fitted)."""
    from .conftest import short_face

    s = short_face()
    frame, _ = synthesize(s, SynthSettings(passes=1, delivered=True), np.random.default_rng(2), beta_true=0.85)
    frame["power_kw"] = 700 + 50 * np.random.default_rng(1).standard_normal(len(frame))
    frame.to_csv(tmp_path / "n.csv", index=False)
    r = calibrate(read_log(tmp_path / "n.csv"), s, rng=np.random.default_rng(0), n_boot=50)
    assert not r.fit_ok and all(e.status == "prior" for e in r.parameters)
    assert r.scenario.coal.surcharge_speed_ratio == s.coal.surcharge_speed_ratio
    assert r.self_check.passed
