"""Conveyor mechanics: running resistance, chain tension, power and energy (docs/model.md §4)."""

from scraperflow.mechanics.power import electrical_power_w, energy_j
from scraperflow.mechanics.tension import LoadIntegrals, Resistances, loop_resistances

__all__ = ["LoadIntegrals", "Resistances", "loop_resistances", "electrical_power_w", "energy_j"]
