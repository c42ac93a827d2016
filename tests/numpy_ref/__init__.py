"""Numpy references of the paper's equations and the default controller's rules (tests
only): the vectorised implementations the compiled ``formation_control.laws`` and
``formation_control.rules`` are checked against, and that
``tests/reference_controller.py`` composes into a whole reference step."""
