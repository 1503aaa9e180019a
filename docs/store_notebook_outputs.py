"""Run the tutorials (``notebooks/*.ipynb``) from top to bottom at their own budgets and store their outputs in them.

The docs show the notebooks with the outputs they hold (``nb_execution_mode = "off"`` in ``docs/conf.py``). Each run
happens in a fresh temporary folder (the files a notebook writes stay there) with one torch thread; stored are the
code cells' text and picture outputs, without the progress bars and the warnings (on stderr or shown), with the run folder's path
written as ``.`` (and the repository's, Python's and the home folder's as placeholders), with a digest of each code
cell's source in its metadata (``sb3_decairl.source_sha256``) and one of all of them in order in the notebook's
(``sources_sha256``), so that ``tests/test_notebooks.py`` can tell outputs that no longer belong to their cells (a
change to the package itself it cannot tell: rerun this after one that changes what a notebook prints). The kernel
imports this checkout's package. A notebook whose run fails is left as it was, the others still run, and the exit
status is 1. Run::

    python docs/store_notebook_outputs.py [notebooks/onion_sorting_tutorial.ipynb ...]

(the imitation notebook needs ``pip install -e ".[imitation]"``, imitation's stack; without it, it is skipped).
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
#: the budget variables the tests set; a stored run uses each notebook's own budget, so they are removed
BUDGET_VARIABLES = ("TUTORIAL_BUDGET", "FEEDING_TUTORIAL_BUDGET", "FEEDING_TUTORIAL_DEMO_PAIRS",
                    "FEEDING_TUTORIAL_EPISODES", "OWN_TASK_BUDGET")


def source_digest(source: str) -> str:
    """The digest a stored cell keeps of its source (``sha256`` of the UTF-8 text)."""
    return hashlib.sha256(source.encode("utf-8")).hexdigest()


def sources_digest(sources: list[str]) -> str:
    """The digest the notebook keeps of all its code cells' sources in order (``sb3_decairl.sources_sha256`` in its
    metadata): ``sha256`` of their digests joined, so that a reordered, added or removed cell shows too."""
    return hashlib.sha256(" ".join(source_digest(s) for s in sources).encode("ascii")).hexdigest()


def _machine_paths(folder: str) -> list[tuple[str, str]]:
    """The paths of this machine an output may hold, longest first, with what they are written as."""
    home = os.path.expanduser("~")
    paths = [(folder, "."), (str(ROOT), "<repository>"), (sys.prefix, "<python>"), (home, "~")]
    return sorted({(p, r) for p, r in paths if p and p != "/"}, key=lambda pr: -len(pr[0]))


def _scrubbed(text: str, folder: str) -> str:
    """``text`` with this machine's paths written as placeholders (the run folder as ``.``)."""
    for path, placeholder in _machine_paths(folder):
        text = text.replace(path, placeholder)
    return text


def _kept(output: dict, folder: str) -> dict | None:
    """``output`` as stored: stderr streams dropped, this machine's paths replaced (:func:`_scrubbed`)."""
    if output.get("output_type") == "stream" and output.get("name") == "stderr":
        return None
    if output.get("output_type") == "display_data" and not any(k.startswith("image/") for k in output.get("data", {})):
        plain = "".join(output.get("data", {}).get("text/plain", ""))
        if not plain.strip() or "Warning" in plain:  # a progress bar's live display, or a warning it shows
            return None
    if output.get("output_type") == "error":  # a cell tagged raises-exception (an untagged one stops the run)
        raise RuntimeError(f"the notebook raised {output.get('ename')}: {output.get('evalue')}")
    if "text" in output:
        output["text"] = _scrubbed(output["text"], folder)
    for key, value in output.get("data", {}).items():
        if (key.startswith("text/") or key == "image/svg+xml") and isinstance(value, str):
            output["data"][key] = _scrubbed(value, folder)
    output.get("metadata", {}).pop("execution", None)
    return output


def store(path: Path) -> bool:
    """Run the notebook at ``path`` and write it back with its outputs; ``False`` when it needs a missing module."""
    notebook = nbformat.read(path, as_version=4)
    missing = [m for m in notebook.metadata.get("sb3_decairl", {}).get("requires", []) if importlib.util.find_spec(m) is None]
    if missing:
        print(f"{path.name}: skipped (needs {', '.join(missing)})")
        return False
    with tempfile.TemporaryDirectory() as folder:
        folder = os.path.realpath(folder)
        NotebookClient(notebook, timeout=1800, kernel_name="python3", resources={"metadata": {"path": folder}}).execute()
        for cell in notebook.cells:
            if cell.cell_type != "code":
                continue
            cell.outputs = [o for o in (_kept(o, folder) for o in cell.outputs) if o is not None]
            cell.metadata.pop("execution", None)
            cell.metadata.setdefault("sb3_decairl", {})["source_sha256"] = source_digest(cell.source)
    code = [cell.source for cell in notebook.cells if cell.cell_type == "code"]
    notebook.metadata.setdefault("sb3_decairl", {})["sources_sha256"] = sources_digest(code)
    nbformat.write(notebook, path)
    print(f"{path.name}: {sum(len(c.outputs) for c in notebook.cells if c.cell_type == 'code')} outputs stored")
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", type=Path, default=NOTEBOOKS)
    args = parser.parse_args(argv)
    for name in BUDGET_VARIABLES:
        os.environ.pop(name, None)
    os.environ["OMP_NUM_THREADS"] = "1"
    # the kernel imports this checkout's package, whatever another install says
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    failed = []
    for path in args.notebooks:
        try:
            store(path.resolve())
        except Exception as error:  # the notebook is left as it was; the others still run
            print(f"{path.name}: not stored ({type(error).__name__}: {str(error)[:300]})")
            failed.append(path.name)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
