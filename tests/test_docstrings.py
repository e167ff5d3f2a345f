"""gc_lib's public functions document their arguments in one style (Google's, as
`gc_lib.ga.stress.stress_search` does): every public module-level function and every public
method of a public class (an explicit ``def``, not a ``@property``) that takes parameters
besides a method's own ``self``/``cls`` has one ``Args:`` section naming exactly those
parameters, in signature order (``*args``/``**kwargs`` as ``*args:``/``**kwargs:``), one entry
each, indented 4 under ``Args:``, continuation lines at least 8. A class whose ``__init__``
takes parameters documents them so in the class docstring (the ``__init__`` itself is exempt)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "gc_lib"
ENTRY = re.compile(r"(\*{0,2}[A-Za-z_]\w*)(?: \([^)]*\))?:(?: |$)")
"""An ``Args:`` entry's head: a name (an optional ``(type)``), a colon."""

Function = ast.FunctionDef | ast.AsyncFunctionDef


def _public(name: str) -> bool:
    return not name.startswith("_")


def _is_static(function: Function) -> bool:
    return any(
        isinstance(decorator, ast.Name) and decorator.id == "staticmethod"
        for decorator in function.decorator_list
    )


def _parameters(function: Function, method: bool) -> list[str]:
    """The function's parameters in signature order, less a method's ``self``/``cls`` (its
    first, unless a ``@staticmethod``)."""
    arguments = function.args
    names = [a.arg for a in [*arguments.posonlyargs, *arguments.args]]
    if method and not _is_static(function) and names and names[0] in ("self", "cls"):
        names = names[1:]
    if arguments.vararg is not None:
        names.append(f"*{arguments.vararg.arg}")
    names.extend(a.arg for a in arguments.kwonlyargs)
    if arguments.kwarg is not None:
        names.append(f"**{arguments.kwarg.arg}")
    return names


def _is_property(function: Function) -> bool:
    for decorator in function.decorator_list:
        if isinstance(decorator, ast.Name) and decorator.id in ("property", "cached_property"):
            return True
        if isinstance(decorator, ast.Attribute) and decorator.attr in (
            "setter",
            "deleter",
            "cached_property",
        ):
            return True
    return False


def args_section(docstring: str | None) -> list[str] | str:
    """The names an ``Args:`` section documents, in order, or what is wrong with it."""
    if docstring is None:
        return "no docstring"
    lines = docstring.expandtabs().splitlines()
    heads = [i for i, line in enumerate(lines) if line.strip() == "Args:"]
    if not heads:
        return "no Args: section"
    if len(heads) > 1:
        return "more than one Args: section"
    start = heads[0]
    indent = len(lines[start]) - len(lines[start].lstrip())
    names: list[str] = []
    for line in lines[start + 1 :]:
        if not line.strip():
            continue
        depth = len(line) - len(line.lstrip())
        if depth <= indent:
            break
        if depth == indent + 4:
            match = ENTRY.match(line.strip())
            if match is None:
                return f"not an entry: {line.strip()!r}"
            names.append(match.group(1))
        elif depth < indent + 8:
            return f"continuation indented {depth - indent}, not 8: {line.strip()!r}"
        elif not names:
            return "Args: section starts with a continuation line"
    return names


def _check(where: str, parameters: list[str], docstring: str | None) -> str | None:
    documented = args_section(docstring)
    if isinstance(documented, str):
        return f"{where}: {documented}"
    if documented != parameters:
        return f"{where}: documents {documented}, takes {parameters}"
    return None


def _targets(path: Path) -> list[tuple[str, list[str], str | None]]:
    """``(where, parameters, docstring)`` for each function of ``path`` that must document its
    arguments."""
    tree = ast.parse(path.read_text(), filename=str(path))
    module = path.relative_to(ROOT).with_suffix("").as_posix().replace("/", ".")
    found = []

    def visit_function(function: Function, qualname: str, method: bool) -> None:
        if _is_property(function):
            return
        parameters = _parameters(function, method)
        if parameters:
            found.append((f"{module}.{qualname}", parameters, ast.get_docstring(function)))

    def visit_class(cls: ast.ClassDef, qualname: str) -> None:
        for node in cls.body:
            name = f"{qualname}.{getattr(node, 'name', '')}"
            if isinstance(node, Function):
                if node.name == "__init__":
                    parameters = _parameters(node, method=True)
                    if parameters:
                        found.append((f"{module}.{name}", parameters, ast.get_docstring(cls)))
                elif _public(node.name):
                    visit_function(node, name, method=True)
            elif isinstance(node, ast.ClassDef) and _public(node.name):
                visit_class(node, name)

    for node in tree.body:
        if isinstance(node, Function) and _public(node.name):
            visit_function(node, node.name, method=False)
        elif isinstance(node, ast.ClassDef) and _public(node.name):
            visit_class(node, node.name)
    return found


def test_args_section_parses_the_google_style() -> None:
    docstring = "Summary.\n\nArgs:\n    a: one,\n        two.\n    *rest: more.\n\nReturns x."
    assert args_section(docstring) == ["a", "*rest"]
    assert args_section("Summary.") == "no Args: section"
    assert args_section("S.\n\nArgs:\n  a: one.").startswith("continuation indented 2")
    assert args_section("S.\n\nArgs:\n    a: one\n      two.").startswith("continuation")


def test_the_walk_finds_the_functions() -> None:
    targets = {where for path in sorted(PACKAGE.rglob("*.py")) for where, *_ in _targets(path)}
    assert "gc_lib.ga.stress.stress_search" in targets
    assert len(targets) > 200


def test_public_functions_document_their_arguments() -> None:
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for where, parameters, docstring in _targets(path):
            problem = _check(where, parameters, docstring)
            if problem is not None:
                offenders.append(problem)
    assert offenders == []
