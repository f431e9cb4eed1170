"""Pareto fronts of the case study under both transport models, side by side (docs/optimization.md).

Runs ``optimize`` (NSGA-II-ARSBX, the scenario's N = 100, G = 200, seed 0, physical profile) on
the embedded case study with ``coal.transport_model = "constant_ratio"`` (ξ = 1) and
``"flight_spill"`` (the physical default: the DEM-calibrated β = 0.749, M* = 0, δ scaled to the flights, MODEL.md
§3.5), each once as the paper asks it and once with production held at the original point's
(``limits.production_goal_t_per_h`` = the cutting rate at 6 m/min), and writes one figure with the
fronts and a Markdown table of A, B, C.

Run: ``PYTHONPATH=src .venv/bin/python scripts/transport_fronts.py [--out docs/images/fronts_transport_models.png]``
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from scraperflow import cutting  # noqa: E402
from scraperflow.adapter import cut_params  # noqa: E402
from scraperflow.optimize.run import optimize_speeds  # noqa: E402
from scraperflow.scenario import Scenario, case_study  # noqa: E402
from scraperflow.units import KG_PER_T  # noqa: E402


def scenario_for(model: str, production_t_per_h: float | None):
    """The case study with ``coal.transport_model`` set (closure defaults filled by the loader) and a production goal."""
    data = case_study().model_dump(mode="json")
    data["coal"]["transport_model"] = model
    if model == "constant_ratio":
        for key in ("surcharge_speed_ratio", "flight_held_load_kg_per_m", "spill_transition_kg_per_m"):
            data["coal"].pop(key, None)
    data["coal"] = {k: v for k, v in data["coal"].items() if v is not None}
    if production_t_per_h is not None:
        data["limits"]["production_goal_t_per_h"] = production_t_per_h
    return Scenario.model_validate(data, strict=False)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/images/fronts_transport_models.png"))
    args = ap.parse_args()
    base = case_study()
    c = cut_params(base)
    goal = float(cutting.mean_cutting_rate_kg_per_s(base.speeds.haulage_speed_m_per_min / 60.0, c.web_depth_m,
                                                    c.mining_height_m, c.density_kg_per_m3, c.recovery_rate)) * 3600 / KG_PER_T
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), sharey=True)
    rows = []
    for ax, (title, prod) in zip(axes, [("the paper's question (production free)", None),
                                         (f"production ≥ {goal:.0f} t/h (the original point's)", goal)]):
        for model, colour in (("constant_ratio", "tab:blue"), ("flight_spill", "tab:red")):
            s = scenario_for(model, prod)
            t0 = time.perf_counter()
            r = optimize_speeds(s)
            wall = time.perf_counter() - t0
            ev = r.front
            ax.scatter(ev.sa_mm2 if hasattr(ev, "sa_mm2") else ev.f[:, 0], ev.energy_j / 1e9, s=10, color=colour,
                       label=model.replace("_", " "))
            groups: list[tuple[list[str], float, float]] = []  # points that coincide share one label
            for name in ("A", "B", "C"):
                p = getattr(r.points, name.lower())
                for names, sa, e in groups:
                    if abs(p.sa_mm2 - sa) <= 1.0 and abs(p.energy_j / 1e9 - e) <= 2e-3:
                        names.append(name)
                        break
                else:
                    groups.append(([name], p.sa_mm2, p.energy_j / 1e9))
            for names, sa, e in groups:
                ax.annotate(" = ".join(names), (sa, e), color=colour, fontsize=9, xytext=(4, 4),
                            textcoords="offset points")
            for name in ("A", "B", "C"):
                p = getattr(r.points, name.lower())
                rows.append((title, model, name, p.haulage_speed_m_per_min, p.chain_speed_m_per_min,
                             p.drum_speed_r_per_min, p.energy_j / 1e9, p.sa_mm2, p.specific_energy_kwh_per_t,
                             p.mean_inflow_t_per_h, ", ".join(f"{v} {side}" for v, side in p.on_bounds) or "–",
                             wall))
            o = r.points.original
            ax.scatter([o.sa_mm2], [o.energy_j / 1e9], marker="x", color=colour, s=50)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("lump-coal area Sa [mm²]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("energy per pass W [10⁹ J]")
    axes[0].legend(title="transport model (× original point)")
    fig.suptitle("case study, physical profile: Pareto fronts of both transport models (NSGA-II-ARSBX, N 100, G 200)")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    print("| question | transport | point | v_q [m/min] | v_j [m/min] | n [r/min] | W [10⁹ J] | Sa [mm²] | kWh/t | production [t/h] | on a bound |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for q, m, n, vq, vj, nd, w, sa, e, prod_, ob, _ in rows:
        print(f"| {q} | {m} | {n} | {vq:.2f} | {vj:.1f} | {nd:.1f} | {w:.3f} | {sa:.0f} | {e:.3f} | {prod_:.0f} | {ob} |")


if __name__ == "__main__":
    main()
