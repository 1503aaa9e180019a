"""The package's layering (docs/design.md, 3): no import circle between modules, and ``common/`` imports nothing of
the package above it. Read from the source (module-level imports), so a new import that breaks either fails here."""

from __future__ import annotations

import ast
import pathlib

import sb3_decairl

PACKAGE_DIR = pathlib.Path(sb3_decairl.__file__).resolve().parent


def _module_name(path: pathlib.Path) -> str:
    parts = ("sb3_decairl",) + path.relative_to(PACKAGE_DIR).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, pathlib.Path]:
    return {_module_name(p): p for p in PACKAGE_DIR.rglob("*.py")}


def _top_level_statements(tree: ast.Module) -> list[ast.stmt]:
    """Statements run at import: the module body and the bodies of its try / if blocks (not ``if TYPE_CHECKING``)."""
    out: list[ast.stmt] = []
    todo = list(tree.body)
    while todo:
        node = todo.pop()
        out.append(node)
        if isinstance(node, ast.Try):
            todo += node.body + node.orelse + node.finalbody + [s for h in node.handlers for s in h.body]
        elif isinstance(node, ast.If) and "TYPE_CHECKING" not in ast.unparse(node.test):
            todo += node.body + node.orelse
    return out


def _imports(name: str, path: pathlib.Path, modules: dict[str, pathlib.Path]) -> set[str]:
    """The package's modules that ``name`` imports at module level (a ``from pkg import sub`` counts ``pkg.sub``)."""
    found: set[str] = set()
    is_package = path.name == "__init__.py"
    for node in _top_level_statements(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name in modules}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = name.split(".") if is_package else name.split(".")[:-1]
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            if base in modules:
                found.add(base)
            found |= {f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in modules}
    found.discard(name)
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _is_parent_package(module: str, other: str) -> bool:
    return module.startswith(other + ".")


def test_no_import_circle() -> None:
    # A module importing its own package's __init__ (which imports it back) is Python's normal package layout,
    # not a circle between two modules; such edges are left out.
    graph = {m: {d for d in deps if not _is_parent_package(m, d)} for m, deps in _graph().items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for dep in sorted(graph[node]):
            if state.get(dep) == 1:
                circle = stack[stack.index(dep):] + [dep]
                raise AssertionError("import circle: " + " -> ".join(circle))
            if dep not in state:
                visit(dep)
        stack.pop()
        state[node] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module)


def test_common_imports_nothing_above_it() -> None:
    above = {
        module: sorted(d for d in deps if not d.startswith("sb3_decairl.common"))
        for module, deps in _graph().items()
        if module.startswith("sb3_decairl.common")
    }
    assert {m: d for m, d in above.items() if d} == {}


def test_the_reader_sees_imports() -> None:
    # Guards the two tests above against a reader that finds nothing: known edges must be seen.
    graph = _graph()
    assert "sb3_decairl.common.agents" in graph["sb3_decairl.common.joint_env"]
    assert "sb3_decairl.interop.imitation" in graph["sb3_decairl.demos.sources"]
    assert "sb3_decairl.demos.joint_demos" in graph["sb3_decairl.demos"]
