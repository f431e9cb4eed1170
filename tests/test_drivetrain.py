"""Drive-train conversions (VFD frequency → chain speed, motor current → power): hand-computed cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scraperflow.drivetrain import (MissingDriveKeyError, chain_speed_from_frequency_m_per_s, motor_power_w,
                                    vfd_speed_factor_m_per_s_per_hz)
from scraperflow.params import DriveTrain

TRAIN = DriveTrain(pole_pairs=2, gear_ratio=40.0, sprocket_radius_m=0.35, voltage_v=3300.0, power_factor=0.86)


def test_vfd_frequency_to_chain_speed():
    # 50 Hz, p = 2: 25 r/s at the motor, 0.625 r/s at the sprocket, × 2π 0.35 m = 1.3744 m/s
    assert chain_speed_from_frequency_m_per_s(50.0, TRAIN) == pytest.approx(50 / 2 / 40 * 2 * math.pi * 0.35, rel=1e-12)
    assert chain_speed_from_frequency_m_per_s(np.array([0.0, 25.0, 50.0]), TRAIN) == pytest.approx(
        [0.0, 0.68722, 1.37445], rel=1e-4)


def test_current_to_power():
    assert motor_power_w(100.0, TRAIN) == pytest.approx(math.sqrt(3) * 3300 * 100 * 0.86, rel=1e-12)
    assert motor_power_w(100.0, TRAIN, voltage_v=1000.0, power_factor=0.5) == pytest.approx(
        math.sqrt(3) * 1000 * 100 * 0.5, rel=1e-12)
    assert motor_power_w(np.array([0.0, 10.0]), TRAIN)[1] == pytest.approx(math.sqrt(3) * 3300 * 10 * 0.86)


def test_missing_keys_are_named():
    bare = DriveTrain(None, 40.0, 0.35, None, 0.86)
    with pytest.raises(MissingDriveKeyError, match=r"drives\.motor_pole_pairs") as e:
        vfd_speed_factor_m_per_s_per_hz(bare)
    assert e.value.keys == ("drives.motor_pole_pairs",)
    with pytest.raises(MissingDriveKeyError, match=r"drives\.motor_voltage_v"):
        motor_power_w(10.0, bare)
    assert motor_power_w(10.0, bare, voltage_v=1000.0) == pytest.approx(math.sqrt(3) * 1000 * 10 * 0.86)
