"""CI-sized DEM validation with the real LIGGGHTS engine (marker ``dem``).

Case (docs/dem.md, DEM.md "What was seen"): 25 m flight-conveyor section, chain 1 m/s,
shearer 0.1 m/s toward the head (σ = +1), 200 kg/s, the paper's particle size r = 0.14 m
(0.8/1/1.2 r), 60 s physical; ≈ 15 s wall on 2 idle cores (DEM timing noise up to 2×).
"""

import json
import shutil
import time

import numpy as np
import pytest

from scraperflow.dem.calibrate import CALIBRATION_PLAN, calibrate, misfit
from scraperflow.dem.compare import DEFAULT_PLAN, compare_run, dem_samples, steady_load_kg_per_m
from scraperflow.dem.deck import DemCase
from scraperflow.dem.readers import read_case
from scraperflow.dem.runner import run_case
from scraperflow.validate import format_table4

pytestmark = [
    pytest.mark.dem,
    pytest.mark.skipif(shutil.which("liggghts") is None,
                       reason="LIGGGHTS ('liggghts') is not installed: apt-get install -y --no-install-recommends liggghts"),
]


@pytest.fixture(scope="module")
def ci_run(tmp_path_factory):
    case = DemCase(name="ci-r0.14", particle_radius_m=0.14, duration_s=60.0)
    folder = tmp_path_factory.mktemp("dem") / "ci"
    t0 = time.perf_counter()
    run = run_case(case, folder, progress=False)
    return run, time.perf_counter() - t0


def test_ci_run_closes_the_mass_balance(ci_run):
    run, wall = ci_run
    # the wall time is printed, not asserted: speed goals live in benchmarks/bench_dem_validation.py
    print(f"\nwall time {wall:.1f} s on {run.manifest['engine']['n_procs']} process(es)")
    bal = run.mass_balance()
    print(f"mass balance {bal}")
    assert bal.error <= 0.01                    # inserted = on the trough + discharged, within 1 %
    assert abs(bal.feed_error) <= 0.01          # the top-up delivers Q·t within 1 %
    assert bal.discharged_kg > 0.5 * bal.target_kg
    assert len(run.frames) == 61 and run.sensors.t_s[-1] == pytest.approx(60.0)
    man = json.loads((run.folder / "manifest.json").read_text())
    assert man["status"] == "completed" and man["case"]["particle_radius_m"] == 0.14
    assert read_case(run.folder).case == run.case  # the folder is self-contained


def test_ci_calibrated_model(ci_run):
    run, _ = ci_run
    case = run.case
    cal = calibrate([run])
    cmp = compare_run(run, cal.xi)
    unc = compare_run(run, 1.0)
    q_fit = steady_load_kg_per_m(case, cal.xi)
    print(f"\nxi_fit = {cal.xi:.4f}; measured speed ratios {cal.measured_speed_ratio}")
    print(f"plateau DEM {cmp.plateau.dem_kg_per_m:.1f} kg/m vs Q/(xi_fit v_j - v_q) = {q_fit:.1f} kg/m "
          f"({cmp.plateau.relative_error:+.2%})")
    print("arrival (DEM, model, difference) [s]:",
          [(round(a.dem_s, 2), round(a.model_s, 2), round(a.difference_s, 2)) for a in cmp.arrival])
    print(format_table4(unc.stats, title="uncalibrated (xi = 1)"))
    print(format_table4(cmp.stats, title=f"calibrated (xi = {cal.xi:.3f})"))
    assert 0.85 < cal.xi < 1.0
    # the downstream plateau is Q/(ξ_fit v_j − v_q) within 5 %
    assert cmp.plateau.windows_used == len(case.sensor_windows_m)
    assert abs(cmp.plateau.dem_kg_per_m / q_fit - 1) <= 0.05
    # arrival at each sensor within one sample interval of the model's
    for a in cmp.arrival:
        assert abs(a.difference_s) <= DEFAULT_PLAN.series_block_s
    # Table-4 statistics of the calibrated model (coarse particles: ~15 per metre of trough);
    # measured: total p 0.59 / R 0.98 (2 MPI ranks), 0.59 / 0.97 (serial); sensors R 0.89 / 0.86.
    # The sensor Spearman has n = 19 (its standard error ≈ 0.06): serially over the three seeds of
    # the CI plan it was 0.86 / 0.91 / 0.87 with the 0.12 T_R deck and 0.78 / 0.91 / 0.87 with the
    # 0.2 T_R deck of issue 22 (docs/dem.md), so the bound sits below the seed spread
    st = cmp.stats
    assert st["total_coal_quantity"].ks_test_p_value > 0.2
    assert st["total_coal_quantity"].spearman_r > 0.95
    assert st["temporal_variation"].spearman_r > 0.75
    assert st["spatial_distribution"].spearman_r > 0.5
    assert st["total_coal_quantity"].mad < 0.05 * cmp.model.total_kg.max()
    # calibration improves the whole-run fit over the ideal ξ = 1
    sm = [dem_samples(run, CALIBRATION_PLAN)]
    assert misfit(sm, cal.xi) < misfit(sm, 1.0)
    assert np.nanmax([abs(a.difference_s) for a in cmp.arrival]) < 2.0
