"""Figures of one simulated pass: load map (paper Fig. 9), load at positions (Fig. 10), power.

matplotlib with the Agg backend; every function writes one PNG to the given path.

The figures cope with non-finite or runaway data (the paper's unstable FTFS scheme,
``numerics.scheme = "paper_ftfs"``, overflows within minutes): NaN and ±inf are not drawn,
values beyond ten times a physical reference (the trough capacity for loads, the installed
power for power, that power over the chain speed for resistances) are clipped to it, and the
figure title says so. The data files are never altered; only the drawing is.
"""

from __future__ import annotations

import functools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from scraperflow.model import PassResult, PassSeries  # noqa: E402

_DIR_NAME = {-1: "against the chain", 1: "with the chain"}
#: Values beyond this multiple of a physical reference are clipped in the drawing.
CLIP_FACTOR = 10.0


class _Display:
    """Collects what was hidden or clipped while preparing arrays for drawing."""

    def __init__(self) -> None:
        self.non_finite = 0
        self.clipped = 0
        self.total = 0

    def __call__(self, values, cap: float) -> np.ndarray:
        """``values`` with NaN/±inf as NaN (not drawn) and |v| > ``cap`` clipped to ±``cap``."""
        a = np.array(values, dtype=float, copy=True)
        bad = ~np.isfinite(a)
        self.total += a.size
        self.non_finite += int(bad.sum())
        a[bad] = np.nan
        if np.isfinite(cap) and cap > 0:
            with np.errstate(invalid="ignore"):
                over = np.abs(a) > cap
            self.clipped += int(over.sum())
            a[over] = np.sign(a[over]) * cap
        return a

    def note(self, cap_text: str) -> str:
        """Title suffix naming what was hidden, or ``""``."""
        parts = []
        if self.non_finite:
            parts.append(f"{100 * self.non_finite / max(self.total, 1):.1f} % not finite (not drawn)")
        if self.clipped:
            parts.append(f"{100 * self.clipped / max(self.total, 1):.1f} % clipped at {cap_text}")
        return f"\nwarning: unstable solution, {', '.join(parts)}" if parts else ""


