"""Callbacks of every trainer's learn see the trainer: checkpoints are whole trainers, evaluation acts on joint states."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback

from sb3_decairl import registry
from sb3_decairl.algorithms import load_trainer
from sb3_decairl.baselines import BC, CoGAIL, SuperSuitPPO
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

SMALL = {"n_steps": 16, "batch_size": 64, "n_epochs": 1, "demo_batch_size": 64}


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(400)


def _trainer(cls, demos):
    if cls is SuperSuitPPO:
        return cls("sb3_decairl/OnionSorting-v0", demos, seed=0, n_envs=2, **SMALL)
    if cls is BC:
        return cls(OnionSortingVecEnv(2, seed=0), demos, seed=0)
    extra = {"bc_epochs": 0} if cls is CoGAIL else {}
    return cls(OnionSortingVecEnv(2, seed=0), demos, seed=0, **SMALL, **extra)


@pytest.mark.parametrize("cls", [a.load_class() for a in registry.trainers()], ids=lambda cls: cls.__name__)
def test_checkpoints_are_whole_trainers_and_evaluation_acts_on_joint_states(cls, demos, tmp_path):
    trainer = _trainer(cls, demos)
    seen = []
    checkpoint = CheckpointCallback(save_freq=1, save_path=str(tmp_path), name_prefix="ckpt")
    evaluation = EvalCallback(OnionSortingVecEnv(1, seed=1), eval_freq=1, n_eval_episodes=1, verbose=0)
    trainer.learn(2 * len(demos) if cls is BC else 64,
                  callback=[checkpoint, evaluation, lambda _locals, _globals: seen.append(1) is None])
    # the evaluation sees the trainer, through the env's action masks where it takes them (SuperSuit's PPO has none)
    evaluated = evaluation.model if cls is SuperSuitPPO else evaluation.model.model
    assert checkpoint.model is trainer and evaluated is trainer and seen
    saved = sorted(tmp_path.glob("ckpt_*.zip"))
    assert saved
    assert type(load_trainer(saved[-1])) is cls
    assert np.isfinite(evaluation.last_mean_reward)  # it evaluated the team on the joint env
