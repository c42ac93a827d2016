"""Formations: slot shapes in the leader's frame (:mod:`.shapes`) and the virtual
leaders whose slots the robots track (:mod:`.leader`, the virtual robots of eq. 1)."""

from formation_control.formation.shapes import (
    ALONG_PATH,
    SHAPES,
    circle,
    column,
    custom,
    line,
    outline_order,
    pair_rest_lengths,
    quadrilateral,
    trail,
    triangle,
    wedge,
)

__all__ = [
    "ALONG_PATH",
    "SHAPES",
    "circle",
    "column",
    "custom",
    "line",
    "outline_order",
    "pair_rest_lengths",
    "quadrilateral",
    "trail",
    "triangle",
    "wedge",
]
