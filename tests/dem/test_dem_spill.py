"""Spill-law calibration from tracked particles on a synthetic dump with a known spill rule:
particles in flight compartments of the chain frame, moved back over their rear flight at the
rate g(M) = v_j (1 − β) G(M) of a known closure; the fit must recover (β, M*, δ)."""

import math
from pathlib import Path

import numpy as np
import pytest

from scraperflow.coalflow.transport import FlightSpill
from scraperflow.dem.deck import DemCase
from scraperflow.dem.readers import DemRun, DumpFrame, SensorSeries
from scraperflow.dem.spill import (PlateauBalance, SpillFitError, SpillSamples, calibrate_spill, compartment_index, fit_spill,
                                   run_spill_samples, spill_samples)

TRUE = FlightSpill(0.78, 110.0, 60.0)


def synthetic_frames(*, closure=TRUE, vj=1.0, pitch=1.0, y0=0.5, k0=6, n_comp=20, m_p=0.25, n_frames=8,
                     dt=1.0, seed=5, forward=0.0):
    """Frames (t, ids, x, mass) of particles in compartments k0..k0+n_comp−1 moved by the known rule."""
    rng = np.random.default_rng(seed)
    loads = np.linspace(60.0, 520.0, n_comp)
    comp = np.concatenate([np.full(int(round(q * pitch / m_p)), k0 + i) for i, q in enumerate(loads)])
    y = y0 + (comp + rng.random(comp.size)) * pitch
    ids = np.arange(1, comp.size + 1)
    frames = []
    for n in range(n_frames):
        t = n * dt
        frames.append((t, ids.copy(), y + vj * t, np.full(ids.size, m_p)))
        cur = np.floor((y - y0) / pitch).astype(int)
        new_y = y.copy()
        for k in np.unique(cur):
            members = np.nonzero(cur == k)[0]
            m_k = members.size * m_p / pitch
            n_back = int(round(float(closure.back_spill_flux(m_k, vj)) * dt / m_p))
            pick = rng.choice(members, size=min(n_back, members.size), replace=False)
            new_y[pick] = y0 + (k - 1 + rng.random(pick.size)) * pitch
            if forward > 0:
                rest = np.setdiff1d(members, pick)
                fw = rng.choice(rest, size=int(round(forward * rest.size)), replace=False)
                new_y[fw] = y0 + (k + 1 + rng.random(fw.size)) * pitch
        y = new_y
    return frames


def test_compartment_index_in_the_chain_frame():
    assert list(compartment_index([0.6, 1.49, 1.51, 3.0], 0.0, 1.0, 1.0, 0.5)) == [0, 0, 1, 2]
    # the chain moved 2 m: the same particles 2 m further on are in the same compartments
    assert list(compartment_index([2.6, 3.49, 3.51, 5.0], 2.0, 1.0, 1.0, 0.5)) == [0, 0, 1, 2]


def test_fit_recovers_the_known_spill_law_from_tracked_particles():
    fr = synthetic_frames()
    s = spill_samples([f[0] for f in fr], [f[1] for f in fr], [f[2] for f in fr], [f[3] for f in fr],
                      chain_speed_m_per_s=1.0, pitch_m=1.0, flight_origin_m=0.5,
                      usable=lambda t0, t1, lo, hi: np.ones(len(lo), bool))
    assert len(s) >= 7 * 20 and np.all(s.forward_flux_kg_per_s == 0)
    # each sample is the known flux within one particle per second
    assert np.max(np.abs(s.back_flux_kg_per_s - TRUE.back_spill_flux(s.load_kg_per_m, 1.0))) <= 0.25 + 1e-9
    fit, rms = fit_spill(s)
    assert fit.surcharge_speed_ratio == pytest.approx(0.78, abs=0.005)
    assert fit.flight_held_load_kg_per_m == pytest.approx(110.0, abs=6.0)
    assert fit.spill_transition_kg_per_m == pytest.approx(60.0, abs=12.0)
    assert fit.effective_held_load_kg_per_m == pytest.approx(140.0, abs=3.0)
    assert rms < 0.2


