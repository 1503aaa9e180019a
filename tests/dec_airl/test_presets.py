"""The named DecAIRL settings are constructor arguments that a trainer takes and keeps in its file."""

from __future__ import annotations

import inspect

from sb3_decairl import DecAIRL
from sb3_decairl.dec_airl import REWARD_LEARNING_CONFIG
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv


def test_the_reward_learning_preset_names_only_constructor_arguments_and_is_kept_in_the_file(onion_demos, tmp_path):
    assert set(REWARD_LEARNING_CONFIG) <= set(inspect.signature(DecAIRL).parameters)
    trainer = DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), onion_demos(300), seed=0, n_steps=32, batch_size=32,
                      **REWARD_LEARNING_CONFIG).learn(64)
    trainer.save(tmp_path / "m.zip")
    loaded = DecAIRL.load(tmp_path / "m.zip")
    for key, value in REWARD_LEARNING_CONFIG.items():
        assert getattr(loaded, key) == value, key
