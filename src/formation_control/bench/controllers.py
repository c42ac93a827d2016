"""The benchmark's controllers, by name.

========================  ==================================================================
``paper-no-escape``       the paper's eqs. 1-8 only: preset ``paper`` with eq. 9's
                          disturbance (tau = 0) and eq. 10's feedback (kp = 0) switched off
``paper``                 the paper's eqs. 1-10 (preset ``paper``)
``default``               this project's controller (preset ``default``)
``orca``                  external reference: ORCA (RVO2 through ``pyrvo``) driving the same
                          robots through the same wheel limits (:mod:`.orca`); optional
``orca-heading``          ORCA with the plain heading rule v = |u| cos e, omega = 3 e instead
                          of the exact body-centre conversion (for comparison; not run by
                          default)
========================  ==================================================================

:func:`make` gives what :func:`formation_control.sim.simulator.simulate` needs: the
controller parameters (the preset with the scenario's control period ``dt``) and a
``Controller`` to use instead of the fleet controller (``None``: the fleet controller
built from those parameters).
"""

from __future__ import annotations

from collections.abc import Iterable

from formation_control.bench.orca import (
    PYRVO_MISSING,
    OrcaController,
    OrcaSettings,
    pyrvo_available,
)
from formation_control.model import ControllerParams, preset
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import Controller

CONTROLLERS: dict[str, str] = {
    "paper-no-escape": "the paper's eqs. 1-8 only (preset paper, tau = 0, kp = 0)",
    "paper": "the paper's eqs. 1-10 (preset paper)",
    "default": "this project's controller (preset default)",
    "orca": "ORCA (RVO2 via pyrvo), its velocity turned into (v, omega) exactly for the"
    " body centre; optional",
    "orca-heading": "ORCA with the plain heading rule v = |u| cos e, omega = 3 e; optional",
}
"""Name -> one-line description, in the benchmark's order."""

DEFAULT_CONTROLLERS: tuple[str, ...] = ("paper-no-escape", "paper", "default", "orca")
"""What the benchmark runs unless told otherwise."""


def names() -> tuple[str, ...]:
    """Every known controller name, in the benchmark's order."""
    return tuple(CONTROLLERS)


def pick(requested: Iterable[str], known: Iterable[str], what: str, plural: str) -> list[str]:
    """The requested names (order kept, duplicates dropped); ValueError naming the known
    ones on an unknown name (``what`` / ``plural``: the nouns used in the message)."""
    allowed = list(known)
    out: list[str] = []
    for name in requested:
        if name not in allowed:
            raise ValueError(f"unknown {what} {name!r}; known {plural}: {', '.join(allowed)}")
        if name not in out:
            out.append(name)
    return out


def check(requested: Iterable[str]) -> list[str]:
    """The requested controller names, checked by :func:`pick`."""
    return pick(requested, CONTROLLERS, "controller", "controllers")


def unavailable(name: str) -> str | None:
    """Why controller ``name`` cannot run here (``None`` when it can)."""
    check([name])
    if name.startswith("orca") and not pyrvo_available():
        return PYRVO_MISSING
    return None


def make(
    name: str, setup: Setup, params: ControllerParams
) -> tuple[ControllerParams, Controller | None]:
    """Controller ``name`` for ``setup``; ``params`` are the scenario's (only its ``dt``,
    s, is kept for the presets; ``orca`` runs at that period too).

    Returns (controller parameters, controller or ``None`` for the fleet controller).
    ValueError on an unknown name, ImportError for ``orca`` without pyrvo.
    """
    check([name])
    dt = params.dt
    if name == "paper-no-escape":
        return preset("paper").replace(conflict={"tau": 0.0, "kp": 0.0}, dt=dt), None
    if name in ("paper", "default"):
        return preset(name).replace(dt=dt), None
    if name == "orca-heading":
        return params, OrcaController(setup.robot, dt, OrcaSettings(conversion="heading"))
    return params, OrcaController(setup.robot, dt)
