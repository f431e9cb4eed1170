"""Cutting a whole-shift log into passes and stops, named as the field names them.

The logged path is already cut into pieces of constant shearer velocity
(:func:`~scraperflow.calibrate.drive.pieces_from_samples`). Pieces are grouped into stages:

* a **stop**: the shearer stands still for at least ``stop_min_s`` (reversals at the face ends,
  breakdowns, shift changes; the conveyor runs on, so a stop still takes energy);
* a **pass**: the pieces between two direction changes (shorter stops inside it belong to it),
  named by the direction of travel: **MG→TG** (towards the tailgate, x decreasing: x = L is the
  head, the maingate) or **TG→MG**;
* **BIDI**: two consecutive passes in opposite directions each covering at least ``full_face``
  of the face, at similar mean haulage speeds, are the two halves of a bidirectional cycle; when
  one is at least :data:`CLEANUP_SPEED_RATIO` times faster, the slower is the cut of a
  unidirectional cycle (**UNI**) and the faster its **cleanup** run (the model still loads a full
  web on it: a partial web is not modelled); a pass covering less is ``partial`` (a snake-in, a
  short reversal).

Coal per pass is the cutting rate of §2.1 at the logged haulage speed, ρ H_w B_h c |u|,
integrated over the pass's pieces (what the model loads; a partial web is not modelled).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scraperflow import cutting
from scraperflow.coalflow.path import PathPiece
from scraperflow.params import CutParams

MG_TO_TG = "MG→TG"
TG_TO_MG = "TG→MG"
STOP = "stop"
#: a full pass this much faster than the full pass before it (in the other direction) is a cleanup run
CLEANUP_SPEED_RATIO = 1.6


@dataclass(frozen=True)
class Stage:
    """One stage of a logged shift.

    Attributes
    ----------
    kind : str
        ``MG→TG``, ``TG→MG`` or ``stop``.
    pattern : str
        ``BIDI`` (one half of a bidirectional cycle), ``UNI`` / ``cleanup`` (the cut and the return
        run of a unidirectional one), ``partial`` (a pass over less than the full-face fraction) or
        "" (a single full pass, or a stop).
    t0_s, t1_s : float
        [s].
    x0_m, x1_m : float
        Shearer position at the start and the end [m].
    coal_kg : float
        Coal cut in the stage [kg].
    direction : int
        σ (+1 towards the head/maingate, −1 towards the tail/tailgate); a stop keeps the last one.
    """

    kind: str
    pattern: str
    t0_s: float
    t1_s: float
    x0_m: float
    x1_m: float
    coal_kg: float
    direction: int

    @property
    def duration_s(self) -> float:
        return self.t1_s - self.t0_s

    @property
    def is_pass(self) -> bool:
        return self.kind != STOP


def segment(pieces: list[PathPiece], c: CutParams, *, stop_min_s: float = 120.0,
            full_face: float = 0.8) -> list[Stage]:
    """Stages of a logged path (module docstring).

    Parameters
    ----------
    pieces : list of PathPiece
    c : CutParams
        For the face length and the cutting rate.
    stop_min_s : float
        Shortest standstill reported as a stop of its own [s].
    full_face : float
        Fraction of the face length a pass must cover to count as a full pass [-].
    """
    L = c.length_m

    def end_x(p):
        return float(np.clip(p.x0_m + p.velocity_m_per_s * (p.t1_s - p.t0_s), 0.0, L))

    def coal(p):
        return float(cutting.mean_cutting_rate_kg_per_s(abs(p.velocity_m_per_s), c.web_depth_m, c.mining_height_m,
                                                        c.density_kg_per_m3, c.recovery_rate)) * (p.t1_s - p.t0_s)

    # group: runs of stopped pieces; moving runs split at direction changes
    groups: list[list[PathPiece]] = []
    kinds: list[str] = []
    for p in pieces:
        moving = p.velocity_m_per_s != 0.0
        kind = (TG_TO_MG if p.velocity_m_per_s > 0 else MG_TO_TG) if moving else STOP
        if groups and kinds[-1] == kind:
            groups[-1].append(p)
        else:
            groups.append([p])
            kinds.append(kind)
    # short stops inside a pass (same direction on both sides) belong to it
    merged_g, merged_k = [], []
    for i, (g, k) in enumerate(zip(groups, kinds)):
        dur = g[-1].t1_s - g[0].t0_s
        if (k == STOP and dur < stop_min_s and merged_k and i + 1 < len(kinds)
                and merged_k[-1] != STOP and kinds[i + 1] == merged_k[-1]):
            merged_g[-1] += g
            continue
        if merged_k and k == merged_k[-1] and k != STOP:
            merged_g[-1] += g
            continue
        if k == STOP and dur < stop_min_s and merged_k:
            merged_g[-1] += g  # a short standstill at a reversal: the end of the pass before it
            continue
        merged_g.append(list(g))
        merged_k.append(k)
    stages = []
    direction = -1
    for g, k in zip(merged_g, merged_k):
        if k != STOP:
            direction = 1 if k == TG_TO_MG else -1
        stages.append(Stage(k, "", g[0].t0_s, g[-1].t1_s, float(g[0].x0_m), end_x(g[-1]), sum(coal(p) for p in g),
                            direction))
    passes = [i for i, s in enumerate(stages) if s.is_pass]
    full = {i for i in passes if abs(stages[i].x1_m - stages[i].x0_m) >= full_face * L}
    pattern = {i: ("" if i in full else "partial") for i in passes}
    def speed(i):  # mean haulage speed over the moving time [m/s]
        moving = sum(p.t1_s - p.t0_s for p in merged_g[i] if p.velocity_m_per_s != 0.0)
        return abs(stages[i].x1_m - stages[i].x0_m) / moving if moving > 0 else 0.0

    for a, b in zip(passes[:-1], passes[1:]):
        if a in full and b in full and stages[a].kind != stages[b].kind and not pattern[a]:
            va, vb = speed(a), speed(b)
            if max(va, vb) >= CLEANUP_SPEED_RATIO * min(va, vb):  # one way cut, the other a cleanup run
                pattern[a], pattern[b] = ("UNI", "cleanup") if va < vb else ("cleanup", "UNI")
            else:
                pattern[a] = pattern[b] = "BIDI"
    return [Stage(s.kind, pattern.get(i, ""), s.t0_s, s.t1_s, s.x0_m, s.x1_m, s.coal_kg, s.direction)
            for i, s in enumerate(stages)]
