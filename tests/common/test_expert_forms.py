"""An expert for recording may be an object with SB3's predict, a plain callable, or return a PettingZoo-style dict of
per-agent actions; each gives the same demonstrations, and a malformed answer names what is wrong."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_decairl.demos import JointDemos
from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv

EXPERT = OnionSortingExpert()


def _record(policy):
    return JointDemos.record(OnionSortingVecEnv(n_envs=4, seed=0), policy, n_pairs=300, seed=0)


def test_every_expert_form_records_the_same_demonstrations():
    reference = _record(EXPERT)

    def joint(obs):
        return EXPERT.predict(obs, deterministic=True)[0]

    def per_agent(obs):
        actions = joint(obs)
        return {"robot": actions[:, 0], "human": actions[:, 1]}

    class DictPredict:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return per_agent(obs), None

    for form in (joint, per_agent, DictPredict()):
        demos = _record(form)
        np.testing.assert_array_equal(demos.acts, reference.acts)
        np.testing.assert_array_equal(demos.obs, reference.obs)


def test_malformed_experts_are_named():
    with pytest.raises(TypeError, match="callable obs -> actions"):
        _record(42)
    with pytest.raises(ValueError, match=r"no entry for agents \['human'\]"):
        _record(lambda obs: {"robot": np.zeros(len(obs), dtype=np.int64)})
    with pytest.raises(ValueError, match="agent 'human' have shape"):
        _record(lambda obs: {"robot": np.zeros(len(obs), dtype=np.int64), "human": np.zeros(3, dtype=np.int64)})


def test_recording_and_evaluation_share_one_adapter_and_its_old_names_import():
    from sb3_decairl.common import expert_forms
    from sb3_decairl.demos import recording
    from sb3_decairl.demos.recording import _batched_actions, _CallableExpert, _joint_from_agents, as_expert
    from sb3_decairl.evaluation import predictions

    assert as_expert is expert_forms.as_expert is predictions.as_expert
    assert _batched_actions is expert_forms.batched_joint_actions is recording.batched_joint_actions
    assert _joint_from_agents is expert_forms.joint_from_agents and _CallableExpert is expert_forms.CallableExpert
    assert predictions.batched_joint_actions is expert_forms.batched_joint_actions
