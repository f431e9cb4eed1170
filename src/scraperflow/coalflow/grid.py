"""Uniform 1-D finite-volume grid along the face (x = 0 tail, x = L head)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Grid:
    """Uniform cells i = 0..N−1 of width Δx = L/N.

    Parameters
    ----------
    length_m : float
        Face (conveyor) length L [m].
    n_cells : int
        Number of cells N [-].
    """

    length_m: float
    n_cells: int

    def __post_init__(self):
        if not (np.isfinite(self.length_m) and self.length_m > 0):
            raise ValueError(f"length_m [m] must be finite and > 0, got {self.length_m}")
        if int(self.n_cells) != self.n_cells or self.n_cells < 2:
            raise ValueError(f"n_cells [-] must be an integer >= 2, got {self.n_cells}")

    @classmethod
    def uniform(cls, length_m: float, dx_m: float) -> "Grid":
        """Grid with N = round(L/Δx) cells (Δx adjusted so that N Δx = L exactly)."""
        if not (np.isfinite(dx_m) and dx_m > 0):
            raise ValueError(f"dx_m [m] must be finite and > 0, got {dx_m}")
        return cls(float(length_m), max(2, int(round(length_m / dx_m))))

    @property
    def dx_m(self) -> float:
        """Cell width Δx [m]."""
        return self.length_m / self.n_cells

    @cached_property
    def edges_m(self) -> np.ndarray:
        """Cell edges x_{i−1/2}, i = 0..N [m]."""
        return np.linspace(0.0, self.length_m, self.n_cells + 1)

    @cached_property
    def centres_m(self) -> np.ndarray:
        """Cell centres x_i [m]."""
        return (np.arange(self.n_cells) + 0.5) * self.dx_m
