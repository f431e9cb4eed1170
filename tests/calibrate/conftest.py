"""Shared fixtures of the calibration tests: a short face so that a synthetic log runs in < 1 s."""

from __future__ import annotations

import numpy as np
import pytest

from scraperflow.calibrate.synth import SynthSettings, synthesize
from scraperflow.scenario import FLIGHT_SPILL_KEYS, load_scenario, scenario_from_dict


def short_face(length_m: float = 160.0, **coal):
    """The case study shortened to ``length_m``; ``coal`` keys override (``transport_model="constant_ratio"``
    clears the flight-spill keys, which that model refuses)."""
    data = load_scenario(None).model_dump()
    data["face"]["length_m"] = length_m
    data["face"]["snake_length_m"] = 30.0
    data["numerics"]["grid_dx_m"] = 0.45
    if coal.get("transport_model") == "constant_ratio":
        data["coal"].update({k: None for k in FLIGHT_SPILL_KEYS})
    data["coal"].update(coal)
    return scenario_from_dict(data)


@pytest.fixture(scope="session")
def scenario():
    return short_face()


def random_theta(rng: np.random.Generator) -> list[float]:
    """True (f, f1, κ) drawn over the admitted ranges the recovery tests use."""
    f, f1 = rng.uniform(0.2, 0.5), rng.uniform(0.3, 0.7)
    return [f, f1, f1 * rng.uniform(0.2, 0.6)]


def write_synthetic(path, scenario, seed: int, theta=None, **settings):
    rng = np.random.default_rng(seed)
    th = random_theta(rng) if theta is None else theta
    frame, truth = synthesize(scenario, SynthSettings(**{"passes": 3, **settings}), rng, theta_true=th)
    frame.to_csv(path, index=False)
    return truth
