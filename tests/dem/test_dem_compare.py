"""Comparison series and calibration, on the committed sample case and on a synthetic "DEM"
run made by the 1-D model itself with a known ξ (which calibration must recover)."""

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from scraperflow.coalflow.grid import Grid
from scraperflow.dem.calibrate import (Calibration, apply_calibration, calibrate, fit_xi, front_kinematics,
                                       mass_ahead_of_chain, misfit, plateau_xi, read_calibration, validate_runs,
                                       write_calibration)
from scraperflow.dem.compare import (DEFAULT_PLAN, SamplingPlan, block_means, compare_run, dem_samples, disperse,
                                     overlap_matrix, run_model, steady_load_kg_per_m)
from scraperflow.dem.deck import DemCase
from scraperflow.dem.figures import comparison_figures, plot_misfit
from scraperflow.dem.readers import DemRun, DumpFrame, SensorSeries, read_case
from scraperflow.dem.results import (DispersionTest, FrontKinematics, MassAheadOfChain, MeasuredSpeedRatio, Plateau,
                                     SensorArrival, SpeedRatio)
from scraperflow.io import write_json
from scraperflow.scenario import case_study

DATA = Path(__file__).resolve().parents[1] / "data" / "dem"
XI_TRUE = 0.88
#: Keys of the written result blocks before they became dataclasses (commit 6078b20).
KEYS = json.loads((DATA / "result_keys_v0_1.json").read_text(encoding="utf-8"))


def synthetic_run(xi: float = XI_TRUE, **kw) -> DemRun:
    """A DemRun whose "measurements" are the 1-D model with ratio ``xi`` (cells as particles)."""
    case = DemCase(particle_radius_m=0.07, duration_s=40.0, **kw)
    fld = run_model(case, xi, DEFAULT_PLAN)
    t = np.round(np.arange(0.0, case.duration_s + 1e-9, case.sensor_interval_s), 9)
    m = fld.at(t)
    grid = fld.grid
    win = overlap_matrix(grid.edges_m, case.sensor_windows_m)
    total = m.sum(axis=1) * grid.dx_m
    inserted = case.feed_rate_kg_per_s * np.clip(t - fld.delay_s, 0, None)
    sensors = SensorSeries(t, total, total, inserted - total, inserted, m @ win.T,
                           total * xi * case.chain_speed_m_per_s, total)
    frames = []
    dt = case.timestep_s()
    for tt in np.arange(0.0, case.duration_s + 1e-9, case.dump_interval_s):
        row = fld.at([tt])[0]
        n = grid.n_cells
        frames.append(DumpFrame(int(round(tt / dt)), {
            "x": grid.centres_m.copy(), "y": np.zeros(n), "z": np.full(n, 0.1),
            "vx": np.full(n, xi * case.chain_speed_m_per_s), "mass": row * grid.dx_m}))
    return DemRun(Path(f"synthetic-xi{xi}"), case, dt, sensors, frames, {"wall_time_s": 0.0})


def test_block_means_and_overlaps():
    t = np.arange(0.0, 4.01, 0.5)
    c, m = block_means(t, t, 2.0, 4.0)
    assert c == pytest.approx([1.0, 3.0])
    assert m == pytest.approx([np.mean([0.5, 1, 1.5, 2]), np.mean([2.5, 3, 3.5, 4])])
    edges = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    w = overlap_matrix(edges, [(0.1, 0.6), (0.75, 2.0)])
    assert w == pytest.approx(np.array([[0.15, 0.25, 0.1, 0.0], [0, 0, 0, 0.25]]))


def test_disperse_conserves_mass_inside():
    grid = Grid.uniform(25.0, 0.25)
    m = np.where((grid.centres_m > 10) & (grid.centres_m < 12), 200.0, 0.0)
    out = disperse(m, grid, np.full(grid.n_cells, 20.0), 0.05)
    assert out.sum() == pytest.approx(m.sum(), rel=1e-9)  # sigma = 1.4 m: nothing reaches the ends
    assert out.max() < m.max() and (out > 1).sum() > (m > 1).sum()
    assert disperse(m, grid, np.zeros(grid.n_cells), 0.05) == pytest.approx(m, abs=1e-6)


def test_model_on_the_case():
    case = DemCase(particle_radius_m=0.07)
    fld = run_model(case, 0.9)
    t_late = 50.0
    x = fld.grid.centres_m
    m = fld.at([t_late])[0]
    xs = case.source_centre_m(t_late - fld.delay_s)
    downstream = (x > xs + 2.0) & (x < case.length_m - 1.0)
    assert m[downstream] == pytest.approx(steady_load_kg_per_m(case, 0.9), rel=1e-9)  # MODEL §3.3c
    assert fld.at([0.5 * fld.delay_s])[0].sum() == 0.0


