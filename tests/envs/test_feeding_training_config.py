"""The package's feeding run: the zoo's YAML entry is generated from its settings in Python, and the public path
``DecAIRL("sb3_decairl/Feeding-v0", demos, env_kwargs=..., **FEEDING_DEC_AIRL_CONFIG)`` trains as deployed and leaves
one file that acts on raw observations."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest
import torch as th
import yaml

pytest.importorskip("pybullet")

from sb3_decairl import DecAIRL  # noqa: E402
from sb3_decairl.demos import JointDemos  # noqa: E402
from sb3_decairl.common.joint_env import make_joint_vec_env  # noqa: E402
from sb3_decairl.envs.feeding import FeedingEnv, feeding_true_state  # noqa: E402
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert  # noqa: E402
from sb3_decairl import zoo_presets  # noqa: E402
from sb3_decairl.envs.feeding.training import (  # noqa: E402
    FEEDING_DEC_AIRL_CONFIG,
    FEEDING_TIMESTEPS,
    FEEDING_TRAINING_ENV_KWARGS,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]
FEEDING = "sb3_decairl/Feeding-v0"


@pytest.mark.parametrize("folder", [ROOT / "zoo_configs", ROOT / "sb3_decairl" / "zoo_configs"])
def test_the_zoo_entry_is_generated_from_the_packages_feeding_run(folder):
    assert zoo_presets.stale_blocks() == []  # the committed block is what the recipe generates now
    entry = dict(yaml.safe_load((folder / "dec_airl.yml").read_text())[FEEDING])
    assert entry.pop("env_kwargs") == FEEDING_TRAINING_ENV_KWARGS
    assert entry.pop("n_timesteps") == FEEDING_TIMESTEPS
    assert (entry.pop("normalize"), entry.pop("policy"), entry.pop("demos")) == (False, "DecMlpPolicy", "feeding_demos.npz")
    # rl-zoo3 evaluates this string itself (our own file, as the zoo reads it)
    entry["policy_kwargs"] = eval(entry["policy_kwargs"], {"__builtins__": {}, "dict": dict, "nn": th.nn})
    expected = {k: list(v) if isinstance(v, tuple) else v for k, v in FEEDING_DEC_AIRL_CONFIG.items()}
    assert entry == expected


def test_the_public_path_trains_as_deployed_and_its_file_acts_on_raw_observations(tmp_path):
    clean = make_joint_vec_env(FeedingEnv, n_envs=1, seed=0)
    demos = JointDemos.record(clean, FeedingScriptedExpert(clean.envs), n_pairs=96, seed=0)
    small = {"n_envs": 1, "n_steps": 32, "batch_size": 32, "demo_batch_size": 32, "bc_epochs": 1,
             "actor_warmup_steps": 32}
    trainer = DecAIRL(FEEDING, demos, env_kwargs=FEEDING_TRAINING_ENV_KWARGS, seed=0,
                      **{**FEEDING_DEC_AIRL_CONFIG, **small})
    assert trainer._env_state_rule is feeding_true_state and trainer.bc_done is False
    trainer.learn(64)
    vec_normalize = trainer.gen_algo.get_vec_normalize_env()
    assert trainer.bc_done and vec_normalize is not None and not vec_normalize.training
    trainer.save(tmp_path / "feeding.zip")
    assert not list(tmp_path.glob("*.pkl"))
    loaded = DecAIRL.load(tmp_path / "feeding.zip")
    raw = demos.obs[:8]
    expected = trainer.gen_algo.policy.predict(vec_normalize.normalize_obs(raw), deterministic=True)[0]
    np.testing.assert_allclose(loaded.predict(raw, deterministic=True)[0], expected, atol=1e-6)
    robot = loaded.agent_policy("robot")
    np.testing.assert_allclose(robot.predict(raw[:, :25], deterministic=True)[0], expected[:, :7], atol=1e-5)


def test_swing_start_episodes_are_those_whose_first_robot_action_swings_the_base():
    from types import SimpleNamespace

    import numpy as np

    from sb3_decairl.envs.feeding.training import SWING_START_JOINT0, swing_start_episodes

    episode_index = np.array([0, 0, 1, 1, 1, 4, 4, 7])
    acts = np.zeros((8, 11))
    acts[[2, 5], 0] = SWING_START_JOINT0  # episodes 1 and 4 start with the swing (at the threshold itself)
    acts[1, 0] = -1.0  # a later row of episode 0: not its start
    acts[7, 0] = SWING_START_JOINT0 + 0.01
    demos = SimpleNamespace(episode_index=episode_index, acts=acts)
    assert swing_start_episodes(demos).tolist() == [1, 4]


def test_the_recipes_demonstrations_hold_each_swing_start_episode_ten_times():
    import numpy as np

    from sb3_decairl.common.agents import AgentLayout
    from sb3_decairl.demos import JointDemos
    from sb3_decairl.envs.feeding.training import (FEEDING_SWING_START_REPEATS, SWING_START_JOINT0,
                                                   weigh_swing_starts)
    from gymnasium import spaces

    layout = AgentLayout(["robot", "human"], [spaces.Box(-50, 50, (1,))] * 2, [spaces.Box(-1, 1, (1,))] * 2)
    episode_index = np.array([0, 0, 1, 1, 1, 2])
    acts = np.zeros((6, 2), dtype=np.float32)
    acts[2, 0] = SWING_START_JOINT0  # episode 1 starts with the swing
    obs = np.arange(12, dtype=np.float32).reshape(6, 2)
    demos = JointDemos(obs, acts, obs + 1, np.zeros(6, bool), episode_index, layout)
    weighted = weigh_swing_starts(demos)
    repeats = FEEDING_SWING_START_REPEATS - 1
    assert len(weighted) == 6 + 3 * repeats and weighted.n_episodes == 3 + repeats and len(demos) == 6
    np.testing.assert_array_equal(weighted.obs, np.concatenate([obs] + [obs[2:5]] * repeats))
