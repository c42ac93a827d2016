"""Which parameters the compiled swarm controller implements (no numba import here, so
the choice can be made without loading the compiler)."""

from __future__ import annotations

from formation_control.model import ControllerParams

COMPILED_MIN_ROBOTS = 64
"""``make_controller(backend="auto")`` takes the swarm kernel for fleets of at least this
many robots (when the parameters allow it); below, the fleet step is as fast."""

_UNSUPPORTED = (
    ("safety.enabled", "the safety filter"),
    ("relaxation.enabled", "slot relaxation"),
    ("escape.gain", "the tangential escape"),
    ("contact.gain", "the contact barrier"),
    ("detours.enabled", "detours round obstacles"),
    ("passing.gain", "the keep-right rule"),
    ("estimator.gain", "the pose estimator"),
    ("exchange.enabled", "slot reassignment"),
    ("reciprocal.horizon", "the ORCA rows between formations"),
    ("knot.speed", "the knot back-off"),
)

_OFF = {"estimator.gain": 1.0}
"""Parameters whose 'off' value is not zero / False."""


def unsupported(params: ControllerParams) -> str | None:
    """The path of the first switched-on parameter the compiled step does not implement
    (e.g. ``"safety.enabled"``), or None."""
    for name, _ in _UNSUPPORTED:
        value = params.get(name)
        if value != _OFF.get(name, 0):
            return name
    return None


def check_supported(params: ControllerParams) -> None:
    """Raise a one-line ValueError naming the first parameter the compiled step lacks."""
    name = unsupported(params)
    if name is not None:
        what = dict(_UNSUPPORTED)[name]
        value = params.get(name)
        raise ValueError(
            f"ControllerParams.{name}={value!r}: {what} is not implemented by the compiled "
            f"swarm controller; switch it off or use the fleet step (FleetController)"
        )


BACKENDS = ("auto", "fleet", "swarm")
"""``fleet``: the one controller step (:class:`formation_control.control.FleetController`,
every rule, compiled); ``swarm``: the paper-only swarm kernel
(:class:`formation_control.swarm.SwarmController`); ``auto``: ``swarm`` where it applies."""


def choose_backend(params: ControllerParams, n: int, backend: str = "auto") -> str:
    """``"fleet"`` or ``"swarm"`` for a fleet of n robots (see :data:`BACKENDS`):
    ``auto`` takes the swarm kernel from :data:`COMPILED_MIN_ROBOTS` robots when the
    parameters allow; ``swarm`` raises the one-line error of :func:`check_supported`
    when they do not."""
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected auto, fleet or swarm, got {backend!r}")
    if backend == "auto":
        ok = unsupported(params) is None and n >= COMPILED_MIN_ROBOTS
        return "swarm" if ok else "fleet"
    if backend == "swarm":
        check_supported(params)
    return backend