def test_perfect_agreement_with_itself():
    run = synthetic_run()
    c = compare_run(run, XI_TRUE)
    for name, st in c.stats.items():
        assert st.n >= 10, name
        assert st.ks_test_p_value == pytest.approx(1.0), name
        assert st.spearman_r == pytest.approx(1.0), name
        assert st.mad == pytest.approx(0.0, abs=1e-6), name
    assert all(abs(a.difference_s) < 1e-6 for a in c.arrival)
    assert c.plateau.relative_error == pytest.approx(0.0, abs=1e-9)
    assert c.speed_ratio.downstream_mean == pytest.approx(XI_TRUE)
    worse = compare_run(run, 1.0)
    assert worse.stats["temporal_variation"].mad > 5.0
    assert worse.plateau.relative_error > 0.1
    lag = [a.difference_s for a in worse.arrival]  # the ξ = 1 model arrives early, more so further on
    assert lag[0] > 0.5 and np.all(np.diff(lag) > 0.3)


def test_samples_do_not_depend_on_the_model():
    run = synthetic_run()
    sm = dem_samples(run)
    a, b = compare_run(sm, 0.8), compare_run(sm, 1.0)
    for name in a.pairs:
        assert np.array_equal(a.pairs[name].coord, b.pairs[name].coord)
        assert np.array_equal(a.pairs[name].dem, b.pairs[name].dem)
    whole = dem_samples(run, SamplingPlan(transient_window_s=None))
    assert whole.window_mask.sum() > sm.window_mask.sum()


def test_calibration_recovers_xi(tmp_path):
    runs = [synthetic_run(), synthetic_run(chain_speed_m_per_s=1.3, feed_rate_kg_per_s=260.0)]
    cal = calibrate(runs)
    assert cal.xi == pytest.approx(XI_TRUE, abs=2e-3)
    assert all(v == pytest.approx(XI_TRUE, abs=3e-3) for v in cal.per_run_xi.values())
    assert cal.objective < 1e-5
    assert plateau_xi(runs[0]) == pytest.approx(XI_TRUE, abs=1e-3)
    xi, f = fit_xi([dem_samples(runs[0])])
    assert misfit([dem_samples(runs[0])], 1.0) > 100 * f
    path = write_calibration(tmp_path / "cal.json", cal)
    back = read_calibration(path)
    assert back.xi == cal.xi and back.training == cal.training
    sc = apply_calibration(case_study("constant_ratio"), back)
    assert sc.coal.coal_velocity_ratio == pytest.approx(XI_TRUE, abs=2e-3)
    spill = apply_calibration(case_study(), back)  # the default flight spill: ξ belongs to the constant ratio
    assert spill.coal.transport_model == "constant_ratio" and spill.coal.surcharge_speed_ratio is None
    assert spill == sc
    (unc, calc), = validate_runs([synthetic_run(chain_speed_m_per_s=0.8, feed_rate_kg_per_s=150.0)], cal)
    assert calc.stats["temporal_variation"].mad < 0.1 * unc.stats["temporal_variation"].mad


@pytest.fixture(scope="module")
def dispersion_cal():
    """ξ and the dispersion test on a linear (model-made) run, judged on a held-out one."""
    return calibrate([synthetic_run()], fit_dispersion=True, holdout=[synthetic_run(chain_speed_m_per_s=1.2)])


def test_dispersion_test_on_a_linear_run_is_not_earned(dispersion_cal):
    cal = dispersion_cal
    d = cal.dispersion_test
    assert not d.earned and d.relative_gain < 0.1
    assert cal.xi == pytest.approx(XI_TRUE, abs=2e-3)


def test_sample_case_comparison_and_figures(tmp_path):
    run = read_case(DATA / "sample_case")
    c = compare_run(run, 0.9, SamplingPlan(transient_window_s=None, total_block_s=1.0, series_block_s=1.0,
                                           profile_start_s=2.0, profile_every_s=2.0))
    assert c.pairs["total_coal_quantity"].model.size >= 3
    assert c.stats["total_coal_quantity"].spearman_r > 0.9  # both rise with the feed
    files = comparison_figures(c, tmp_path, "sample")
    files.append(plot_misfit(np.linspace(0.8, 1, 5), np.linspace(1, 2, 5), 0.9, tmp_path / "m.png"))
    for f in files:
        assert f.stat().st_size > 10_000 and f.read_bytes()[:4] == b"\x89PNG"


# --------------------------------------------------------------------------------------------
# result dataclasses: the keys of validation.json / calibration.json, and reading them back
# --------------------------------------------------------------------------------------------
def _through_json(d: dict) -> dict:
    """What a file holds: NaN written as null (as :func:`scraperflow.io.write_json` does)."""
    def null(v):
        if isinstance(v, float) and np.isnan(v):
            return None
        if isinstance(v, dict):
            return {k: null(x) for k, x in v.items()}
        return [null(x) for x in v] if isinstance(v, (list, tuple)) else v
    return json.loads(json.dumps(null(d), allow_nan=False))


