"""The package's layering (docs/design.md, 3): no import circle between modules, and ``common/`` imports nothing of
the package above it, neither at module level nor by a module name handed to ``importlib`` (what it needs from above,
the file schemas and the class table, is handed in by ``sb3_decairl.registry``). Read from the source, so a new
import that breaks either fails here."""

from __future__ import annotations

import ast
import pathlib
import textwrap

import sb3_decairl
from sb3_decairl.common.deprecation import MOVED_MODULES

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


def _is_above_common(module: str) -> bool:
    return (module == "sb3_decairl" or module.startswith("sb3_decairl.")) and not (
        module == "sb3_decairl.common" or module.startswith("sb3_decairl.common."))


_DYNAMIC_IMPORTS = {"import_module", "__import__", "find_spec", "spec_from_file_location"}


def _called_name(func: ast.expr) -> str:
    return func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else ""


def _imports_above_common(source: str, modules: dict[str, pathlib.Path]) -> list[str]:
    """What a module of ``common/`` imports from above it by name anywhere in its source (inside functions too):
    module names handed to ``importlib.import_module``/``__import__`` as literals and, in a module that imports by name
    at all, every string literal that names a module of the package above ``common/`` (a name kept in a tuple and
    handed over in a loop). (Two lazy ``import`` statements are the layering's known exceptions: the deprecated
    ``common.imitation_interop`` shim and ``joint_env``'s subprocess factory, which imports ``sb3_decairl`` to
    register the envs.)"""
    found: list[str] = []
    dynamic = False
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and _called_name(node.func) in _DYNAMIC_IMPORTS:
            dynamic = True
            first = node.args[0] if node.args else None
            if isinstance(first, ast.Constant) and isinstance(first.value, str) and _is_above_common(first.value):
                found.append(f"{_called_name(node.func)}({first.value!r})")
    if dynamic:
        found += [f"{node.value!r} handed to importlib" for node in ast.walk(tree)
                  if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in modules
                  and _is_above_common(node.value)]
    return found


#: the deprecation shims: an earlier module path (common/deprecation.py's MOVED_MODULES) reaches the module that
#: replaced it wherever that now lives, by design, and only when a user imports the earlier path
MOVED_PATH_SHIMS = {"sb3_decairl.common.deprecation", "sb3_decairl.common.demos"}


def test_common_imports_nothing_above_it_by_name() -> None:
    modules = _modules()
    found = {name: _imports_above_common(path.read_text(encoding="utf-8"), modules)
             for name, path in modules.items() if name.startswith("sb3_decairl.common") and name not in MOVED_PATH_SHIMS}
    assert {m: f for m, f in found.items() if f} == {}


def test_the_reader_sees_imports_by_name() -> None:
    # Guards the test above: each way common/ could reach above it is seen (the model_io of before the registry
    # imported the policies and baselines by name in a loop).
    modules = _modules()
    by_name_in_a_loop = textwrap.dedent("""
        import importlib

        def classes():
            for module in ("sb3_decairl.dec_ppo.policies", "sb3_decairl.baselines"):
                importlib.import_module(module)
    """)
    assert _imports_above_common(by_name_in_a_loop, modules) == [
        "'sb3_decairl.dec_ppo.policies' handed to importlib", "'sb3_decairl.baselines' handed to importlib"]
    assert _imports_above_common("import importlib\nimportlib.import_module('sb3_decairl.registry')\n", modules)[0] == \
        "import_module('sb3_decairl.registry')"
    assert _imports_above_common("def f():\n    return __import__('sb3_decairl.baselines')\n", modules)[0] == \
        "__import__('sb3_decairl.baselines')"
    # names of classes (stable names, earlier import paths) and of common/'s own modules are not imports above it
    fine = "import importlib\nALIASES = {'sb3_decairl.dec_ppo.policies.DecActorCriticPolicy': 'sb3_decairl.X'}\n" \
           "importlib.import_module('sb3_decairl.common.agents')\n"
    assert _imports_above_common(fine, modules) == []


def test_the_reader_sees_imports() -> None:
    # Guards the two tests above against a reader that finds nothing: known edges must be seen.
    graph = _graph()
    assert "sb3_decairl.common.agents" in graph["sb3_decairl.common.joint_env"]
    assert "sb3_decairl.interop.imitation" in graph["sb3_decairl.demos.sources"]
    assert "sb3_decairl.demos.joint_demos" in graph["sb3_decairl.demos"]


