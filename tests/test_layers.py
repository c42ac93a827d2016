"""The package's layers: a module never imports one of a higher layer.

Walks every module's imports (the ``ast`` of each file, so lazy imports inside functions
count too) and checks them against the order below. Modules of the same layer may
import each other."""

from __future__ import annotations

import ast
from pathlib import Path

import formation_control

LAYERS: list[set[str]] = [
    # 0: the data model (parameters, state), geometry and arcs, formations and leaders
    {"model", "geometry", "formation"},
    # 1: the paper's equations; 2: the default's rules and the detour roadmap
    {"laws"},
    {"rules"},
    # 3: the fleet step and controller
    {"control"},
    # 4: the simulator
    {"sim"},
    # 5: scenarios and the trap families
    {"scenario"},
    # 6: everything that uses a simulation: output files, recordings, pictures, benchmarks,
    # the Python API, sweeps
    {"outputs", "record", "viz", "bench", "api", "sweep"},
    # 7: the runtime (controller and robot processes over Zenoh or ROS 2)
    {"runtime"},
    # 8: the command line, and the package's face (its __init__ loads the API lazily)
    {"cli", "__main__", "__init__"},
]
TOP_LEVEL_MODULES = {"__init__", "__main__", "api"}
"""The only modules outside a folder: the package's face and the API it loads."""
MAX_LINES = 450
"""No module runs past about 400 lines."""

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
    for u in {u for u, _ in _modules()}:
        _layer(u)


def test_modules_live_in_folders():
    flat = {p.stem for p in ROOT.glob("*.py")}
    assert flat == TOP_LEVEL_MODULES


def test_no_module_runs_long():
    long = [
        f"{path.relative_to(ROOT)}: {n} lines"
        for _, path in _modules()
        if (n := len(path.read_text().splitlines())) > MAX_LINES
    ]
    assert not long, "\n".join(long)


def test_no_module_imports_a_higher_layer():
    bad = []
    for unit, path in _modules():
        mine = _layer(unit)
        for other in _imports(path) - {unit}:
            if other == "__version__":
                continue
            if _layer(other) > mine:
                bad.append(f"{path.relative_to(ROOT)} (layer {mine}) imports {other}")
    assert not bad, "\n".join(bad)


def test_the_walk_sees_imports():
    # a module known to import the laws from the rules layer: the walk is not vacuous
    assert "laws" in _imports(ROOT / "rules" / "knot.py") or "laws" in _imports(
        ROOT / "rules" / "contact.py"
    )
    assert "control" in _imports(ROOT / "sim" / "simulator.py")


def test_verbs_do_not_import_the_entry_point():
    # cli/main.py loads the verbs; a verb importing it back would be an import circle
    circle = [
        p.name
        for p in (ROOT / "cli").glob("*.py")
        if p.stem not in ("main", "__init__")
        and any(
            isinstance(n, ast.ImportFrom) and n.module == "formation_control.cli.main"
            for n in ast.walk(ast.parse(p.read_text()))
        )
    ]
    assert not circle
    assert (ROOT / "cli" / "errors.py").exists()