def test_comparison_records_keep_the_written_keys():
    c = compare_run(synthetic_run(), XI_TRUE)
    s = c.summary()
    # every key 0.1 wrote, in its order; 0.2 adds the transport model and its parameters at the end
    assert list(s) == KEYS["comparison_summary"] + ["transport"]
    assert s["transport"] == {"transport_model": "constant_ratio", "coal_velocity_ratio": XI_TRUE}
    assert isinstance(c.plateau, Plateau) and isinstance(c.speed_ratio, SpeedRatio)
    assert all(isinstance(a, SensorArrival) for a in c.arrival)
    assert len(c.arrival) == len(c.samples.run.case.sensor_windows_m)
    assert [list(a) for a in s["arrival"]] == [KEYS["arrival"]] * len(c.arrival)
    assert list(s["plateau"]) == KEYS["plateau"] and list(s["speed_ratio"]) == KEYS["speed_ratio"]
    # round trip: the written mapping rebuilds the record
    assert Plateau(**s["plateau"]) == c.plateau and SpeedRatio(**s["speed_ratio"]) == c.speed_ratio
    assert tuple(SensorArrival(**a) for a in s["arrival"]) == c.arrival
    assert [a.window for a in c.arrival] == [1, 2, 3]


def test_plateau_without_dem_plateau_is_nan_and_written_as_null(tmp_path):
    c = compare_run(read_case(DATA / "sample_case"), 1.0)
    assert np.isnan(c.plateau.dem_kg_per_m) and np.isnan(c.plateau.relative_error) and c.plateau.windows_used == 0
    assert c.plateau.model_kg_per_m == pytest.approx(steady_load_kg_per_m(c.samples.run.case, 1.0))
    doc = json.loads(write_json(tmp_path / "v.json", c.summary()).read_text(encoding="utf-8"))
    assert doc["plateau"] == {"dem_kg_per_m": None, "model_kg_per_m": c.plateau.model_kg_per_m,
                              "relative_error": None, "windows_used": 0}


def test_front_kinematics_and_mass_ahead_records():
    run = synthetic_run()
    fk = front_kinematics(run)
    assert list(fk.to_dict()) == KEYS["front"] and fk.note is None
    assert len(fk.t_s) == len(fk.x10_m) == len(fk.x90_m) >= 4
    assert fk.speed10_ratio == pytest.approx(XI_TRUE, abs=0.01)  # the model-made front moves at ξ v_j
    assert FrontKinematics.from_dict(_through_json(fk.to_dict())) == fk
    fast = front_kinematics(synthetic_run(chain_speed_m_per_s=5.0, feed_rate_kg_per_s=1000.0))
    assert list(fast.to_dict()) == KEYS["front_not_seen"] and fast.note and fast.speed10_ratio is None
    assert FrontKinematics.from_dict(_through_json(fast.to_dict())) == fast
    back = FrontKinematics.from_dict({**fk.to_dict(), "r2_sqrt": None})  # NaN comes back from null
    assert np.isnan(back.r2_sqrt)
    m = mass_ahead_of_chain(run, XI_TRUE, 0.0)
    assert list(m.to_dict()) == KEYS["mass_ahead_of_chain"] and m.frames > 0
    assert m.model_max_kg == pytest.approx(0.0, abs=1e-6)  # no dispersion: nothing ahead of the flights
    assert MassAheadOfChain.from_dict(_through_json(m.to_dict())) == m


def test_calibration_records_keep_the_written_keys_and_read_back(dispersion_cal, tmp_path):
    cal = dispersion_cal
    d = cal.to_dict()
    assert list(d) == KEYS["calibration"]
    folder = cal.training[0]
    assert isinstance(cal.measured_speed_ratio[folder], MeasuredSpeedRatio)
    assert list(d["measured_speed_ratio"][folder]) == KEYS["measured_speed_ratio"]
    assert isinstance(cal.dispersion_test, DispersionTest)
    assert list(d["dispersion_test"]) == KEYS["dispersion_test"]
    assert list(d["dispersion_test"]["mass_ahead_of_chain"][folder]) == KEYS["mass_ahead_of_chain"]
    assert list(d["dispersion_test"]["front"][folder]) == KEYS["front"]
    assert list(d["plan"]) == KEYS["plan"] and d["plan"] == asdict(cal.plan)
    assert d["coal_velocity_ratio"] == d["xi"] == cal.xi
    back = read_calibration(write_calibration(tmp_path / "cal.json", cal))
    assert back == cal and back.to_dict() == d
    assert DispersionTest.from_dict(_through_json(cal.dispersion_test.to_dict())) == cal.dispersion_test
    # without the dispersion test the file keeps an empty block, and reads back as None
    plain = Calibration(cal.xi, cal.objective, cal.training, cal.per_run_xi, cal.measured_speed_ratio)
    assert plain.to_dict()["dispersion_test"] == {} and plain.to_dict()["plan"] == {}
    assert read_calibration(write_calibration(tmp_path / "plain.json", plain)) == plain
