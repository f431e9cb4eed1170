"""Response-surface figures (scraperflow.rsm.figures)."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from scraperflow.rsm.design import box_behnken_design, factors_from_scenario
from scraperflow.rsm.figures import (
    display_scale,
    pareto_figure,
    predicted_vs_actual_figure,
    response_label,
    surface_figure,
    write_figures,
)
from scraperflow.rsm.fit import fit_response_surface
from scraperflow.scenario import case_study


@pytest.fixture(scope="module")
def fit():
    d = box_behnken_design(factors_from_scenario(case_study()), 3)
    a, b, c = d.coded.T
    rng = np.random.default_rng(11)
    z = 6e4 - 2.3e4 * a + 1.7e4 * b + 1.4e3 * c - 6.4e3 * a * b + 1.07e4 * a * a + rng.normal(0, 800, d.n_runs)
    return fit_response_surface(d, z**2, model="quadratic", transform="sqrt", response="energy_j",
                                response_unit="J")


def test_surface_figure_axes_and_labels(fit):
    fig = surface_figure(fit, (0, 2), grid=11)
    assert isinstance(fig, Figure)
    ax3, ax2 = fig.axes[0], fig.axes[1]
    assert ax3.name == "3d"
    assert "[m/min]" in ax2.get_xlabel() and "[r/min]" in ax2.get_ylabel()
    assert "$10^{9}$ J" in ax3.get_zlabel()
    assert "B = 65 m/min" in fig._suptitle.get_text()


def test_surface_figure_invalid(fit):
    with pytest.raises(ValueError, match="pair"):
        surface_figure(fit, (0, 0))
    with pytest.raises(ValueError, match="pair"):
        surface_figure(fit, (0, 3))
    with pytest.raises(ValueError, match="grid"):
        surface_figure(fit, (0, 1), grid=2)


def test_predicted_vs_actual_and_pareto(fit):
    fig = predicted_vs_actual_figure(fit)
    ax = fig.axes[0]
    assert "actual" in ax.get_xlabel() and "[$10^{9}$ J]" in ax.get_xlabel()
    par = pareto_figure(fit)
    ax = par.axes[0]
    ticks = dict(zip(ax.get_yticks(), [t.get_text() for t in ax.get_yticklabels()]))
    assert ticks[max(ticks)] == "A"  # largest |t| at the top
    assert "A²" in ticks.values()
    with pytest.raises(ValueError, match="alpha"):
        pareto_figure(fit, alpha=2)
    with pytest.raises(ValueError):
        predicted_vs_actual_figure(None)


def test_display_scale_and_label(fit):
    assert display_scale([1.2e9, 3e9]) == 9
    assert display_scale([5440.0, 27460.0]) == 3
    assert display_scale([0.5, 3.0]) == 0
    assert response_label(fit, 9) == "energy per pass $E$ [$10^{9}$ J]"
    with pytest.raises(ValueError):
        display_scale([np.nan])
    with pytest.raises(ValueError, match="RsmFit"):
        response_label(None)


def test_write_figures_pngs(fit, tmp_path):
    paths = write_figures(fit, tmp_path / "figs", dpi=60)
    names = sorted(p.name for p in paths)
    assert names == ["pareto.png", "predicted_vs_actual.png", "surface_AB.png", "surface_AC.png", "surface_BC.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in (tmp_path / "figs").iterdir() if p.suffix != ".png"]  # no temp files left
    with pytest.raises(ValueError, match="dpi"):
        write_figures(fit, tmp_path / "x", dpi=10)