def test_pooled_fit_over_chain_speeds_and_forward_motion_is_seen():
    parts = []
    for vj in (0.6, 1.5):
        fr = synthetic_frames(vj=vj, dt=0.5, seed=11)
        parts.append(spill_samples([f[0] for f in fr], [f[1] for f in fr], [f[2] for f in fr], [f[3] for f in fr],
                                   chain_speed_m_per_s=vj, pitch_m=1.0, flight_origin_m=0.5,
                                   usable=lambda t0, t1, lo, hi: np.ones(len(lo), bool)))
    fit, _ = fit_spill(SpillSamples.concat(parts))
    assert fit.surcharge_speed_ratio == pytest.approx(0.78, abs=0.01)
    assert fit.effective_held_load_kg_per_m == pytest.approx(140.0, abs=5.0)
    fr = synthetic_frames(forward=0.01, n_frames=3)
    s = spill_samples([f[0] for f in fr], [f[1] for f in fr], [f[2] for f in fr], [f[3] for f in fr],
                      chain_speed_m_per_s=1.0, pitch_m=1.0, flight_origin_m=0.5,
                      usable=lambda t0, t1, lo, hi: np.ones(len(lo), bool))
    assert np.sum(s.forward_flux_kg_per_s) > 0


def _tracked_samples():
    fr = synthetic_frames()
    return spill_samples([f[0] for f in fr], [f[1] for f in fr], [f[2] for f in fr], [f[3] for f in fr],
                         chain_speed_m_per_s=1.0, pitch_m=1.0, flight_origin_m=0.5,
                         usable=lambda t0, t1, lo, hi: np.ones(len(lo), bool))


def test_plateau_balance_residual_is_the_steady_mass_balance():
    q, vj, vq = np.array([200.0, 450.0]), np.array([1.0, 0.8]), np.array([0.1, -0.05])
    feed = TRUE.flux(q, vj) - vq * q  # the feed whose plateau is q: f(q) − σ v_q q = Q̄
    bal = PlateauBalance(q, feed, vq, vj)
    np.testing.assert_allclose(bal.residual_kg_per_s(TRUE), 0.0, atol=1e-10)
    slower = FlightSpill(0.7, TRUE.flight_held_load_kg_per_m, TRUE.spill_transition_kg_per_m)
    assert np.all(bal.residual_kg_per_s(slower) < 0)  # a slower bed carries less than the feed


def test_plateau_constrained_fit_matches_the_plateaus_first():
    s = _tracked_samples()
    alone, rms_alone = fit_spill(s)
    # plateaus consistent with the true law: the joint fit stays at the compartment fit
    q, vj, vq = np.array([150.0, 300.0, 500.0]), np.ones(3), np.array([0.1, -0.1, 0.05])
    bal = PlateauBalance(q, TRUE.flux(q, vj) - vq * q, vq, vj)
    joint, rms_joint = fit_spill(s, plateaus=bal)
    assert joint.surcharge_speed_ratio == pytest.approx(alone.surcharge_speed_ratio, abs=0.01)
    assert np.max(np.abs(bal.residual_kg_per_s(joint))) < 0.5
    # plateaus of a faster bed (β 0.85): the joint fit follows them and leaves the compartment samples
    fast = FlightSpill(0.85, TRUE.flight_held_load_kg_per_m, TRUE.spill_transition_kg_per_m)
    bal = PlateauBalance(q, fast.flux(q, vj) - vq * q, vq, vj)
    moved, rms_moved = fit_spill(s, plateaus=bal)
    assert np.max(np.abs(bal.residual_kg_per_s(moved))) < 0.02 * np.max(np.abs(bal.residual_kg_per_s(alone)))
    assert moved.surcharge_speed_ratio > alone.surcharge_speed_ratio + 0.03
    assert rms_moved > 2 * rms_alone  # the RMS is that of the compartment samples


