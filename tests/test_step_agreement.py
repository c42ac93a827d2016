"""One compiled fleet step against one numpy reference step, from states of recorded runs.

Each scenario (the entity and simulation experiments on the DEFAULT preset, trial 0 of
the smallest scenario of every trap family, and antipodal_8 trial 1 up to its knot
back-off; all with ``detours.openings: detour``, the rules the reference implements) is
run once with the compiled :class:`formation_control.control.fleet.FleetController`
driving the robots. The controller's input is kept at every SAMPLE_EVERY-th tick, at
every GOVERNED_EVERY-th tick where the safety filter governs or a deadlock disturbance
is drawn, and wherever a knot back-off or a wall-pin escape starts. From each kept input
(measured state, slots, obstacles, memory and the state of the controller's Generator)
one compiled step and one reference step (``reference_controller.ReferenceController``,
numpy, with the exact least-violation safety filter of ``reference_safety``) must agree:
commands, forces and memory to ATOL (ATOL_LP on ticks whose soft rows cannot all be
met), flags and slot indices exactly.
:func:`test_situations_covered` checks that the kept ticks include governed robots,
deadlocks, fresh disturbances, soft rows that cannot all be met (t* by linprog), hard
rows that cannot (the last resort), slot exchanges, a back-off, a wall-pin escape and
separation rows, so
the comparison cannot pass on idle ticks alone.
:func:`test_filter_agrees_on_random_rows` compares the two safety filters alone.
"""

from __future__ import annotations

import functools
from collections import Counter
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
import pytest

import reference_safety
from formation_control.control.fleet import FleetController
from formation_control.control.memory import ControllerMemory
from formation_control.geometry import Shapes
from formation_control.model import DEFAULT, ControllerParams, RobotParams
from formation_control.model.state import FleetState, SlotTargets
from formation_control.rules import safety_filter
from formation_control.scenario import experiments
from formation_control.scenario import trap_families as traps
from formation_control.scenario.library import load_builtin
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import simulate
from numpy_ref import safety
from reference_controller import ReferenceController

ATOL = 1e-9
ATOL_LP = 1e-8
"""Ticks where some robot's soft rows cannot all be met: the reference finds the least
violation t* with scipy's linprog, the compiled filter with an incremental LP and loosens
the rows by t* + SOFT_TOL (1e-9 m/s); where two rows meet at a shallow angle the closest
point then moves by 1-2e-9 m/s in u = (v, half diagonal omega) (up to 7.6e-9 rad/s in
omega, antipodal_8 tick 492), inside the filter's documented band of 2e-9 m/s over the
least violation."""
SAMPLE_EVERY = 50
"""Every this many ticks an input is kept, whatever happens in it."""
GOVERNED_EVERY = 3
"""Of the ticks where the filter governs or a disturbance is drawn, every this many."""
SCENARIOS = (
    "entity",
    "simulation",
    *(names[0] for names in traps.FAMILIES.values()),
    "antipodal_8:1",  # trial 1 (seed 1): a knot back-off at t = 29.9 s
    "crossing_400",  # 400 robots: the safety stage's bounds and second pass (64 or more)
)
DURATION = {"entity": 45.0, "antipodal_8": 40.0, "antipodal_8:1": 31.0, "crossing_400": 8.0}
"""s: runs cut short (the rest of the run adds time, not situations)."""
PIN_SLACK = {"door_3", "corridor_line_5"}
"""Scenarios run with relaxed slots 0.01 m further out (``pin.slack``)."""


def trial(name: str) -> int:
    """The trap trial (and seed) of a scenario name: after its colon, else 0."""
    return int(name.split(":")[1]) if ":" in name else 0


def scenario(name: str) -> tuple[Setup, ControllerParams]:
    """Set-up and parameters of one scenario (trap trials: trial 0, or the trial after a
    colon, ``antipodal_8:1``; the run's seed is the trial's, :func:`trial`)."""
    if name in ("entity", "simulation"):
        setup, params = getattr(experiments, name)(), DEFAULT
    elif name == "crossing_400":
        _, setup, params, _ = load_builtin(name)
    else:
        setup, params = traps.trial_setup(name.split(":")[0], trial(name))
    # the numpy reference has the rules without the openings' choice (its squeeze is
    # tested in test_openings.py); detours.openings: detour is the rules unchanged
    params = params.replace(detours={"openings": "detour"})
    if name in PIN_SLACK:  # slack pins more robots at walls: escapes to compare
        params = params.replace(pin={"slack": 0.01})
    if name in DURATION:
        setup = replace(setup, duration=min(setup.duration, DURATION[name]))
    return setup, params


@dataclass(frozen=True)
class Tick:
    """A controller input kept from a run."""

    k: int
    state: FleetState
    slots: SlotTargets
    obstacles: Shapes
    memory: ControllerMemory
    rng_state: dict[str, Any]


def _copy(obj: Any) -> Any:
    """A dataclass with its array fields copied (other fields shared, e.g. the roadmap)."""
    return replace(
        obj,
        **{
            f.name: getattr(obj, f.name).copy()
            for f in fields(obj)
            if isinstance(getattr(obj, f.name), np.ndarray)
        },
    )


