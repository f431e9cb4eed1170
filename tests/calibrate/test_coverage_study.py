"""scripts/calibration_coverage.py in small form: one log of each kind that matters (one pass and four, normal and
overloaded, both transports, power- and current-logged); the full study is ≥ 24 logs (docs/calibration.md)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "calibration_coverage.py"


@pytest.mark.slow
def test_coverage_study_small_form():
    spec = importlib.util.spec_from_file_location("calibration_coverage", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    # combos: 0 1-pass/normal/spill/power, 7 1-pass/over/ratio/current, 9 4-pass/normal/spill/current,
    # 14 4-pass/over/ratio/power
    rows, s = mod.run([0, 7, 9, 14])
    assert s["self_check_all_passed"] and s["own_energy_max_abs"] < 0.01
    assert s["parameters"]["f"]["identified"] == 4 and s["parameters"]["f"]["identified_within_3pct"] == 1.0
    one_pass = [r for r in rows if r["passes"] == 1]
    assert all(r["parameters"]["f1"]["status"] == "combined" and r["parameters"]["lambda"]["status"] == "combined"
               for r in one_pass)
    assert all(r["parameters"]["f1"]["status"] == "identified" for r in rows if r["passes"] == 4)
    assert s["parameters"]["f1"]["identified_within_3pct"] == 1.0
    assert s["held_out"]["calibrated_within_3pct"] == 1.0
    assert s["held_out"]["calibrated_not_worse_than_prior"] == 1.0
