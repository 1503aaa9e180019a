"""The README's Python example runs as written (with a smaller training budget; the benchmark measures the real one),
and so do the examples that moved from the README into the guides (docs/guides/baselines.md, docs/guides/own_task.md)."""

from __future__ import annotations

import pathlib
import re

import pytest

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"
#: the guides that hold the README's earlier "Baselines" and "Your own task" examples
BASELINES_GUIDE = README.parent / "docs" / "guides" / "baselines.md"
OWN_TASK_GUIDE = README.parent / "docs" / "guides" / "own_task.md"


def _python_example() -> str:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 1, "the README has a Python example"
    return blocks[0]


def test_readme_python_example_runs(tmp_path, monkeypatch, capsys):
    code = _python_example()
    assert "trainer.learn(300_000" in code, "the budget the README's claim is about"
    monkeypatch.chdir(tmp_path)
    exec(compile(code.replace("trainer.learn(300_000", "trainer.learn(8_192"), "README.md", "exec"), {})
    printed = capsys.readouterr().out
    assert "lba_reachable_robot" in printed and "adverse_reachable" in printed
    assert (tmp_path / "onion_demos.npz").exists() and (tmp_path / "robot.onnx").stat().st_size > 0


#: the imports of the README's Python examples before the package's folders were split (commit a447d7f): user code
#: copied from it must still run for a release, warning where a path moved. (Its own-task example's
#: ``from sb3_decairl.common.metrics import evaluate_team, lba`` is left out: that module was removed without a shim
#: when evaluation/metrics.py was split, commit 9e7dca8; ``sb3_decairl.evaluation`` gives both.)
PREVIOUS_README_IMPORTS = """
import torch
torch.set_num_threads(1)

import sb3_decairl
from sb3_decairl import DecAIRL, DecPPO
from sb3_decairl.common.demos import JointDemos
from sb3_decairl.envs.onion_sorting import OnionSortingExpert, OnionSortingVecEnv
from sb3_decairl.tasks import onion_static_metrics

from sb3_decairl.common.joint_env import make_joint_vec_env

from sb3_decairl.baselines import MAAIRL, CoGAIL, BC, SuperSuitPPO
from sb3_decairl.algorithms import load_trainer
"""


def test_the_previous_readme_imports_still_work_with_a_warning_naming_the_new_path(monkeypatch):
    import sys
    import warnings

    import sb3_decairl
    from sb3_decairl.algorithms import load_trainer
    from sb3_decairl.demos import JointDemos
    from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv

    for moved in ("sb3_decairl.common.demos", "sb3_decairl.envs.onion_sorting"):
        monkeypatch.delitem(sys.modules, moved, raising=False)  # their warning is raised at the first import
    namespace: dict = {"__name__": "__main__"}
    with warnings.catch_warnings(record=True) as caught:
        # Python's default filters: DeprecationWarnings are shown only where the script's own code raises them
        warnings.resetwarnings()
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.filterwarnings("default", category=DeprecationWarning, module="__main__")
        exec(compile(PREVIOUS_README_IMPORTS, "previous README.md", "exec"), namespace)
    messages = [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning)]
    assert len(messages) == 2, messages
    assert messages[0].startswith("sb3_decairl.common.demos moved to sb3_decairl.demos")
    assert messages[1].startswith("sb3_decairl.envs.onion_sorting moved to sb3_decairl.envs.onion.env")
    assert "OnionSortingVecEnv: sb3_decairl.envs.onion.vec_env" in messages[1]
    assert all(w.filename == "previous README.md" for w in caught)  # the user's import lines
    assert namespace["JointDemos"] is JointDemos and namespace["OnionSortingVecEnv"] is OnionSortingVecEnv
    assert namespace["OnionSortingExpert"] is OnionSortingExpert and namespace["load_trainer"] is load_trainer
    assert namespace["sb3_decairl"] is sb3_decairl


def test_readme_baselines_example_runs(tmp_path, monkeypatch):
    """The baselines guide's example, on a small budget and small demonstrations."""
    from sb3_decairl.tasks import record_onion_demos

    blocks = re.findall(r"```python\n(.*?)```", BASELINES_GUIDE.read_text(), flags=re.S)
    code = next(b for b in blocks if "sb3_decairl.baselines" in b)
    assert ".learn(300_000)" in code
    monkeypatch.chdir(tmp_path)
    record_onion_demos(n_pairs=500, seed=0).save(tmp_path / "onion_demos.npz")
    exec(compile(code.replace(".learn(300_000)", ".learn(1_024)"), str(BASELINES_GUIDE), "exec"), {})
    from sb3_decairl.algorithms import load_trainer
    from sb3_decairl.baselines import MAAIRL

    assert type(load_trainer(tmp_path / "ma_airl.zip")) is MAAIRL


def test_readme_own_task_example_runs(tmp_path, monkeypatch, capsys):
    """The "Your own task" guide's example (its 150k-step budget is the claim; a short one here)."""
    blocks = re.findall(r"```python\n(.*?)```", OWN_TASK_GUIDE.read_text(), flags=re.S)
    code = next(b for b in blocks if "class LampTeam" in b)
    assert "trainer.learn(150_000)" in code
    monkeypatch.chdir(tmp_path)
    exec(compile(code.replace("trainer.learn(150_000)", "trainer.learn(4_096)"), str(OWN_TASK_GUIDE), "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("{'robot': ") and printed[1].startswith("reward ") and printed[2] in {"0", "1", "2", "3"}
    assert (tmp_path / "robot.onnx").stat().st_size > 0


@pytest.mark.slow
def test_readme_python_example_as_written_prints_what_the_readme_says(tmp_path, monkeypatch, capsys):
    """The example at its own budget (300k steps): it prints exactly the dict the README shows below it."""
    text = README.read_text()
    claimed = re.search(r"prints `(\{'lba_reachable_robot'.*?\})`", text)
    assert claimed, "the README states what the example prints"
    monkeypatch.chdir(tmp_path)
    exec(compile(_python_example(), "README.md", "exec"), {})
    assert claimed.group(1) in capsys.readouterr().out


def test_the_readme_is_a_landing_page_whose_sections_the_docs_include():
    """At most about 200 lines; docs/getting_started.md includes its install, quickstart, Python and command-line
    parts by their markers (the docs build fails on a missing one), and every docs page it links to exists."""
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    for part in ("install", "quickstart", "python", "cli"):
        assert f"<!-- getting-started: {part} -->" in text and f"<!-- getting-started: {part} end -->" in text, part
    for target in re.findall(r"\]\(((?:docs|notebooks)/[^)#]*)", text):
        assert (README.parent / target).exists(), target
