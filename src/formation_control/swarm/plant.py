"""The simulated robots of :class:`formation_control.sim.plant.DiffDrivePlant` for the
compiled fleet step: the wheel drivers' limits, eqs. 7-8 and the exact arc motion of
the body centre. One implementation: the compiled functions live in
:mod:`formation_control.sim.plant` and :mod:`formation_control.geometry.arcs`; this module
re-exports them (:func:`plant_step` without noise draws is the ideal plant)."""

from __future__ import annotations

from formation_control.geometry.arcs import arc_motion, wrap_angle
from formation_control.sim.plant import drive, plant_step

__all__ = ["arc_motion", "drive", "plant_step", "wrap_angle"]