def test_calibrate_spill_reports_both_fits_and_defaults_to_the_compartments():
    run = synthetic_run()
    plateau = {"synthetic-spill": 260.0}
    fit = calibrate_spill([run], plateaus_kg_per_m=plateau)
    assert not fit.plateau_constrained and fit.alternative is not None
    joint = calibrate_spill([run], plateaus_kg_per_m=plateau, plateau_constraint=True)
    assert joint.plateau_constrained and joint.closure == fit.alternative[0] and joint.alternative[0] == fit.closure
    chk, jchk = fit.plateau_check["synthetic-spill"], joint.plateau_check["synthetic-spill"]
    assert abs(jchk["difference"]) < 0.1 * abs(chk["difference"])  # the plateau is matched
    assert chk["xi_alternative_fit"] == pytest.approx(jchk["xi_fit"])
    d = joint.to_dict()
    assert d["plateau_constrained"] and d["alternative_fit"]["plateau_constrained"] is False
    with pytest.raises(SpillFitError, match="plateau"):
        calibrate_spill([run], plateau_constraint=True)


def test_frames_too_far_apart_are_not_paired_and_errors():
    fr = synthetic_frames(dt=2.0, n_frames=3)
    s = spill_samples([f[0] for f in fr], [f[1] for f in fr], [f[2] for f in fr], [f[3] for f in fr],
                      chain_speed_m_per_s=1.0, pitch_m=1.0, flight_origin_m=0.5,
                      usable=lambda t0, t1, lo, hi: np.ones(len(lo), bool))
    assert len(s) == 0
    with pytest.raises(SpillFitError, match="at least 6"):
        fit_spill(s)
    z = SpillSamples(np.full(10, 50.0), np.zeros(10), np.zeros(10), np.ones(10))
    with pytest.raises(SpillFitError, match="no spill"):
        fit_spill(z)


def synthetic_run(tmp_name="synthetic-spill"):
    """A DemRun whose dumps are the synthetic compartments (flights of the deck: x = L − p/2 − k p)."""
    case = DemCase(particle_radius_m=0.07, length_m=40.0, duration_s=7.0, source_start_m=2.0,
                   haulage_speed_m_per_s=0.1)
    fr = synthetic_frames(y0=(case.length_m - 0.5) % 1.0)
    dt = case.timestep_s()
    frames = [DumpFrame(int(round(t / dt)), {"id": ids.astype(float), "x": x, "y": np.zeros(x.size),
                                             "z": np.full(x.size, 0.1), "vx": np.ones(x.size),
                                             "vz": np.zeros(x.size), "mass": m}) for t, ids, x, m in fr]
    t = np.arange(0.0, 7.01, 0.1)
    z = np.zeros_like(t)
    sensors = SensorSeries(t, z, z, z, z, np.zeros((t.size, 3)))
    return DemRun(Path(tmp_name), case, dt, sensors, frames, {})


def test_run_samples_exclude_the_loading_zone_and_the_ends():
    run = synthetic_run()
    s = run_spill_samples(run)
    # compartments 6..25 (x 6.5..26.5 at t = 0, moving 1 m/s): all clear of the source (2-2.7 m) and the ends
    assert len(s) == 7 * 20
    fit = calibrate_spill([run], plateaus_kg_per_m={"synthetic-spill": 300.0})
    assert fit.closure.surcharge_speed_ratio == pytest.approx(0.78, abs=0.005)
    assert fit.diameter_over_flight_height["synthetic-spill"] == pytest.approx(0.14 / 0.15)
    chk = fit.plateau_check["synthetic-spill"]
    c = run.case
    assert chk["xi_plateau"] == pytest.approx((c.feed_rate_kg_per_s / 300.0 + 0.1) / 1.0)
    b = fit.closure.surcharge_speed_ratio
    assert chk["xi_fit"] == pytest.approx(b + (1 - b) * fit.closure.effective_held_load_kg_per_m / 300.0)
    d = fit.to_dict()
    assert d["transport_model"] == "flight_spill" and d["n_samples"] == 140
    assert fit.identified and fit.samples_beyond_onset > 50   # loads up to 520 kg/m, onset 170 kg/m
    # a loading zone over the compartments removes them
    near = DemRun(run.folder, DemCase(**{**c.to_dict(), "materials": c.materials, "source_start_m": 15.0,
                                         "feed_end_s": math.inf, "radius_factors": c.radius_factors,
                                         "mass_fractions": c.mass_fractions,
                                         "sensor_windows_m": c.sensor_windows_m}),
                  run.timestep_s, run.sensors, run.frames, {})
    assert len(run_spill_samples(near)) < len(s)


