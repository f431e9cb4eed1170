"""V24 (fast part), docs/model.md §12: the closed-form cycle evaluator against the dynamic cycle.

The dynamic cycle (``scraperflow.cycle.run.simulate_cycle``: finite volumes at C = 1, stages ×
schedule pieces, warm-up to the periodic state) and the closed form
(``scraperflow.cycle.evaluate.evaluate_schedule``) run the same stages and the same chain-speed
schedule on the case-study face. Tolerance: W within 0.1 % (V8's), per cycle and per stage;
measured 1.5e-5 (bidirectional, constant), 2.5e-6 (unidirectional), 3.9e-5 (load-following
with 1 s ramp pieces, 49 pieces), worst stage 9e-5.
"""

from __future__ import annotations

import pytest

from scraperflow.adapter import cut_params, mech_params
from scraperflow.cycle.evaluate import evaluate_schedule
from scraperflow.cycle.run import simulate_cycle
from scraperflow.cycle.setup import cycle_schedule, cycle_stages
from scraperflow.scenario import case_study


@pytest.mark.parametrize("cycle,schedule", [("bidirectional", "constant"), ("unidirectional", "constant"),
                                            ("bidirectional", "load-following")])
def test_fast_cycle_equals_dynamic_cycle(cycle, schedule):
    sc = case_study("constant_ratio")
    dyn = simulate_cycle(sc, cycle, schedule)
    stages = cycle_stages(sc, cycle, schedule)
    sched = cycle_schedule(sc, stages, schedule)
    fast = evaluate_schedule(cut_params(sc), mech_params(sc), stages, sched)
    assert fast.energy_j[0] == pytest.approx(dyn.energy_j, rel=1e-3)
    assert fast.specific_energy_kwh_per_t[0] == pytest.approx(dyn.specific_energy_kwh_per_t, rel=1e-3)
    assert fast.coal_cut_kg[0] == pytest.approx(dyn.coal_cut_kg, rel=1e-9)
    assert fast.production_t_per_h[0] == pytest.approx(dyn.production_t_per_h, rel=1e-9)
    for sf, sd in zip(fast.stages, dyn.stages):
        assert sf.energy_j[0] == pytest.approx(sd.energy_j, rel=1e-3), sf.name
        assert sf.max_chain_tension_n[0] == pytest.approx(sd.max_chain_tension_n, rel=2e-3), sf.name
