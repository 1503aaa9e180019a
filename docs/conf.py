"""Sphinx configuration of the sb3-decairl documentation.

Build (warnings are errors, as in CI)::

    pip install -e ".[docs]"
    python -m sphinx -W --keep-going -b html docs docs/_build/html

At start-up it copies the tutorials of ``notebooks/`` into ``docs/tutorials/`` (rendered with the outputs stored in
them, never executed), writes one API page per public module into ``docs/api/`` (every name of the module's
``__all__``), and fails when a public name has no docstring (``docs/check_public_docstrings.py``).
"""

from __future__ import annotations

import pathlib
import shutil
import sys
import warnings

DOCS = pathlib.Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS))

import check_public_docstrings as public  # noqa: E402  (docs/check_public_docstrings.py)

from sb3_decairl.version import __version__  # noqa: E402

project = "sb3-decairl"
author = "sb3-decairl contributors"
copyright = "sb3-decairl contributors, MIT licensed"
release = version = __version__

extensions = ["sphinx.ext.autodoc", "myst_nb"]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "check_public_docstrings.py", "README.md"]
html_theme = "furo"
html_title = f"sb3-decairl {release}"
myst_enable_extensions = ["colon_fence"]
myst_heading_anchors = 3
nb_execution_mode = "off"  # the notebooks are shown with the outputs they hold; tests/test_notebooks.py runs them
suppress_warnings = ["myst.header"]

autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
autoclass_content = "both"

# --- the tutorials: copies of notebooks/*.ipynb (docs/tutorials/*.ipynb are ignored by git) ---
TUTORIALS = DOCS / "tutorials"
for notebook in sorted((ROOT / "notebooks").glob("*.ipynb")):
    target = TUTORIALS / notebook.name
    if not target.exists() or target.read_bytes() != notebook.read_bytes():
        shutil.copyfile(notebook, target)

# --- the API reference: one page per public module, every name of its __all__ (docs/api/ is ignored by git) ---
API = DOCS / "api"


def _api_pages() -> dict[str, str]:
    """``{file name: reST}`` of the API pages. An object exported by several public modules is described once, at
    the first module of ``PUBLIC_MODULES`` that exports it; the others link to it."""
    import importlib
    import inspect

    pages, described = {}, {}
    order = list(public.PUBLIC_MODULES[1:]) + [public.PUBLIC_MODULES[0]]  # the top package's names are aliases
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for module_name in order:
            module = importlib.import_module(module_name)
            title = f"``{module_name}``"
            lines = [title, "=" * len(title), "", f".. automodule:: {module_name}", "   :no-members:", ""]
            for name in public.public_names(module_name):
                obj = getattr(module, name)
                key = id(obj) if (inspect.isclass(obj) or inspect.isroutine(obj)) else None
                if key is not None and key in described:
                    role = "class" if inspect.isclass(obj) else "func"
                    lines += [f".. py:data:: {name}", f"   :no-index:", "",
                              f"   The same object as :py:{role}:`{described[key]}`.", ""]
                    continue
                if name == "__version__":
                    lines += [".. py:data:: __version__", "", f"   The package's version (``{obj}``).", ""]
                elif inspect.isclass(obj):
                    lines += [f".. autoclass:: {module_name}.{name}", ""]
                elif inspect.isroutine(obj) or callable(obj) and hasattr(obj, "__wrapped__"):
                    lines += [f".. autofunction:: {module_name}.{name}", ""]
                else:
                    lines += [f".. autodata:: {module_name}.{name}", "   :no-value:", ""]
                if key is not None:
                    described[key] = f"{module_name}.{name}"
            pages[module_name] = "\n".join(lines)
    index = ["API reference", "=============", "",
             "Every public name of the package: the names in each public module's ``__all__``. A name exported by "
             "several modules is described at one of them and linked from the others.", "",
             ".. toctree::", "   :maxdepth: 1", ""]
    index += [f"   {name}" for name in public.PUBLIC_MODULES]
    pages["index"] = "\n".join(index)
    return pages


API.mkdir(exist_ok=True)
for _name, _text in _api_pages().items():
    _path = API / f"{_name}.rst"
    if not _path.exists() or _path.read_text() != _text + "\n":
        _path.write_text(_text + "\n")


def _fail_on_missing_docstrings(app) -> None:
    from sphinx.errors import ExtensionError

    missing = public.missing_docstrings()
    if missing:
        raise ExtensionError("public names without a docstring (docs/check_public_docstrings.py): " + ", ".join(missing))


def _data_docstring(app, what, name, obj, options, lines) -> None:
    """A public constant's ``#:`` comment, read where it is defined (a package re-exporting it has none itself)."""
    if what not in ("data", "attribute"):
        return
    module_name, _, attr = name.rpartition(".")
    if module_name in public.PUBLIC_MODULES:
        doc = public.data_doc(module_name, attr)
        if doc:  # in place of what autodoc found there (for a re-exported dict: dict's own docstring)
            lines[:] = doc + [""]


def setup(app):
    app.connect("builder-inited", _fail_on_missing_docstrings)
    app.connect("autodoc-process-docstring", _data_docstring)
    return {"parallel_read_safe": True}
