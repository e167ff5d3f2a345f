"""The architecture, checked: gc_lib's sub-packages are layers, and no import runs upward; gc_lib
imports neither Prefect nor MLflow; schemas imports nothing of this project but itself."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LAYERS = ["system", "genome", "benchmarks", "rl", "ga", "baselines", "methods", "results"]
"""gc_lib's groups, lowest first (the order of `gc_lib/__init__.py`'s docstring)."""


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
        elif isinstance(node, ast.Import):
            names.extend(alias.name for alias in node.names)
    return names


def test_every_gc_lib_module_is_in_a_layer() -> None:
    groups = {p.relative_to(ROOT / "gc_lib").parts[0] for p in (ROOT / "gc_lib").rglob("*.py")}
    assert groups - {"__init__.py"} == set(LAYERS)


def test_no_import_runs_up_between_gc_lib_layers() -> None:
    upward = []
    for path in (ROOT / "gc_lib").rglob("*.py"):
        parts = path.relative_to(ROOT / "gc_lib").parts
        if len(parts) == 1:
            continue
        here = LAYERS.index(parts[0])
        for name in _imports(path):
            target = name.split(".")
            inside = target[0] == "gc_lib" and len(target) > 1 and target[1] in LAYERS
            if inside and LAYERS.index(target[1]) > here:
                upward.append(f"{path.relative_to(ROOT)} imports {name}")
    assert upward == []


def test_gc_lib_stays_free_of_orchestration_and_tracking() -> None:
    found = [
        f"{path.relative_to(ROOT)} imports {name}"
        for path in (ROOT / "gc_lib").rglob("*.py")
        for name in _imports(path)
        if name.split(".")[0] in {"prefect", "prefect_dask", "mlflow", "tasks", "flows"}
    ]
    assert found == []


def test_schemas_import_only_pydantic_and_themselves() -> None:
    ours = {"gc_lib", "tasks", "flows", "tests"}
    found = [
        f"{path.relative_to(ROOT)} imports {name}"
        for path in (ROOT / "schemas").rglob("*.py")
        for name in _imports(path)
        if name.split(".")[0] in ours
    ]
    assert found == []
