"""Which parameters the compiled swarm controller implements (no numba import here, so
the choice can be made without loading the compiler)."""

from __future__ import annotations

from formation_control.params import ControllerParams

COMPILED_MIN_ROBOTS = 64
"""``make_controller(backend="auto")`` compiles the step for fleets of at least this many
robots (when the parameters allow it); below, the numpy controller is as fast."""

_UNSUPPORTED = (
    ("governor", "the safety filter"),
    ("relax_slots", "slot relaxation"),
    ("vortex_gain", "the tangential escape"),
    ("contact_gain", "the contact barrier"),
    ("navigate", "detours round obstacles"),
    ("pass_gain", "the keep-right rule"),
    ("estimate_gain", "the pose estimator"),
    ("reassign_slots", "slot reassignment"),
    ("reciprocal_horizon", "the ORCA rows between formations"),
    ("backoff_speed", "the knot back-off"),
)

_OFF = {"estimate_gain": 1.0}
"""Fields whose 'off' value is not zero / False."""


def unsupported(params: ControllerParams) -> str | None:
    """The first switched-on field the compiled step does not implement, or None."""
    for name, _ in _UNSUPPORTED:
        value = getattr(params, name)
        if value != _OFF.get(name, 0):
            return name
    return None


def check_supported(params: ControllerParams) -> None:
    """Raise a one-line ValueError naming the first field the compiled step lacks."""
    name = unsupported(params)
    if name is not None:
        what = dict(_UNSUPPORTED)[name]
        value = getattr(params, name)
        raise ValueError(
            f"ControllerParams.{name}={value!r}: {what} is not implemented by the compiled "
            f"swarm controller; switch it off or use the numpy FleetController"
        )


def choose_backend(params: ControllerParams, n: int, backend: str = "auto") -> str:
    """``"numpy"`` or ``"compiled"`` for a fleet of n robots: ``auto`` compiles from
    :data:`COMPILED_MIN_ROBOTS` robots when the parameters allow; ``compiled`` raises
    the one-line error of :func:`check_supported` when they do not."""
    if backend not in ("auto", "numpy", "compiled"):
        raise ValueError(f"backend: expected auto, numpy or compiled, got {backend!r}")
    if backend == "auto":
        ok = unsupported(params) is None and n >= COMPILED_MIN_ROBOTS
        return "compiled" if ok else "numpy"
    if backend == "compiled":
        check_supported(params)
    return backend
