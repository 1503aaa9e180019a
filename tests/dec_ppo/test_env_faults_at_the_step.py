"""An env fault stops training at its first step with one message naming the env copy, that copy's own step, the
agent, the field and the value: observations of the wrong shape (short, scalar), dtype or kind (complex, object,
string), terminal and truncation flags that are not booleans (NaN, a string), masks with NaN or the wrong width.

The faults come from a tiny PettingZoo ParallelEnv (three copies, only copy 2 faulty, from its step 13, after an
episode end at step 10), seen through ``JointEnv``; from the same env seen as a gymnasium joint env that corrupts the
joint values itself; and from a VecEnv whose batch is faulty."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.utils.env import ParallelEnv
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnvWrapper

from sb3_decairl import DecAIRL, DecPPO
from sb3_decairl.common.env_checks import EnvCopyChecks, FaultyEnvError
from sb3_decairl.common.joint_env import JointEnv
from sb3_decairl.demos import JointDemos

BAD_COPY, BAD_STEP, EPISODE = 2, 13, 10
N_ENVS = 3
NAN = float("nan")


class TinyLine(ParallelEnv):
    """Two agents (a robot seeing 4 numbers, a human 3, three actions each), episodes of ``EPISODE`` steps, a team
    reward of 1; ``fault`` from the copy's step ``BAD_STEP`` on (its steps counted across episodes)."""

    metadata = {"name": "tiny_line_v0"}
    possible_agents = ["robot", "human"]

    def __init__(self, fault: str | None = None) -> None:
        self.fault, self.t, self.agents = fault, 0, list(self.possible_agents)

    def observation_space(self, agent):
        return spaces.Box(0.0, 1.0, (4,) if agent == "robot" else (3,), np.float32)

    def action_space(self, agent):
        return spaces.Discrete(3)

    @property
    def faulty(self) -> bool:
        return self.fault is not None and self.t >= BAD_STEP

    def _obs(self):
        obs = {"robot": np.full(4, 0.5, np.float32), "human": np.full(3, 0.5, np.float32)}
        if self.faulty:
            obs["human"] = {
                "short_obs": np.full(2, 0.5, np.float32),
                "scalar_obs": np.float32(0.5),
                "complex_obs": np.full(3, 0.5 + 1j),
                "object_obs": np.array([0.5, None, 0.5], dtype=object),
                "string_obs": "0.5 0.5 0.5",
            }.get(self.fault, obs["human"])
            if self.fault == "missing_agent_obs":
                del obs["human"]
            elif self.fault == "extra_agent_obs":
                obs["ghost"] = np.zeros(3, np.float32)
        return obs

    def reset(self, seed=None, options=None):
        self.agents, self.episode_t = list(self.possible_agents), 0
        return self._obs(), {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        self.episode_t += 1
        ended = self.episode_t >= EPISODE
        terminations = {a: False for a in self.agents}
        truncations = {a: ended for a in self.agents}
        rewards = {a: 1.0 for a in self.agents}
        if self.faulty:
            if self.fault == "nan_terminated":
                terminations["human"] = NAN
            elif self.fault == "string_truncated":
                truncations["robot"] = "no"
            elif self.fault == "nan_reward":
                rewards = {a: NAN for a in self.agents}
            elif self.fault == "four_tuple":
                return self._obs(), rewards, terminations, {a: {} for a in self.agents}
        return self._obs(), rewards, terminations, truncations, {a: {} for a in self.agents}

    def action_mask(self, agent):
        if self.faulty and agent == "human":
            if self.fault == "nan_mask":
                return np.array([1.0, NAN, 1.0])
            if self.fault == "wide_mask":
                return np.ones(4, dtype=np.int8)
        return np.ones(3, dtype=np.int8)


def copies(make) -> DummyVecEnv:
    return DummyVecEnv([lambda i=i: make(i == BAD_COPY) for i in range(N_ENVS)])


def trains_until(env, match: str, model_class=DecPPO) -> str:
    model = DecPPO("DecMlpPolicy", env, n_steps=16, batch_size=16, seed=0) if model_class is DecPPO else model_class(env)
    with pytest.raises(FaultyEnvError, match=match) as info:
        model.learn(N_ENVS * 16 * 3)
    message = str(info.value)
    assert "\n" not in message
    assert len(re.findall(r"step \d+", message)) == 1, message  # one step count: the copy's own
    assert model.num_timesteps <= N_ENVS * BAD_STEP  # it stopped at that step, not rounds later
    return message


PARALLEL_FAULTS = [
    ("short_obs", r"the observation of agent 'human' has shape \(2,\), its observation space's is \(3,\): \[0\.5, 0\.5"),
    ("scalar_obs", r"the observation of agent 'human' has shape \(\), its observation space's is \(3,\): 0\.5"),
    ("complex_obs", r"the observation of agent 'human' holds complex numbers, not real numbers: \[0\.5\+1\.j"),
    ("object_obs", r"the observation of agent 'human' holds Python objects, not real numbers: \[0\.5, None"),
    ("string_obs", r"the observation of agent 'human' holds strings, not real numbers: '0\.5 0\.5 0\.5'"),
    ("nan_terminated", r"the termination flag of agent 'human' is nan \(float\), not a bool"),
    ("string_truncated", r"the truncation flag of agent 'robot' is 'no' \(str\), not a bool"),
    ("nan_mask", r"entry 1 of the action mask of agent 'human' is nan, not a boolean or 0/1: \[ ?1\., +nan, +1\.\]"),
    ("wide_mask", r"the action mask of agent 'human' has 4 entries, not one for each of the 3 actions: \[1, 1, 1, 1\]"),
    ("nan_reward", r"the parallel env's reward of agent 'robot' is nan"),
    ("extra_agent_obs", r"the env returned agent\(s\) \['ghost'\] that are not its agents \['robot', 'human'\]"),
    ("four_tuple", r"step must return \(observations, rewards, terminations, truncations, infos\), five dicts"),
]


@pytest.mark.parametrize(("fault", "match"), PARALLEL_FAULTS, ids=[f for f, _ in PARALLEL_FAULTS])
def test_a_parallel_env_fault_is_named_at_its_step(fault, match):
    message = trains_until(copies(lambda bad: JointEnv(TinyLine(fault if bad else None))), match)
    assert message.startswith(f"env copy {BAD_COPY}, its step {BAD_STEP}: "), message


class CorruptJoint(gym.Wrapper):
    """The tiny line as a gymnasium joint env whose joint values go wrong from its step ``BAD_STEP`` on."""

    def __init__(self, fault: str | None) -> None:
        super().__init__(JointEnv(TinyLine()))
        self.fault, self.t = fault, 0

    @property
    def faulty(self) -> bool:
        return self.fault is not None and self.t >= BAD_STEP

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.t += 1
        if self.faulty:
            if self.fault == "short_obs":
                obs = obs[:-1]
            elif self.fault == "scalar_obs":
                obs = np.float32(0.5)  # a DummyVecEnv would broadcast it over the whole observation
            elif self.fault == "complex_obs":
                obs = obs.astype(np.complex64)  # a DummyVecEnv would drop the imaginary parts
            elif self.fault == "string_terminated":
                terminated = "False"  # truthy: a DummyVecEnv would end the episode
            elif self.fault == "nan_truncated":
                truncated = NAN
            elif self.fault == "string_reward":
                reward = "5"  # a DummyVecEnv would store 5.0
            elif self.fault == "huge_reward":
                reward = 1e300  # finite, but inf in SB3's float32 buffers
        return obs, reward, terminated, truncated, info

    def action_masks(self):
        masks = self.env.unwrapped.action_masks()
        if self.faulty and self.fault == "nan_mask":
            masks = masks.astype(np.float64)
            masks[4] = NAN
        elif self.faulty and self.fault == "wide_mask":
            masks = np.ones(7, dtype=bool)
        return masks


JOINT_FAULTS = [
    ("short_obs", r"the observation has shape \(6,\), the observation space's is \(7,\): \[0\.5"),
    ("scalar_obs", r"the observation has shape \(\), the observation space's is \(7,\): 0\.5"),
    ("complex_obs", r"the observation holds complex numbers, not real numbers: \[0\.5\+0\.j"),
    ("string_terminated", r"the terminated flag is 'False' \(str\), not a bool"),
    ("nan_truncated", r"the truncated flag is nan \(float\), not a bool"),
    ("string_reward", r"the team reward is '5' \(str\), not a finite number"),
    ("huge_reward", r"the team reward is 1e\+300, beyond float32's range"),
    ("nan_mask", r"agent 'human' entry 1 of the joint action mask is nan, not a boolean or 0/1"),
    ("wide_mask", r"the joint action mask has 7 entries, not one for each of the 6 actions"),
]


@pytest.mark.parametrize(("fault", "match"), JOINT_FAULTS, ids=[f for f, _ in JOINT_FAULTS])
def test_a_gymnasium_joint_env_fault_is_named_at_its_step(fault, match):
    message = trains_until(copies(lambda bad: CorruptJoint(fault if bad else None)), match)
    assert message.startswith(f"env copy {BAD_COPY}, its step {BAD_STEP}: "), message


@pytest.mark.parametrize(("reset", "match"), [
    (lambda env: env._obs(), r"reset must return \(observations, infos\), two dicts by agent"),
    (lambda env: ({"robot": np.full(4, 0.5, np.float32)}, {}), r"the observations of reset lack agent\(s\) \['human'\]"),
])
def test_a_reset_of_another_api_or_without_an_agent_is_named(reset, match, monkeypatch):
    monkeypatch.setattr(TinyLine, "reset", lambda self, seed=None, options=None: reset(self))
    with pytest.raises(FaultyEnvError, match=match):
        DecPPO("DecMlpPolicy", copies(lambda bad: JointEnv(TinyLine())), n_steps=16, batch_size=16, seed=0).learn(48)


def test_a_faulty_observation_at_reset_is_step_0():
    class ShortAtReset(TinyLine):
        def reset(self, seed=None, options=None):
            obs, infos = super().reset(seed=seed, options=options)
            return {**obs, "robot": obs["robot"][:3]}, infos

    env = DummyVecEnv([lambda: JointEnv(TinyLine()), lambda: JointEnv(ShortAtReset())])
    model = DecPPO("DecMlpPolicy", env, n_steps=16, batch_size=16, seed=0)
    with pytest.raises(FaultyEnvError, match=r"^env copy 1, its step 0: at reset, the observation of agent 'robot' "
                                             r"has shape \(3,\), its observation space's is \(4,\)"):
        model.learn(64)


@pytest.mark.parametrize(("fault", "match"), [
    ("nan_obs", r"agent 'human' observation entry 1 of the observation is nan \(non-finite\)"),
    ("inf_reward", r"the team reward is inf \(non-finite\)"),
    ("nan_done", r"the episode-end flag \(done\) is nan \(float64\), not a bool"),
    ("nan_mask", r"agent 'robot' entry 2 of the joint action mask is nan, not a boolean or 0/1"),
    ("narrow_mask", r"the joint action mask has 5 entries, not one for each of the 6 actions"),
])
def test_a_faulty_batch_is_named_by_copy_and_step(fault, match):
    """A VecEnv (a batched one, as the onion line's) whose batch goes wrong at copy 2's step 13: the same message
    for each check, with the copy's own step (not the steps of all copies)."""

    class FaultyBatch(VecEnvWrapper):
        def __init__(self, venv):
            super().__init__(venv)
            self.t = 0

        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            self.t += 1
            if self.t >= BAD_STEP:
                if fault == "nan_obs":
                    obs[BAD_COPY, 5] = NAN
                elif fault == "inf_reward":
                    rewards[BAD_COPY] = np.inf
                elif fault == "nan_done":
                    dones = dones.astype(np.float64)
                    dones[BAD_COPY] = NAN
            return obs, rewards, dones, infos

        def action_masks(self):
            masks = np.ones((self.num_envs, 6), dtype=bool)
            if self.t >= BAD_STEP and fault == "nan_mask":
                masks = masks.astype(np.float32)
                masks[BAD_COPY, 2] = NAN
            elif self.t >= BAD_STEP and fault == "narrow_mask":
                masks = masks[:, :5]
            return masks

    env = FaultyBatch(DummyVecEnv([lambda: JointEnv(TinyLine()) for _ in range(N_ENVS)]))
    message = trains_until(env, match)
    assert message.startswith(f"env copy {BAD_COPY if 'narrow' not in fault else 0}, its step {BAD_STEP}: "), message


def test_decairl_stops_at_the_same_step_with_the_same_message():
    demos = JointDemos.record(JointEnv(TinyLine()), lambda obs: np.ones((len(obs), 2), dtype=np.int64), n_pairs=40,
                              seed=0)
    message = trains_until(copies(lambda bad: JointEnv(TinyLine("short_obs" if bad else None))),
                           r"the observation of agent 'human' has shape \(2,\)",
                           model_class=lambda e: DecAIRL(e, demos, seed=0, n_steps=16, batch_size=16))
    assert message.startswith(f"env copy {BAD_COPY}, its step {BAD_STEP}: ")


def test_the_copies_are_wrapped_once_and_stay_usable():
    env = copies(lambda bad: JointEnv(TinyLine()))
    model = DecPPO("DecMlpPolicy", env, n_steps=16, batch_size=16, seed=0)
    model.learn(N_ENVS * 16)
    model.learn(N_ENVS * 16, reset_num_timesteps=False)
    assert all(isinstance(e, EnvCopyChecks) and not isinstance(e.env, EnvCopyChecks) for e in env.envs)
    assert [e.steps for e in env.envs] == [32] * N_ENVS  # each copy's own steps, across learn calls
    assert env.get_attr("agent_layout")[0] == model.agent_layout  # attributes still reach the env inside
    assert env.envs[0].agent_layout == model.agent_layout and isinstance(env.envs[0].parallel_env, TinyLine)
    assert np.asarray(env.env_method("action_masks")).shape == (N_ENVS, 6)
