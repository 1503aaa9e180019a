"""``benchmarks/reward_transfer.py`` and ``benchmarks/imitation_airl.py`` run end to end (tiny budgets; the numbers
in ``benchmarks/results/`` come from the full ones)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_reward_transfer_script(tmp_path):
    out = tmp_path / "transfer.json"
    results = _script("reward_transfer").main([
        "--seeds", "0", "--pairs", "500", "--timesteps", "2048", "--transfer-steps", "2048", "--episodes", "4",
        "--rewards", "g_maxent", "env", "--sb3-ppo", "g_maxent", "--output", str(out),
    ])
    assert json.loads(out.read_text())["summary"] == results["summary"]
    assert set(results["summary"]) == {"g_maxent/hook", "env/env", "g_maxent/sb3_ppo_supersuit"}
    rows = results["seeds"][0]["transfer"]
    assert all(r["steps"] == 2048 and "untrained" in r for r in rows)
    assert results["config"]["expert_return"] == pytest.approx(86.44, abs=0.01)


def test_imitation_airl_script(tmp_path):
    pytest.importorskip("imitation")
    out = tmp_path / "airl.json"
    results = _script("imitation_airl").main([
        "--seeds", "0", "--pairs", "1100", "--timesteps", "4096", "--variants", "masked_logit", "--output", str(out),
    ])
    (run,) = results["runs"]
    assert run["variant"] == "masked_logit" and run["timesteps"] >= 4096
    assert 0.0 <= run["lba_reachable_robot"] <= 1.0
