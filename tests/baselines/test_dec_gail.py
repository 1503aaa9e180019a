"""DecGAIL: GAIL's discriminator D(s, a) on the joint state and action (logit and gradient penalty by hand), the
generator reward -log(1 - D), DecAIRL's local actors and round, and its file (schema-checked, nothing unpickled)."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_decairl.algorithms import load_trainer
from sb3_decairl.baselines import DecGAIL
from sb3_decairl.baselines.dec_gail import DecGAILDiscriminator, gail_discriminator_step
from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.dec_airl.airl import reward_net_inputs
from sb3_decairl.envs import OnionSortingVecEnv

SMALL = {"n_steps": 32, "batch_size": 256, "n_epochs": 2, "demo_batch_size": 256, "reward_hid_sizes": (32, 32),
         "policy_kwargs": {"net_arch": {"pi": [32], "vf": [32]}}}


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(2000)


def small_trainer(demos, **kwargs) -> DecGAIL:
    return DecGAIL(OnionSortingVecEnv(4, seed=0), demos, seed=0, **{**SMALL, **kwargs})


def collect_batch(trainer: DecGAIL) -> tuple[np.ndarray, ...]:
    """One rollout of the current policy as the reward hook receives it (the policy restored afterwards)."""
    captured = []

    def capture(obs, acts, next_obs, dones):
        captured.append(tuple(np.array(x) for x in (obs, acts, next_obs, dones)))
        return np.zeros(len(dones), dtype=np.float32)

    hook, trainer.gen_algo.reward_fn = trainer.gen_algo.reward_fn, capture
    policy_state = {k: v.clone() for k, v in trainer.gen_algo.policy.state_dict().items()}
    try:
        trainer.gen_algo.learn(trainer.gen_algo.n_steps * trainer.gen_algo.n_envs)
    finally:
        trainer.gen_algo.reward_fn = hook
        trainer.gen_algo.policy.load_state_dict(policy_state)
    return captured[0]


# ---------------------------------------------------------------------- the discriminator by hand
def _tiny_layout() -> AgentLayout:
    return AgentLayout(["a", "b"], [spaces.Box(0, 1, (2,)), spaces.Box(0, 1, (1,))], [spaces.Discrete(3), spaces.Discrete(2)])


def _by_hand(disc: DecGAILDiscriminator, obs: np.ndarray, acts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The inputs ``x = [s, onehot(a_a), onehot(a_b)]`` and the logit ``w2 . tanh(W1 x + b1) + b2``, in numpy."""
    x = np.concatenate([obs, np.eye(3)[acts[:, 0]], np.eye(2)[acts[:, 1]]], axis=1)
    first, last = disc.net.mlp[0], disc.net.mlp[2]
    w1, b1 = first.weight.detach().numpy().astype(np.float64), first.bias.detach().numpy().astype(np.float64)
    w2, b2 = last.weight.detach().numpy()[0].astype(np.float64), float(last.bias.detach()[0])
    return x, np.tanh(x @ w1.T + b1) @ w2 + b2


