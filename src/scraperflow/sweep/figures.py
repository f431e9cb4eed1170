"""Sweep figures (matplotlib, Agg): responses against inputs, parallel coordinates, tornado of Sobol indices."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from scraperflow.io import atomic_path
from scraperflow.scenario import unit_of

#: Display scale and unit of responses stored in SI.
_DISPLAY = {
    "energy_j": (1e-9, "10⁹ J"), "no_load_energy_j": (1e-9, "10⁹ J"),
    "coal_cut_kg": (1e-3, "t"), "pass_time_s": (1 / 60, "min"), "duration_s": (1 / 60, "min"),
}
#: Columns whose display unit differs from their name's suffix: the axis then names the display
#: unit in the label itself ("coal_cut [t]", not "coal_cut_kg [t]"), so label and values agree.
_DISPLAY_NAMES = {"energy_j": "energy", "no_load_energy_j": "no_load_energy", "coal_cut_kg": "coal_cut",
                  "pass_time_s": "pass_time", "duration_s": "duration"}


def _label(name: str) -> tuple[float, str]:
    if name in _DISPLAY:
        scale, unit = _DISPLAY[name]
    else:
        scale, unit = 1.0, unit_of(name.split(".")[-1])
    base = name.split(".")[-1]
    base = _DISPLAY_NAMES.get(base, base)
    return scale, f"{base} [{unit}]" if unit != "-" else base


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return Path(path)


def response_grid(frame: pd.DataFrame, inputs: list[str], outputs: list[str], path, *, title: str = "") -> Path:
    """Scatter grid: each kept output (rows) against each varied input (columns).

    Points are coloured by the next input (the first for a single input), so an interaction
    shows as a spread of colours at one abscissa.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nr, nc = len(outputs), len(inputs)
    fig, axes = plt.subplots(nr, nc, figsize=(3.2 * nc + 0.6, 2.3 * nr + 1.4), squeeze=False, sharex="col",
                             layout="constrained")
    for j, key in enumerate(inputs):
        xs, xlabel = _label(key)
        colour_key = inputs[(j + 1) % nc] if nc > 1 else key
        c = frame[colour_key].to_numpy(dtype=float)
        for i, out in enumerate(outputs):
            ys, ylabel = _label(out)
            ax = axes[i, j]
            sc = ax.scatter(frame[key].to_numpy(dtype=float) * xs, frame[out].to_numpy(dtype=float) * ys, c=c,
                            s=10, cmap="viridis", alpha=0.8, linewidths=0)
            if i == nr - 1:
                ax.set_xlabel(xlabel, fontsize=8)
            if j == 0:
                ax.set_ylabel(ylabel, fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
        cb = fig.colorbar(sc, ax=axes[:, j].tolist(), location="top", shrink=0.85, aspect=25, pad=0.01)
        cb.set_label("colour: " + _label(colour_key)[1], fontsize=7)
        cb.ax.tick_params(labelsize=6)
    if title:
        fig.suptitle(f"{title}: responses against inputs ({len(frame)} points)", fontsize=10)
    return _save(fig, Path(path))


def parallel_coordinates(frame: pd.DataFrame, columns: list[str], colour_by: str, path, *, title: str = "") -> Path:
    """Parallel-coordinates plot: every point a line through its inputs and outputs, each axis min–max scaled.

    The axis ticks give each column's minimum and maximum in display units; lines are
    coloured by ``colour_by``. Columns that do not vary are named in the title, not drawn.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors

    constant = [c for c in columns if np.nanmin(frame[c]) == np.nanmax(frame[c])]
    columns = [c for c in columns if c not in constant] or columns[:1]
    if colour_by in constant:
        colour_by = columns[-1]
    data = np.column_stack([frame[c].to_numpy(dtype=float) for c in columns])
    lo, hi = np.nanmin(data, axis=0), np.nanmax(data, axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    z = (data - lo) / span
    cval = frame[colour_by].to_numpy(dtype=float)
    norm = colors.Normalize(np.nanmin(cval), np.nanmax(cval) if np.nanmax(cval) > np.nanmin(cval) else np.nanmin(cval) + 1)
    cmap = matplotlib.colormaps["viridis"]
    fig, ax = plt.subplots(figsize=(1.6 * len(columns) + 2.0, 4.2))
    xs = np.arange(len(columns))
    order = np.argsort(cval)
    alpha = 0.6 if len(frame) < 300 else max(0.05, 60.0 / len(frame))
    for k in order:
        ax.plot(xs, z[k], color=cmap(norm(cval[k])), lw=0.8, alpha=alpha)
    for j, c in enumerate(columns):
        scale, _ = _label(c)
        ax.axvline(j, color="0.3", lw=0.8)
        ax.text(j, -0.06, f"{lo[j] * scale:.4g}", ha="center", va="top", fontsize=7)
        ax.text(j, 1.04, f"{hi[j] * scale:.4g}", ha="center", va="bottom", fontsize=7)
    ax.set_xticks(xs, [_label(c)[1].replace(" [", "\n[") for c in columns], fontsize=7)
    ax.set_ylim(-0.15, 1.15)
    ax.set_yticks([])
    for side in ("top", "right", "left"):
        ax.spines[side].set_visible(False)
    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=ax, pad=0.01)
    cb.set_label(_label(colour_by)[1], fontsize=8)
    if title:
        dropped = ("; constant, not drawn: " + ", ".join(f"{_label(c)[1]} = {float(frame[c].iloc[0]) * _label(c)[0]:.4g}"
                                                           for c in constant)) if constant else ""
        ax.set_title(f"{title}: parallel coordinates (axis ends: min and max){dropped}", fontsize=9)
    fig.tight_layout()
    return _save(fig, Path(path))


def tornado(indices, path) -> Path:
    """Tornado of Sobol indices: per response, inputs sorted by total index, bars S1 and ST with intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(indices)
    d = len(indices[0].names)
    nc = n if n <= 2 else 2
    nr = math.ceil(n / nc)
    fig, axes = plt.subplots(nr, nc, figsize=(5.2 * nc + 0.5, (0.42 * d + 1.3) * nr + 0.5), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax, ix in zip(axes.flat, indices):
        order = np.argsort(ix.st)
        y = np.arange(d)
        ax.barh(y + 0.2, ix.st[order], height=0.38, xerr=ix.st_conf[order], color="tab:blue", label="total ST",
                error_kw={"lw": 0.8, "capsize": 2})
        ax.barh(y - 0.2, ix.s1[order], height=0.38, xerr=ix.s1_conf[order], color="tab:orange",
                label="first order S1", error_kw={"lw": 0.8, "capsize": 2})
        ax.set_yticks(y, [ix.names[k].split(".")[-1] for k in order], fontsize=7)
        ax.axvline(0, color="0.3", lw=0.6)
        ax.set_xlim(min(-0.05, float(np.min(ix.s1 - ix.s1_conf)) - 0.02),
                    max(1.05, float(np.max(np.r_[ix.st + ix.st_conf, ix.s1 + ix.s1_conf])) + 0.02))
        ax.set_title(ix.output, fontsize=9)
        ax.tick_params(axis="x", labelsize=7)
        ax.grid(axis="x", alpha=0.3)
    axes.flat[0].legend(fontsize=7, loc="lower right")
    fig.suptitle("Sobol indices with 95 % bootstrap intervals", fontsize=10)
    fig.tight_layout()
    return _save(fig, Path(path))


def robust_ecdf(samples: dict, response: str, comparison, path, *, statistic: str = "") -> Path:
    """Empirical CDF of the response over the fixed sample at the nominal and the robust optimum."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scale, label = _label(response)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for (name, v), colour in zip(samples.items(), ("tab:red", "tab:blue")):
        v = np.sort(np.asarray(v, dtype=float)) * scale
        row = comparison[comparison["point"] == name].iloc[0]
        speeds = f"({row.haulage_speed_m_per_min:.2f}, {row.chain_speed_m_per_min:.1f}, {row.drum_speed_r_per_min:.1f})"
        rel = min((row[c] for c in comparison.columns if c.startswith("reliability_")), default=1.0)
        ax.step(v, np.arange(1, v.size + 1) / v.size, where="post", color=colour,
                label=f"{name} {speeds}, constraints hold in {100 * rel:.0f} %")
        ax.axvline(row[f"statistic_{response}"] * scale, color=colour, ls="--", lw=0.8)
    ax.set_xlabel(label)
    ax.set_ylabel("fraction of the sample")
    ax.set_title(f"{label.split(' [')[0]} over the sample (dashed: {statistic})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, title="speeds (v_q, v_j, n)", title_fontsize=7, loc="lower right")
    fig.tight_layout()
    return _save(fig, Path(path))
