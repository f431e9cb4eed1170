"""Robust optimisation: spec errors, the statistic and reliability rules, a small run, the CLI route."""

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from scraperflow.cli import main
from scraperflow.errors import ScenarioError
from scraperflow.optimize.robust import (
    RobustSpec,
    RobustSpeedProblem,
    SerialSampleEvaluator,
    Statistic,
    draw_sample,
    load_robust_spec,
    optimize_robust,
    sample_scenarios,
)
from scraperflow.scenario import case_study

SPEC = """name = "t"
[uncertain."coal.surcharge_speed_ratio"]
distribution = "triangular"
low = 0.70
mode = 0.75
high = 0.80
[uncertain."face.inclination_deg"]
distribution = "normal"
mean = 6.0
sd = 3.0
low = -5.0
high = 15.0
[sample]
size = 8
seed = 2
[objective]
statistic = "quantile"
q = 0.9
response = "specific_energy_kwh_per_t"
[optimizer]
population_size = 12
generations = 6
"""


@pytest.fixture
def spec_file(tmp_path):
    p = tmp_path / "robust.toml"
    p.write_text(SPEC, encoding="utf-8")
    return p


@pytest.mark.parametrize("patch, expected", [
    (('[uncertain."face.inclination_deg"]', '[uncertain."speeds.chain_speed_m_per_min"]'),
     "the speeds are the decision variables"),
    (('q = 0.9\n', ''), "objective.q [dimensionless]: a quantile objective needs q"),
    (('response = "specific_energy_kwh_per_t"', 'response = "peak_power_w"'), "objective.response"),
    (('size = 8', 'size = 1'), "sample.size"),
    (('high = 15.0', 'high = 30.0'), "uncertain.face.inclination_deg.high [deg]"),
])
def test_invalid_specs_name_the_field(tmp_path, patch, expected):
    p = tmp_path / "bad.toml"
    p.write_text(SPEC.replace(*patch), encoding="utf-8")
    with pytest.raises(ScenarioError) as exc:
        load_robust_spec(p)
    assert expected in str(exc.value)


def test_refused_sample_point_is_named(tmp_path):
    spec = RobustSpec.model_validate({"uncertain": {"face.inclination_deg": {"low": -24.0, "high": -20.0}}})
    values = draw_sample(spec, np.random.default_rng(0))
    with pytest.raises(Exception, match="sample point 0 .*face.inclination_deg"):
        sample_scenarios(case_study("constant_ratio"), ["face.inclination_deg"], values)


class _Fixed:
    """An evaluator with known sample values: 10 samples, 2 candidates, 1 constraint."""

    uses_dask = False

    def __init__(self):
        r = np.arange(1.0, 11.0)
        self.resp = np.column_stack([r, 2 * r])
        # candidate 0: g <= 0 in 9 of 10 samples; candidate 1: in 10 of 10
        self.g = np.stack([np.r_[-np.ones(9), 0.5], -np.ones(10)], axis=1)[:, :, None]

    def __call__(self, x):
        return np.zeros_like(self.resp), np.full_like(self.resp, 3000.0), self.resp, self.g


def _problem(stat, q, reliability):
    sc = case_study("constant_ratio").model_dump()
    sc["limits"].update(use_capacity_constraint=False, use_power_constraint=False, use_tension_constraint=False)
    from scraperflow.scenario import scenario_from_dict

    p = RobustSpeedProblem(scenario_from_dict(sc), _Fixed(), stat, q, reliability)
    p.names = ("g_x",)
    return p


def test_statistic_and_reliability_rules():
    x = np.array([[3.0, 40.0, 40.0], [3.0, 40.0, 40.0]])
    ev = _problem(Statistic.MEAN, None, 0.9).evaluate_detailed(x)
    np.testing.assert_allclose(ev.statistic, [5.5, 11.0])
    ev = _problem(Statistic.QUANTILE, 0.9, 0.9).evaluate_detailed(x)
    np.testing.assert_allclose(ev.statistic, [9.0, 18.0])  # inverted CDF: the 9th of 10 values
    assert ev.g[:, 0].tolist() == [-1.0, -1.0] and ev.cv.tolist() == [0.0, 0.0]  # 90 % reliability met
    np.testing.assert_allclose(ev.reliability[:, 0], [0.9, 1.0])
    ev = _problem(Statistic.QUANTILE, 0.9, 0.95).evaluate_detailed(x)
    assert ev.g[:, 0].tolist() == [0.5, -1.0] and ev.cv[0] > 0 and ev.cv[1] == 0  # 95 %: candidate 0 fails


def test_small_run_meets_the_reliability_and_is_reproducible(spec_file):
    spec, base = load_robust_spec(spec_file)
    a = optimize_robust(spec, base)
    b = optimize_robust(spec, base)
    pd.testing.assert_frame_equal(a.comparison, b.comparison)
    assert a.comparison.point.tolist() == ["nominal_C", "robust_C", "nominal_B", "robust_B"]
    rel = a.comparison.filter(like="reliability_")
    assert (rel.iloc[1] >= spec.constraints.reliability).all() and (rel.iloc[3] >= 0.95).all()
    assert len(a.sample) == 8 and not a.uses_dask
    # the statistic is the 0.9-quantile of the response at robust C over the same sample
    ev = SerialSampleEvaluator(sample_scenarios(base, list(spec.uncertain), a.sample.to_numpy()),
                               "specific_energy_kwh_per_t")
    resp = ev(a.front.x[a.index_c][None, :])[2][:, 0]
    assert a.front.statistic[a.index_c] == np.quantile(resp, 0.9, method="inverted_cdf")


def test_cli_route_writes_outputs(spec_file, tmp_path):
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["optimize", "--robust", str(spec_file), "--gens", "4", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "robust C vs nominal C" in res.output
    for name in ("robust_front.csv", "robust_comparison.csv", "robust_sample.csv", "robust_run.json",
                 "fig_robust_ecdf.png"):
        assert (out / name).is_file(), name
    res = CliRunner().invoke(main, ["optimize", "face.toml", "--robust", str(spec_file)])
    assert res.exit_code == 2 and "base scenario comes from the spec" in res.output
