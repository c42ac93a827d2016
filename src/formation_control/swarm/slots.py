"""Slot targets of N robots from G leaders, compiled. One implementation: the compiled
formulas (:func:`formation_control.formation.leader.trapezoid`, ``leader_at``, ``rigid_slot``,
``slot_arrays``) live in :mod:`formation_control.formation.leader`, whose
:func:`~formation_control.formation.leader.slot_targets` runs them; this module re-exports it
for the compiled fleet step and the benchmarks (call it with a LeaderSet)."""

from __future__ import annotations

from formation_control.formation.leader import LeaderSet, slot_arrays, slot_targets, trapezoid

__all__ = ["LeaderSet", "slot_arrays", "slot_targets", "trapezoid"]
