"""DecAIRL's separate reward net (``separate_reward_net``, the default): the learned reward is a net of its own, trained
each round on the round's rollout beside the discriminator, so the policies are those without it, bit for bit; it is
what ``reward``, ``reward_net`` and ``reward_fn_of`` give, and a file keeps it (and resumes it)."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
import torch as th

from sb3_decairl.baselines import MAAIRL, DecGAIL
from sb3_decairl.dec_airl import DecAIRL
from sb3_decairl.dec_airl.dec_airl import REWARD_NET_BATCH_SIZE, REWARD_NET_UPDATES
from sb3_decairl.envs import OnionSortingVecEnv
from sb3_decairl.interop.imitation import reward_fn_of

SMALL = {"n_steps": 32, "batch_size": 64, "n_epochs": 1, "demo_batch_size": 64, "reward_hid_sizes": (16,),
         "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}}
ROUND = 4 * 32


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(600)


def _trainer(demos, cls=DecAIRL, **kwargs):
    return cls(OnionSortingVecEnv(4, seed=0), demos, seed=0, **{**SMALL, **kwargs})


def _edited(path, out, edit) -> None:
    """Copy the model file ``path`` to ``out`` with ``edit(config)`` applied to its ``dec_airl.json``."""
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "dec_airl.json":
                config = json.loads(data)
                edit(config)
                data = json.dumps(config).encode()
            dst.writestr(item, data)


def _params(module: th.nn.Module) -> th.Tensor:
    return th.cat([p.detach().flatten() for p in module.parameters()])


@pytest.mark.parametrize("options", [
    {},
    {"normalize_obs": True, "freeze_obs_stats": True, "normalize_gen_reward": True, "bc_epochs": 1},
    {"uniform_negatives": 0.5, "actor_warmup_steps": ROUND, "bc_state_weights": "balanced"},
    {"n_disc_updates_per_round": 0},
])
def test_the_policies_and_the_discriminator_are_those_without_it(demos, options):
    with_net = _trainer(demos, **options).learn(3 * ROUND)
    without = _trainer(demos, separate_reward_net=False, **options).learn(3 * ROUND)
    assert with_net.separate_reward_net and not without.separate_reward_net
    assert th.equal(_params(with_net.gen_algo.policy), _params(without.gen_algo.policy))
    assert th.equal(_params(with_net.discriminator.net), _params(without.discriminator.net))
    assert not th.equal(_params(with_net.reward_net), _params(with_net.discriminator.net))
    obs, acts = demos.obs[:50], demos.acts[:50]
    np.testing.assert_array_equal(with_net.predict(obs, deterministic=True)[0], without.predict(obs, deterministic=True)[0])
    assert not np.allclose(with_net.reward(obs, acts), without.reward(obs, acts))


def test_the_learned_reward_is_the_separate_net_and_it_trains_every_round(demos, monkeypatch):
    trainer = _trainer(demos, n_disc_updates_per_round=0)
    steps = []
    update = trainer.reward_discriminator.update
    monkeypatch.setattr(trainer.reward_discriminator, "update",
                        lambda expert, generated: steps.append((len(expert), len(generated))) or update(expert, generated))
    disc_before, net_before = _params(trainer.discriminator.net), _params(trainer.reward_net)
    trainer.learn(2 * ROUND)
    assert steps == [(min(REWARD_NET_BATCH_SIZE, ROUND), min(REWARD_NET_BATCH_SIZE, ROUND))] * (2 * REWARD_NET_UPDATES)
    assert th.equal(_params(trainer.discriminator.net), disc_before)  # no discriminator step was asked for
    assert not th.equal(_params(trainer.reward_net), net_before)
    obs, acts = demos.obs[:20], demos.acts[:20]
    with th.no_grad():
        trainer.reward_net.eval()
        g = trainer.reward_net.base(th.as_tensor(obs, dtype=th.float32), th.as_tensor(acts)).numpy()
        trainer.reward_net.train()
    np.testing.assert_allclose(trainer.reward(obs, acts), g, rtol=1e-6)
    reward_fn = reward_fn_of(trainer)
    np.testing.assert_allclose(reward_fn(obs, acts, obs, np.zeros(len(obs), dtype=bool)), g, rtol=1e-5)


def test_a_file_keeps_the_net_and_two_loads_resume_alike(demos, tmp_path):
    trainer = _trainer(demos).learn(2 * ROUND)
    trainer.save(tmp_path / "m.zip")
    with zipfile.ZipFile(tmp_path / "m.zip") as archive:
        assert json.loads(archive.read("dec_airl.json"))["separate_reward_net"] is True
    loaded = DecAIRL.load(tmp_path / "m.zip")
    obs, acts = demos.obs[:30], demos.acts[:30]
    np.testing.assert_array_equal(loaded.reward(obs, acts), trainer.reward(obs, acts))
    assert loaded.separate_reward_net and th.equal(_params(loaded.discriminator.net), _params(trainer.discriminator.net))
    runs = [DecAIRL.load(tmp_path / "m.zip", env=OnionSortingVecEnv(4, seed=0), demos=demos).learn(
        ROUND, reset_num_timesteps=False) for _ in range(2)]
    assert th.equal(_params(runs[0].reward_net), _params(runs[1].reward_net))
    assert not th.equal(_params(runs[0].reward_net), _params(loaded.reward_net))


def test_a_file_without_it_reads_as_the_discriminators_reward(demos, tmp_path):
    trainer = _trainer(demos, separate_reward_net=False).learn(ROUND)
    trainer.save(tmp_path / "m.zip")
    with zipfile.ZipFile(tmp_path / "m.zip") as archive:
        assert "separate_reward_net" not in json.loads(archive.read("dec_airl.json"))  # as files before the option
    loaded = DecAIRL.load(tmp_path / "m.zip")
    assert not loaded.separate_reward_net and loaded.reward_net is loaded.discriminator.net
    np.testing.assert_array_equal(loaded.reward(demos.obs[:10], demos.acts[:10]), trainer.reward(demos.obs[:10], demos.acts[:10]))


def test_a_file_of_the_net_without_its_streams_state_is_refused(demos, tmp_path):
    _trainer(demos).learn(ROUND).save(tmp_path / "m.zip")
    _edited(tmp_path / "m.zip", tmp_path / "bad.zip", lambda config: config["random_state"].pop("reward_net_sampling"))
    with pytest.raises(ValueError, match="reward_net_sampling"):
        DecAIRL.load(tmp_path / "bad.zip")


def test_a_file_that_says_it_has_the_net_but_lacks_it_is_refused(demos, tmp_path):
    _trainer(demos, separate_reward_net=False).learn(ROUND).save(tmp_path / "m.zip")

    def claim_the_net(config):
        config["random_state"]["reward_net_sampling"] = config["random_state"]["demo_sampling"]
        config["separate_reward_net"] = True

    _edited(tmp_path / "m.zip", tmp_path / "bad.zip", claim_the_net)
    with pytest.raises(ValueError, match="separate_reward_net"):
        DecAIRL.load(tmp_path / "bad.zip")


@pytest.mark.parametrize("cls", [MAAIRL, DecGAIL])
def test_trainers_without_a_joint_log_pi_take_false_only(demos, cls):
    assert not _trainer(demos, cls=cls).separate_reward_net
    with pytest.raises(ValueError, match="separate_reward_net=False only"):
        _trainer(demos, cls=cls, separate_reward_net=True)


@pytest.mark.parametrize("value", [1, "yes"])
def test_a_non_bool_is_refused(demos, value):
    with pytest.raises(TypeError, match="separate_reward_net must be a bool"):
        _trainer(demos, separate_reward_net=value)