class Recorder:
    """The compiled controller driving a run, keeping some of its inputs (module doc)."""

    def __init__(self, ctrl: FleetController, params: ControllerParams) -> None:
        self.ctrl = ctrl
        self.hold, self.backoff_hold = params.conflict.hold, params.knot.hold
        self.escape_hold = params.pin.back + params.pin.turn
        self.kept: list[Tick] = []
        self.k = 0
        self.busy = 0  # ticks so far where the filter governed or a disturbance was drawn

    def initial_memory(self, state: FleetState) -> ControllerMemory:
        return self.ctrl.initial_memory(state)

    def step(
        self,
        state: FleetState,
        slots: SlotTargets,
        obstacles: Shapes,
        memory: ControllerMemory,
        rng: np.random.Generator,
    ) -> Any:
        tick = Tick(
            self.k, _copy(state), _copy(slots), obstacles, _copy(memory), rng.bit_generator.state
        )
        out = self.ctrl.step(state, slots, obstacles, memory, rng)
        busy = bool(out[2].governed.any() or np.any(out[1].hold == self.hold))
        backoff = out[1].backoff
        started = backoff is not None and bool(np.any(backoff == self.backoff_hold))
        escape = out[1].escape
        started = started or (escape is not None and bool(np.any(escape == self.escape_hold)))
        if busy:
            self.busy += 1
        if self.k % SAMPLE_EVERY == 0 or started or (busy and self.busy % GOVERNED_EVERY == 1):
            self.kept.append(tick)
        self.k += 1
        return out


def _generator(state: dict[str, Any]) -> np.random.Generator:
    """A Generator in the recorded state."""
    bits = getattr(np.random, state["bit_generator"])()
    bits.state = state
    return np.random.Generator(bits)


def _differences(
    name: str,
    a: Any,
    b: Any,
    k: int,
    out: list[str],
    worst: dict[str, float],
    atol: float = ATOL,
) -> None:
    """Appends to ``out`` every field of the dataclasses a (reference) and b (compiled)
    that disagrees (floats beyond ``atol``, anything else not exactly); the largest float
    difference of each field goes to ``worst``."""
    for f in fields(a):
        if not f.compare:  # a cache (ControllerMemory.packed), not part of the state
            continue
        key = f"{name}.{f.name}"
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "roadmap_of":
            if x is not y:
                out.append(f"tick {k}: {key} differs")
            continue
        if f.name == "roadmap":
            if (x is None) != (y is None) or (
                x is not None
                and not (np.array_equal(x.nodes, y.nodes) and np.array_equal(x.dist, y.dist))
            ):
                out.append(f"tick {k}: {key} differs")
            continue
        if f.name == "head":  # the ring's start: compared through the window below
            continue
        if f.name == "history":  # the deadlock window, oldest row first
            x, y = np.roll(x, -a.head, axis=0), np.roll(y, -b.head, axis=0)
        if x is None or y is None:
            if (x is None) != (y is None):
                out.append(f"tick {k}: {key} is None in one step only")
            continue
        x, y = np.asarray(x), np.asarray(y)
        if x.shape != y.shape or x.dtype.kind != y.dtype.kind:
            out.append(f"tick {k}: {key} {x.dtype}{x.shape} vs {y.dtype}{y.shape}")
        elif x.dtype.kind == "f":
            d = float(np.max(np.abs(x - y), initial=0.0))
            worst[key] = max(worst.get(key, 0.0), d)
            if not d <= atol:
                out.append(f"tick {k}: {key} differs by {d:.3g}")
        elif not np.array_equal(x, y):
            out.append(f"tick {k}: {key} differs at {np.flatnonzero(x != y)[:5]}")


@dataclass(frozen=True)
class Agreement:
    """What :func:`compare` found in one scenario: the ticks compared, the disagreements,
    the largest float difference of each field and the situations met (ticks with)."""

    ticks: int
    mismatches: list[str]
    worst: dict[str, float]
    seen: Counter[str]


