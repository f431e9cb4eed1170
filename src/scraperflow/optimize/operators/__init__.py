"""Variation operators of NSGA-II-ARSBX as pure kernels (docs/model.md §7.2–§7.5).

Every kernel takes its random draws either from a passed :class:`numpy.random.Generator`
or as explicit arrays (the ``draw_*`` functions), so that tests can feed identical draws to
two operators.
"""

from scraperflow.optimize.operators.mutation import clamp, draw_polynomial_mutation, polynomial_mutation
from scraperflow.optimize.operators.rsbx import rotation_basis, rsbx_children
from scraperflow.optimize.operators.sbx import SbxDraws, draw_sbx, sbx_children
from scraperflow.optimize.operators.split import arsbx_variation, operator_split

__all__ = [
    "SbxDraws",
    "draw_sbx",
    "sbx_children",
    "rotation_basis",
    "rsbx_children",
    "clamp",
    "draw_polynomial_mutation",
    "polynomial_mutation",
    "operator_split",
    "arsbx_variation",
]
