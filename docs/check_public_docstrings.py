"""Every public name of the package's public modules (their ``__all__``) has a docstring.

Classes, functions and modules need a docstring of their own (not one inherited from a base class); data (constants,
tables) needs a ``#:`` comment or a string just after its assignment, in the module that defines it. The docs build
(``docs/conf.py``) runs this check and fails on a missing docstring; it also runs alone::

    python docs/check_public_docstrings.py
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import sys
import warnings
from types import ModuleType
from typing import Any

#: the modules whose ``__all__`` is the public API, in the order of the API reference
PUBLIC_MODULES = (
    "sb3_decairl",
    "sb3_decairl.dec_ppo",
    "sb3_decairl.dec_airl",
    "sb3_decairl.baselines",
    "sb3_decairl.demos",
    "sb3_decairl.evaluation",
    "sb3_decairl.envs",
    "sb3_decairl.envs.onion",
    "sb3_decairl.envs.feeding",
    "sb3_decairl.envs.domains",
    "sb3_decairl.tasks",
    "sb3_decairl.interop.imitation",
    "sb3_decairl.registry",
    "sb3_decairl.configs",
    "sb3_decairl.zoo_samplers",
    "sb3_decairl.zoo_presets",
)


def public_names(module_name: str) -> list[str]:
    """The names in ``__all__`` of ``module_name``."""
    module = importlib.import_module(module_name)
    names = getattr(module, "__all__", None)
    if names is None:
        raise ValueError(f"{module_name} has no __all__: the API reference documents the names listed there")
    return list(names)


def _own_doc(obj: Any) -> str | None:
    """The docstring ``obj`` defines itself: a class's own ``__doc__`` (not a base class's), a function's."""
    if inspect.isclass(obj):
        doc = obj.__dict__.get("__doc__")
    else:
        doc = getattr(obj, "__doc__", None)
    return doc if isinstance(doc, str) and doc.strip() else None


def _is_documentable(obj: Any) -> bool:
    return inspect.isclass(obj) or inspect.isroutine(obj) or inspect.ismodule(obj) or callable(obj) and hasattr(obj, "__wrapped__")


def _candidate_modules(module: ModuleType, name: str) -> list[str]:
    """Modules that may define the data ``name`` exported by ``module``: the module, the modules it imports ``name``
    from (``from X import name``, followed on), and the modules of its package."""
    import ast

    names, todo = [], [module.__name__]
    while todo:
        current = todo.pop(0)
        if current in names:
            continue
        names.append(current)
        try:
            source = inspect.getsource(importlib.import_module(current))
        except (OSError, TypeError, ImportError):
            continue
        package = current if hasattr(importlib.import_module(current), "__path__") else current.rpartition(".")[0]
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.ImportFrom) and any(alias.name == name for alias in node.names):
                base = package.rsplit(".", node.level - 1)[0] if node.level else ""
                todo.append(".".join(p for p in (base, node.module or "") if p))
    path = getattr(module, "__path__", None)
    if path is not None:
        names += [info.name for info in pkgutil.walk_packages(path, module.__name__ + ".")]
    return names


def data_doc(module_name: str, name: str) -> list[str] | None:
    """The ``#:`` comment (or following string) of the data ``name`` in ``module_name`` or in a module of its package."""
    from sphinx.pycode import ModuleAnalyzer

    module = importlib.import_module(module_name)
    for candidate in _candidate_modules(module, name):
        try:
            docs = ModuleAnalyzer.for_module(candidate).find_attr_docs()
        except Exception:  # a module without source (or one that fails to parse) documents nothing here
            continue
        if ("", name) in docs:
            return [line for line in docs[("", name)]]
    return None


def missing_docstrings(modules: tuple[str, ...] = PUBLIC_MODULES) -> list[str]:
    """``module.name`` of every public name without a docstring."""
    missing = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for module_name in modules:
            module = importlib.import_module(module_name)
            if not _own_doc(module):
                missing.append(f"{module_name} (the module)")
            for name in public_names(module_name):
                obj = getattr(module, name)
                if name == "__version__":
                    continue  # documented by the package's docstring and the API page
                if _is_documentable(obj):
                    if not _own_doc(obj):
                        missing.append(f"{module_name}.{name}")
                elif not data_doc(module_name, name):
                    missing.append(f"{module_name}.{name} (data: no #: comment where it is defined)")
    return missing


def main() -> int:
    missing = missing_docstrings()
    for entry in missing:
        print(f"no docstring: {entry}")
    print(f"{len(missing)} public names without a docstring")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