@functools.cache
def compare(name: str) -> Agreement:
    """Runs scenario ``name`` (compiled controller) and compares one step of each
    controller on every kept input (module docstring)."""
    setup, params = scenario(name)
    args = (params, setup.robot, setup.offsets, setup.group)
    rec = Recorder(FleetController(*args), params)
    simulate(setup, params, trial(name), controller=rec)
    ref, cc = ReferenceController(*args), FleetController(*args)
    lp: list[float] = []  # t* of every soft block the reference could not meet
    original = reference_safety.min_max_violation
    separating: list[int] = []  # separation rows the reference added, per call
    original_sep = safety.separation_rows

    def counted(*rows: Any) -> tuple[float, Any]:
        t, x = original(*rows)
        lp.append(t)
        return t, x

    def counted_sep(*args: Any) -> Any:
        soft = original_sep(*args)
        before = 0 if args[-1] is None else len(args[-1][0])
        separating.append(0 if soft is None else len(soft[0]) - before)
        return soft

    mismatches: list[str] = []
    worst: dict[str, float] = {}
    seen: Counter[str] = Counter()
    reference_safety.min_max_violation = counted
    safety.separation_rows = counted_sep
    try:
        for t in rec.kept:
            solved, separated = len(lp), len(separating)
            a = ref.step(
                _copy(t.state),
                _copy(t.slots),
                t.obstacles,
                _copy(t.memory),
                _generator(t.rng_state),
            )
            b = cc.step(
                _copy(t.state),
                _copy(t.slots),
                t.obstacles,
                _copy(t.memory),
                _generator(t.rng_state),
            )
            atol = ATOL_LP if any(np.isfinite(lp[solved:])) else ATOL
            for part, x, y in zip(("command", "memory", "diagnostics"), a, b, strict=True):
                _differences(part, x, y, t.k, mismatches, worst, atol)
            cmd, mem, diag = a
            n = len(cmd.v)
            seen["ticks"] += 1
            seen["governed"] += bool(diag.governed.any())
            seen["deadlocked"] += bool(diag.deadlocked.any())
            seen["disturbance drawn"] += bool(np.any(mem.hold == params.conflict.hold))
            seen["feedback"] += bool(diag.feedback_active.any())
            seen["soft rows infeasible"] += any(np.isfinite(lp[solved:]))
            seen["hard rows infeasible"] += any(np.isinf(lp[solved:]))
            seen["separating"] += sum(separating[separated:]) > 0
            seen["slots exchanged"] += bool(
                diag.slot_index is not None and np.any(diag.slot_index != np.arange(n))
            )
            seen["backing off"] += bool(mem.backoff is not None and np.any(mem.backoff > 0))
            seen["escaping a wall pin"] += bool(mem.escape is not None and np.any(mem.escape > 0))
    finally:
        reference_safety.min_max_violation = original
        safety.separation_rows = original_sep
    return Agreement(len(rec.kept), mismatches, worst, seen)


@pytest.mark.parametrize("name", SCENARIOS)
def test_one_step_agrees(name: str) -> None:
    got = compare(name)
    assert got.ticks >= 20
    assert not got.mismatches, "\n".join(got.mismatches[:20])
    assert got.worst["command.v"] <= ATOL_LP  # floats were compared at all


def test_situations_covered() -> None:
    seen: Counter[str] = sum((compare(name).seen for name in SCENARIOS), Counter())
    for what in ("governed", "deadlocked", "disturbance drawn", "soft rows infeasible"):
        assert seen[what] >= 10, (what, dict(seen))
    once = ("hard rows infeasible", "slots exchanged", "backing off", "escaping a wall pin")
    for what in (*once, "separating"):
        assert seen[what] >= 1, (what, dict(seen))


def test_filter_agrees_on_random_rows() -> None:
    """reference_safety.filter_command against the compiled rules.safety_filter on seeded
    random fleets whose soft rows (and some whose safety rows) cannot all be met."""
    rb = RobotParams()
    hd, rng = rb.half_diagonal, np.random.default_rng(7)
    limits = (DEFAULT.safety.max_rows, DEFAULT.reciprocal.max_rows, DEFAULT.reciprocal.turn_max)
    paths: Counter[str] = Counter()
    original = reference_safety.min_max_violation

    def counted(*rows: Any) -> tuple[float, Any]:
        t, x = original(*rows)
        paths["finite t*" if np.isfinite(t) else "hard infeasible"] += 1
        return t, x

    reference_safety.min_max_violation = counted
    try:
        for _ in range(30):
            n = 6
            left, right = rng.uniform(-0.3, 0.3, (2, n))
            box_a, box_b = safety.wheel_box(
                left, right, rb.speed_max, rb.wheel_speed_max, rb.accel_max, rb.wheel_base, 0.05
            )
            v_req, w_req = rng.uniform(-0.5, 0.5, n), rng.uniform(-3.0, 3.0, n)
            v_lim, w_lim = 0.5 * (left + right), (right - left) / rb.wheel_base
            r, q = rng.integers(0, 40), rng.integers(0, 40)
            who, a, b = rng.integers(0, n, r), rng.normal(size=(r, 2)), rng.uniform(-0.05, 0.3, r)
            s_who, s_a, s_b = (
                rng.integers(0, n, q),
                rng.normal(size=(q, 2)),
                rng.uniform(-0.3, 0.1, q),
            )
            got = safety_filter.filter_command(
                v_req, w_req, v_lim, w_lim, who, a, b, box_a, box_b, hd, s_who, s_a, s_b,
                *limits,
            )  # fmt: skip
            want = reference_safety.filter_command(
                v_req, w_req, v_lim, w_lim, who, a, b, box_a, box_b, hd, (s_who, s_a, s_b),
                max_rows=limits[0], max_soft=limits[1], soft_turn_max=limits[2],
            )  # fmt: skip
            np.testing.assert_allclose(got[0], want[0], rtol=0, atol=ATOL)
            np.testing.assert_allclose(got[1], want[1], rtol=0, atol=ATOL)
            np.testing.assert_array_equal(got[2], want[2])
    finally:
        reference_safety.min_max_violation = original
    assert paths["finite t*"] >= 10 and paths["hard infeasible"] >= 1, dict(paths)
