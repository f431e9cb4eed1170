"""The per-step bookkeeping of the finite volumes: cumulative masses, frames, the observer and the
peak load outside the loading zones (the g_cap load, docs/model.md §6.4). Pure numerics; no I/O."""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.source import DrumSource

#: ``observer(t_s, states)``: blocks of step-end times [s] and loads [kg/m] (rows), the initial state first.
Observer = Callable[[np.ndarray, np.ndarray], None]

class Recorder:
    """Collects the per-step bookkeeping, frames and the peak load (outside the loading zones)."""

    def __init__(self, grid: Grid, n_steps: int, flux: Callable[[np.ndarray], np.ndarray], frame_every: int | None,
                 observer: Observer | None, sources: Sequence[DrumSource] = (), dt_s: float = 0.0):
        self.grid = grid
        self.sources = tuple(sources)
        self.dt = dt_s
        self.flux = flux
        s = n_steps + 1
        self.t = np.zeros(s)
        self.inflow = np.zeros(s)
        self.delivered = np.zeros(s)
        self.lost = np.zeros(s)
        self.stored = np.zeros(s)
        self.outflow = np.zeros(s)
        self.frame_every = frame_every
        self.frames_t: list[float] = []
        self.frames: list[np.ndarray] = []
        self.observer = observer
        self.peak = (0.0, 0.0, 0.0)

    def record(self, n0: int, t: np.ndarray, states: np.ndarray, d_in: np.ndarray, d_out: np.ndarray,
               d_lost: np.ndarray):
        """States for step ends n0+1..n0+B (rows), with the increments of each step."""
        b = states.shape[0]
        sl = slice(n0 + 1, n0 + 1 + b)
        self.t[sl] = t
        self.inflow[sl] = self.inflow[n0] + np.cumsum(d_in)
        self.delivered[sl] = self.delivered[n0] + np.cumsum(d_out)
        self.lost[sl] = self.lost[n0] + np.cumsum(d_lost)
        self.stored[sl] = states.sum(axis=1) * self.grid.dx_m
        self.outflow[sl] = self.flux(states[:, -1])
        self._frames_and_peak(n0 + 1, t, states)

    def record_initial(self, m0: np.ndarray):
        self.stored[0] = m0.sum() * self.grid.dx_m
        self.outflow[0] = float(self.flux(m0[-1:])[0])
        self._frames_and_peak(0, np.zeros(1), m0[None, :], t_start=np.zeros(1), t_stop=np.array([self.dt]))

    def _outside_zones(self, t_pos: np.ndarray, t_start: np.ndarray, t_end: np.ndarray) -> np.ndarray:
        """(B, N) mask of the cells whose centres lie outside the loading zones (at ``t_pos``) of the drums
        that load on each step [t_start, t_end]."""
        c = self.grid.centres_m
        L = self.grid.length_m
        inside = np.zeros((t_end.size, c.size), dtype=bool)
        for src in self.sources:
            live = src.mass_kg(t_start, t_end) > 0
            if not np.any(live):
                continue
            x = src.position_m(t_pos, L)
            lo = np.maximum(x - 0.5 * src.width_m, 0.0)
            hi = np.minimum(x + 0.5 * src.width_m, L)
            inside |= live[:, None] & (c[None, :] >= lo[:, None]) & (c[None, :] <= hi[:, None])
        return ~inside

    def _frames_and_peak(self, n_first: int, t: np.ndarray, states: np.ndarray, *, t_start=None, t_stop=None):
        if t_start is None:
            t_start = self.t[n_first - 1 + np.arange(states.shape[0])]
        masked = np.where(self._outside_zones(t, t_start, t if t_stop is None else t_stop), states, -np.inf)
        flat = int(np.argmax(masked))
        k, i = divmod(flat, states.shape[1])
        if masked[k, i] > self.peak[0]:
            self.peak = (float(states[k, i]), float(self.grid.centres_m[i]), float(t[k]))
        if self.frame_every:
            n = n_first + np.arange(states.shape[0])
            for k in np.nonzero(n % self.frame_every == 0)[0]:
                self.frames_t.append(float(t[k]))
                self.frames.append(states[k].copy())
        if self.observer is not None:
            self.observer(t, states)
