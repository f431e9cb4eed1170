"""Sweep runs without Dask: values, batching, refused points, restart from checkpoints, outputs."""

import json

import numpy as np
import pandas as pd
import pytest

from scraperflow.model import evaluate_batch
from scraperflow.scenario import case_study, scenario_from_dict
from scraperflow.sweep.run import CHECKPOINT_DIR, evaluate_design, run_sweep
from scraperflow.sweep.spec import sweep_spec_from_dict

SPEC = {
    "name": "t",
    "parameters": {"face.length_m": {"low": 200.0, "high": 400.0, "levels": 3},
                   "face.inclination_deg": {"low": -22.0, "high": 6.0, "levels": 3},
                   "speeds.chain_speed_m_per_min": {"low": 40.0, "high": 60.0, "levels": 2}},
    "run": {"haulage_speed_m_per_min": 5.0},
}


@pytest.fixture
def spec():
    return sweep_spec_from_dict(SPEC)


def test_points_equal_direct_evaluations(spec, tmp_path):
    frame, stats = evaluate_design(spec, case_study(), tmp_path, batch_size=5)
    assert len(frame) == 18 and stats["n_tasks"] == 4
    ok = frame[frame.status == "ok"]
    for row in ok.sample(4, random_state=0).itertuples(index=False):
        data = case_study().model_dump()
        data["face"].update(length_m=row[2], inclination_deg=row[3])
        s = scenario_from_dict(data)
        ref = evaluate_batch(s, 5.0 / 60, row[4] / 60, 35.0 / 60)
        assert getattr(row, "specific_energy_kwh_per_t") == ref.specific_energy_kwh_per_t[0]
        assert getattr(row, "max_chain_tension_kn") == ref.max_chain_tension_n[0] / 1e3
    assert (ok["speeds.haulage_speed_m_per_min"] == 5.0).all() and (ok["speeds.drum_speed_r_per_min"] == 35.0).all()


def test_refused_points_are_rows_with_the_reason(spec, tmp_path):
    frame, _ = evaluate_design(spec, case_study(), tmp_path)
    bad = frame[frame["face.inclination_deg"] == -22.0]
    assert len(bad) == 6 and (bad.status == "error").all()
    assert bad.error.str.contains("face.inclination_deg").all() and bad.specific_energy_kwh_per_t.isna().all()
    assert (frame[frame["face.inclination_deg"] > -22].status == "ok").all()


def test_batch_size_does_not_change_the_rows(spec, tmp_path):
    a, _ = evaluate_design(spec, case_study(), tmp_path / "a", batch_size=1)
    b, _ = evaluate_design(spec, case_study(), tmp_path / "b", batch_size=18)
    pd.testing.assert_frame_equal(a, b)


def test_speed_only_sweep_is_bitwise_reproducible_across_restarts(tmp_path):
    """Fixed batches: an interrupted and restarted run gives the same bits as an uninterrupted one."""
    spec = sweep_spec_from_dict({"parameters": {
        "speeds.haulage_speed_m_per_min": {"low": 2.0, "high": 7.0, "levels": 12},
        "speeds.chain_speed_m_per_min": {"low": 30.0, "high": 100.0, "levels": 10}},
        "execution": {"batch_size": 30}})

    def crash(done, total):
        if done >= 50:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        evaluate_design(spec, case_study(), tmp_path / "r", on_progress=crash)
    restarted, stats = evaluate_design(spec, case_study(), tmp_path / "r")
    fresh, _ = evaluate_design(spec, case_study(), tmp_path / "f")
    assert stats["batch_size"] == 30 and stats["n_restored"] == 60 and stats["n_tasks"] == 2
    pd.testing.assert_frame_equal(restarted, fresh, check_exact=True)


def test_restart_skips_finished_points(spec, tmp_path):
    class Stop(Exception):
        pass

    def crash(done, total):
        if done >= 8:
            raise Stop

    with pytest.raises(Stop):
        evaluate_design(spec, case_study(), tmp_path, batch_size=4, on_progress=crash)
    assert len(list((tmp_path / CHECKPOINT_DIR).glob("batch-*.parquet"))) == 2
    seen = []
    frame, stats = evaluate_design(spec, case_study(), tmp_path, batch_size=4,
                                   on_progress=lambda d, t: seen.append(d))
    assert stats["n_restored"] == 8 and stats["n_tasks"] == 3 and seen[0] == 8
    ref, _ = evaluate_design(spec, case_study(), tmp_path / "fresh")
    pd.testing.assert_frame_equal(frame, ref)


def test_run_sweep_writes_parquet_and_figures(spec, tmp_path):
    res = run_sweep(spec, case_study(), tmp_path, spec_source="mem")
    names = {f.name for f in res.files}
    assert {"results.parquet", "fig_responses.png", "fig_parallel.png", "sweep_run.json"} <= names
    assert not (tmp_path / CHECKPOINT_DIR).exists()
    back = pd.read_parquet(tmp_path / "results.parquet")
    pd.testing.assert_frame_equal(back, res.frame)
    import pyarrow.parquet as pq

    meta = json.loads(pq.read_schema(tmp_path / "results.parquet").metadata[b"scraperflow"])
    assert meta["spec"]["name"] == "t" and meta["base_scenario"]["face"]["length_m"] == 340.0
    # a rerun finds every point done and evaluates nothing
    again = run_sweep(spec, case_study(), tmp_path, figures=False)
    assert again.n_restored == 18 and again.n_tasks == 0


def test_optimize_points(tmp_path):
    spec = sweep_spec_from_dict({"parameters": {"face.length_m": {"low": 250.0, "high": 350.0, "levels": 2}},
                                 "run": {"kind": "optimize", "population_size": 12, "generations": 4, "seed": 1},
                                 "outputs": {"keep": ["energy_j", "g_cap"]}})
    frame, stats = evaluate_design(spec, case_study(), tmp_path)
    assert stats["n_tasks"] == 2 and (frame.status == "ok").all()
    assert (frame.front_size >= 1).all() and (frame.g_cap <= 1e-12).all()
    lo, hi = 2.0, 7.0
    assert frame["speeds.haulage_speed_m_per_min"].between(lo, hi).all()


def test_saltelli_sweep_writes_indices(tmp_path):
    spec = sweep_spec_from_dict({
        "parameters": {"face.length_m": {"low": 200.0, "high": 500.0},
                       "resistance.chain_pan_friction": {"low": 0.3, "high": 0.4}},
        "design": {"kind": "saltelli", "points": 32, "seed": 2},
        "outputs": {"keep": ["specific_energy_kwh_per_t"]}})
    res = run_sweep(spec, case_study(), tmp_path)
    table = pd.read_csv(tmp_path / "sensitivity.csv", comment="#")
    assert len(res.frame) == 32 * 4 and len(table) == 2
    st = dict(zip(table.parameter, table.ST))
    assert st["face.length_m"] > st["resistance.chain_pan_friction"] > 0
    assert (tmp_path / "fig_tornado.png").is_file()
