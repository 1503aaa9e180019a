"""The previous release's README (0.1.0, kept as it was in ``tests/previous_release/README_0.1.0.md``): every Python
example in it runs against the current code, on small budgets, so a user's script copied from it does not break
silently between releases (a moved import path warns, it does not fail)."""

from __future__ import annotations

import pathlib
import re

import pytest

PREVIOUS_README = pathlib.Path(__file__).resolve().parent / "previous_release" / "README_0.1.0.md"
#: each example's budget as the README gave it -> a small one (the benchmarks measure the real ones)
BUDGETS = {"trainer.learn(300_000, progress_bar=True)": "trainer.learn(8_192)", ".learn(300_000)": ".learn(1_024)",
           "trainer.learn(150_000)": "trainer.learn(4_096)"}


def _examples() -> list[str]:
    return re.findall(r"```python\n(.*?)```", PREVIOUS_README.read_text(), flags=re.S)


def test_the_previous_readme_holds_its_three_examples():
    examples = _examples()
    assert len(examples) == 3
    assert all(any(budget in code for budget in BUDGETS) for code in examples)


@pytest.mark.parametrize("index", range(3), ids=["quick_example", "baselines", "own_task"])
def test_each_example_of_the_previous_readme_runs_against_the_current_code(index, tmp_path, monkeypatch, capsys):
    from sb3_decairl.tasks import record_onion_demos

    code = _examples()[index]
    for budget, small in BUDGETS.items():
        code = code.replace(budget, small)
    monkeypatch.chdir(tmp_path)
    if "onion_demos.npz" in code and "demos.save(" not in code:  # the baselines example reads the quick example's file
        record_onion_demos(n_pairs=500, seed=0).save(tmp_path / "onion_demos.npz")
    exec(compile(code, str(PREVIOUS_README), "exec"), {"__name__": "__main__"})
    printed = capsys.readouterr().out
    if index == 0:
        assert "lba_reachable_robot" in printed and (tmp_path / "robot.onnx").stat().st_size > 0
