"""Stages of a cut cycle and the built-in cycles (docs/model.md §14).

A cycle is an ordered list of :class:`Stage` s. Each stage moves the shearer at a constant
haulage speed from one position to another (or holds it, ``idle``), cuts the web fraction
ω(x) given by piecewise-linear knots in shearer position, and runs the chain at a speed that
is constant within the stage unless a schedule (``cycle/schedule.py``) splits it. The load on the
conveyor carries over from one stage to the next.

Geometry of the built-in cycles (face from x = 0, the tail, to x = L, the head; the chain runs
toward the head). At each face end the shearer sumps in along the snake:

* ``snake``: from the end, L_b into the face at the snake speed, cutting the wedge
  ω = (distance from the end)/L_b (0 → 1);
* ``cleanup`` back to the end at the snake speed, cutting the triangle the wedge left,
  ω = 1 − (distance from the end)/L_b;
* ``cleanup`` through the sumped L_b at the cutting speed (already cut, ω = 0), then ``cut``
  the rest of the face to the other end, ω = 1.

So every pass takes exactly one web off the whole face (∫ω dx = L per pass). ``bidirectional``
does this from both ends (two webs per cycle); ``unidirectional`` cuts from the head to the tail
and cleans up back to the head at the cleanup speed without new web (one web per cycle). Each
reversal of the shearer adds an ``idle`` stage of ``reversal_time_s``. Pure data; no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
import numpy as np

from scraperflow.params import CycleKind, CycleName, StageKind, StageRole

__all__ = ["CycleKind", "CycleName", "Stage", "StageKind", "StageRole", "builtin_cycle", "stage_start_times_s"]


def stage_start_times_s(stages) -> np.ndarray:
    """Start times of the stages and the cycle end, t_0 = 0 … t_n = T_cycle [s] (shape n + 1)."""
    return np.concatenate([[0.0], np.cumsum([s.duration_s for s in stages])])


@dataclass(frozen=True)
class Stage:
    """One stage of a cycle.

    Attributes
    ----------
    name : str
        Label for tables, e.g. ``"cut to tail"``.
    kind : StageKind
    start_m, end_m : float
        Shearer position at the start and end [m], in [0, L]; equal for ``idle``.
    haulage_speed_m_per_s : float
        v_q [m/s] (> 0; 0 for ``idle``).
    drum_speed_r_per_s : float
        n [r/s].
    chain_speed_m_per_s : float
        v_j [m/s] (> 0), unless a schedule replaces it.
    web_knots : tuple of (position [m], ω [-]) pairs
        ω(x_s) by linear interpolation between knots sorted by position, constant beyond the
        outer knots. Empty for ``idle``.
    duration_s : float
        |end − start|/v_q, or the given idle time [s].
    role : StageRole, optional
        Which speeds of a cycle optimisation the stage runs at (cut, snake, run-through, cleanup,
        idle); default from ``kind`` (a snake's wedge cleanup is set to ``snake`` by the built-in
        cycles, which run it at the snake speeds).
    """

    name: str
    kind: StageKind
    start_m: float
    end_m: float
    haulage_speed_m_per_s: float
    drum_speed_r_per_s: float
    chain_speed_m_per_s: float
    web_knots: tuple[tuple[float, float], ...] = field(default=())
    duration_s: float = math.nan
    role: StageRole | None = None

    def __post_init__(self):
        if self.role is None:
            object.__setattr__(self, "role", {StageKind.CUT: StageRole.CUT, StageKind.SNAKE: StageRole.SNAKE,
                                              StageKind.CLEANUP: StageRole.CLEANUP,
                                              StageKind.IDLE: StageRole.IDLE}[StageKind(self.kind)])
        else:
            object.__setattr__(self, "role", StageRole(self.role))
        if self.kind is StageKind.IDLE:
            if self.start_m != self.end_m:
                raise ValueError(f"stage {self.name!r}: an idle stage keeps the shearer in place (start_m = end_m)")
            if not (self.duration_s >= 0 and math.isfinite(self.duration_s)):
                raise ValueError(f"stage {self.name!r}: idle duration_s [s] must be finite and >= 0")
        else:
            if not (self.haulage_speed_m_per_s > 0 and math.isfinite(self.haulage_speed_m_per_s)):
                raise ValueError(f"stage {self.name!r}: haulage_speed [m/s] must be > 0")
            if self.start_m == self.end_m:
                raise ValueError(f"stage {self.name!r}: a moving stage needs start_m != end_m [m]")
            object.__setattr__(self, "duration_s", abs(self.end_m - self.start_m) / self.haulage_speed_m_per_s)
        if not (self.chain_speed_m_per_s > 0 and math.isfinite(self.chain_speed_m_per_s)):
            raise ValueError(f"stage {self.name!r}: chain_speed [m/s] must be > 0")
        for x, w in self.web_knots:
            if not (0.0 <= w <= 1.0):
                raise ValueError(f"stage {self.name!r}: web fraction ω [-] must lie in [0, 1], got {w} at x = {x} m")

    @property
    def direction(self) -> int:
        """σ = +1 toward the head (with the chain), −1 toward the tail; 0 when idle."""
        return int(np.sign(self.end_m - self.start_m))

    def web_fraction(self, shearer_position_m):
        """ω(x_s) [-] by linear interpolation of the knots (0 without knots)."""
        x = np.asarray(shearer_position_m, dtype=float)
        if not self.web_knots:
            return np.zeros_like(x)
        k = sorted(self.web_knots)
        return np.interp(x, [a for a, _ in k], [b for _, b in k])

    def web_length_m(self) -> float:
        """∫ω dx over the stage's path [m]: the length of full web it cuts (exact for the knots)."""
        if self.kind is StageKind.IDLE or not self.web_knots:
            return 0.0
        lo, hi = sorted((self.start_m, self.end_m))
        pts = sorted({lo, hi, *(x for x, _ in self.web_knots if lo < x < hi)})
        w = self.web_fraction(np.array(pts))
        return float(np.sum(0.5 * (w[1:] + w[:-1]) * np.diff(pts)))


