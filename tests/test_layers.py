"""The packages stack in layers: a module imports only its own layer and the ones below."""

from __future__ import annotations

import ast
from pathlib import Path

import clothlab

SRC = Path(clothlab.__file__).resolve().parent
#: Lowest first. A package may import itself and any package listed before it.
LAYERS = [
    {"checks", "numerics", "progress", "serialization"},
    {"cloth"},
    {"sim"},
    {"reference", "render"},
    {"metrics"},
    {"primitives"},
    {"scenes"},
    {"dmp"},
    {"perception"},
    {"aml"},
    {"robots"},
    {"tasks"},
    {"policies"},
    {"pipeline"},
    {"data"},
    {"learning"},
    {"bench"},
    {"demo", "demo_unfold", "demo_pick", "demo_pipeline", "sweep", "measure", "cli", "cli_record"},
]
RANK = {name: rank for rank, names in enumerate(LAYERS) for name in names}


def _imports(path: Path) -> set[str]:
    """The clothlab subpackages a module imports (at any depth in the file)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == "clothlab" and len(parts) > 1:
                found.add(parts[1])
    return found


def test_every_package_is_in_a_layer():
    packages = {p.stem if p.is_file() else p.name for p in SRC.iterdir()}
    packages = {p for p in packages if not p.startswith(("_", ".")) and p not in ("assets",)}
    assert packages <= set(RANK), sorted(packages - set(RANK))


def test_no_module_imports_a_layer_above_its_own():
    violations = []
    for path in sorted(SRC.rglob("*.py")):
        relative = path.relative_to(SRC)
        if relative == Path("__init__.py"):
            continue  # the package root registers the environments
        own = relative.parts[0].removesuffix(".py")
        for imported in _imports(path):
            if RANK.get(imported, -1) > RANK[own]:
                violations.append(f"{relative} imports clothlab.{imported}")
    assert not violations, "\n".join(violations)


def test_import_clothlab_stays_light():
    import subprocess
    import sys

    code = (
        "import sys, clothlab; heavy = ('torch', 'mujoco', 'numba', 'cv2', 'pyarrow');"
        "print([m for m in heavy if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
