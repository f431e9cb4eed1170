"""Telemetry inputs of the address space to one :class:`~scraperflow.live.advisor.Sample` (SI).

The address space takes each quantity in more than one form, as mines measure it:

* chain speed as ``ChainSpeed`` [m/s] or as the VFD output frequency ``VFDFrequency`` [Hz],
  v_j = f/p · 2π r / i (:func:`scraperflow.drivetrain.chain_speed_from_frequency_m_per_s`);
* drive power as the total ``DrivePower`` [kW], as the per-drive ``DrivePowerHead`` and
  ``DrivePowerTail`` [kW] (summed), or as the motor currents ``MotorCurrentHead`` and
  ``MotorCurrentTail`` [A] of one motor of each drive, P = n √3 U I cos φ with n the motors of
  that drive (the motors of a drive share its load), U and cos φ from ``MotorVoltage`` [V] and
  ``MotorPowerFactor`` [-] when written, else the scenario's ``drives.motor_voltage_v`` and
  ``drives.motor_power_factor`` (:func:`scraperflow.drivetrain.motor_power_w`).

The last written form of a quantity wins: writing one form forgets the values of the others
(:data:`ALTERNATIVES`). A conversion that needs a scenario key that is not set raises
:class:`~scraperflow.drivetrain.MissingDriveKeyError` naming the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scraperflow.drivetrain import chain_speed_from_frequency_m_per_s, motor_power_w
from scraperflow.live.advisor import Sample
from scraperflow.params import DriveTrain

_CHAIN = ("ChainSpeed", "VFDFrequency")
_POWER = (("DrivePower",), ("DrivePowerHead", "DrivePowerTail"), ("MotorCurrentHead", "MotorCurrentTail"))

#: input name -> the inputs a write of it makes forgotten (the other forms of the same quantity)
ALTERNATIVES: dict[str, tuple[str, ...]] = {
    **{n: tuple(m for m in _CHAIN if m != n) for n in _CHAIN},
    **{n: tuple(m for g in _POWER if n not in g for m in g) for grp in _POWER for n in grp},
}


@dataclass(frozen=True)
class DriveInputs:
    """What the conversions need of the face: the drive train and the motors per drive.

    Attributes
    ----------
    train : DriveTrain
        p, i, r, U, cos φ (None: the scenario does not set them).
    head_motors, tail_motors : int
        Motors of the head drive and of the tail drive [-].
    """

    train: DriveTrain
    head_motors: int
    tail_motors: int

    @classmethod
    def of(cls, scenario) -> "DriveInputs":
        from scraperflow.adapter import drive_train

        d = scenario.drives
        return cls(drive_train(scenario), d.head_drive_count, d.drive_count - d.head_drive_count)

    @classmethod
    def unknown(cls) -> "DriveInputs":
        """No drive train known: only ChainSpeed and the powers in kW can be used."""
        return cls(DriveTrain(None, None, math.nan, None, None), 1, 1)


def chain_speed_m_per_s(vals: dict[str, float], drives: DriveInputs) -> float:
    """v_j [m/s] from ``ChainSpeed`` or ``VFDFrequency`` (NaN: neither)."""
    if "ChainSpeed" in vals:
        return float(vals["ChainSpeed"])
    if "VFDFrequency" in vals:
        return float(chain_speed_from_frequency_m_per_s(vals["VFDFrequency"], drives.train))
    return math.nan


def power_w(vals: dict[str, float], drives: DriveInputs) -> float | None:
    """Electrical input of all drives [W] from the power or current inputs (None: not measured)."""
    if "DrivePower" in vals:
        return float(vals["DrivePower"]) * 1e3
    parts = [vals[n] for n in ("DrivePowerHead", "DrivePowerTail") if n in vals]
    if parts:
        return float(sum(parts)) * 1e3
    currents = [(vals[n], k) for n, k in (("MotorCurrentHead", drives.head_motors),
                                          ("MotorCurrentTail", drives.tail_motors)) if n in vals]
    if not currents:
        return None
    u, c = vals.get("MotorVoltage"), vals.get("MotorPowerFactor")
    return float(sum(k * motor_power_w(i_a, drives.train, u, c) for i_a, k in currents))


def sample_from_inputs(vals: dict[str, float], time_s: float, drives: DriveInputs) -> Sample:
    """The :class:`Sample` at ``time_s`` [s] of the input values by name (address-space units).

    Raises
    ------
    MissingDriveKeyError
        A VFD frequency or motor current with the scenario key its conversion needs not set.
    """
    drum = vals.get("DrumSpeed")
    return Sample(time_s=time_s, shearer_position_m=float(vals.get("Position", math.nan)),
                  chain_speed_m_per_s=chain_speed_m_per_s(vals, drives), power_w=power_w(vals, drives),
                  drum_speed_r_per_s=None if drum is None else float(drum) / 60.0)