def _tolerant(fn):
    """Run a figure function with numpy's floating-point warnings off (non-finite data is expected)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with np.errstate(all="ignore"):
            return fn(*args, **kwargs)
    return wrapper


def _ylim_from_zero(ax) -> None:
    """``ax.set_ylim(bottom=0)`` that also works when no finite data was drawn."""
    lo, hi = ax.get_ylim()
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= 0:
        ax.set_ylim(0.0, 1.0)
    else:
        ax.set_ylim(bottom=0)


#: The load map is drawn on at most this many time rows and position columns (block maxima, so
#: peaks stay visible); a figure of 10⁷ quads costs gigabytes and shows no more at 120 dpi.
MAX_MAP_ROWS, MAX_MAP_COLS = 900, 700


def _block_max(a: np.ndarray, axis: int, n_max: int) -> tuple[np.ndarray, int]:
    """Maxima over consecutive blocks along ``axis`` so that at most n_max remain, and the block size."""
    n = a.shape[axis]
    k = max(1, -(-n // n_max))
    if k == 1:
        return a, 1
    pad = (-n) % k
    if pad:
        widths = [(0, 0)] * a.ndim
        widths[axis] = (0, pad)
        a = np.pad(a, widths, mode="edge")
    shape = list(a.shape)
    shape[axis:axis + 1] = [shape[axis] // k, k]
    return a.reshape(shape).max(axis=axis + 1), k


def decimated_map(x_m: np.ndarray, t_s: np.ndarray, load: np.ndarray):
    """Load map reduced to ≤ MAX_MAP_ROWS × MAX_MAP_COLS by block maxima: (x, t, M)."""
    m, kt = _block_max(np.asarray(load), 0, MAX_MAP_ROWS)
    m, kx = _block_max(m, 1, MAX_MAP_COLS)
    t = np.asarray(t_s)[::kt][: m.shape[0]]
    x = np.asarray(x_m)[::kx][: m.shape[1]]
    return x, t, m


def _frame_index(series: PassSeries, t_s: float) -> int:
    return int(np.argmin(np.abs(series.flow.frames_t_s - t_s)))


@_tolerant
def plot_load_map(result: PassResult, path: Path, *, profile_times_s: list[float]) -> Path:
    """Spatiotemporal load M(x, t) with the shearer path, and load profiles at chosen times."""
    n = len(result.passes)
    fig, axes = plt.subplots(n, 2, figsize=(12, 4.6 * n), squeeze=False,
                             gridspec_kw={"width_ratios": [1.25, 1]})
    cap = CLIP_FACTOR * result.trough_capacity_kg_per_m
    for row, ps in zip(axes, result.passes):
        x = ps.flow.grid.centres_m
        tf = ps.flow.frames_t_s
        show = _Display()
        m = show(ps.flow.frames_kg_per_m, cap)
        note = show.note(f"{cap:.0f} kg/m")
        ax = row[0]
        xd, td, md = decimated_map(x, tf, m)
        finite = np.isfinite(md)
        vmin, vmax = (float(np.min(md[finite])), float(np.max(md[finite]))) if finite.any() else (0.0, 1.0)
        mesh = ax.pcolormesh(xd, td / 60.0, np.ma.masked_invalid(md), shading="auto", cmap="viridis",
                             rasterized=True, vmin=vmin, vmax=vmax if vmax > vmin else vmin + 1.0)
        step = max(1, ps.t_s.size // 2000)
        ax.plot(ps.shearer_position_m[::step], ps.t_s[::step] / 60.0, color="w", lw=1.2, ls="--",
                label="shearer $x_s(t)$")
        ax.set_xlabel("position along the face x [m] (0 = tail, L = head)")
        ax.set_ylabel("time t [min]")
        ax.set_title(f"coal load M(x, t), cutting {_DIR_NAME[ps.direction]}{note}", fontsize=10 if note else None)
        ax.legend(loc="upper center", fontsize=8, framealpha=0.6)
        fig.colorbar(mesh, ax=ax, label="coal load M [kg/m]")
        ax2 = row[1]
        for t in profile_times_s:
            k = _frame_index(ps, t)
            ax2.plot(x, m[k], lw=1.4, label=f"t = {tf[k] / 60:.1f} min")  # m: as drawn (finite, clipped)
        ax2.axhline(result.trough_capacity_kg_per_m, color="crimson", ls=":", lw=1.2,
                    label=f"trough capacity {result.trough_capacity_kg_per_m:.0f} kg/m")
        ax2.set_xlabel("position x [m]")
        ax2.set_ylabel("coal load M [kg/m]")
        ax2.set_title("load profiles" + note, fontsize=10 if note else None)
        ax2.set_xlim(0, ps.flow.grid.length_m)
        _ylim_from_zero(ax2)
        ax2.grid(alpha=0.3)
        ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


@_tolerant
def plot_load_at_positions(result: PassResult, path: Path, *, positions_m: list[float]) -> Path:
    """Coal load at fixed positions over the pass (paper Fig. 10)."""
    fig, ax = plt.subplots(figsize=(9, 4.5))
    cap = CLIP_FACTOR * result.trough_capacity_kg_per_m
    show = _Display()
    for ps in result.passes:
        x = ps.flow.grid.centres_m
        for pos in positions_m:
            i = int(np.clip(np.searchsorted(x, pos), 0, x.size - 1))
            label = f"x = {x[i]:.0f} m" + (f", {_DIR_NAME[ps.direction]}" if len(result.passes) > 1 else "")
            ax.plot(ps.flow.frames_t_s / 60.0, show(ps.flow.frames_kg_per_m[:, i], cap), lw=1.4, label=label)
    ax.set_xlabel("time t [min]")
    ax.set_ylabel("coal load M [kg/m]")
    note = show.note(f"{cap:.0f} kg/m")
    ax.set_title("coal load at fixed positions over the pass" + note, fontsize=10 if note else None)
    ax.grid(alpha=0.3)
    _ylim_from_zero(ax)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def draw_power_limits(ax, drive_count: int, rated_power_per_drive_kw: float, *, total_colour="C0",
                      per_drive_colour="C1") -> tuple:
    """Draw each power limit beside the curve it limits: installed total N_d P_r, and P_r per drive.

    A total power is compared with the installed power N_d P_r, the power of one drive with
    its rating P_r; each line is drawn in its curve's colour and its label says which curve
    it bounds, so the total never seems to overload a per-drive rating.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axis in kW.
    drive_count : int
        N_d [-].
    rated_power_per_drive_kw : float
        P_r [kW].

    Returns
    -------
    (Line2D, Line2D)
        The installed-total line and the per-drive line.
    """
    installed = drive_count * rated_power_per_drive_kw
    total = ax.axhline(installed, color=total_colour, ls="--", lw=1.0,
                       label=f"installed total {drive_count} × {rated_power_per_drive_kw:.0f} = {installed:.0f} kW "
                             "(limit of total P)")
    per_drive = ax.axhline(rated_power_per_drive_kw, color=per_drive_colour, ls=":", lw=1.2,
                           label=f"rated per drive {rated_power_per_drive_kw:.0f} kW (limit of per-drive P)")
    return total, per_drive


@_tolerant
def plot_power(result: PassResult, path: Path) -> Path:
    """Drive power over the pass and the resistance components behind it."""
    p = result.scenario.drives
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(10, 7.5), sharex=True)
    cap_kw = CLIP_FACTOR * p.drive_rated_power_kw * p.drive_count
    show = _Display()
    for k, ps in enumerate(result.passes):  # colour: the quantity (so each meets its limit); line style: direction
        suffix = f" ({_DIR_NAME[ps.direction]})" if len(result.passes) > 1 else ""
        ls = "-" if k == 0 else "-."
        ax.plot(ps.t_s / 60.0, show(ps.power_w / 1e3, cap_kw), lw=1.5, color="C0", ls=ls, label=f"total P{suffix}")
        ax.plot(ps.t_s / 60.0, show(ps.power_per_drive_w / 1e3, cap_kw), lw=1.2, color="C1", ls=ls,
                label=f"per drive (÷{p.drive_count}){suffix}")
    draw_power_limits(ax, p.drive_count, p.drive_rated_power_kw, total_colour="C0", per_drive_colour="C1")
    ax.set_ylabel("power [kW]")
    note = show.note(f"{cap_kw:.0f} kW")
    energy = (f"energy {result.energy_kwh:.0f} kWh ({result.specific_energy_kwh_per_t:.3f} kWh/t)"
              if np.isfinite(result.energy_kwh) else "energy not finite")
    ax.set_title(f"drive power over the pass — {energy}{note}", fontsize=10 if note else None)
    ax.grid(alpha=0.3)
    _ylim_from_zero(ax)
    ax.legend(fontsize=8, loc="best")
    ps = result.passes[0]
    r = ps.resistances
    comps = {
        "return strand T1": r.t1_n,
        "loaded strand, chain": r.t4_n - r.t3_n,
        "loaded strand, coal T3": r.t3_n,
        "snake bend F7+F8": r.f7_n + r.f8_n,
        "vertical bends F9+F10": r.f9_n + r.f10_n,
        "sprocket + return wheel": r.t_head_n + r.t_tail_n + r.t_g_n,
    }
    v_j = float(result.speeds.chain_speed_m_per_s)
    cap_kn = cap_kw / max(v_j, 1e-3)
    shown = _Display()
    ax2.stackplot(ps.t_s / 60.0, *[shown(v / 1e3, cap_kn) for v in comps.values()], labels=list(comps), alpha=0.85)
    ax2.set_xlabel("time t [min]")
    ax2.set_ylabel("resistance [kN]")
    note2 = shown.note(f"{cap_kn:.0f} kN")
    ax2.set_title(f"running resistance F_z by component ({_DIR_NAME[ps.direction]}){note2}",
                  fontsize=10 if note2 else None)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="lower right", ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
