"""``benchmarks/reward_transfer.py`` and ``benchmarks/imitation_airl.py`` run end to end (tiny budgets; the numbers
in ``benchmarks/results/`` come from the full ones)."""

from __future__ import annotations

import json

import pytest

from benchmarks import imitation_airl, reward_transfer


def test_reward_transfer_script(tmp_path):
    out = tmp_path / "transfer.json"
    results = reward_transfer.main([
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
    results = imitation_airl.main([
        "--seeds", "0", "--pairs", "1100", "--timesteps", "4096", "--variants", "masked_logit", "--output", str(out),
    ])
    (run,) = results["runs"]
    assert run["variant"] == "masked_logit" and run["timesteps"] >= 4096
    assert 0.0 <= run["lba_reachable_robot"] <= 1.0
