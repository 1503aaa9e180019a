"""SuperSuitPPO: SB3 PPO over SuperSuit's conversion on the AIRL reward (the comparator SB3 users run today)."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from sb3_decairl.dec_airl.airl import reward_net_inputs
from sb3_decairl.baselines import SuperSuitPPO

ONION = "sb3_decairl/OnionSorting-v0"
SMALL = {"n_envs": 4, "n_steps": 32, "batch_size": 64, "n_epochs": 1, "demo_batch_size": 64, "reward_hid_sizes": (16,),
         "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}}


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(1000)


class Capture(BaseCallback):
    """Copies the relabelled rollout (this callback runs after the relabelling one)."""

    def _on_step(self) -> bool:
        return True

    def __init__(self, trainer: SuperSuitPPO) -> None:
        super().__init__()
        self.trainer = trainer

    def _on_rollout_end(self) -> None:
        assert self.model is self.trainer  # user callbacks see the trainer
        buffer = self.trainer.gen_algo.rollout_buffer
        self.rewards = buffer.rewards.copy()
        self.log_probs = buffer.log_probs.copy()
        team = self.trainer._team_rollout()
        self.recomputed = self.trainer._joint_log_pi(team["obs"], team["acts"]).numpy()  # before PPO's update


def test_each_team_gets_f_minus_the_joint_log_prob_of_the_shared_network(demos):
    model = SuperSuitPPO(ONION, demos, seed=0, n_disc_updates_per_round=0, **SMALL)
    capture = Capture(model)
    model.learn(32 * 4, callback=capture)
    team = model._team_rollout()
    records = model._recorder.records
    obs0 = records[0][0]
    # entry c * 2 + i is agent i of copy c: the team's global state joins its two entries' local observations
    np.testing.assert_array_equal(team["obs"][:4], np.concatenate([obs0[0::2], obs0[1::2]], axis=1))
    np.testing.assert_array_equal(team["acts"][:4], np.stack([records[0][1][0::2], records[0][1][1::2]], axis=1))
    gen = reward_net_inputs(model.agent_layout, model.device, team["obs"], team["acts"], team["next_obs"], team["dones"])
    model.reward_net.eval()
    with th.no_grad():
        f = model.reward_net(*gen).numpy()
    expected = f - capture.log_probs.reshape(-1, 2).sum(axis=1)
    rewards = capture.rewards.reshape(-1, 2)
    np.testing.assert_allclose(rewards[:, 0], rewards[:, 1])
    np.testing.assert_allclose(rewards[:, 0], expected, rtol=1e-5, atol=1e-5)
    # the joint log-prob recomputed from the observations is the one the rollout stored
    np.testing.assert_allclose(capture.recomputed, capture.log_probs.reshape(-1, 2).sum(axis=1), atol=1e-5)


def test_decentralized_execution_and_counts(demos):
    model = SuperSuitPPO(ONION, demos, seed=0, **SMALL).learn(256)
    assert model.num_timesteps == 256 and model.gen_algo.num_timesteps == 512
    obs = demos.obs[:100].copy()
    joint, _ = model.predict(obs, deterministic=True)
    robot, _ = model.agent_policy("robot").predict(obs[:, :13], deterministic=True)
    np.testing.assert_array_equal(joint[:, 0], robot)
    shuffled = obs.copy()
    shuffled[:, 13:] = obs[np.random.default_rng(0).permutation(100), 13:]
    np.testing.assert_array_equal(model.predict(shuffled, deterministic=True)[0][:, 0], joint[:, 0])


def test_seeded_repeat_and_save_load(demos, tmp_path):
    a = SuperSuitPPO(ONION, demos, seed=1, **SMALL).learn(256)
    b = SuperSuitPPO(ONION, demos, seed=1, **SMALL).learn(256)
    for x, y in zip(a.gen_algo.policy.state_dict().values(), b.gen_algo.policy.state_dict().values()):
        assert th.equal(x, y)
    for x, y in zip(a.reward_net.state_dict().values(), b.reward_net.state_dict().values()):
        assert th.equal(x, y)
    a.save(tmp_path / "ss.zip")
    loaded = SuperSuitPPO.load(tmp_path / "ss.zip", ONION, demos)
    np.testing.assert_array_equal(loaded.predict(demos.obs[:50], deterministic=True)[0], a.predict(demos.obs[:50], deterministic=True)[0])
    np.testing.assert_array_equal(loaded.reward(demos.obs[:50], demos.acts[:50]), a.reward(demos.obs[:50], demos.acts[:50]))
    loaded.learn(128, reset_num_timesteps=False)
    with pytest.raises(FileNotFoundError, match="no SuperSuitPPO file"):  # as SB3's load and every trainer's
        SuperSuitPPO.load(tmp_path / "missing.zip", ONION)


def _rewrite_config(path, target, edit):
    """A copy of the file at ``path`` whose ``supersuit_ppo.json`` is ``edit(config)``."""
    with zipfile.ZipFile(path) as source, zipfile.ZipFile(target, "w") as out:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == "supersuit_ppo.json":
                data = json.dumps(edit(json.loads(data))).encode()
            out.writestr(info.filename, data)
    return target


def test_files_of_before_the_rename_name_the_copies_n_copies_and_still_load(demos, tmp_path):
    model = SuperSuitPPO(ONION, demos, seed=0, **{**SMALL, "n_envs": 3})
    model.save(tmp_path / "new.zip")
    with zipfile.ZipFile(tmp_path / "new.zip") as archive:
        config = json.loads(archive.read("supersuit_ppo.json"))
    assert config["n_envs"] == 3 and "n_copies" not in config  # written under the current name

    def old_key(c):  # the file as the code before the rename wrote it: same format, the key n_copies
        return {("n_copies" if k == "n_envs" else k): v for k, v in c.items()}

    old = _rewrite_config(tmp_path / "new.zip", tmp_path / "old.zip", old_key)
    loaded = SuperSuitPPO.load(old, ONION, demos)
    assert loaded.n_envs == 3 and loaded.gen_algo.n_envs == 6
    np.testing.assert_array_equal(loaded.predict(demos.obs[:50], deterministic=True)[0],
                                  model.predict(demos.obs[:50], deterministic=True)[0])
    loaded.save(tmp_path / "resaved.zip")  # saved again: under the current name
    with zipfile.ZipFile(tmp_path / "resaved.zip") as archive:
        assert json.loads(archive.read("supersuit_ppo.json"))["n_envs"] == 3
    both = _rewrite_config(tmp_path / "new.zip", tmp_path / "both.zip", lambda c: {**c, "n_copies": 3})
    with pytest.raises(ValueError, match="field 'n_copies' is the earlier name of n_envs"):
        SuperSuitPPO.load(both, ONION)
    neither = _rewrite_config(tmp_path / "new.zip", tmp_path / "neither.zip",
                              lambda c: {k: v for k, v in c.items() if k != "n_envs"})
    with pytest.raises(ValueError, match="field 'n_envs' is missing"):
        SuperSuitPPO.load(neither, ONION)


def test_the_earlier_name_n_copies_still_works_with_a_deprecation_warning(demos):
    small = {k: v for k, v in SMALL.items() if k != "n_envs"}
    with pytest.warns(DeprecationWarning, match="n_copies is now called n_envs"):
        model = SuperSuitPPO(ONION, demos, seed=0, n_copies=2, **small)
    assert model.n_envs == 2 and model.gen_algo.n_envs == 4
    with pytest.warns(DeprecationWarning, match="n_copies is now called n_envs"):
        assert model.n_copies == 2
    with pytest.raises(AttributeError):
        model.n_copies = 3  # read-only
    with pytest.raises(TypeError, match="give n_envs only"), pytest.warns(DeprecationWarning):
        SuperSuitPPO(ONION, demos, n_envs=2, n_copies=2, **small)


def test_padded_agents_on_the_continuous_domain():
    """Feeding's agents differ in widths (robot 25 obs / 7 actions, human 23 / 4): SuperSuit pads them; the padded
    action dims are not the human's choice, so they do not enter its log-prob."""
    from sb3_decairl.demos import JointDemos
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.envs.feeding import FeedingEnv
    from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

    venv = make_joint_vec_env(FeedingEnv, n_envs=2, seed=0)
    feeding = JointDemos.record(venv, FeedingScriptedExpert(venv.envs), n_pairs=200, seed=0)
    venv.close()
    model = SuperSuitPPO(FeedingEnv, feeding, seed=0, n_envs=2, n_steps=16, batch_size=32, n_epochs=1, demo_batch_size=32)
    model.learn(64)
    assert model.num_timesteps == 64
    actions, _ = model.predict(feeding.obs[:5])
    assert actions.shape == (5, 11)
    log_pi = model._joint_log_pi(feeding.obs[:5], feeding.acts[:5])
    entry = model._entry_actions(feeding.acts[:5]).reshape(5, 2, -1)
    assert np.all(entry[:, 1, 4:] == 0)
    assert log_pi.shape == (5,) and th.isfinite(log_pi).all()
    with pytest.raises(TypeError, match="ParallelEnv"):
        SuperSuitPPO(42, feeding)


def test_reward_inputs_and_counts_are_checked(demos):
    model = SuperSuitPPO(ONION, demos, seed=0, **SMALL)
    with pytest.raises(ValueError, match=r"must lie in \[0, 6\)"):
        model.reward(demos.obs[:3], demos.acts[:3] * 0 + 99)
    with pytest.raises(ValueError, match="integer dtype"):
        model.reward(demos.obs[:3], demos.acts[:3] + 0.5)
    with pytest.raises(ValueError, match="n_envs must be an integer >= 1"):
        SuperSuitPPO(ONION, demos, n_envs=1.5)
