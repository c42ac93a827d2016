"""The package's layers: a module never imports one of a higher layer.

Walks every module's imports (the ``ast`` of each file, so lazy imports inside functions
count too) and checks them against the order below. Modules of the same layer may
import each other."""

from __future__ import annotations

import ast
from pathlib import Path

import formation_control

LAYERS: list[set[str]] = [
    # 0: data and geometry
    {
        "atomic",
        "params",
        "state",
        "geometry_kernels",
        "geometry",
        "kinematics",
        "formation",
        "reference",
    },  # fmt: skip
    # 1: the paper's equations; 2: the default's rules and the detour roadmap
    {"laws"},
    {"rules", "navigate", "safety_kernels"},
    # 3: the fleet step and controller
    {"control"},
    # 4: the simulator
    {"sim"},
    # 5: scenarios, the fused kernel for large fleets of the paper preset
    {"scenario", "swarm"},
    # 6: everything that uses a simulation
    {
        "experiments",
        "traps",
        "pipeline",
        "report",
        "tidy",
        "record",
        "viz",
        "bench",
        "api",
        "sweep",
    },
    # 7: the runtime (controller and robot processes over Zenoh)
    {"runtime"},
    # 8: the command line, and the package's face (its __init__ loads the API lazily)
    {"cli", "__main__", "__init__"},
]
# the numpy references of the equations and rules, used only by the tests' reference
# controller; production code must not import them
REFERENCES = {"forces", "conflict", "dynamics", "assign", "relax", "reciprocal", "corners",
              "safety", "estimate", "neighbours"}  # fmt: skip

ROOT = Path(formation_control.__file__).parent


def _unit(module: str) -> str:
    """The top-level unit of a dotted module name inside the package."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _layer(unit: str) -> int:
    for k, layer in enumerate(LAYERS):
        if unit in layer:
            return k
    raise AssertionError(f"{unit}: not in any layer of tests/test_layers.py")


def _imports(path: Path) -> set[str]:
    """Units of formation_control imported by one file."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "formation_control":
                out.update(a.name for a in node.names)
            elif node.module.startswith("formation_control."):
                out.add(_unit(node.module))
        elif isinstance(node, ast.Import):
            out.update(_unit(a.name) for a in node.names if a.name.startswith("formation_control."))
    return out


def _modules() -> list[tuple[str, Path]]:
    rows = []
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT)
        unit = rel.parts[0].removesuffix(".py")
        rows.append((unit, path))
    return rows


def test_every_module_has_a_layer():
    units = {u for u, _ in _modules()} - REFERENCES
    for u in units:
        _layer(u)


def test_no_module_imports_a_higher_layer():
    bad = []
    for unit, path in _modules():
        if unit in REFERENCES:
            continue
        mine = _layer(unit)
        for other in _imports(path) - {unit}:
            if other == "__version__":
                continue
            if other in REFERENCES:
                bad.append(f"{path.relative_to(ROOT)} imports the numpy reference {other}")
            elif _layer(other) > mine:
                bad.append(f"{path.relative_to(ROOT)} (layer {mine}) imports {other}")
    assert not bad, "\n".join(bad)


def test_the_walk_sees_imports():
    # a module known to import the laws from the rules layer: the walk is not vacuous
    assert "laws" in _imports(ROOT / "rules" / "knot.py") or "laws" in _imports(
        ROOT / "rules" / "contact.py"
    )
    assert "control" in _imports(ROOT / "sim" / "simulator.py")
