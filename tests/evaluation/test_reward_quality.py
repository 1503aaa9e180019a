"""Checks of a learned reward (sb3_decairl.evaluation.learned_reward): alternatives, ranking, discriminator accuracy,
rank correlation, and the ranking DecAIRL logs every round."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.logger import KVWriter, Logger

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.dec_airl import DecAIRL
from sb3_decairl.envs import OnionSortingVecEnv
from sb3_decairl.evaluation.learned_reward import alternative_actions, expert_ranking, reward_quality

SMALL = {"n_steps": 32, "batch_size": 128, "n_epochs": 1, "demo_batch_size": 128, "reward_hid_sizes": (16, 16),
         "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}}


def box_layout() -> AgentLayout:
    return AgentLayout(["robot", "human"], [spaces.Box(-1, 1, (2,)), spaces.Box(-1, 1, (3,))],
                       [spaces.Box(-1, 1, (2,)), spaces.Box(-0.5, 0.5, (1,))])


def discrete_layout() -> AgentLayout:
    return AgentLayout(["robot", "human"], [spaces.Box(-1, 1, (2,)), spaces.Box(-1, 1, (3,))],
                       [spaces.Discrete(3), spaces.Discrete(2)])


def test_box_alternatives_lie_in_each_agents_box():
    alts = alternative_actions(box_layout(), np.zeros((50, 3), np.float32), None, 7, np.random.default_rng(0))
    assert alts.shape == (50, 7, 3)
    assert np.all(np.abs(alts[..., :2]) <= 1) and np.all(np.abs(alts[..., 2]) <= 0.5)
    assert np.abs(alts[..., 2]).max() > 0.4  # drawn over the whole box, not a corner of it


def test_discrete_alternatives_are_every_other_valid_joint_action():
    acts = np.array([[0, 0], [2, 1]])
    masks = np.array([[1, 1, 1, 1, 1], [1, 0, 1, 1, 1]], dtype=bool)  # state 2: the robot's action 1 is invalid
    alts = alternative_actions(discrete_layout(), acts, masks, 0, np.random.default_rng(0))
    first = {tuple(a) for a in alts[0]}
    assert first == {(a, b) for a in range(3) for b in range(2)} - {(0, 0)}
    second = {tuple(a) for a in alts[1]}
    assert second == {(0, 0), (0, 1), (2, 0)}  # padded with repeats of a valid one, never the invalid robot 1


def test_ranking_of_a_reward_peaked_at_the_expert_and_of_one_that_prefers_anything_else():
    layout, rng = box_layout(), np.random.default_rng(1)
    expert = rng.uniform(-0.4, 0.4, size=(200, 3)).astype(np.float32)
    obs = np.repeat(np.arange(200, dtype=np.float32)[:, None], 5, axis=1)  # the state names its expert action
    lookup = {float(o[0]): a for o, a in zip(obs, expert)}

    def peaked(o, a):
        return -np.sum((a - np.stack([lookup[float(x)] for x in o[:, 0]])) ** 2, axis=1)

    good = expert_ranking(peaked, layout, obs, expert, None, 10, rng)
    bad = expert_ranking(lambda o, a: -peaked(o, a), layout, obs, expert, None, 10, rng)
    assert good["expert_ranked_first"] == 1.0 and good["expert_above_alternative"] == 1.0
    assert bad["expert_ranked_first"] == 0.0 and bad["expert_above_alternative"] == 0.0


@pytest.fixture(scope="module")
def trained(onion_demos):
    demos = onion_demos(512)
    trainer = DecAIRL(OnionSortingVecEnv(4, seed=0), demos, seed=0, **SMALL)
    trainer.learn(256)
    return trainer, demos


def test_reward_quality_reports_every_figure_and_a_true_reward_that_is_g_correlates_fully(trained):
    trainer, demos = trained
    report = reward_quality(trainer, demos, env=OnionSortingVecEnv(2, seed=3), true_reward=trainer.reward,
                            n_states=100, gen_steps=64)
    assert report["n_states"] == 100 and report["n_alternatives"] >= 1
    for key in ("expert_ranked_first", "expert_above_alternative", "disc_acc_expert", "disc_acc_gen"):
        assert 0.0 <= report[key] <= 1.0, key
    assert report["spearman_true_reward"] == pytest.approx(1.0)
    negated = reward_quality(trainer, demos, true_reward=lambda o, a: -trainer.reward(o, a), n_states=100)
    assert negated["spearman_true_reward"] == pytest.approx(-1.0)
    assert "disc_acc_gen" not in negated


def test_reward_quality_refuses_foreign_or_missing_demonstrations(trained, onion_demos):
    trainer, demos = trained
    foreign = onion_demos(512)
    foreign.obs = foreign.obs[:, :-1]
    with pytest.raises(ValueError, match="width"):
        reward_quality(trainer, foreign)
    trainer_without = DecAIRL(OnionSortingVecEnv(2, seed=0), None, seed=0, **SMALL)
    with pytest.raises(ValueError, match="needs demonstrations"):
        reward_quality(trainer_without)


class _Capture(KVWriter):
    def __init__(self) -> None:
        self.rows: list[dict] = []

    def write(self, key_values, key_excluded, step=0) -> None:
        self.rows.append(dict(key_values))


def test_training_logs_the_ranking_every_round_without_changing_a_training_draw(onion_demos, monkeypatch):
    demos = onion_demos(512)
    logged = DecAIRL(OnionSortingVecEnv(4, seed=0), demos, seed=0, **SMALL)
    capture = _Capture()
    logged.gen_algo.set_logger(Logger(None, [capture]))
    logged.learn(256)
    rows = [r for r in capture.rows if "reward/expert_ranked_first" in r]
    assert len(rows) == 2  # two rounds of 4 x 32 steps
    assert all(0.0 <= r["reward/expert_ranked_first"] <= 1.0 for r in rows)

    monkeypatch.setattr(DecAIRL, "reward_ranking", lambda self, *a, **k: {})
    quiet = DecAIRL(OnionSortingVecEnv(4, seed=0), demos, seed=0, **SMALL)
    quiet.gen_algo.set_logger(Logger(None, [_Capture()]))
    quiet.learn(256)
    for a, b in zip(logged.reward_net.parameters(), quiet.reward_net.parameters()):
        assert th.equal(a, b)
    for a, b in zip(logged.gen_algo.policy.parameters(), quiet.gen_algo.policy.parameters()):
        assert th.equal(a, b)
