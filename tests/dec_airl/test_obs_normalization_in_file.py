"""A DecAIRL trained under VecNormalize keeps its observation statistics in its own file: loaded alone it acts on raw
observations (``predict`` and ``agent_policy``), loaded with a raw env it trains on in the same scaling; no pickle."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from stable_baselines3.common.vec_env import VecNormalize

from sb3_decairl import DecAIRL
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(400)


@pytest.fixture()
def normalized(demos):
    env = VecNormalize(OnionSortingVecEnv(n_envs=2, seed=0), norm_obs=True, norm_reward=False)
    return DecAIRL(env, demos, seed=0, n_steps=32, batch_size=32).learn(128)


def test_loaded_alone_it_acts_on_raw_observations(normalized, demos, tmp_path):
    normalized.save(tmp_path / "m.zip")
    assert [n for n in zipfile.ZipFile(tmp_path / "m.zip").namelist() if n.endswith(".pkl")] == []
    vec_normalize = normalized.gen_algo.get_vec_normalize_env()
    raw = demos.obs[:200]
    expected = normalized.gen_algo.policy.predict(vec_normalize.normalize_obs(raw), deterministic=True)[0]
    loaded = DecAIRL.load(tmp_path / "m.zip")
    np.testing.assert_array_equal(loaded.predict(raw, deterministic=True)[0], expected)
    robot = loaded.agent_policy("robot")
    np.testing.assert_array_equal(robot.predict(raw[:, :13], deterministic=True)[0], expected[:, 0])
    # without the statistics the raw observations give other actions (the test would not see a missing scaling)
    assert not np.array_equal(loaded.gen_algo.policy.predict(raw, deterministic=True)[0], expected)


def test_loaded_with_a_raw_env_it_trains_on_in_the_same_scaling(normalized, demos, tmp_path):
    normalized.save(tmp_path / "m.zip")
    saved = json.loads(zipfile.ZipFile(tmp_path / "m.zip").read("dec_airl.json"))["obs_normalization"]
    resumed = DecAIRL.load(tmp_path / "m.zip", env=OnionSortingVecEnv(n_envs=2, seed=1), demos=demos)
    vec_normalize = resumed.gen_algo.get_vec_normalize_env()
    assert isinstance(vec_normalize, VecNormalize) and vec_normalize.training
    np.testing.assert_array_equal(vec_normalize.obs_rms.mean, np.asarray(saved["mean"]))
    resumed.learn(64, reset_num_timesteps=False)
    assert resumed.num_timesteps == normalized.num_timesteps + 64


@pytest.mark.parametrize(("field", "value", "match"), [("var", "negative", r"var\[0\]' must be a finite number >= 0"),
                                                       ("clip_obs", -5.0, "clip_obs' must be a finite number > 0"),
                                                       ("mean", "short", "mean must be 26 finite numbers"),
                                                       ("training", "no", "training' must be true or false")])
def test_tampered_statistics_are_refused(normalized, tmp_path, field, value, match):
    normalized.save(tmp_path / "m.zip")
    with zipfile.ZipFile(tmp_path / "m.zip") as archive:
        members = {n: archive.read(n) for n in archive.namelist()}
    config = json.loads(members["dec_airl.json"])
    stats = config["obs_normalization"]
    stats[field] = {"negative": [-1.0] * len(stats["var"]), "short": stats["mean"][:3]}.get(value, value)
    members["dec_airl.json"] = json.dumps(config).encode()
    with zipfile.ZipFile(tmp_path / "m.zip", "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    with pytest.raises(ValueError, match=match):
        DecAIRL.load(tmp_path / "m.zip")