def test_logit_loss_and_gradient_penalty_by_hand():
    th.manual_seed(0)
    layout = _tiny_layout()
    disc = DecGAILDiscriminator(layout, hid_sizes=(4,), activation="tanh", normalize_input=False)
    rng = np.random.default_rng(0)
    obs_e, obs_g = rng.random((5, 3)), rng.random((5, 3))
    acts_e = np.stack([rng.integers(3, size=5), rng.integers(2, size=5)], axis=1)
    acts_g = np.stack([rng.integers(3, size=5), rng.integers(2, size=5)], axis=1)
    alpha = rng.random(5)
    x_e, logit_e = _by_hand(disc, obs_e, acts_e)
    x_g, logit_g = _by_hand(disc, obs_g, acts_g)
    # the logit: the state-action net on (s, a) alone; the next state and the end flag are not read
    t = lambda a, dtype=th.float32: th.as_tensor(a, dtype=dtype)  # noqa: E731
    got = disc(t(obs_e), t(acts_e, th.long), t(obs_g), t(np.ones(5)))
    np.testing.assert_allclose(got.detach().numpy(), logit_e, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(disc.base(t(obs_e), t(acts_e, th.long)).detach().numpy(), logit_e, rtol=1e-5, atol=1e-6)
    # binary cross-entropy (expert 1, generator 0) and lam * mean((|grad_x d(x_mix)| - 1)^2) at the interpolates
    softplus = lambda z: np.log1p(np.exp(-np.abs(z))) + np.maximum(z, 0)  # noqa: E731
    bce = np.mean(np.concatenate([softplus(-logit_e), softplus(logit_g)]))
    first, last = disc.net.mlp[0], disc.net.mlp[2]
    w1, b1 = first.weight.detach().numpy().astype(np.float64), first.bias.detach().numpy().astype(np.float64)
    w2 = last.weight.detach().numpy()[0].astype(np.float64)
    mix = alpha[:, None] * x_e + (1 - alpha[:, None]) * x_g
    grads = (w2 * (1 - np.tanh(mix @ w1.T + b1) ** 2)) @ w1  # d logit / d x at each interpolate
    penalty = 7.0 * np.mean((np.linalg.norm(grads, axis=1) - 1.0) ** 2)
    before = [p.detach().clone() for p in disc.parameters()]
    stats = gail_discriminator_step(disc, th.optim.SGD(disc.parameters(), lr=0.1), [t(obs_e), t(acts_e, th.long)],
                                    [t(obs_g), t(acts_g, th.long)], t(alpha), grad_penalty=7.0)
    assert stats["loss"] == pytest.approx(bce, rel=1e-5)
    assert stats["grad_penalty"] == pytest.approx(penalty, rel=1e-4) and penalty > 1e-3
    assert stats["acc_expert"] == pytest.approx(np.mean(logit_e > 0)) and stats["acc_gen"] == pytest.approx(np.mean(logit_g < 0))
    assert any(not th.equal(a, b) for a, b in zip(before, disc.parameters()))  # it stepped
    # without the penalty the step's loss is the cross-entropy alone (and its penalty reported as 0)
    plain = gail_discriminator_step(disc, th.optim.SGD(disc.parameters(), lr=0.0), [t(obs_e), t(acts_e, th.long)],
                                    [t(obs_g), t(acts_g, th.long)], t(alpha), grad_penalty=0.0)
    assert plain["grad_penalty"] == 0.0
    # Co-GAIL's official form: the sum of the two terms' means (twice the mean on batches of equal size)
    _, logit_e = _by_hand(disc, obs_e, acts_e)
    _, logit_g = _by_hand(disc, obs_g, acts_g)
    summed = gail_discriminator_step(disc, th.optim.SGD(disc.parameters(), lr=0.0), [t(obs_e), t(acts_e, th.long)],
                                     [t(obs_g), t(acts_g, th.long)], t(alpha), grad_penalty=0.0, bce="sum")
    assert summed["loss"] == pytest.approx(np.mean(softplus(-logit_e)) + np.mean(softplus(logit_g)), rel=1e-5)
    assert summed["loss"] == pytest.approx(2 * plain["loss"], rel=1e-5)
    with pytest.raises(ValueError, match="bce must be one of"):
        gail_discriminator_step(disc, th.optim.SGD(disc.parameters(), lr=0.0), [t(obs_e), t(acts_e, th.long)],
                                [t(obs_g), t(acts_g, th.long)], t(alpha), grad_penalty=0.0, bce="max")


def test_the_logit_has_no_log_pi_term_and_the_reward_is_minus_log_one_minus_d(demos):
    trainer = small_trainer(demos, n_disc_updates_per_round=0)
    batch = collect_batch(trainer)
    obs, acts, next_obs, dones = reward_net_inputs(trainer.agent_layout, trainer.device, *batch)
    trainer.reward_net.eval()
    with th.no_grad():
        logits = trainer.discriminator_logits(obs, acts, next_obs, dones)
        net = trainer.reward_net.net
        by_hand = net.mlp(th.cat([net.obs_norm(obs), trainer.agent_layout.one_hot_actions(acts)], dim=1)).squeeze(-1)
        th.testing.assert_close(logits, by_hand)
        for param in trainer.gen_algo.policy.parameters():  # another policy: the same logits (no log pi in them)
            param.add_(0.5)
        th.testing.assert_close(trainer.discriminator_logits(obs, acts, next_obs, dones), logits)
    rewards = trainer.gen_algo.reward_fn(*batch)  # no discriminator step: the generator reward of these logits
    d = th.sigmoid(logits).numpy()
    np.testing.assert_allclose(rewards, -np.log(1.0 - d), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(trainer.reward(batch[0], batch[1]), logits.numpy(), rtol=1e-5, atol=1e-6)


def test_discriminator_accuracy_rises_on_separable_data(demos):
    """Expert rows against one rollout of the untrained (near-uniform) team: the accuracy rises from chance; the
    gradient penalty holds the logits back (it regularizes), so without it the accuracy rises further and faster."""
    final = {}
    for grad_penalty in (10.0, 0.0):
        trainer = small_trainer(demos, n_disc_updates_per_round=1, disc_lr=3e-3, grad_penalty=grad_penalty)
        batch = collect_batch(trainer)
        accs, losses = [], []
        for _ in range(150):
            trainer.gen_algo.reward_fn(*batch)
            accs.append(trainer._disc_stats["acc"])
            losses.append(trainer._disc_stats["loss"])
        assert set(trainer._disc_stats) == {"loss", "grad_penalty", "acc", "acc_expert", "acc_gen"}
        assert 0.3 <= accs[0] <= 0.7, accs[:5]  # an untrained discriminator cannot tell them apart
        assert np.mean(losses[-10:]) < 0.8 * losses[0], (losses[0], losses[-10:])
        final[grad_penalty] = (np.mean(accs[-10:]), np.mean(losses[-10:]))
    assert final[10.0][0] > 0.75 and final[0.0][0] > 0.9, final
    assert final[0.0][1] < final[10.0][1], final


# ---------------------------------------------------------------------- arguments, file, face
def test_arguments_that_do_not_apply_are_refused(demos):
    env = OnionSortingVecEnv(2, seed=0)
    with pytest.raises(ValueError, match="GAIL's -log\\(1 - D\\)"):
        DecGAIL(env, demos, gen_reward="airl")
    with pytest.raises(TypeError, match="no shaping potential"):
        DecGAIL(env, demos, potential_hid_sizes=(8,))
    with pytest.raises(TypeError, match="no shaping potential"):
        DecGAIL(env, demos, disc_gamma=0.9)
    with pytest.raises(ValueError, match="grad_penalty must be >= 0"):
        DecGAIL(env, demos, grad_penalty=-1.0)
    trainer = DecGAIL(env, demos, grad_penalty=3.0, n_steps=16, batch_size=16)
    assert trainer.grad_penalty == 3.0 and trainer.gen_algo.policy.actor_obs == "local"  # DecAIRL's local actors


def test_save_load_predict_and_a_hostile_file(demos, tmp_path):
    trainer = small_trainer(demos, grad_penalty=4.0).learn(256)
    trainer.save(tmp_path / "m.zip")
    with zipfile.ZipFile(tmp_path / "m.zip") as archive:
        config = json.loads(archive.read("dec_airl.json"))
        members = sorted(archive.namelist())
    assert members == ["dec_airl.json", "generator.pth", "reward_net.pth"]
    assert (config["format"], config["algorithm"], config["grad_penalty"]) == ("sb3_decairl.DecGAIL/1", "DecGAIL", 4.0)
    assert set(config["reward_net"]) == {"hid_sizes", "activation", "normalize_input"}
    for loaded in (DecGAIL.load(tmp_path / "m.zip"), load_trainer(tmp_path / "m.zip")):
        assert type(loaded) is DecGAIL and loaded.grad_penalty == 4.0 and loaded.num_timesteps == trainer.num_timesteps
        np.testing.assert_array_equal(loaded.reward(demos.obs[:50], demos.acts[:50]), trainer.reward(demos.obs[:50], demos.acts[:50]))
        np.testing.assert_array_equal(loaded.predict(demos.obs[:50], deterministic=True)[0],
                                      trainer.predict(demos.obs[:50], deterministic=True)[0])
    # the format's schema is checked before anything is built
    config["grad_penalty"] = -1
    with zipfile.ZipFile(tmp_path / "m.zip") as source, zipfile.ZipFile(tmp_path / "bad.zip", "w") as out:
        for name in source.namelist():
            out.writestr(name, json.dumps(config) if name == "dec_airl.json" else source.read(name))
    with pytest.raises(ValueError, match="member 'dec_airl.json': field 'grad_penalty' must be a finite number >= 0"):
        load_trainer(tmp_path / "bad.zip")
    # a sibling's load says which trainer the file holds
    from sb3_decairl import DecAIRL
    from sb3_decairl.baselines import MAAIRL

    for other in (DecAIRL, MAAIRL):
        with pytest.raises(ValueError, match=f"holds a DecGAIL trainer, not a {other.__name__}"):
            other.load(tmp_path / "m.zip")
    with pytest.raises(ValueError, match="holds a DecAIRL trainer, not a DecGAIL"):
        DecAIRL(OnionSortingVecEnv(2, seed=0), demos, n_steps=16, batch_size=16).save(tmp_path / "airl.zip")
        DecGAIL.load(tmp_path / "airl.zip")
