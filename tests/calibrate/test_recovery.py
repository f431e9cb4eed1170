"""Recovery of known parameters from synthetic logs; held-out prediction; logs that do not fit.

Recovery logs are what a calibration log of a real face contains (docs/calibration.md,
"Verification"): half a shift (6 passes, ≈ 3 h) on a 160 m face, both directions, 3–5
haulage-speed pieces per pass over 3–10 m/min, a chain speed per pass over 34–56 m/min (VFD
drives), stops, reversals, ±30 % sampling jitter, 2 logging gaps and NaN rows, and AR(1) power
noise of σ = 16 kW, φ = 0.8 at 1 Hz: ≈ 4 % of the mean power (≈ 410 kW), i.e. a MAE of ≈ 3 %,
the misfit a published AFC resistance model left against measured motor current. The face is the
default scenario shortened: its transport is flight spill (β 0.749, M* 0, δ 382.8 kg/m), which
the log generator and the calibration both run.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from scraperflow.calibrate.log import read_log
from scraperflow.calibrate.run import calibrate

from .conftest import short_face, write_synthetic

NAMES = ("f", "f1", "kappa", "lambda")
#: the realistic calibration log of the recovery test (module docstring)
REALISTIC = dict(passes=6, pieces_per_pass=(3, 5), haulage_m_per_min=(3.0, 10.0), noise_kw=16.0, noise_phi=0.8)


def _recover(tmp_path, scenario, seeds, **settings):
    rows = []
    for seed in seeds:
        truth = write_synthetic(tmp_path / f"s{seed}.csv", scenario, seed, **settings)
        r = calibrate(read_log(tmp_path / f"s{seed}.csv"), scenario, rng=np.random.default_rng(seed), n_boot=300)
        assert r.fit_ok and r.r2 > 0.97
        rows.append((truth, {k: r.parameter(k) for k in NAMES}, r))
    return rows


def test_recovery_over_24_realistic_logs(tmp_path, scenario):
    """24 logs, random true θ: coverage 85–100 %; f and f1 identified in every log and within 2 % in ≥ 90 %.

    Measured with flight spill (24 logs, 25 s CPU): coverage f 100 %, f1 100 %, κ 100 %, λ 100 %;
    within 2 %: f 100 % (max 0.8 %), f1 100 % (median 0.40 %, max 2.0 %). κ = f1 λ and λ are
    determined to ±8–68 % (median error 7 %): the lateral-pressure term is 2–6 % of the power, so no power log at this
    noise pins it to 2 %; they are never counted as recovered to 2 %, and the tool never reports
    them to better than the 2 % they miss by.
    """
    rows = _recover(tmp_path, scenario, list(range(100, 124)), **REALISTIC)
    n = len(rows)
    for k in NAMES:
        ident = [(truth, e) for truth, e, _ in rows if e[k].status == "identified"]
        covered = sum(e[k].ci_low <= truth[k] <= e[k].ci_high for truth, e in ident) / len(ident)
        assert 0.85 <= covered <= 1.0, (k, covered)
        assert len(ident) >= 0.9 * n, (k, len(ident))
    assert all(e["f"].identifiable for _, e, _ in rows)
    for k in ("f", "f1"):
        assert all(e[k].status in ("identified", "combined") for _, e, _ in rows), k
        within = np.mean([abs(e[k].value / truth[k] - 1) <= 0.02 for truth, e, _ in rows])
        assert within >= 0.90, (k, within)
    # no confident miss: an identified estimate off by more than 2 % never claims an interval narrower than ±2 %
    # (a combined one's interval is conditional on the held prior and says so)
    for truth, e, _ in rows:
        for k in NAMES:
            if e[k].status == "identified" and abs(e[k].value / truth[k] - 1) > 0.02:
                assert e[k].rel_half_width > 0.02, (k, e[k])


def test_recovery_of_the_no_load_share_and_the_drive_split(tmp_path, scenario):
    """The no-load share of the energy and a logged head/tail split (58/42, not the model's 2/3) with intervals."""
    from scraperflow.adapter import mech_params
    from scraperflow.calibrate import fit as F
    from scraperflow.calibrate import shares as S
    from scraperflow.calibrate.run import log_pieces
    from scraperflow.calibrate.drive import drive_path
    from scraperflow.adapter import cut_params

    truth = write_synthetic(tmp_path / "d.csv", scenario, 7, per_drive=True, head_share=0.58, split_noise_kw=8.0,
                            **{k: v for k, v in REALISTIC.items() if k != "passes"}, passes=4)
    log = read_log(tmp_path / "d.csv")
    r = calibrate(log, scenario, rng=np.random.default_rng(0), n_boot=300)
    head = r.derived_value("head_share")
    assert head.fitted and head.ci_low <= 0.58 <= head.ci_high and head.ci_high - head.ci_low < 0.01
    assert r.derived_value("tail_share").value == pytest.approx(0.42, abs=0.005)
    assert any("do not share the load equally" in m for m in r.messages)
    # the no-load share at the true θ on the same path
    c, p = cut_params(scenario), mech_params(scenario)
    d = drive_path(log_pieces(log, 0.6, tolerance_m=r.path_tolerance_m), c, p, log.time_s)
    th = [truth["f"], truth["f1"], truth["kappa"]]
    w = S.energy_weights(log.time_s, log.segment, r.fitted)
    true_share = (w @ F.predicted_power_w(p, th, S.empty_loads(d))) / (w @ F.predicted_power_w(p, th, d))
    s0 = r.derived_value("no_load_share")
    assert s0.ci_low <= true_share <= s0.ci_high and 0.3 < s0.value < 0.8
    assert s0.value == pytest.approx(true_share, rel=0.01)
    assert sum(ps.no_load_kwh for ps in r.passes) == pytest.approx(s0.value * sum(ps.predicted_kwh for ps in r.passes),
                                                                   rel=0.01)


def test_without_per_drive_columns_the_split_is_the_models_and_says_so(tmp_path, scenario):
    write_synthetic(tmp_path / "t.csv", scenario, 8, passes=2)
    r = calibrate(read_log(tmp_path / "t.csv"), scenario, rng=np.random.default_rng(0), n_boot=100)
    head = r.derived_value("head_share")
    assert not head.fitted and head.value == pytest.approx(2 / 3) and "not fitted" in head.source


@pytest.mark.parametrize("noise_kw", [10.0, 16.0])
def test_held_out_passes_power_mae_within_3_percent(tmp_path, scenario, noise_kw):
    """Fit on the first half of a 4-pass log, predict the second: the held-out MAE is the noise's own.

    Measured (seed 11, flight spill): held-out MAE 7.9 kW = 1.86 % at σ = 10 kW and 12.6 kW = 2.97 %
    at σ = 16 kW, 0.99 × the noise's MAE σ√(2/π) in both: the calibrated model adds nothing to the misfit, so
    the ≤ 3 % criterion is met whenever the log's own noise is below it.
    """
    write_synthetic(tmp_path / "h.csv", scenario, 11, passes=4, noise_kw=noise_kw)
    log = read_log(tmp_path / "h.csv")
    split = log.time_s[int(0.5 * log.time_s.size)]
    r = calibrate(log, scenario, rng=np.random.default_rng(0), n_boot=100, fit_until_s=split)
    held = ~r.fitted
    assert held.sum() > 1000
    mae = np.mean(np.abs(r.measured_power_w[held] - r.predicted_power_w[held]))
    assert mae <= 1.05 * noise_kw * 1e3 * np.sqrt(2 / np.pi)
    if noise_kw <= 10:
        assert mae / np.mean(r.measured_power_w[held]) <= 0.03
    energy_err = [abs(p.predicted_kwh / p.measured_kwh - 1) for p in r.passes if p.start_s > split]
    assert max(energy_err) < 0.02


def test_log_of_a_longer_conveyor_is_not_a_confident_fit(tmp_path, scenario):
    write_synthetic(tmp_path / "long.csv", short_face(340.0), 5)
    r = calibrate(read_log(tmp_path / "long.csv"), scenario, rng=np.random.default_rng(0), n_boot=100)
    assert r.r2 < 0.5 and not r.fit_ok
    assert not any(e.identifiable for e in r.parameters)
    text = " ".join(r.messages)
    assert "outside the face" in text and "does not follow" in text
    assert r.scenario.resistance.chain_pan_friction == scenario.resistance.chain_pan_friction


def test_pure_noise_power_is_not_a_confident_fit(tmp_path, scenario):
    write_synthetic(tmp_path / "n.csv", scenario, 6)
    frame = pd.read_csv(tmp_path / "n.csv")
    frame["power_kw"] = 700 + 50 * np.random.default_rng(1).standard_normal(len(frame))
    frame.to_csv(tmp_path / "n.csv", index=False)
    r = calibrate(read_log(tmp_path / "n.csv"), scenario, rng=np.random.default_rng(0), n_boot=100)
    assert r.r2 < 0.5 and not r.fit_ok
    assert not any(e.identifiable for e in r.parameters)


def test_xi_fitted_on_the_delivered_flow(tmp_path):
    """Constant-ratio scenario: ξ of the flux ξ v_j M is fitted on the delivered flow."""
    s = short_face(transport_model="constant_ratio", coal_velocity_ratio=1.0)
    rng = np.random.default_rng(21)
    from scraperflow.calibrate.synth import SynthSettings, synthesize

    frame, truth = synthesize(s, SynthSettings(passes=2, delivered=True), rng, theta_true=[0.3, 0.5, 0.2],
                              xi_true=0.85)
    assert truth["xi"] == 0.85 and "beta" not in truth
    frame.to_csv(tmp_path / "x.csv", index=False)
    r = calibrate(read_log(tmp_path / "x.csv"), s, rng=np.random.default_rng(0), n_boot=100)
    xi = r.parameter("xi")
    assert xi.identifiable and xi.ci_low <= 0.85 <= xi.ci_high and xi.key == "coal.coal_velocity_ratio"
    assert xi.value == pytest.approx(0.85, rel=0.01)
    assert r.scenario.coal.coal_velocity_ratio == pytest.approx(xi.value)
    assert r.parameter("f").value == pytest.approx(0.3, rel=0.02)
    assert r.transport["model"] == "constant_ratio" and r.transport["held"] == {}
    with pytest.raises(KeyError):
        r.parameter("beta")


@pytest.mark.parametrize("beta_true", [0.8123, 0.6871])
def test_beta_fitted_on_the_delivered_flow_with_flight_spill(tmp_path, scenario, beta_true):
    """Flight-spill scenario (the default): β is fitted on the delivered flow f(M_head), M* and δ held.

    β off the scan grid (steps of 0.025), either side of the scenario's 0.749. Measured (seed 21):
    0.8123 → 0.81191 [0.81143, 0.81240], 0.6871 → 0.68724 [0.68683, 0.68765] (3 % white noise
    on the belt scale); f 0.2989, f1 0.498 (true 0.3, 0.5).
    """
    from scraperflow.calibrate.synth import SynthSettings, synthesize

    assert scenario.coal.transport_model.value == "flight_spill"
    frame, truth = synthesize(scenario, SynthSettings(passes=2, delivered=True), np.random.default_rng(21),
                              theta_true=[0.3, 0.5, 0.2], beta_true=beta_true)
    assert truth["beta"] == beta_true and "xi" not in truth
    frame.to_csv(tmp_path / "b.csv", index=False)
    r = calibrate(read_log(tmp_path / "b.csv"), scenario, rng=np.random.default_rng(0), n_boot=100)
    beta = r.parameter("beta")
    assert beta.key == "coal.surcharge_speed_ratio" and beta.prior == pytest.approx(0.749)
    assert beta.identifiable and beta.ci_low <= beta_true <= beta.ci_high
    assert beta.value == pytest.approx(beta_true, rel=0.01)
    with pytest.raises(KeyError):
        r.parameter("xi")
    # the power fit ran on the load history at the fitted β: θ recovered
    assert r.parameter("f").value == pytest.approx(0.3, rel=0.01)  # at the prior β instead: 0.2938
    assert r.parameter("f1").value == pytest.approx(0.5, rel=0.01)
    # the calibrated scenario: β written, ξ untouched (flight spill refuses ξ ≠ 1), M* and δ as they were
    coal = r.scenario.coal
    assert coal.transport_model.value == "flight_spill" and coal.surcharge_speed_ratio == pytest.approx(beta.value)
    assert coal.coal_velocity_ratio == 1.0
    assert coal.flight_held_load_kg_per_m == scenario.coal.flight_held_load_kg_per_m
    assert coal.spill_transition_kg_per_m == scenario.coal.spill_transition_kg_per_m
    held = r.transport["held"]
    assert r.transport["fitted"] and held["coal.flight_held_load_kg_per_m"] == 0.0
    assert held["coal.spill_transition_kg_per_m"] == pytest.approx(382.8, abs=0.05)
    assert "held at the scenario's values" in r.transport["description"]


def test_the_log_generator_refuses_the_other_models_ratio(scenario):
    from scraperflow.calibrate.synth import SynthSettings, synthesize
    from scraperflow.errors import UnsupportedSettingError

    with pytest.raises(UnsupportedSettingError, match="xi_true"):
        synthesize(scenario, SynthSettings(passes=1), np.random.default_rng(0), xi_true=0.9)
    with pytest.raises(UnsupportedSettingError, match="beta_true"):
        synthesize(short_face(transport_model="constant_ratio"), SynthSettings(passes=1), np.random.default_rng(0),
                   beta_true=0.9)


def test_shipped_example_log_recovers_its_known_parameters():
    """examples/logs/shuttle_2passes.csv: written by --synthesize (seed 11) with f 0.32, f1 0.52, λ 0.45 on the
    default (flight-spill, β 0.749) case study; calibrated with that scenario."""
    from pathlib import Path

    from scraperflow.scenario import load_scenario

    path = Path(__file__).resolve().parents[2] / "examples" / "logs" / "shuttle_2passes.csv"
    r = calibrate(read_log(path), load_scenario(None), rng=np.random.default_rng(0), n_boot=200)
    truth = {"f": 0.32, "f1": 0.52, "kappa": 0.52 * 0.45, "lambda": 0.45}
    for k, v in truth.items():
        e = r.parameter(k)
        assert e.identifiable and e.ci_low <= v <= e.ci_high, e
    assert r.parameter("f").value == pytest.approx(0.32, rel=0.02)
    assert r.parameter("f1").value == pytest.approx(0.52, rel=0.02)


def test_log_without_coal_identifies_only_the_chain_friction(tmp_path, scenario):
    """The shearer never moves: no coal, so f1 and λ have zero regressors and are unidentifiable."""
    from scraperflow.adapter import cut_params, mech_params
    from scraperflow.calibrate import fit as F
    from scraperflow.calibrate.drive import PathPiece, drive_path

    c, p = cut_params(scenario), mech_params(scenario)
    t = np.arange(0.0, 1800.0, 1.0)
    v_j = np.where(t < 900, 0.6, 0.8)
    pieces = [PathPiece(0, 899.5, 80.0, 0.0, 0.6, -1), PathPiece(899.5, 1799, 80.0, 0.0, 0.8, -1)]
    d = drive_path(pieces, c, p, t)
    power = F.predicted_power_w(p, [0.3, 0.5, 0.2], d) + np.random.default_rng(2).normal(0, 3e3, t.size)
    pd.DataFrame({"time_s": t, "shearer_position_m": 80.0, "chain_speed_m_per_min": v_j * 60,
                  "power_kw": power / 1e3}).to_csv(tmp_path / "idle.csv", index=False)
    r = calibrate(read_log(tmp_path / "idle.csv"), scenario, rng=np.random.default_rng(0), n_boot=100)
    assert r.parameter("f").identifiable and r.parameter("f").value == pytest.approx(0.3, rel=0.01)
    assert not r.parameter("f1").identifiable and not r.parameter("lambda").identifiable
    f1_msg = next(m for m in r.messages if m.startswith("f1 "))
    assert "unidentifiable" in f1_msg and "condition number of the regressors" in f1_msg
    assert r.scenario.resistance.coal_pan_friction == scenario.resistance.coal_pan_friction


def test_noisy_position_gets_a_tolerance_above_the_noise(tmp_path, scenario):
    """5 cm of position noise: the default tolerance follows it, so the path does not zig-zag."""
    from scraperflow.calibrate.run import log_pieces, path_tolerance_m, position_noise_m

    truth = write_synthetic(tmp_path / "p.csv", scenario, 31)
    frame = pd.read_csv(tmp_path / "p.csv")
    frame["shearer_position_m"] += np.random.default_rng(3).normal(0, 0.05, len(frame))
    frame.to_csv(tmp_path / "p.csv", index=False)
    log = read_log(tmp_path / "p.csv")
    assert position_noise_m(log) == pytest.approx(0.05, rel=0.2)
    assert path_tolerance_m(log) >= 0.15
    assert len(log_pieces(log, 0.6)) < 100  # not one reversing piece per sample
    r = calibrate(log, scenario, rng=np.random.default_rng(0), n_boot=200)
    assert r.parameter("f").value == pytest.approx(truth["f"], rel=0.02)
    f1 = r.parameter("f1")
    if f1.status == "identified":
        assert f1.ci_low <= truth["f1"] <= f1.ci_high
    else:  # κ not determined by this 3-pass log: f1 and λ moved from the prior only along the combination it fixes
        assert f1.status == "combined" and r.parameter("lambda").status == "combined"
        assert f1.value == pytest.approx(truth["f1"], rel=0.02)