def _half(length_m: float, snake_m: float, end: str, *, v_cut, v_snake, n, v_j, reversal_s) -> list[Stage]:
    """Sump in at ``end`` (``"tail"`` or ``"head"``) and cut the face to the other end."""
    L, b = length_m, snake_m
    if end == "tail":
        x_end, x_in, x_far = 0.0, b, L
    else:
        x_end, x_in, x_far = L, L - b, 0.0
    other = "head" if end == "tail" else "tail"
    stages = []
    if b > 0:
        stages += [
            Stage(f"snake in at {end}", StageKind.SNAKE, x_end, x_in, v_snake, n, v_j, ((x_end, 0.0), (x_in, 1.0))),
            Stage(f"reverse at {end}", StageKind.IDLE, x_in, x_in, 0.0, n, v_j, (), reversal_s),
            Stage(f"clean wedge at {end}", StageKind.CLEANUP, x_in, x_end, v_snake, n, v_j, ((x_end, 1.0), (x_in, 0.0)),
                  role=StageRole.SNAKE),
            Stage(f"reverse at {end}", StageKind.IDLE, x_end, x_end, 0.0, n, v_j, (), reversal_s),
        ]
        # back through the sumped section, already cut, at the cutting speed
        stages.append(Stage(f"run through snake at {end}", StageKind.CLEANUP, x_end, x_in, v_cut, n, v_j,
                            ((x_end, 0.0), (x_in, 0.0)), role=StageRole.RUN_THROUGH))
    stages.append(Stage(f"cut to {other}", StageKind.CUT, x_in if b > 0 else x_end, x_far, v_cut, n, v_j,
                        ((x_in, 1.0), (x_far, 1.0))))
    return stages


def builtin_cycle(name: CycleName | str, *, length_m: float, snake_length_m: float, haulage_speed_m_per_s: float,
                  drum_speed_r_per_s: float, chain_speed_m_per_s: float, snake_speed_ratio: float = 0.3,
                  cleanup_speed_m_per_s: float | None = None, reversal_time_s: float = 60.0) -> list[Stage]:
    """The stages of a built-in cycle, starting with the shearer at the head (x = L).

    Parameters
    ----------
    name : {"bidirectional", "unidirectional"}
    length_m, snake_length_m : float
        L and L_b [m] (0 ≤ L_b < L).
    haulage_speed_m_per_s, drum_speed_r_per_s, chain_speed_m_per_s : float
        Cutting v_q [m/s], n [r/s] and v_j [m/s].
    snake_speed_ratio : float
        Snake and wedge-cleanup speed as a fraction of v_q [-] (default 0.3).
    cleanup_speed_m_per_s : float, optional
        Speed of the unidirectional return run without new web [m/s] (default 2 v_q; the caller
        caps it at the machine limit).
    reversal_time_s : float
        Idle time at every reversal of the shearer [s].

    Returns
    -------
    list of Stage
    """
    name = CycleName(name)
    if not (0.0 <= snake_length_m < length_m):
        raise ValueError(f"snake length L_b [m] must lie in [0, L), got {snake_length_m}")
    if not (0.0 < snake_speed_ratio <= 1.0):
        raise ValueError(f"snake_speed_ratio [-] must lie in (0, 1], got {snake_speed_ratio}")
    v_snake = snake_speed_ratio * haulage_speed_m_per_s
    kw = dict(v_cut=haulage_speed_m_per_s, v_snake=v_snake, n=drum_speed_r_per_s, v_j=chain_speed_m_per_s,
              reversal_s=reversal_time_s)
    L = length_m
    rev = lambda x: Stage("reverse", StageKind.IDLE, x, x, 0.0, drum_speed_r_per_s, chain_speed_m_per_s, (), reversal_time_s)  # noqa: E731
    if name is CycleName.BIDIRECTIONAL:
        return [*_half(L, snake_length_m, "head", **kw), rev(0.0), *_half(L, snake_length_m, "tail", **kw), rev(L)]
    v_clean = 2.0 * haulage_speed_m_per_s if cleanup_speed_m_per_s is None else cleanup_speed_m_per_s
    return [*_half(L, snake_length_m, "head", **kw), rev(0.0),
            Stage("clean up to head", StageKind.CLEANUP, 0.0, L, v_clean, drum_speed_r_per_s, chain_speed_m_per_s,
                  ((0.0, 0.0), (L, 0.0))),
            rev(L)]
