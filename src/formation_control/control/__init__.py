"""The fleet step: the compiled composition of :mod:`formation_control.laws` and
:mod:`formation_control.rules`, for one fleet or for batched scenes."""
