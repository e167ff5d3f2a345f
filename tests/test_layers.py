"""The architecture, checked: the project's packages are layers (schemas, gc_lib, experiments,
tasks, flows, gcurriculum) and no import runs upward between them; the server stack imports
none of them and only the CLI imports it; gc_lib's sub-packages are layers too; gc_lib and
experiments import neither Prefect nor MLflow; schemas imports nothing of this project but
itself."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["schemas", "gc_lib", "experiments", "tasks", "flows", "gcurriculum"]
"""The project's packages, lowest first: each imports only those before it (and itself)."""
OURS = {*PACKAGES, "stack", "tests"}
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


def _package_imports(package: str) -> list[tuple[Path, str]]:
    return [(p, n) for p in (ROOT / package).rglob("*.py") for n in _imports(p)]


def test_no_import_runs_up_between_the_packages() -> None:
    upward = [
        f"{path.relative_to(ROOT)} imports {name}"
        for package in PACKAGES
        for path, name in _package_imports(package)
        if (top := name.split(".")[0]) in PACKAGES and PACKAGES.index(top) > PACKAGES.index(package)
    ]
    assert upward == []


def test_only_the_cli_imports_the_stack_and_the_stack_none_of_ours() -> None:
    into = [
        f"{path.relative_to(ROOT)} imports {name}"
        for package in PACKAGES
        if package != "gcurriculum"
        for path, name in _package_imports(package)
        if name.split(".")[0] == "stack"
    ]
    out_of = [
        f"{path.relative_to(ROOT)} imports {name}"
        for path, name in _package_imports("stack")
        if name.split(".")[0] in OURS - {"stack"}
    ]
    assert (into, out_of) == ([], [])


def test_gc_lib_and_experiments_stay_free_of_orchestration_and_tracking() -> None:
    found = [
        f"{path.relative_to(ROOT)} imports {name}"
        for package in ("gc_lib", "experiments")
        for path, name in _package_imports(package)
        if name.split(".")[0] in {"prefect", "prefect_dask", "mlflow"}
    ]
    assert found == []


def test_schemas_import_only_pydantic_and_themselves() -> None:
    found = [
        f"{path.relative_to(ROOT)} imports {name}"
        for path, name in _package_imports("schemas")
        if name.split(".")[0] in OURS - {"schemas"}
    ]
    assert found == []
