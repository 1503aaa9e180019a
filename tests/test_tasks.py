"""tasks: onion masks, static metrics, perception wrapper and the docs/design.md, 6 evaluation suite."""

from __future__ import annotations

import numpy as np

from sb3_decairl.envs.onion import model as onion_model
from sb3_decairl.envs.onion.env import OnionSortingExpert, perceive_global_state
from sb3_decairl.tasks import (
    PerceivingPolicy,
    evaluate_onion,
    onion_action_masks,
    onion_static_metrics,
    record_onion_demos,
)

N = onion_model.N_JOINT_STATES


def test_action_masks_match_the_env_on_every_valid_joint_state():
    masks = onion_action_masks(onion_model.JOINT_OBS[:N])
    assert masks.shape == (N, 12) and masks.dtype == bool
    np.testing.assert_array_equal(masks, onion_model.JOINT_MASK[:N])
    # a single observation works too
    np.testing.assert_array_equal(onion_action_masks(onion_model.JOINT_OBS[5])[0], onion_model.JOINT_MASK[5])


def test_expert_static_metrics_are_perfect():
    demos = record_onion_demos(n_pairs=300, seed=0)
    out = onion_static_metrics(OnionSortingExpert(), demos)
    lbas = {k: v for k, v in out.items() if k.startswith("lba_")}
    assert set(lbas) == {f"lba_{s}_{a}" for s in ("reachable", "valid", "demo") for a in ("robot", "human")}
    assert all(v == 1.0 for v in lbas.values()), lbas
    assert out["adverse_combinations"] == 0 and out["adverse_reachable"] == 0


class AlwaysActs:
    """Every agent takes its first valid non-noop action (noop only when nothing else is allowed)."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True, action_masks=None):
        obs = np.asarray(observation, dtype=np.float32).reshape(-1, onion_model.GLOBAL_OBS_DIM)
        masks = onion_action_masks(obs) if action_masks is None else np.asarray(action_masks, dtype=bool)
        masks = masks.reshape(-1, 2, onion_model.N_ACTIONS).copy()
        acting = masks[..., 1:]
        actions = np.where(acting.any(-1), acting.argmax(-1) + 1, 0)
        return actions.astype(np.int64), state


def test_a_policy_that_never_waits_has_adverse_interactions():
    out = onion_static_metrics(AlwaysActs())
    assert out["adverse_combinations"] > 0
    assert out["adverse_reachable"] > 0
    assert out["lba_valid_robot"] < 1.0


class Recorder:
    def __init__(self):
        self.seen = []

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.seen.append(np.array(observation))
        return np.zeros((len(observation), 2), dtype=np.int64), state


def test_perceiving_policy_changes_what_a_global_state_policy_sees():
    states = onion_model.JOINT_OBS[:N]
    inner = Recorder()
    noisy = PerceivingPolicy(inner, lambda o, rng: perceive_global_state(o, "robot", eps=1.0, rng=rng), seed=0)
    noisy.predict(states)
    seen = inner.seen[-1]
    d = onion_model.LOCAL_OBS_DIM
    np.testing.assert_array_equal(seen[:, :d], states[:, :d])  # the robot's own slice is exact
    human_pred = states[:, d + 8 : d + 11]
    known = human_pred[:, 0] == 0
    assert known.any()
    # eps=1: every known prediction of the other agent is flipped (bad <-> good); unknown stays
    np.testing.assert_array_equal(seen[known, d + 9], states[known, d + 10])
    np.testing.assert_array_equal(seen[known, d + 10], states[known, d + 9])
    np.testing.assert_array_equal(seen[~known], states[~known])
    clean = PerceivingPolicy(inner, lambda o, rng: perceive_global_state(o, "robot", eps=0.0, rng=rng))
    clean.predict(states)
    np.testing.assert_array_equal(inner.seen[-1], states)


class ReadsTheOther:
    """A global-state policy that perception noise must affect: each agent acts as the expert unless the OTHER
    agent's prediction reads "good", where it waits."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float32).reshape(-1, onion_model.GLOBAL_OBS_DIM)
        other_good = obs.reshape(-1, 2, onion_model.LOCAL_OBS_DIM)[..., 10][:, ::-1] > 0.5
        actions = OnionSortingExpert().predict(obs)[0]
        return np.where(other_good, 0, actions).astype(np.int64), state


def test_static_metrics_with_perception_noise_match_a_hand_computation():
    # eps=1 flips every known prediction of the other agent, so each agent's noisy view is deterministic
    expert = OnionSortingExpert()
    states = onion_model.JOINT_OBS[expert.reachable_state_indices()]
    truth = expert.predict(states)[0]
    policy = ReadsTheOther()
    clean, noisy = onion_static_metrics(policy, eps=0.0), onion_static_metrics(policy, eps=1.0)
    for i, agent in enumerate(("robot", "human")):
        seen = perceive_global_state(states, agent, eps=1.0, rng=np.random.default_rng(0))
        assert noisy[f"lba_reachable_{agent}"] == float(np.mean(policy.predict(seen)[0][:, i] == truth[:, i]))
        assert clean[f"lba_reachable_{agent}"] == float(np.mean(policy.predict(states)[0][:, i] == truth[:, i]))
    assert noisy["lba_reachable_robot"] != clean["lba_reachable_robot"], "the noise reached the policy"
    assert all(v == 1.0 for k, v in onion_static_metrics(expert, eps=0.0).items() if k.startswith("lba_"))


def test_evaluate_onion_reports_clean_and_noisy_rows():
    results = evaluate_onion(OnionSortingExpert(), n_episodes=10)
    assert set(results) == {"clean", "noisy"}
    keys = {
        "lba_reachable_robot", "lba_reachable_human", "lba_valid_robot", "lba_valid_human",
        "adverse_combinations", "adverse_reachable", "mean_reward", "mean_steps", "mean_adverse",
        "episode_rewards", "team_precision", "team_recall",
    }
    for row in results.values():
        assert keys <= set(row), keys - set(row)
        assert len(row["episode_rewards"]) == 10
    clean, noisy = results["clean"], results["noisy"]
    assert all(clean[k] == 1.0 for k in keys if k.startswith("lba_"))
    assert clean["adverse_combinations"] == 0 and clean["mean_adverse"] == 0
    # The expert reads the global state, so a mislabelled prediction of the other agent can change its
    # action: its noisy LBA may drop below 1 but never exceeds the clean one.
    assert all(0.0 <= noisy[k] <= clean[k] for k in keys if k.startswith("lba_"))
