"""Training on a faulty env stops at the first bad step with an error naming the agent, the field, the step and the
value: non-finite or out-of-space observations, rewards that are not finite numbers, masks that forbid every action."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_decairl import DecAIRL, DecPPO
from sb3_decairl.common.env_checks import FaultyEnvError
from sb3_decairl.common.joint_env import JointEnv
from sb3_decairl.envs.onion.env import OnionSortingEnv
from sb3_decairl.tasks import record_onion_demos

BAD_STEP = 7


class Faulty(gym.Wrapper):
    """The onion line's joint env, with one fault from step ``BAD_STEP`` on."""

    def __init__(self, fault: str) -> None:
        super().__init__(JointEnv(OnionSortingEnv(terminate_on_negative_reward=False)))
        self.fault, self.t = fault, 0

    def action_masks(self) -> np.ndarray:
        masks = self.env.action_masks()
        if self.fault == "mask" and self.t >= BAD_STEP:
            masks[6:] = False  # the human may do nothing
        return masks

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.t += 1
        if self.t >= BAD_STEP:
            if self.fault == "nan_obs":
                obs = obs.copy()
                obs[15] = np.nan  # the human's entry 2
            elif self.fault == "huge_obs":
                obs = obs.copy()
                obs[3] = 1e6
            elif self.fault == "inf_reward":
                reward = float("inf")
        return obs, reward, terminated, truncated, info


class StringRewardLine(OnionSortingEnv):
    """The onion line whose agents' rewards become strings (``"5"`` would pass ``float()`` silently)."""

    def step(self, actions):
        obs, rewards, terminations, truncations, infos = super().step(actions)
        return obs, {a: "5" for a in rewards}, terminations, truncations, infos


@pytest.mark.parametrize(("fault", "match"), [
    ("nan_obs", r"agent 'human' observation entry 2 of the observation is nan"),
    ("huge_obs", r"agent 'robot' observation entry 3 of the observation is 1e\+06, outside"),
    ("inf_reward", r"the team reward is inf"),
    ("mask", r"the action mask of agent 'human' forbids every action"),
])
def test_a_faulty_env_stops_training_at_its_first_bad_step(fault, match):
    env = DummyVecEnv([lambda: Faulty(fault)])
    model = DecPPO("DecMlpPolicy", env, n_steps=32, batch_size=32, seed=0)
    with pytest.raises(FaultyEnvError, match=match) as info:
        model.learn(64)
    assert str(info.value).startswith(f"env copy 0, its step {BAD_STEP}: ")  # the copy's own step, for every check
    assert model.num_timesteps <= BAD_STEP + 1  # stopped there, not rounds later


def test_a_reward_that_is_not_a_number_names_the_agent():
    model = DecPPO("DecMlpPolicy", StringRewardLine(), n_steps=32, batch_size=32, seed=0)
    with pytest.raises(FaultyEnvError, match="reward of agent 'robot' is '5' \\(str\\)"):
        model.learn(64)


def test_decairl_on_a_faulty_env_stops_the_same_way():
    demos = record_onion_demos(n_pairs=200, seed=0)
    trainer = DecAIRL(DummyVecEnv([lambda: Faulty("nan_obs")]), demos, seed=0, n_steps=32, batch_size=32)
    with pytest.raises(FaultyEnvError, match="non-finite"):
        trainer.learn(64)
