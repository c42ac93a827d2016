"""Batched mode: B independent scenarios stepped together in one compiled call.

Robots of all scenes are concatenated (scene 0's robots first, then scene 1's, ...);
each robot carries its scene index and pairs never cross scenes, each scene has its
own cell grid (so its sums run in the same order as alone) and its own numpy Generator
for eq. 9 draws (drawn exactly as a controller running that scene alone draws). Results
therefore equal stepping each scenario on its own. Obstacles, when given, are shared
by every scene.

    ctrl = batch_controller(params, robot, [offsets_0, ...], [group_0, ...])
    state = stack_states([state_0, ...]); memory = ctrl.initial_memory(state)
    cmd, memory, diag = ctrl.step(state, stack_slots([slots_0, ...]), obstacles, memory,
                                  [rng_0, ...])
    left_0, left_1, ... = split(cmd.left, sizes)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields

import numpy as np
from numpy.typing import NDArray

from formation_control.model import ControllerParams, RobotParams
from formation_control.model.state import FleetState, SlotTargets
from formation_control.swarm.controller import SwarmController

Array = NDArray[np.float64]
Index = NDArray[np.intp]


def scene_index(sizes: Sequence[int]) -> Index:
    """(sum(sizes),) scene index of every robot of the concatenated scenes."""
    return np.repeat(np.arange(len(sizes), dtype=np.intp), np.asarray(sizes, dtype=np.intp))


def batch_controller(
    params: ControllerParams,
    robot: RobotParams,
    offsets: Sequence[Array],
    groups: Sequence[Index] | None = None,
) -> SwarmController:
    """One compiled controller for B scenes: offsets[b] (n_b, 2) and groups[b] (n_b,) of
    scene b (groups default to one formation per scene)."""
    if len(offsets) == 0:
        raise ValueError("batch_controller: expected at least one scene")
    sizes = [len(o) for o in offsets]
    if groups is None:
        groups = [np.zeros(k, np.intp) for k in sizes]
    if len(groups) != len(offsets) or any(len(g) != k for g, k in zip(groups, sizes, strict=True)):
        raise ValueError("batch_controller: groups must match offsets scene by scene")
    return SwarmController(
        params,
        robot,
        np.concatenate([np.asarray(o, dtype=float).reshape(-1, 2) for o in offsets]),
        np.concatenate([np.asarray(g, dtype=np.intp) for g in groups]),
        scene_index(sizes),
    )


def stack_states(states: Sequence[FleetState]) -> FleetState:
    """The concatenated state of B scenes (scene order)."""
    return FleetState(
        *(np.concatenate([getattr(s, f.name) for s in states]) for f in fields(FleetState))
    )


def stack_slots(slots: Sequence[SlotTargets]) -> SlotTargets:
    """The concatenated slot targets of B scenes (scene order)."""
    return SlotTargets(
        *(np.concatenate([getattr(s, f.name) for s in slots]) for f in fields(SlotTargets))
    )


def split(values: np.ndarray, sizes: Sequence[int]) -> list[np.ndarray]:
    """Per-scene views of a concatenated (N, ...) array."""
    return np.split(values, np.cumsum(np.asarray(sizes))[:-1])


def scene_rngs(seeds: Sequence[int]) -> list[np.random.Generator]:
    """One independent numpy Generator per scene, ``default_rng(seed)``."""
    return [np.random.default_rng(s) for s in seeds]
