"""`sb3-decairl evaluate` runs on one torch thread, as `train` does (the work itself stubbed: this checks the
setting)."""

from __future__ import annotations

import pytest
import torch

import sb3_decairl.algorithms
import sb3_decairl.envs.onion.tasks
from sb3_decairl.cli import main


@pytest.fixture
def two_threads():
    torch.set_num_threads(2)
    yield
    torch.set_num_threads(1)


@pytest.mark.parametrize("env", [[], ["--env", "sb3_decairl/OnionSorting-v0"]])
def test_evaluate_loads_and_evaluates_on_one_torch_thread(env, two_threads, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # the metrics go to ./evaluation.json
    model = tmp_path / "m.zip"
    model.write_bytes(b"stub")
    seen = {}

    def load_trainer(path):
        seen["load"] = torch.get_num_threads()
        return object()

    def evaluate_onion(trainer, demos, **kwargs):
        seen["evaluate"] = torch.get_num_threads()
        return {"clean": {"mean_reward": 1.0}}

    monkeypatch.setattr(sb3_decairl.algorithms, "load_trainer", load_trainer)
    monkeypatch.setattr(sb3_decairl.envs.onion.tasks, "evaluate_onion", evaluate_onion)  # the onion domain's evaluator
    assert torch.get_num_threads() == 2
    assert main(["evaluate", str(model), "--episodes", "1", *env]) == 0
    assert seen == {"load": 1, "evaluate": 1}
    assert "mean_reward" in capsys.readouterr().out and (tmp_path / "evaluation.json").is_file()
