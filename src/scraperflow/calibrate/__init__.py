"""Calibration of the resistance coefficients (and ξ) to measured drive logs (docs/calibration.md)."""

from scraperflow.calibrate.log import LogError, MeasuredLog, read_log
from scraperflow.calibrate.result import CalibrationResult, ParameterEstimate, PassEnergy
from scraperflow.calibrate.run import calibrate

__all__ = ["LogError", "MeasuredLog", "read_log", "CalibrationResult", "ParameterEstimate", "PassEnergy",
           "calibrate"]
