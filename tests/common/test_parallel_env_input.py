"""DecAIRL and DecPPO take a PettingZoo ParallelEnv as it is (wrapped in JointEnv for the user), as JointDemos.record
does."""

from __future__ import annotations

import numpy as np

from sb3_decairl import DecAIRL, DecPPO
from sb3_decairl.demos import JointDemos
from sb3_decairl.envs.onion.env import OnionSortingEnv, OnionSortingExpert


def test_a_parallel_env_is_taken_by_every_entry_point():
    demos = JointDemos.record(OnionSortingEnv(), OnionSortingExpert(), n_pairs=200, seed=0)
    ppo = DecPPO("DecMlpPolicy", OnionSortingEnv(), n_steps=32, batch_size=32, seed=0).learn(64)
    trainer = DecAIRL(OnionSortingEnv(), demos, seed=0, n_steps=32, batch_size=32).learn(64)
    for model in (ppo, trainer):
        assert model.num_timesteps >= 64
        actions, _ = model.predict(demos.obs[:5], deterministic=True)
        assert np.asarray(actions).shape == (5, 2)
