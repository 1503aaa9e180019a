"""Run the tutorials (``notebooks/*.ipynb``) from top to bottom at their own budgets and store their outputs in them.

The docs show the notebooks with the outputs they hold (``nb_execution_mode = "off"`` in ``docs/conf.py``). Each run
happens in a fresh temporary folder (the files a notebook writes stay there) with one torch thread; stored are the
code cells' text and picture outputs, without the progress bars and the warnings (on stderr or shown), with the run folder's path
written as ``.``, and with a digest of each code cell's source in its metadata (``sb3_decairl.source_sha256``), so that
``tests/test_notebooks.py`` can tell outputs that no longer belong to their cell. A notebook whose run fails is left as
it was. Run::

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


def _kept(output: dict, folder: str) -> dict | None:
    """``output`` as stored: stderr streams dropped, the run folder's path written as ``.``."""
    if output.get("output_type") == "stream" and output.get("name") == "stderr":
        return None
    if output.get("output_type") == "display_data" and not any(k.startswith("image/") for k in output.get("data", {})):
        plain = "".join(output.get("data", {}).get("text/plain", ""))
        if not plain.strip() or "Warning" in plain:  # a progress bar's live display, or a warning it shows
            return None
    if output.get("output_type") == "error":
        raise RuntimeError(f"the notebook raised {output.get('ename')}: {output.get('evalue')}")
    if "text" in output:
        output["text"] = output["text"].replace(folder, ".")
    for key, value in output.get("data", {}).items():
        if key.startswith("text/") and isinstance(value, str):
            output["data"][key] = value.replace(folder, ".")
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
    for path in args.notebooks:
        store(path.resolve())
    return 0


if __name__ == "__main__":
    sys.exit(main())
