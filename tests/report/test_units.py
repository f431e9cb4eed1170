"""One unit convention in what a person reads: kW and kN columns, axis labels that match the values,
power limits drawn against the curve they bound."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from scraperflow.model import evaluate_batch  # noqa: E402
from scraperflow.report.simulate_figures import draw_power_limits  # noqa: E402
from scraperflow.scenario import case_study  # noqa: E402
from scraperflow.sweep.figures import _label  # noqa: E402
from scraperflow.sweep.run import evaluate_design  # noqa: E402
from scraperflow.sweep.spec import DEFAULT_OUTPUTS, RESPONSES, sweep_spec_from_dict  # noqa: E402


def test_sweep_columns_are_in_kw_and_kn_as_named(tmp_path):
    spec = sweep_spec_from_dict({"parameters": {"speeds.chain_speed_m_per_min": {"low": 40.0, "high": 60.0,
                                                                                  "levels": 2}},
                                 "outputs": {"keep": ["peak_power_kw", "mean_power_kw", "max_chain_tension_kn",
                                                      "required_pretension_kn", "peak_electrical_power_kw"]}})
    frame, _ = evaluate_design(spec, case_study(), tmp_path)
    s = case_study().speeds
    ref = evaluate_batch(case_study(), np.full(2, s.haulage_speed_m_per_min / 60), np.array([40.0, 60.0]) / 60,
                         np.full(2, s.drum_speed_r_per_min / 60))
    np.testing.assert_allclose(frame["peak_power_kw"], ref.peak_power_w / 1e3, rtol=1e-12)
    np.testing.assert_allclose(frame["mean_power_kw"], ref.mean_power_w / 1e3, rtol=1e-12)
    np.testing.assert_allclose(frame["peak_electrical_power_kw"], ref.peak_electrical_power_w / 1e3, rtol=1e-12)
    np.testing.assert_allclose(frame["max_chain_tension_kn"], ref.max_chain_tension_n / 1e3, rtol=1e-12)
    np.testing.assert_allclose(frame["required_pretension_kn"], ref.required_pretension_n / 1e3, rtol=1e-12)
    # the case study's peak is a few hundred kW, not hundreds of thousands
    assert 100 < frame["peak_power_kw"].max() < 5000


def test_no_sweep_response_is_in_w_or_n():
    assert not [n for n in RESPONSES if n.endswith(("_w", "_n"))]
    assert "peak_power_kw" in DEFAULT_OUTPUTS and "max_chain_tension_kn" in DEFAULT_OUTPUTS


def test_old_si_names_are_read_with_a_warning(caplog):
    with caplog.at_level("WARNING", logger="scraperflow"):
        spec = sweep_spec_from_dict({"parameters": {"face.length_m": {"low": 200.0, "high": 300.0, "levels": 2}},
                                     "outputs": {"keep": ["peak_power_w", "max_chain_tension_n", "g_cap"]}})
    assert spec.outputs.keep == ["peak_power_kw", "max_chain_tension_kn", "g_cap"]
    assert "'peak_power_w' is now kept as 'peak_power_kw' (kW)" in caplog.text


@pytest.mark.parametrize("name, scale, label", [
    ("peak_power_kw", 1.0, "peak_power_kw [kW]"),
    ("max_chain_tension_kn", 1.0, "max_chain_tension_kn [kN]"),
    ("specific_energy_kwh_per_t", 1.0, "specific_energy_kwh_per_t [kWh/t]"),
    ("energy_kwh", 1.0, "energy_kwh [kWh]"),
    ("drum_rate_kg_per_s", 1.0, "drum_rate_kg_per_s [kg/s]"),
    ("energy_j", 1e-9, "energy [10⁹ J]"),
    ("coal_cut_kg", 1e-3, "coal_cut [t]"),
    ("face.length_m", 1.0, "length_m [m]"),
])
def test_axis_labels_say_the_unit_of_the_values_drawn(name, scale, label):
    assert _label(name) == (scale, label)


def test_power_limits_are_the_installed_total_and_the_rating_per_drive():
    fig, ax = plt.subplots()
    total, per_drive = draw_power_limits(ax, 3, 1000.0)
    assert total.get_ydata()[0] == 3000.0 and "installed total" in total.get_label()
    assert "3000 kW" in total.get_label() and "total P" in total.get_label()
    assert per_drive.get_ydata()[0] == 1000.0 and "per-drive P" in per_drive.get_label()
    plt.close(fig)
