"""Figures of one cut cycle: the load map with the shearer path, drive power, chain speed and load.

matplotlib with the Agg backend; every function writes one PNG to the given path. Stage
boundaries are drawn as thin grey lines and labelled by stage kind on the time axis.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from scraperflow.report.simulate_figures import decimated_map, draw_power_limits  # noqa: E402
from scraperflow.units import KG_PER_T  # noqa: E402

_KIND_COLOUR = {"cut": "#1f77b4", "snake": "#ff7f0e", "cleanup": "#2ca02c", "idle": "#7f7f7f"}


def _stage_spans(ax, result, *, horizontal: bool, label: bool = True) -> None:
    """Shade stage kinds along the time axis (x axis when ``horizontal``, else y) [h]."""
    seen = set()
    for s in result.stages:
        k = s.stage.kind.value
        a, b = s.t0_s / 3600.0, s.t1_s / 3600.0
        lab = k if (label and k not in seen) else None
        seen.add(k)
        if horizontal:
            ax.axvspan(a, b, color=_KIND_COLOUR[k], alpha=0.10, lw=0, label=lab)
        else:
            ax.axhspan(a, b, color=_KIND_COLOUR[k], alpha=0.0, lw=0)


def _title(result) -> str:
    s = result.summary()
    return (f"{s['cycle']} cycle, chain speed {s['chain_speed_schedule']}: {s['cycle_time_min']:.0f} min, "
            f"{s['coal_cut_t']:.0f} t, {s['production_t_per_h']:.0f} t/h, "
            f"{s['specific_energy_kwh_per_t']:.3f} kWh/t")


def plot_cycle_load_map(result, path: Path) -> Path:
    """M(x, t) over the cycle as a heat map (x across, t down) with the shearer path over it."""
    se = result.series
    fig, ax = plt.subplots(figsize=(10, 7.5))
    xd, td, md = decimated_map(se.x_m, se.frames_t_s, se.frames_kg_per_m)
    cap = result.summary()["trough_capacity_kg_per_m"]
    vmax = max(float(np.max(md)) if md.size else 1.0, 1.0)
    mesh = ax.pcolormesh(xd, td / 3600.0, md, shading="auto", cmap="viridis", rasterized=True, vmin=0.0, vmax=vmax)
    step = max(1, se.t_s.size // 4000)
    ax.plot(se.shearer_position_m[::step], se.t_s[::step] / 3600.0, color="w", lw=1.3, ls="--",
            label="shearer $x_s(t)$")
    for s in result.stages[1:]:
        ax.axhline(s.t0_s / 3600.0, color="0.85", lw=0.4, alpha=0.6)
    for s in result.stages:
        if s.duration_s > 0.04 * result.cycle_time_s:
            ax.text(1.01, (s.t0_s + s.t1_s) / 2 / 3600.0, s.stage.name, transform=ax.get_yaxis_transform(),
                    fontsize=7, va="center", ha="left")
    ax.set_ylim(result.cycle_time_s / 3600.0, 0.0)
    ax.set_xlim(0, float(se.x_m[-1] + 0.5 * (se.x_m[1] - se.x_m[0])))
    ax.set_xlabel("position along the face x [m] (0 = tail, L = head)")
    ax.set_ylabel("time in the cycle t [h]")
    ax.set_title(f"coal load M(x, t) over the cycle (trough capacity {cap:.0f} kg/m)\n{_title(result)}", fontsize=10)
    ax.legend(loc="lower left", fontsize=8, framealpha=0.6)
    cb = fig.colorbar(mesh, ax=ax, label="coal load M [kg/m]", pad=0.17)
    if cap < vmax:
        cb.ax.axhline(cap, color="crimson", lw=1.5)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_cycle_power(result, path: Path) -> Path:
    """Total drive power and power per drive over the cycle, with the rated and installed power."""
    p = result.scenario.drives
    se = result.series
    fig, ax = plt.subplots(figsize=(11, 4.8))
    _stage_spans(ax, result, horizontal=True)
    th = se.t_s / 3600.0
    ax.plot(th, se.power_w / 1e3, lw=1.2, color="k", label=f"total P ({p.drive_count} drives)")
    ax.plot(th, se.power_w / p.drive_count / 1e3, lw=1.2, color="tab:red",
            label=f"per drive (equal sharing, P/{p.drive_count})")
    draw_power_limits(ax, p.drive_count, p.drive_rated_power_kw, total_colour="k", per_drive_colour="tab:red")
    s = result.summary()
    ax.set_xlabel("time in the cycle t [h]")
    ax.set_ylabel("drive power [kW]")
    ax.set_xlim(0, result.cycle_time_s / 3600.0)
    ax.set_ylim(bottom=0)
    ax.set_title(f"drive power over the cycle: {s['energy_kwh']:.0f} kWh, no-load share {100 * s['no_load_share']:.0f} %, "
                 f"peak {s['peak_power_kw']:.0f} kW of {s['installed_power_kw']:.0f} kW installed\n{_title(result)}",
                 fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_cycle_chain_speed(result, path: Path) -> Path:
    """Chain speed over the cycle, with the coal on the conveyor and the delivered flow."""
    se = result.series
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    th = se.t_s / 3600.0
    _stage_spans(ax, result, horizontal=True)
    ax.plot(th, se.chain_speed_m_per_s * 60.0, color="tab:blue", lw=1.4, label="chain speed $v_j$")
    sched = result.schedule
    if sched.target_speed_m_per_s:
        tt = np.array([[a, b] for a, b, _ in sched.target_speed_m_per_s]).ravel() / 3600.0
        vv = np.repeat([v for _, _, v in sched.target_speed_m_per_s], 2) * 60.0
        ax.plot(tt, vv, color="tab:orange", lw=1.0, ls="--", label="target before the ramp limit")
    ax.set_ylabel("chain speed $v_j$ [m/min]")
    ax.set_ylim(0, max(10.0, 1.15 * float(np.max(se.chain_speed_m_per_s)) * 60.0))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower left", ncol=3)
    ax.set_title(f"chain speed and coal over the cycle\n{_title(result)}", fontsize=10)
    _stage_spans(ax2, result, horizontal=True, label=False)
    ax2.plot(th, se.mass_on_conveyor_kg / KG_PER_T, color="tab:brown", lw=1.4, label="coal on the conveyor")
    ax2.set_ylabel("coal on the conveyor [t]")
    ax2.set_ylim(bottom=0)
    ax3 = ax2.twinx()
    ax3.plot(th, se.delivered_flow_kg_per_s * 3.6, color="tab:green", lw=0.9, alpha=0.8, label="delivered at the head")
    ax3.set_ylabel("delivered flow [t/h]")
    ax3.set_ylim(bottom=0)
    h1, l1 = ax2.get_legend_handles_labels()
    h2, l2 = ax3.get_legend_handles_labels()
    ax2.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
    ax2.set_xlabel("time in the cycle t [h]")
    ax2.set_xlim(0, result.cycle_time_s / 3600.0)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