# ---------------------------------------------------------------------- packages
#: the algorithm packages and what sits above them: neither ``common/`` nor ``persistence/`` may import any of them
ALGORITHM_PACKAGES = ("dec_ppo", "dec_airl", "baselines", "trainers", "algorithms", "registry", "cli", "zoo")
#: the floors that import no algorithm
LOWER_FLOORS = ("common", "persistence")


def _package_of(module: str) -> str:
    """The package right under ``sb3_decairl`` a module belongs to (``"persistence"``, ``"zoo"`` for ``zoo.py``)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _all_imports(source: str, name: str, is_package: bool) -> set[str]:
    """Every module of the package ``source`` names in an import, anywhere (inside functions too): ``import``,
    ``from ... import`` (relative ones resolved) and string literals handed to ``importlib.import_module`` /
    ``__import__`` / ``find_spec``."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = name.split(".") if is_package else name.split(".")[:-1]
                base = ".".join(anchor[: len(anchor) - node.level + 1] + ([base] if base else []))
            found |= {base} | {f"{base}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Call) and _called_name(node.func) in _DYNAMIC_IMPORTS and node.args:
            first = node.args[0]
            if isinstance(first, ast.Constant) and isinstance(first.value, str):
                found.add(first.value)
    return {m for m in found if m.startswith("sb3_decairl.")}


def _package_edges() -> dict[str, dict[str, set[str]]]:
    """package -> package it imports -> the modules whose imports make that edge (deprecation shims left out)."""
    edges: dict[str, dict[str, set[str]]] = {}
    for name, path in _modules().items():
        if name in MOVED_PATH_SHIMS or name in MOVED_MODULES:
            continue
        here = _package_of(name)
        for imported in _all_imports(path.read_text(encoding="utf-8"), name, path.name == "__init__.py"):
            there = _package_of(imported)
            if there and there != here:
                edges.setdefault(here, {}).setdefault(there, set()).add(name)
    return edges


def test_no_upward_import_from_common_or_persistence():
    edges = _package_edges()
    upward = {(low, high): sorted(edges[low][high]) for low in LOWER_FLOORS for high in edges.get(low, {})
              if high in ALGORITHM_PACKAGES or (low == "common" and high == "persistence")}
    assert upward == {}


def _package_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for dep in sorted(edges.get(node, ())):
            if state.get(dep) == 1:
                return stack[stack.index(dep):] + [dep]
            if dep not in state and (found := visit(dep)) is not None:
                return found
        stack.pop()
        state[node] = 2
        return None

    return next((c for p in sorted(edges) if p not in state and (c := visit(p)) is not None), None)


#: imports between packages that close a cycle today, each known and left to untangle (a new one fails):
#: ``demos.sources`` <-> ``interop.imitation`` (the imitation converters), ``evaluation.predictions`` -> ``dec_ppo``
#: (lazily, against ``dec_ppo.dec_ppo`` -> ``evaluation.masks``) and the deprecated ``common.imitation_interop`` shim
KNOWN_PACKAGE_CYCLES = {("interop", "demos"), ("evaluation", "dec_ppo"), ("common", "interop")}


def test_no_import_cycle_between_packages():
    edges = {p: set(d) - {q for (a, q) in KNOWN_PACKAGE_CYCLES if a == p} for p, d in _package_edges().items()}
    assert _package_cycle(edges) is None
    assert edges.get("persistence", set()) == {"common"} and "persistence" not in edges.get("common", set())
    for low, high in KNOWN_PACKAGE_CYCLES:  # still there: when one is untangled, drop it from the list
        assert high in _package_edges().get(low, {}), (low, high)


def test_the_package_reader_sees_upward_imports_and_cycles():
    lazy = "def f():\n    from sb3_decairl.dec_ppo.dec_ppo import DecPPO\n    import importlib\n" \
           "    importlib.import_module('sb3_decairl.baselines.bc')\n"
    assert _all_imports(lazy, "sb3_decairl.persistence.x", False) == {
        "sb3_decairl.dec_ppo.dec_ppo", "sb3_decairl.dec_ppo.dec_ppo.DecPPO", "sb3_decairl.baselines.bc"}
    assert _all_imports("from ..dec_ppo import policies\n", "sb3_decairl.persistence.x", False) >= {"sb3_decairl.dec_ppo"}
    assert _package_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _package_cycle({"a": {"b"}, "b": {"c"}}) is None
    assert "common" in _package_edges()["persistence"]
