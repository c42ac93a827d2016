"""Compile the controller's numba kernels once and write numba's cache, so that the test
workers load them instead of each compiling them again (``make test`` runs this beside
the linters; without it every pytest-xdist worker compiles the same kernels on its own).

    python tests/warm_numba.py
"""

from __future__ import annotations

import dataclasses
import time


def main() -> None:
    start = time.perf_counter()
    import formation_control as fc
    from formation_control.bench import controllers as registry
    from formation_control.scenario import trap_families as traps
    from formation_control.sim.simulator import simulate

    fc.run("entity", seed=0, duration=0.5)  # the batched step (sim.batch)
    setup, params = traps.trial_setup("door_3", 0)  # the per-tick step (FleetController)
    setup = dataclasses.replace(setup, duration=0.5)
    cparams, controller = registry.make("default", setup, params)
    simulate(setup, cparams, seed=0, controller=controller)
    print(f"numba kernels compiled and cached in {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
