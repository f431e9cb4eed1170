"""The flight spill applied between flight compartments (``coal.spill_dispersion = "compartment"``).

MODEL.md §3.5, "Not in the model (decision rule)": the continuum closure moves the back-spill
g(M) = v_j (1 − β) G(M) between grid cells; on the chain the coal spills over a flight, from
one compartment (the coal between two flights, one pitch p_f long) into the one behind it.
Applied between compartments, the same law is a semi-discrete upwind scheme of cell size p_f in
the chain frame, whose leading error is a one-sided dispersion

    D ≈ p_f (1 − β) v_j G′(M) / 2      (p_f (1 − β) v_j / 2 on the linear branch of G),

acting only backwards (coal never passes a flight forward). No new parameter: p_f is the pitch
of the flights the law was fitted on.

At CFL = 1 the grid cells move with the chain (one cell per step, Δt = Δx/v_j), so a
compartment is a fixed group of n_p = p_f/Δx Lagrangian cells. Per step, before the shift:

    M_k = mean load of the cells of compartment k inside the trough        [kg/m]
    T_k = C (1 − β) G(M_k)   (Σ over cells of M, i.e. mass/Δx; C = 1 a full step)
    cells of k lose T_k in proportion to their load; the cells of k − 1 gain T_k equally;

the rearmost compartment in the trough does not spill (the tail wall is behind it). Mass is
conserved exactly (what k loses, k − 1 gains); T_k ≤ C (1 − β) Σ_{i∈k} M_i, so M ≥ 0; M_k − T_k/n_k
is increasing in M_k (G′ ≤ 1), so the compartment scheme is monotone and stable. Coal only
moves backwards relative to the chain, so nothing lies ahead of the continuum's leading
characteristic. The plateau is unchanged: a steady train of equal compartments has equal
transfers in and out, as the continuum has equal fluxes.
"""

from __future__ import annotations

import numpy as np

from scraperflow.coalflow.grid import Grid
from scraperflow.errors import UnsupportedSettingError


class Compartments:
    """Flight compartments of a closure on a grid (the cells of one pitch in the chain frame).

    Parameters
    ----------
    grid : Grid
        Uniform grid; the pitch must be a whole number of cells.
    closure : FlightSpill
        The law (β, M*, δ) and the compartment geometry (``flight_pitch_m``, ``flight_origin_m``).

    Raises
    ------
    UnsupportedSettingError
        ``numerics.grid_dx_m`` when the flight pitch is not a whole number of cells.
    """

    def __init__(self, grid: Grid, closure):
        dx = grid.dx_m
        pitch = float(closure.flight_pitch_m)
        n_p = int(round(pitch / dx))
        if n_p < 1 or abs(n_p * dx - pitch) > 1e-9 * pitch:
            raise UnsupportedSettingError(
                "numerics.grid_dx_m", f"[m]: coal.spill_dispersion = \"compartment\" needs the flight pitch "
                f"{pitch:g} m to be a whole number of cells, got Δx = {dx:g} m")
        self.closure = closure
        self.cells_per_pitch = n_p
        #: a flight at t = 0, rounded to the nearest cell edge [cells]
        self.origin_cells = int(round(float(closure.flight_origin_m) / dx)) % n_p
        self.c1 = 1.0 - closure.surcharge_speed_ratio
        self._i = np.arange(grid.n_cells)

    def index(self, shift_cells: int) -> np.ndarray:
        """Compartment of every cell (0 = the rearmost in the trough) after the chain moved ``shift_cells``."""
        k = (self._i - self.origin_cells - int(shift_cells)) // self.cells_per_pitch
        return k - k[0]

    def transfer(self, m: np.ndarray, shift_cells: int, courant: float = 1.0) -> np.ndarray:
        """The load after one step of back-spill between compartments (before the shift) [kg/m].

        Parameters
        ----------
        m : ndarray
            Load per cell [kg/m].
        shift_cells : int
            Cells the chain has moved since t = 0 (the compartment phase).
        courant : float
            Fraction of a full step Δx/v_j (1, or less for a shortened last step) [-].
        """
        k = self.index(shift_cells)
        nk = int(k[-1]) + 1
        mass = np.bincount(k, weights=m, minlength=nk)  # Σ M over the cells of each compartment
        cnt = np.bincount(k, minlength=nk).astype(float)
        load = mass / cnt
        t = courant * self.c1 * np.asarray(self.closure.spill(load), dtype=float)
        t[0] = 0.0  # the rearmost compartment: the tail wall is behind it
        with np.errstate(divide="ignore", invalid="ignore"):
            kept = np.where(mass > 0.0, 1.0 - t / np.where(mass > 0.0, mass, 1.0), 1.0)
        gain = np.zeros(nk)
        gain[:-1] = t[1:] / cnt[:-1]
        return m * kept[k] + gain[k]
