"""The finite volumes' bookkeeping: the peak load outside the loading zones (docs/model.md §6.4)."""

from __future__ import annotations

import numpy as np
import pytest

from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.recorder import Recorder
from scraperflow.coalflow.source import DrumSource


def _recorder(sources, dt=1.0):
    grid = Grid.uniform(10.0, 1.0)  # cell centres 0.5 … 9.5 m
    return grid, Recorder(grid, 4, lambda m: m, None, None, sources, dt)


def test_the_peak_skips_the_cells_of_a_loading_zone_and_follows_the_drum():
    # a drum at x = 2 + t (zone 2 m wide) loading on every step
    src = DrumSource(start_m=2.0, velocity_m_per_s=1.0, rate_kg_per_s=1.0, width_m=2.0)
    grid, rec = _recorder([src])
    m = np.zeros(10)
    m[2] = 100.0  # centre 2.5 m: inside the zone [1, 3] at t = 0
    m[6] = 10.0
    rec.record_initial(m)
    assert rec.peak[0] == pytest.approx(10.0) and rec.peak[1] == pytest.approx(6.5)
    # one step later the drum is at 3 (zone [2, 4]): 2.5 m is still inside; a step later (zone [3, 5]) it is not
    rec.record(0, np.array([1.0]), m[None, :], np.zeros(1), np.zeros(1), np.zeros(1))
    assert rec.peak[0] == pytest.approx(10.0)
    rec.record(1, np.array([2.0]), m[None, :], np.zeros(1), np.zeros(1), np.zeros(1))
    assert rec.peak == (pytest.approx(100.0), pytest.approx(2.5), pytest.approx(2.0))


def test_a_drum_that_loads_nothing_has_no_zone():
    src = DrumSource(start_m=2.0, velocity_m_per_s=0.0, rate_kg_per_s=1.0, width_m=2.0, t_end_s=0.5)
    grid, rec = _recorder([src], dt=0.25)
    m = np.zeros(10)
    m[2] = 100.0
    rec.record_initial(m)  # loads on [0, 0.25]: the zone counts
    assert rec.peak[0] == 0.0
    rec.record(0, np.array([1.0]), m[None, :], np.zeros(1), np.zeros(1), np.zeros(1))  # step [0.25, 1]: loads 0.25 s
    assert rec.peak[0] == 0.0
    rec.record(1, np.array([2.0]), m[None, :], np.zeros(1), np.zeros(1), np.zeros(1))  # step [1, 2]: stopped
    assert rec.peak[0] == pytest.approx(100.0)
