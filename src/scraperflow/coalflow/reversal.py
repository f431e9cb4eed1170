"""Chain reversal (v_j < 0) by mirror symmetry: the reversed piece is the forward piece on the mirrored face.

A mine reverses the armoured face conveyor to clear a jam or at the face ends (AFCState REVERSE,
MODEL §16): the loaded strand then runs toward the tail at x = 0. With x′ = L − x the face seen
from the other end is a face like any other whose loaded strand runs toward its "head" x′ = L,
so a reversed piece is solved as the forward piece at |v_j| on that mirrored face, by the same
provider and the same pass assembly, and its end load is mirrored back (docs/model.md §3.6,
"Chain reversal").

What is mirrored
----------------
* **the piece** (:func:`mirror_piece`): shearer start x_s′ = L − x_s, direction σ′ = −σ (the
  front drum stays the front drum, x_d′ = L − x_d, and the snake bend, behind the shearer, stays
  on the same side of it: [x_s, x_s + L_b] for σ = −1 is [x_s′ − L_b, x_s′] for σ′ = +1), the
  web-fraction knots (L − x, ω), v_j′ = |v_j|; haulage speed, durations, start times, drum
  speeds and the chain travel (∫|v_j| dt, MODEL §3.6: it keeps increasing through a reversal)
  unchanged;
* **the load** (``provider.mirror(state)``): M′(x′) = M(L − x′), exact on the uniform grid of
  the finite volumes (the cells reversed) and on the fronts of front tracking (positions
  L − x reversed, the states between them reversed);
* **the mechanics** (:func:`mirror_mech`): the inclination is that of the conveying direction
  (MODEL §1: a > 0 when the loaded strand runs uphill, +sin a on the loaded strand, −sin a on the
  return strand, docs/model.md §4.1), so a reversed chain on a face of inclination a conveys
  at a′ = −a; the drives at the end the loaded strand runs to are now the tail drives, so the
  head drive count becomes N_d − N_h. Everything else of §4 is one parameter for both ends
  (one sprocket diameter, wrap angle and wheel coefficient c_w, the pretension S_pre where the
  chain leaves the end the loaded strand runs to) and stays; the tail-wheel model (explicit or
  K2) belongs to the wheel where the return strand turns onto the loaded strand, whichever end
  that is; ``drive_split = "head"`` (the paper's reference profile: all traction where the
  loaded strand arrives, S_max = S4) stays that profile. The discharge-wheel term T_g (coal
  carried round the wheel the loaded strand runs onto) is computed from the load arriving at
  the tail: that coal is carried round the tail wheel, which is how it leaves the model.

The tail outflow. There is no discharge at the tail: the coal the reversed chain carries past
x = 0 leaves the model there and is counted as lost (``PieceOutcome.lost_kg``, and on its own
in ``PieceOutcome.past_tail_kg``), never as delivered (``delivered_kg`` is 0 for a reversed
piece), so cut = delivered + on conveyor + lost holds as for a forward piece.

Refused by name: rows of one piece with mixed signs of v_j, or a stopped chain among reversed
rows (``chain_speed_m_per_min``); the flight-compartment dispersion (its phase needs the signed
chain displacement, not the chain travel: ``coal.spill_dispersion``); a reversed chain whose
loaded strand would run downhill steeper than the friction angle (the same limit
:func:`scraperflow.adapter.check_inclination` puts on a forward face: ``face.inclination_deg``).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from scraperflow.errors import InfeasibleSpeedError, UnsupportedSettingError
from scraperflow.params import MechParams, SpillDispersion


def is_reversed(piece) -> bool:
    """Whether a :class:`~scraperflow.coalflow.path.Piece` runs the chain in reverse (every row v_j < 0).

    Returns
    -------
    bool
        False when no row has v_j < 0 (a forward piece: the provider's own checks refuse v_j ≤ 0
        or non-finite there); True when every row has a finite v_j < 0.

    Raises
    ------
    InfeasibleSpeedError
        Some rows reversed and others not (a mixed sign, a stopped chain or a non-finite speed
        among reversed rows), naming ``chain_speed_m_per_min`` [m/min].
    """
    v = np.asarray(piece.chain_speed_m_per_s, dtype=float)
    neg = v < 0
    if not neg.any():
        return False
    if not bool(np.all(np.isfinite(v) & neg)):
        k = int(np.flatnonzero(~(np.isfinite(v) & neg))[0])
        raise InfeasibleSpeedError(
            f"chain_speed_m_per_min [m/min]: the rows of one piece must share the sign of v_j (a reversed chain, "
            f"v_j < 0, in some rows and {60 * v[k]:g} m/min in row {k}); split the piece at the reversal")
    return True


def mirror_piece(piece, length_m: float):
    """The forward piece on the mirrored face x′ = L − x of a reversed piece (and back: an involution in x).

    Parameters
    ----------
    piece : Piece
    length_m : float
        L [m].

    Returns
    -------
    Piece
        σ′ = −σ, x_s′ = L − x_s, knots (L − x, ω), v_j′ = |v_j|; the rest unchanged.
    """
    L = float(length_m)
    knots = tuple(sorted((L - float(x), float(w)) for x, w in piece.web_knots))
    return replace(piece, direction=-int(piece.direction), x_start_m=L - np.asarray(piece.x_start_m, dtype=float),
                   chain_speed_m_per_s=np.abs(np.asarray(piece.chain_speed_m_per_s, dtype=float)), web_knots=knots)


def mirror_mech(p: MechParams) -> MechParams:
    """The mechanics of the mirrored face: inclination negated, head and tail drives swapped.

    Raises
    ------
    UnsupportedSettingError
        ``face.inclination_deg``: the reversed loaded strand would run downhill steeper than
        arctan min(f, f1), where the pass model cannot place the minimum tension (the limit of
        :func:`scraperflow.adapter.check_inclination`).
    """
    limit = math.atan(min(p.chain_pan_friction, p.coal_pan_friction))
    if -p.inclination_rad < -limit:
        raise UnsupportedSettingError(
            "face.inclination_deg",
            f"a reversed chain runs the loaded strand downhill at {math.degrees(p.inclination_rad):.2f} deg, steeper "
            f"than the friction angle {math.degrees(limit):.2f} deg (arctan min(f, f1)): the tension model cannot "
            f"place the minimum tension there")
    return replace(p, inclination_rad=-p.inclination_rad, head_drive_count=p.drive_count - p.head_drive_count)


def reversed_piece(provider, state, piece, *, assemble: bool = True):
    """Solve a reversed piece (every row v_j < 0) on ``provider`` by the mirror rule.

    Parameters
    ----------
    provider : LoadProvider
        With ``cut``, ``mech``, ``mirror(state)`` and ``mirrored(mech)``.
    state : object
        The provider's load at the start of the piece (on the real face).
    piece : Piece
        v_j < 0 in every row.
    assemble : bool

    Returns
    -------
    PieceOutcome
        End load on the real face; ``delivered_kg`` 0; ``lost_kg`` the k_d loss plus the coal
        carried past the tail (``past_tail_kg``); the assembly (and ``detail``) of the mirrored
        face, whose totals (energy, peak power, maximum tension, pretension shift) do not
        depend on the frame; the peak load as the provider reports it.
    """
    from scraperflow.coalflow.path import PieceOutcome

    cl = getattr(provider.cut, "flight_spill", None)
    if cl is not None and getattr(cl, "dispersion", None) is SpillDispersion.COMPARTMENT:
        raise UnsupportedSettingError(
            "coal.spill_dispersion", "the flight-compartment phase follows the signed chain displacement, which a "
            "reversed chain runs back; a reversed chain runs with \"none\" only")
    forward = mirror_piece(piece, provider.cut.length_m)
    out = provider.mirrored(mirror_mech(provider.mech)).piece(provider.mirror(state), forward, assemble=assemble)
    tail = np.asarray(out.delivered_kg, dtype=float)
    return PieceOutcome(provider.mirror(out.end_state), out.cut_kg, np.zeros_like(tail), out.lost_kg + tail,
                        out.peak_load_kg_per_m, out.assembled, out.detail, past_tail_kg=tail)
