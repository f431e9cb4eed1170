"""Drive-train conversions of telemetry: VFD output frequency to chain speed, motor current to power.

Pure functions of :class:`~scraperflow.params.DriveTrain` (built from the scenario's ``[drives]``
keys by :func:`scraperflow.adapter.drive_train`). Shared by the historian reader
(:mod:`scraperflow.calibrate.historian`) and the live advisory (:mod:`scraperflow.live`).
"""

from __future__ import annotations

import math

import numpy as np

from scraperflow.errors import InputError
from scraperflow.params import DriveTrain


class MissingDriveKeyError(InputError):
    """A conversion needs a scenario key that is not set; ``keys`` names them (``drives.…``)."""

    def __init__(self, keys: list[str], what: str):
        self.keys = tuple(keys)
        super().__init__(f"{what} needs the scenario's {' and '.join(keys)}")


def vfd_speed_factor_m_per_s_per_hz(train: DriveTrain) -> float:
    """Chain speed per VFD output frequency, 2π r / (p i) [(m/s)/Hz].

    Raises
    ------
    MissingDriveKeyError
        ``drives.motor_pole_pairs`` or ``drives.gear_ratio`` not set.

    Notes
    -----
    v_j = f/p · 2π r / i (synchronous speed, slip neglected).
    """
    missing = [k for k, v in (("drives.motor_pole_pairs", train.pole_pairs), ("drives.gear_ratio", train.gear_ratio))
               if v is None]
    if missing:
        raise MissingDriveKeyError(missing, "a VFD output frequency (v_j = f/p · 2π r / i)")
    return 2.0 * math.pi * train.sprocket_radius_m / (train.pole_pairs * train.gear_ratio)


def chain_speed_from_frequency_m_per_s(frequency_hz, train: DriveTrain):
    """v_j [m/s] of a VFD output frequency f [Hz] (scalar or array); see :func:`vfd_speed_factor_m_per_s_per_hz`."""
    return np.asarray(frequency_hz, dtype=float) * vfd_speed_factor_m_per_s_per_hz(train) if np.ndim(frequency_hz) \
        else float(frequency_hz) * vfd_speed_factor_m_per_s_per_hz(train)


def motor_power_w(current_a, train: DriveTrain, voltage_v=None, power_factor=None):
    """Electrical input P = √3 U I cos φ [W] of a motor current I [A] (scalar or array).

    Parameters
    ----------
    current_a : float or ndarray
        I [A].
    train : DriveTrain
        U and cos φ where ``voltage_v`` / ``power_factor`` are None (``drives.motor_voltage_v``,
        ``drives.motor_power_factor``).
    voltage_v, power_factor : float or ndarray, optional
        Measured U line-to-line [V] and cos φ [-].

    Raises
    ------
    MissingDriveKeyError
        U or cos φ neither given nor in the scenario.
    """
    missing = []
    if voltage_v is None and train.voltage_v is None:
        missing.append("drives.motor_voltage_v")
    if power_factor is None and train.power_factor is None:
        missing.append("drives.motor_power_factor")
    if missing:
        raise MissingDriveKeyError(missing, "a motor current (P = √3 U I cos φ)")
    u = train.voltage_v if voltage_v is None else voltage_v
    c = train.power_factor if power_factor is None else power_factor
    return math.sqrt(3) * u * current_a * c
