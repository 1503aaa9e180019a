"""The tutorials run from top to bottom: every one at a small budget in the default run, the onion tutorial at its
own (the headline run) under ``-m slow``, where it must end at the README's figures."""

import hashlib
import os
import pathlib
import re

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = pathlib.Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def _run(path: pathlib.Path, folder: pathlib.Path) -> list[dict]:
    """Execute the notebook in ``folder``; its code cells' outputs (none of them an error)."""
    notebook = nbformat.read(path, as_version=4)
    for module in notebook.metadata.get("sb3_decairl", {}).get("requires", []):
        pytest.importorskip(module)  # e.g. the imitation notebook runs in the imitation lane only
    NotebookClient(notebook, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(folder)}}).execute()
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    return outputs


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    monkeypatch.setenv("TUTORIAL_BUDGET", os.environ.get("TUTORIAL_BUDGET", "40000"))
    monkeypatch.setenv("FEEDING_TUTORIAL_BUDGET", os.environ.get("FEEDING_TUTORIAL_BUDGET", "2048"))
    monkeypatch.setenv("OWN_TASK_BUDGET", os.environ.get("OWN_TASK_BUDGET", "8192"))
    outputs = _run(path, tmp_path)
    if "onion" in path.stem:
        assert (tmp_path / "onion_episode.png").stat().st_size > 0
    assert (tmp_path / "robot_policy.onnx").exists() or "onion" not in path.stem
    if "own_task" in path.stem:
        assert (tmp_path / "robot_policy.onnx").stat().st_size > 0
    if "feeding" in path.stem:
        assert (tmp_path / "feeding_demos.npz").exists() and (tmp_path / "feeding_episode.png").stat().st_size > 0
        assert any(o.get("output_type") == "display_data" for o in outputs), "the episode frames are shown"


@pytest.mark.slow
def test_onion_tutorial_at_its_own_budget_ends_at_the_headline(tmp_path, monkeypatch):
    monkeypatch.delenv("TUTORIAL_BUDGET", raising=False)
    outputs = _run(NOTEBOOKS[0].with_name("onion_sorting_tutorial.ipynb"), tmp_path)
    text = "".join(o.get("text", "") for o in outputs)
    assert "trained for 30" in text, text[-1500:]  # 300k steps (rounded up to whole rounds)
    assert "learned: LBA on the reachable states robot 1.000 human 1.000" in text, text[-1500:]
    assert "adverse reachable states 0\n" in text.split("untrained:")[0], text[-1500:]


@pytest.mark.slow
def test_own_task_tutorial_at_its_own_budget_reaches_the_expert(tmp_path, monkeypatch):
    monkeypatch.delenv("OWN_TASK_BUDGET", raising=False)  # its whole budget: the figures of docs/guides/own_task.md
    outputs = _run(NOTEBOOKS[0].with_name("own_task_tutorial.ipynb"), tmp_path)
    text = "".join(o.get("text", "") for o in outputs)
    assert "{'robot': 1.0, 'human': 1.0}" in text and "team reward 40.0" in text, text[-1000:]


#: what a path of the machine a notebook ran on looks like in its outputs
MACHINE_PATH = re.compile(r"/home/|/Users/|/root/|/var/folders/|/private/|/tmp/|[A-Za-z]:\\|site-packages|dist-packages")


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_the_notebook_holds_the_outputs_of_its_current_cells(path):
    """The docs show the notebooks with their stored outputs (``docs/store_notebook_outputs.py`` runs them at their
    own budgets and stores them): each code cell keeps the digest of the source its outputs came from, and the
    notebook the digest of all of them in order."""
    notebook = nbformat.read(path, as_version=4)
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert any(cell.outputs for cell in code), f"{path.name} holds no outputs: run docs/store_notebook_outputs.py"
    for number, cell in enumerate(code, 1):
        digest = cell.metadata.get("sb3_decairl", {}).get("source_sha256")
        assert digest == _digest(cell.source), (
            f"{path.name}, code cell {number}: changed since its outputs were stored (docs/store_notebook_outputs.py)")
    assert notebook.metadata.get("sb3_decairl", {}).get("sources_sha256") == hashlib.sha256(
        " ".join(_digest(cell.source) for cell in code).encode("ascii")).hexdigest(), (
        f"{path.name}: its code cells were added, removed or reordered since the outputs were stored")
    for cell in code:
        for output in cell.outputs:
            assert output.get("output_type") != "error"
            data = output.get("data", {})
            text = output.get("text", "") + "".join(v for k, v in data.items() if k.startswith("text/") or k == "image/svg+xml")
            assert str(ROOT) not in text and not MACHINE_PATH.search(text), f"{path.name}: a path of the machine it ran on"