def test_a_fit_without_loads_beyond_the_onset_is_flagged():
    from scraperflow.dem.spill import SpillFit

    fit = SpillFit(FlightSpill(0.7, 0.0, 500.0), 1.0, 100, (50.0, 480.0), 0.0, samples_beyond_onset=0)
    assert not fit.identified and fit.to_dict()["identified"] is False


def _speed_samples(beta_of_v, speeds, seed=3, n=400):
    """Synthetic compartment samples g = v (1 − β(v)) G(M) + noise at each chain speed."""
    from scraperflow.dem.spill import SpillSamples

    rng = np.random.default_rng(seed)
    shape = FlightSpill(0.75, 20.0, 300.0)
    parts = []
    for v in speeds:
        m = rng.uniform(5.0, 560.0, n)
        g = v * (1.0 - beta_of_v(v)) * shape.spill(m) + rng.normal(0.0, 3.0, n)
        parts.append(SpillSamples(m, np.maximum(g, 0.0), np.zeros(n), np.full(n, float(v))))
    return parts


def test_speed_test_finds_a_chain_speed_dependence_only_when_there_is_one():
    from scraperflow.dem.spill import spill_speed_test

    speeds = [0.55, 0.9, 1.3, 1.7]
    names = [f"v{v}" for v in speeds]
    flat = spill_speed_test(_speed_samples(lambda v: 0.75, speeds), names, [40] * 4, n_boot=60)
    assert not flat.demanded and flat.intervals["slope"][0] < 0.0 < flat.intervals["slope"][1]
    assert flat.closure.surcharge_speed_ratio == pytest.approx(0.75, abs=0.01)
    lo, hi = flat.intervals["beta"]
    assert lo < 0.75 < hi
    for r in flat.per_run.values():
        assert r["beta"] == pytest.approx(0.75, abs=0.02)
    slope = spill_speed_test(_speed_samples(lambda v: 0.68 + 0.08 * v, speeds), names, [40] * 4, n_boot=60)
    assert slope.demanded and slope.p_value < 0.05
    assert slope.slope_per_m_per_s == pytest.approx(0.08, abs=0.015)
    with pytest.raises(SpillFitError, match="two chain speeds"):
        spill_speed_test(_speed_samples(lambda v: 0.75, [1.0, 1.0]), ["a", "b"], [40, 40], n_boot=10)


def test_speed_test_needs_the_runs_to_agree_not_only_the_samples():
    """Run-to-run scatter unrelated to speed: the sample bootstrap may see a slope, the runs do not."""
    from scraperflow.dem.spill import spill_speed_test

    speeds = [0.55, 0.6, 0.9, 1.3, 1.6, 1.7]
    offsets = dict(zip(speeds, [0.06, -0.02, -0.06, 0.0, 0.03, 0.0]))  # no trend with speed
    parts = _speed_samples(lambda v: 0.76 + offsets[v], speeds)
    st = spill_speed_test(parts, [f"v{v}" for v in speeds], [40] * 6, n_boot=60)
    assert st.run_slope_95[0] < 0.0 < st.run_slope_95[1]
    assert not st.demanded
