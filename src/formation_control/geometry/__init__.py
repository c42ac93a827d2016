"""Vectorised clearance between rounded convex polygons (robots and obstacles).

Every shape is a *rounded convex polygon*: a convex polygon given by its vertices in
counter-clockwise order, possibly degenerate (1 distinct vertex = a point, 2 = a segment),
Minkowski-summed with a disc of radius ``r >= 0``:

=========  ==========================  ====================
kind       vertices                    radius
=========  ==========================  ====================
circle     1 (the centre)              circle radius
rectangle  4 corners                   0
polygon    K >= 3 corners              0
wall       2 (the two end points)      thickness / 2
=========  ==========================  ====================

Sets of shapes are stored as a struct of arrays with the vertex arrays padded to a common
count ``V`` by repeating the last vertex; the padding creates zero-length edges, which every
function here ignores.  All functions are pure, work on float64 arrays with the shapes
stated in their docstrings (shapes on the leading axis), use metres and radians, and contain
no Python loop over shapes, robots or pairs.  ``polygon_distance`` and ``clearance`` run a
compiled numba kernel (``geometry.kernels``, one loop over the rows in machine code);
``polygon_distance_numpy`` is the vectorised numpy reference it reproduces.

Sign convention: a *signed distance* / *clearance* is ``> 0`` when the shapes are apart (the
Euclidean gap) and ``<= 0`` when they touch or overlap (minus the penetration depth, i.e.
the length of the shortest translation that separates them).  It is continuous across
contact and never NaN/Inf for finite input.  ``normal`` always points from ``b`` towards
``a``: the direction in which ``a`` should move to increase the distance.
"""

from formation_control.geometry.clearance import (
    clearance,
    footprint_clearance_matrix,
    overlaps,
    pairwise_clearance,
    polygon_distance,
    polygon_distance_numpy,
)
from formation_control.geometry.shapes import (
    KINDS,
    Shapes,
    ShapesLike,
    circle,
    concat,
    empty_shapes,
    polygon,
    rect_vertices,
    rectangle,
    wall,
)

__all__ = [
    "KINDS",
    "Shapes",
    "ShapesLike",
    "circle",
    "clearance",
    "concat",
    "empty_shapes",
    "footprint_clearance_matrix",
    "overlaps",
    "pairwise_clearance",
    "polygon",
    "polygon_distance",
    "polygon_distance_numpy",
    "rect_vertices",
    "rectangle",
    "wall",
]
